// The Euler characteristic of a voxel level set's surface from local lattice terms, the
// closing's candidate sets and the distance transforms behind them (detail/voxel_euler.hpp;
// used by close_tunnels and close_handles).
//
// Local Euler characteristic. Marching cubes triangulates each loop of a cell without
// interior vertices (m - 2 triangles, m - 3 diagonals) or with one (m triangles, m spokes),
// so each loop contributes F - E_inside + V_inside = 1. The remaining vertices are the
// crossed lattice edges and the remaining edges the face segments (one per face with two
// crossed edges, two on an ambiguous face), each counted once in the lattice. Hence
//   chi(surface) = sum over cells of loops - sum over faces of segments + crossed edges,
// a sum of local terms. For a binary mask at 0.5 every ambiguous face has saddle value
// 0.5 = iso, which joins the outside pair (each inside corner is cut off on its own), so the
// loops of a cell depend on its 8 corner bits alone: a 256-entry table built here from the
// face rule (tests compare the sum with analyze_topology on extracted surfaces).
//
// Distance transforms: exact squared Euclidean, separable (Felzenszwalb and Huttenlocher
// 2012), in index units, parallel over lattice lines.
//
// The grey-value surface's loops (grey_loop_table): the cell's loops taken from its corner
// signs and the decisions of its ambiguous faces as marching cubes makes them (the
// asymptotic decider: the inside pair of a face is joined when d0 d2 > d1 d3 for the inside
// diagonal, d = F - iso), so the loops are those of the extracted grey-value surface.
#include "detail/voxel_euler.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <vector>

namespace isoparam::detail {

namespace {

// The binary mask's loops per corner configuration: the grey-value table's with every
// ambiguous face's inside corners cut off (decision 0 on all six faces).
std::array<std::uint8_t, 256> build_loop_table() {
  std::array<std::uint8_t, 256> table{};
  const std::vector<std::uint8_t>& grey = grey_loop_table();
  for (std::size_t cfg = 0; cfg < 256; ++cfg) table[cfg] = grey[cfg * 64];
  return table;
}

std::vector<std::uint8_t> build_grey_loop_table() {
  std::vector<std::uint8_t> table(256 * 64, 0);
  std::array<std::array<int, 2>, 12> edge{};
  int ne = 0;
  for (int c = 0; c < 8; ++c)
    for (int a = 0; a < 3; ++a)
      if (!(c & (1 << a))) edge[static_cast<std::size_t>(ne++)] = {c, c | (1 << a)};
  auto edge_id = [&](int p, int q) {
    for (int e = 0; e < 12; ++e) {
      const auto& ed = edge[static_cast<std::size_t>(e)];
      if ((ed[0] == p && ed[1] == q) || (ed[0] == q && ed[1] == p)) return e;
    }
    return -1;
  };
  for (int cfg = 0; cfg < 256; ++cfg)
    for (int dec = 0; dec < 64; ++dec) {
      auto in = [&](int c) { return (cfg >> c) & 1; };
      std::array<int, 12> parent{};
      std::iota(parent.begin(), parent.end(), 0);
      auto find = [&](int x) {
        while (parent[static_cast<std::size_t>(x)] != x) x = parent[static_cast<std::size_t>(x)];
        return x;
      };
      auto unite = [&](int a, int b) { parent[static_cast<std::size_t>(find(a))] = find(b); };
      for (int a = 0; a < 3; ++a)
        for (int s = 0; s < 2; ++s) {
          const int u = (a + 1) % 3, w = (a + 2) % 3;
          const int base = s << a;
          const int q[4] = {base, base | (1 << u), base | (1 << u) | (1 << w), base | (1 << w)};
          int fe[4];
          int crossed = 0;
          for (int i = 0; i < 4; ++i) {
            fe[i] = edge_id(q[i], q[(i + 1) % 4]);
            crossed += in(q[i]) != in(q[(i + 1) % 4]) ? 1 : 0;
          }
          if (crossed == 2) {
            int first = -1;
            for (int i = 0; i < 4; ++i)
              if (in(q[i]) != in(q[(i + 1) % 4])) {
                if (first < 0)
                  first = fe[i];
                else
                  unite(first, fe[i]);
              }
          } else if (crossed == 4) {
            // Joined inside pair: the outside corners are cut off; else the inside ones.
            const int joined = (dec >> (2 * a + s)) & 1;
            for (int i = 0; i < 4; ++i)
              if (in(q[i]) != joined) unite(fe[(i + 3) % 4], fe[i]);
          }
        }
      int loops = 0;
      for (int e = 0; e < 12; ++e) {
        const auto& ed = edge[static_cast<std::size_t>(e)];
        if (in(ed[0]) != in(ed[1]) && find(e) == e) ++loops;
      }
      table[static_cast<std::size_t>(cfg * 64 + dec)] = static_cast<std::uint8_t>(loops);
    }
  return table;
}

}  // namespace

const std::array<std::uint8_t, 256>& loop_table() {
  static const std::array<std::uint8_t, 256> table = build_loop_table();
  return table;
}

const std::vector<std::uint8_t>& grey_loop_table() {
  static const std::vector<std::uint8_t> table = build_grey_loop_table();
  return table;
}

void touched_elements(const Dims& d, const std::vector<std::int64_t>& set,
                      std::vector<std::int64_t>& cells, std::vector<std::int64_t>& faces,
                      std::vector<std::int64_t>& edges) {
  cells.clear();
  faces.clear();
  edges.clear();
  for (const std::int64_t p : set) {
    const std::int64_t i = p % d.nx, j = (p / d.nx) % d.ny, k = p / (d.nx * d.ny);
    for (int c = 0; c < 8; ++c) {
      const std::int64_t a = i - (c & 1), b = j - ((c >> 1) & 1), e = k - ((c >> 2) & 1);
      if (a >= 0 && b >= 0 && e >= 0) cells.push_back(d.at(a, b, e));
    }
    const std::int64_t q[3] = {i, j, k};
    for (int ax = 0; ax < 3; ++ax) {
      const int u = (ax + 1) % 3, w = (ax + 2) % 3;
      for (int m = 0; m < 4; ++m) {
        std::int64_t r[3] = {q[0], q[1], q[2]};
        r[u] -= m & 1;
        r[w] -= (m >> 1) & 1;
        if (r[0] >= 0 && r[1] >= 0 && r[2] >= 0) faces.push_back(d.at(r[0], r[1], r[2]) * 3 + ax);
      }
      std::int64_t r[3] = {q[0], q[1], q[2]};
      edges.push_back(d.at(r[0], r[1], r[2]) * 3 + ax);
      r[ax] -= 1;
      if (r[ax] >= 0) edges.push_back(d.at(r[0], r[1], r[2]) * 3 + ax);
    }
  }
  for (auto* v : {&cells, &faces, &edges}) {
    std::sort(v->begin(), v->end());
    v->erase(std::unique(v->begin(), v->end()), v->end());
  }
}

void edt(std::vector<float>& f, const Dims& d, const Index3& lo, const Index3& hi) {
  const std::int64_t stride[3] = {1, d.nx, d.nx * d.ny};
  for (int a = 0; a < 3; ++a) {
    const int u = (a + 1) % 3, w = (a + 2) % 3;
    const std::int64_t len = hi[static_cast<std::size_t>(a)] - lo[static_cast<std::size_t>(a)];
    const std::int64_t nu = hi[static_cast<std::size_t>(u)] - lo[static_cast<std::size_t>(u)];
    const std::int64_t nw = hi[static_cast<std::size_t>(w)] - lo[static_cast<std::size_t>(w)];
    tbb::parallel_for(
        tbb::blocked_range<std::int64_t>(0, nu * nw, 64),
        [&](const tbb::blocked_range<std::int64_t>& r) {
          std::vector<float> g(static_cast<std::size_t>(len)), z(static_cast<std::size_t>(len) + 1);
          std::vector<std::int64_t> v(static_cast<std::size_t>(len));
          for (std::int64_t line = r.begin(); line < r.end(); ++line) {
            const std::int64_t cu = lo[static_cast<std::size_t>(u)] + line % nu;
            const std::int64_t cw = lo[static_cast<std::size_t>(w)] + line / nu;
            const std::int64_t base =
                cu * stride[u] + cw * stride[w] + lo[static_cast<std::size_t>(a)] * stride[a];
            for (std::int64_t q = 0; q < len; ++q)
              g[static_cast<std::size_t>(q)] = f[static_cast<std::size_t>(base + q * stride[a])];
            // Lower envelope of parabolas (skipping far points).
            std::int64_t kk = -1;
            for (std::int64_t q = 0; q < len; ++q) {
              const float gq = g[static_cast<std::size_t>(q)];
              if (gq >= kFar) continue;
              const auto fq = static_cast<double>(gq) + static_cast<double>(q * q);
              while (kk >= 0) {
                const std::int64_t p = v[static_cast<std::size_t>(kk)];
                const double fp = static_cast<double>(g[static_cast<std::size_t>(p)]) +
                                  static_cast<double>(p * p);
                const double s = (fq - fp) / (2.0 * static_cast<double>(q - p));
                if (s <= static_cast<double>(z[static_cast<std::size_t>(kk)])) {
                  --kk;
                } else {
                  break;
                }
              }
              ++kk;
              v[static_cast<std::size_t>(kk)] = q;
              if (kk == 0) {
                z[0] = -kFar;
              } else {
                const std::int64_t p = v[static_cast<std::size_t>(kk - 1)];
                const double fp = static_cast<double>(g[static_cast<std::size_t>(p)]) +
                                  static_cast<double>(p * p);
                z[static_cast<std::size_t>(kk)] =
                    static_cast<float>((fq - fp) / (2.0 * static_cast<double>(q - p)));
              }
            }
            if (kk < 0) continue;  // no feature on this line: all stay far
            std::int64_t m = 0;
            for (std::int64_t q = 0; q < len; ++q) {
              while (m < kk && static_cast<double>(z[static_cast<std::size_t>(m + 1)]) <
                                   static_cast<double>(q))
                ++m;
              const std::int64_t p = v[static_cast<std::size_t>(m)];
              const double dq = static_cast<double>(q - p);
              f[static_cast<std::size_t>(base + q * stride[a])] =
                  static_cast<float>(dq * dq + static_cast<double>(g[static_cast<std::size_t>(p)]));
            }
          }
        });
  }
}

std::vector<std::vector<std::int64_t>> closing_sets(const Bits& bits, const Dims& d,
                                                    const Index3& lo, const Index3& hi,
                                                    std::int32_t r, std::vector<float>& f,
                                                    std::vector<std::int32_t>& label) {
  const auto np = static_cast<std::size_t>(d.nx * d.ny * d.nz);
  const double r2 = static_cast<double>(r) * r;
  auto for_box = [&](auto&& fn) {
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(lo[2], hi[2], 1),
                      [&](const tbb::blocked_range<std::int64_t>& rz) {
                        for (std::int64_t k = rz.begin(); k < rz.end(); ++k)
                          for (std::int64_t j = lo[1]; j < hi[1]; ++j)
                            for (std::int64_t i = lo[0]; i < hi[0]; ++i)
                              fn(static_cast<std::size_t>(d.at(i, j, k)));
                      });
  };
  // Dilation: within r of an inside voxel. Erosion of it: more than r from a voxel
  // outside the dilation.
  std::vector<std::uint8_t> dil(np, 0);
  if (r == 1) {
    // The ball of radius 1 is a voxel and its face neighbours: the same sets without the
    // transforms (f > r2 marks the eroded voxels, as the transform would).
    auto all_or_any = [&](std::size_t p, const std::vector<std::uint8_t>& m, bool all) {
      const auto q = static_cast<std::int64_t>(p);
      const std::int64_t c[3] = {q % d.nx, (q / d.nx) % d.ny, q / (d.nx * d.ny)};
      const std::int64_t stride[3] = {1, d.nx, d.nx * d.ny};
      for (std::size_t a = 0; a < 3; ++a)
        for (const std::int64_t s : {-1, 1}) {
          if (c[a] + s < lo[a] || c[a] + s >= hi[a]) continue;
          const bool v = m[static_cast<std::size_t>(q + s * stride[a])] != 0;
          if (all ? !v : v) return !all;
        }
      return all;
    };
    for_box([&](std::size_t p) { dil[p] = bits[p] || all_or_any(p, bits, false) ? 1 : 0; });
    f.assign(np, 0.0f);
    for_box([&](std::size_t p) { f[p] = dil[p] && all_or_any(p, dil, true) ? kFar : 0.0f; });
  } else {
    f.assign(np, kFar);
    for_box([&](std::size_t p) { f[p] = bits[p] ? 0.0f : kFar; });
    edt(f, d, lo, hi);
    for_box([&](std::size_t p) { dil[p] = static_cast<double>(f[p]) <= r2 ? 1 : 0; });
    for_box([&](std::size_t p) { f[p] = dil[p] ? kFar : 0.0f; });
    edt(f, d, lo, hi);
  }
  // Candidates: closed but not inside; 26-connected sets, labelled in raster order.
  std::vector<std::vector<std::int64_t>> sets;
  std::fill(label.begin(), label.end(), -1);
  std::vector<std::int64_t> stack;
  auto candidate = [&](std::size_t p) {
    return dil[p] && static_cast<double>(f[p]) > r2 && !bits[p];
  };
  for (std::int64_t k = lo[2]; k < hi[2]; ++k)
    for (std::int64_t j = lo[1]; j < hi[1]; ++j)
      for (std::int64_t i = lo[0]; i < hi[0]; ++i) {
        const auto p = static_cast<std::size_t>(d.at(i, j, k));
        if (label[p] >= 0 || !candidate(p)) continue;
        const auto id = static_cast<std::int32_t>(sets.size());
        sets.emplace_back();
        label[p] = id;
        stack.assign(1, static_cast<std::int64_t>(p));
        while (!stack.empty()) {
          const std::int64_t q = stack.back();
          stack.pop_back();
          sets.back().push_back(q);
          const std::int64_t qi = q % d.nx, qj = (q / d.nx) % d.ny, qk = q / (d.nx * d.ny);
          for (std::int64_t dz = -1; dz <= 1; ++dz)
            for (std::int64_t dy = -1; dy <= 1; ++dy)
              for (std::int64_t dx = -1; dx <= 1; ++dx) {
                const std::int64_t x = qi + dx, y = qj + dy, z = qk + dz;
                if (x < lo[0] || y < lo[1] || z < lo[2] || x >= hi[0] || y >= hi[1] || z >= hi[2])
                  continue;
                const auto s = static_cast<std::size_t>(d.at(x, y, z));
                if (label[s] >= 0 || !candidate(s)) continue;
                label[s] = id;
                stack.push_back(static_cast<std::int64_t>(s));
              }
        }
        std::sort(sets.back().begin(), sets.back().end());
      }
  return sets;
}

}  // namespace isoparam::detail
