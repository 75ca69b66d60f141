// Closing tunnels in a binary mask (disks.hpp: close_tunnels, mask_surface_euler).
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
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <functional>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <type_traits>

#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/vec.hpp"
#include "isoparam/topology.hpp"
#include "isoparam/detail/timing.hpp"

namespace isoparam {

void TunnelClosingOptions::validate() const {
  if (!std::isfinite(iso)) throw InvalidInput("close tunnels: iso must be finite");
  if (max_radius < 1 || max_radius > 64)
    throw InvalidInput("close tunnels: max_radius must be in [1, 64] voxels, got " +
                       std::to_string(max_radius));
  if (!(max_changed_fraction >= 0.0 && max_changed_fraction <= 1.0))
    throw InvalidInput("close tunnels: max_changed_fraction must be in [0, 1], got " +
                       format_double(max_changed_fraction));
  mc.validate();
}

namespace {

using Bits = std::vector<std::uint8_t>;

const std::vector<std::uint8_t>& grey_loop_table();  // below

// The binary mask's loops per corner configuration: the grey-value table's with every
// ambiguous face's inside corners cut off (decision 0 on all six faces).
std::array<std::uint8_t, 256> build_loop_table() {
  std::array<std::uint8_t, 256> table{};
  const std::vector<std::uint8_t>& grey = grey_loop_table();
  for (std::size_t cfg = 0; cfg < 256; ++cfg) table[cfg] = grey[cfg * 64];
  return table;
}

const std::array<std::uint8_t, 256>& loop_table() {
  static const std::array<std::uint8_t, 256> table = build_loop_table();
  return table;
}

Bits binarize(const Volume& v, double iso) {
  Bits out(static_cast<std::size_t>(v.lattice().points()));
  v.visit([&](auto data) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out.size(), 1 << 16),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i < r.end(); ++i)
                          out[i] = static_cast<double>(data[i]) > iso ? 1 : 0;
                      });
  });
  return out;
}

/// The local terms of chi for the elements whose lowest corner is q, given an inside test.
struct Dims {
  std::int64_t nx, ny, nz;
  std::int64_t at(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return i + nx * (j + ny * k);
  }
};

template <class In>
std::int64_t cell_term(const Dims& d, std::int64_t i, std::int64_t j, std::int64_t k,
                       const In& in) {
  if (i + 1 >= d.nx || j + 1 >= d.ny || k + 1 >= d.nz) return 0;
  int cfg = 0;
  for (int c = 0; c < 8; ++c)
    if (in(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1))) cfg |= 1 << c;
  return loop_table()[static_cast<std::size_t>(cfg)];
}

/// Face with normal axis a and lowest corner (i, j, k): minus its segments.
template <class In>
std::int64_t face_term(const Dims& d, int a, std::int64_t i, std::int64_t j, std::int64_t k,
                       const In& in) {
  const std::int64_t n[3] = {d.nx, d.ny, d.nz};
  const std::int64_t p[3] = {i, j, k};
  const int u = (a + 1) % 3, w = (a + 2) % 3;
  if (p[u] + 1 >= n[u] || p[w] + 1 >= n[w]) return 0;
  bool c[4];
  for (int m = 0; m < 4; ++m) {
    std::int64_t q[3] = {i, j, k};
    if (m == 1 || m == 2) ++q[u];
    if (m == 2 || m == 3) ++q[w];
    c[m] = in(q[0], q[1], q[2]);
  }
  int crossed = 0;
  for (int m = 0; m < 4; ++m) crossed += c[m] != c[(m + 1) % 4] ? 1 : 0;
  return -(crossed / 2);
}

/// Edge along axis a from (i, j, k): 1 if crossed.
template <class In>
std::int64_t edge_term(const Dims& d, int a, std::int64_t i, std::int64_t j, std::int64_t k,
                       const In& in) {
  std::int64_t q[3] = {i, j, k};
  const std::int64_t n[3] = {d.nx, d.ny, d.nz};
  if (q[a] + 1 >= n[a]) return 0;
  const bool x = in(q[0], q[1], q[2]);
  ++q[a];
  return x != in(q[0], q[1], q[2]) ? 1 : 0;
}

// chi over the whole lattice: `cell(i, j, k)` gives a cell's term (the binary mask's loops,
// or the grey-value surface's, below), the faces and edges come from the inside test.
template <class In, class Cell>
std::int64_t euler_sum(const Dims& d, const In& in, const Cell& cell) {
  return tbb::parallel_reduce(
      tbb::blocked_range<std::int64_t>(0, d.nz, 1), std::int64_t{0},
      [&](const tbb::blocked_range<std::int64_t>& r, std::int64_t acc) {
        for (std::int64_t k = r.begin(); k < r.end(); ++k)
          for (std::int64_t j = 0; j < d.ny; ++j)
            for (std::int64_t i = 0; i < d.nx; ++i) {
              acc += cell(i, j, k);
              for (int a = 0; a < 3; ++a)
                acc += face_term(d, a, i, j, k, in) + edge_term(d, a, i, j, k, in);
            }
        return acc;
      },
      [](std::int64_t a, std::int64_t b) { return a + b; });
}

/// The cells, faces and edges (keys: linear, and linear * 3 + axis) with a corner in `set`.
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

/// Change of chi when the voxels `set` (linear indices) become inside. The elements
/// touched are those with a corner in the set; each is counted once (by its key).
std::int64_t euler_change(const Dims& d, const Bits& mask, const std::vector<std::int64_t>& set,
                          const std::vector<std::int32_t>& label, std::int32_t id) {
  std::vector<std::int64_t> cells, faces, edges;  // keys: linear * 3 + axis for faces/edges
  touched_elements(d, set, cells, faces, edges);
  auto before = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return mask[static_cast<std::size_t>(d.at(i, j, k))] != 0;
  };
  auto after = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    const auto p = static_cast<std::size_t>(d.at(i, j, k));
    return mask[p] != 0 || label[p] == id;
  };
  std::int64_t delta = 0;
  auto split = [&](std::int64_t lin, std::int64_t& i, std::int64_t& j, std::int64_t& k) {
    i = lin % d.nx;
    j = (lin / d.nx) % d.ny;
    k = lin / (d.nx * d.ny);
  };
  std::int64_t i = 0, j = 0, k = 0;
  for (const std::int64_t c : cells) {
    split(c, i, j, k);
    delta += cell_term(d, i, j, k, after) - cell_term(d, i, j, k, before);
  }
  for (const std::int64_t f : faces) {
    split(f / 3, i, j, k);
    const int ax = static_cast<int>(f % 3);
    delta += face_term(d, ax, i, j, k, after) - face_term(d, ax, i, j, k, before);
  }
  for (const std::int64_t e : edges) {
    split(e / 3, i, j, k);
    const int ax = static_cast<int>(e % 3);
    delta += edge_term(d, ax, i, j, k, after) - edge_term(d, ax, i, j, k, before);
  }
  return delta;
}

// ---- The grey-value surface's Euler characteristic (close_handles) ----------------------
// The same sum, with the cell's loops taken from its corner signs and the decisions of its
// ambiguous faces as marching cubes makes them (the asymptotic decider: the inside pair of a
// face is joined when d0 d2 > d1 d3 for the inside diagonal, d = F - iso), so the loops
// are those of the extracted grey-value surface.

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

const std::vector<std::uint8_t>& grey_loop_table() {
  static const std::vector<std::uint8_t> table = build_grey_loop_table();
  return table;
}

/// The loops of the grey-value cell with lowest corner (i, j, k); val(i, j, k) = F - iso.
template <class Val>
std::int64_t grey_cell_term(const Dims& d, std::int64_t i, std::int64_t j, std::int64_t k,
                            const Val& val) {
  if (i + 1 >= d.nx || j + 1 >= d.ny || k + 1 >= d.nz) return 0;
  double v[8];
  int cfg = 0;
  for (int c = 0; c < 8; ++c) {
    v[c] = val(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
    if (v[c] > 0.0) cfg |= 1 << c;
  }
  int dec = 0;
  for (int a = 0; a < 3; ++a)
    for (int s = 0; s < 2; ++s) {
      const int u = (a + 1) % 3, w = (a + 2) % 3;
      const int base = s << a;
      const int q[4] = {base, base | (1 << u), base | (1 << u) | (1 << w), base | (1 << w)};
      const bool i0 = v[q[0]] > 0.0, i1 = v[q[1]] > 0.0, i2 = v[q[2]] > 0.0, i3 = v[q[3]] > 0.0;
      if (!(i0 == i2 && i1 == i3 && i0 != i1)) continue;  // not ambiguous
      const double p02 = v[q[0]] * v[q[2]], p13 = v[q[1]] * v[q[3]];
      if (i0 ? (p02 > p13) : (p13 > p02)) dec |= 1 << (2 * a + s);
    }
  return grey_loop_table()[static_cast<std::size_t>(cfg * 64 + dec)];
}

template <class In>
std::int64_t euler_sum(const Dims& d, const In& in) {
  return euler_sum(d, in, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return cell_term(d, i, j, k, in);
  });
}

template <class Val>
std::int64_t grey_euler_sum(const Dims& d, const Val& val) {
  auto in = [&](std::int64_t i, std::int64_t j, std::int64_t k) { return val(i, j, k) > 0.0; };
  return euler_sum(d, in, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return grey_cell_term(d, i, j, k, val);
  });
}


/// Change of the grey surface's chi when the voxels of `set` (changed(p) true for exactly
/// those) take the values `proposed`.
template <class Changed>
std::int64_t grey_euler_change(const Dims& d, const std::vector<float>& g, double iso,
                               const std::vector<std::int64_t>& set, const Changed& changed,
                               const std::vector<float>& proposed) {
  std::vector<std::int64_t> cells, faces, edges;
  touched_elements(d, set, cells, faces, edges);
  auto before = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<double>(g[static_cast<std::size_t>(d.at(i, j, k))]) - iso;
  };
  auto after = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    const auto p = static_cast<std::size_t>(d.at(i, j, k));
    return static_cast<double>(changed(p) ? proposed[p] : g[p]) - iso;
  };
  auto in_before = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return before(i, j, k) > 0.0;
  };
  auto in_after = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return after(i, j, k) > 0.0;
  };
  std::int64_t delta = 0;
  for (const std::int64_t c : cells) {
    const std::int64_t i = c % d.nx, j = (c / d.nx) % d.ny, k = c / (d.nx * d.ny);
    delta += grey_cell_term(d, i, j, k, after) - grey_cell_term(d, i, j, k, before);
  }
  for (const std::int64_t f : faces) {
    const std::int64_t c = f / 3, i = c % d.nx, j = (c / d.nx) % d.ny, k = c / (d.nx * d.ny);
    const int ax = static_cast<int>(f % 3);
    delta += face_term(d, ax, i, j, k, in_after) - face_term(d, ax, i, j, k, in_before);
  }
  for (const std::int64_t e : edges) {
    const std::int64_t c = e / 3, i = c % d.nx, j = (c / d.nx) % d.ny, k = c / (d.nx * d.ny);
    const int ax = static_cast<int>(e % 3);
    delta += edge_term(d, ax, i, j, k, in_after) - edge_term(d, ax, i, j, k, in_before);
  }
  return delta;
}

/// Whether the voxels outside `solid` that touch `t` (26-neighbours, not in t) stay
/// connected to each other (6-connected outside the solid and t) within `limit` visited
/// voxels: then adding t to the solid splits nothing off the rest, and a rise of chi is a
/// handle closed. Serial; `stamp` (one per voxel, all below `*tick` on entry) is scratch.
bool stays_connected(const Dims& d, const Bits& solid, const std::vector<std::int64_t>& t,
                     const std::function<bool(std::size_t)>& in_t, std::uint64_t limit,
                     std::vector<std::uint32_t>& stamp, std::uint32_t* tick) {
  const std::uint32_t target = ++*tick, seen = ++*tick;
  std::vector<std::int64_t> touch;
  for (const std::int64_t p : t) {
    const std::int64_t i = p % d.nx, j = (p / d.nx) % d.ny, k = p / (d.nx * d.ny);
    for (std::int64_t dz = -1; dz <= 1; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          const std::int64_t x = i + dx, y = j + dy, z = k + dz;
          if (x < 0 || y < 0 || z < 0 || x >= d.nx || y >= d.ny || z >= d.nz) continue;
          const auto q = static_cast<std::size_t>(d.at(x, y, z));
          if (solid[q] || in_t(q) || stamp[q] == target) continue;
          stamp[q] = target;
          touch.push_back(static_cast<std::int64_t>(q));
        }
  }
  if (touch.size() <= 1) return !touch.empty();  // none: t was a piece of its own
  // Breadth-first from all of them at once, a front per group (union-find over the
  // touching voxels): fronts that meet join; a group whose front dies out is enclosed.
  std::vector<std::uint32_t> parent(touch.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::size_t groups = touch.size();
  std::unordered_map<std::int64_t, std::uint32_t> owner;
  std::vector<std::int64_t> front = touch, next;
  for (std::uint32_t k = 0; k < touch.size(); ++k) {
    stamp[static_cast<std::size_t>(touch[k])] = seen;
    owner[touch[k]] = k;
  }
  const std::int64_t n[3] = {d.nx, d.ny, d.nz};
  const std::int64_t stride[3] = {1, d.nx, d.nx * d.ny};
  std::uint64_t visited = touch.size();
  std::vector<std::uint8_t> alive(touch.size());
  while (groups > 1) {
    if (visited > limit || front.empty()) return false;
    next.clear();
    for (const std::int64_t p : front) {
      const std::uint32_t gp = owner[p];
      const std::int64_t c[3] = {p % d.nx, (p / d.nx) % d.ny, p / (d.nx * d.ny)};
      for (int a = 0; a < 3; ++a)
        for (const std::int64_t s : {-1, 1}) {
          if (c[a] + s < 0 || c[a] + s >= n[a]) continue;
          const std::int64_t q = p + s * stride[a];
          const auto uq = static_cast<std::size_t>(q);
          if (solid[uq] || in_t(uq)) continue;
          if (stamp[uq] == seen) {
            const std::uint32_t x = find(gp), y = find(owner[q]);
            if (x != y) {
              parent[x] = y;
              if (--groups == 1) return true;
            }
            continue;
          }
          stamp[uq] = seen;
          owner[q] = gp;
          next.push_back(q);
          ++visited;
        }
    }
    // A group with nothing left to grow is enclosed: t would seal it off.
    std::fill(alive.begin(), alive.end(), 0);
    std::size_t live = 0;
    for (const std::int64_t q : next) {
      const std::uint32_t r = find(owner[q]);
      if (!alive[r]) {
        alive[r] = 1;
        ++live;
      }
    }
    if (live < groups) return false;
    front.swap(next);
  }
  return true;
}

/// Whether some voxel of t has a face neighbour in `solid` (not in t): t then joins the
/// solid rather than making a piece of its own.
bool touches_solid(const Dims& d, const Bits& solid, const std::vector<std::int64_t>& t,
                   const std::function<bool(std::size_t)>& in_t) {
  const std::int64_t n[3] = {d.nx, d.ny, d.nz};
  const std::int64_t stride[3] = {1, d.nx, d.nx * d.ny};
  for (const std::int64_t p : t) {
    const std::int64_t c[3] = {p % d.nx, (p / d.nx) % d.ny, p / (d.nx * d.ny)};
    for (int a = 0; a < 3; ++a)
      for (const std::int64_t s : {-1, 1}) {
        if (c[a] + s < 0 || c[a] + s >= n[a]) continue;
        const auto q = static_cast<std::size_t>(p + s * stride[a]);
        if (solid[q] && !in_t(q)) return true;
      }
  }
  return false;
}

constexpr float kFar = 1e20f;

/// In-place squared EDT of f (0 at features, kFar elsewhere) over the box `lo`..`hi` of the
/// lattice `d`, one axis at a time.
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

/// The voxels that the closing of `bits` by the ball of radius r (exact Euclidean, index
/// units) adds inside the box lo..hi, as 26-connected sets labelled in raster order (each
/// sorted); label[p] is the set of voxel p (-1 elsewhere). `f` is scratch. Only the box's
/// voxels count as features: the same as the grey closing restricted to the box.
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

/// Euler change of bits' surface for each set (independent: two sets share no cell).
std::vector<std::int64_t> set_euler_changes(const Dims& d, const Bits& bits,
                                            const std::vector<std::vector<std::int64_t>>& sets,
                                            const std::vector<std::int32_t>& label) {
  std::vector<std::int64_t> delta(sets.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, sets.size(), 1),
                    [&](const tbb::blocked_range<std::size_t>& rr) {
                      for (std::size_t s = rr.begin(); s < rr.end(); ++s)
                        delta[s] = euler_change(d, bits, sets[s], label, static_cast<std::int32_t>(s));
                    });
  return delta;
}

std::int64_t genus_of(const Bits& mask, const Lattice& lat, const McOptions& mc,
                      std::uint32_t component, bool& exists) {
  Volume v(lat, Volume::Storage(mask), "tunnel-closing mask");
  const IsoSurface s = extract_isosurface(v, 0.5, mc);
  const Topology t = analyze_topology(s.mesh);
  exists = component < t.components.size();
  return exists ? t.components[component].genus : 0;
}

}  // namespace

std::int64_t mask_surface_euler(const Volume& mask, double iso) {
  if (!std::isfinite(iso)) throw InvalidInput("mask euler: iso must be finite");
  const Bits bits = binarize(mask, iso);
  const Lattice& lat = mask.lattice();
  const Dims d{lat.dims[0], lat.dims[1], lat.dims[2]};
  return euler_sum(d, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return bits[static_cast<std::size_t>(d.at(i, j, k))] != 0;
  });
}

std::int64_t grey_surface_euler(const ScalarField& field, double iso) {
  if (!std::isfinite(iso)) throw InvalidInput("grey euler: iso must be finite");
  const Lattice& lat = field.lattice();
  std::vector<float> g(static_cast<std::size_t>(lat.points()));
  field.sample(lat.box(), g);
  const Dims d{lat.dims[0], lat.dims[1], lat.dims[2]};
  return grey_euler_sum(d, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<double>(g[static_cast<std::size_t>(d.at(i, j, k))]) - iso;
  });
}

Volume close_tunnels(const Volume& mask, const TunnelClosingOptions& options,
                     TunnelClosingReport* report) {
  options.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const Lattice& lat = mask.lattice();
  const Dims d{lat.dims[0], lat.dims[1], lat.dims[2]};
  const auto np = static_cast<std::size_t>(lat.points());
  Bits bits = binarize(mask, options.iso);
  TunnelClosingReport rep;
  Index3 blo{d.nx, d.ny, d.nz}, bhi{0, 0, 0};
  for (std::int64_t k = 0; k < d.nz; ++k)
    for (std::int64_t j = 0; j < d.ny; ++j)
      for (std::int64_t i = 0; i < d.nx; ++i)
        if (bits[static_cast<std::size_t>(d.at(i, j, k))]) {
          ++rep.inside_before;
          const std::int64_t q[3] = {i, j, k};
          for (std::size_t a = 0; a < 3; ++a) {
            blo[a] = std::min(blo[a], q[a]);
            bhi[a] = std::max(bhi[a], q[a] + 1);
          }
        }
  if (rep.inside_before == 0)
    throw InvalidInput("close tunnels: the mask " + mask.describe() + " has no voxel above " +
                       format_double(options.iso));
  bool exists = false;
  rep.genus_before = genus_of(bits, lat, options.mc, options.component, exists);
  if (!exists)
    throw InvalidInput("close tunnels: component " + std::to_string(options.component) +
                       " does not exist in the surface of " + mask.describe() + " at " +
                       format_double(options.iso));
  rep.genus_after = rep.genus_before;
  std::uint64_t budget = static_cast<std::uint64_t>(options.max_changed_fraction *
                                                    static_cast<double>(rep.inside_before));
  if (options.max_changed_voxels) budget = std::min(budget, options.max_changed_voxels);
  rep.budget = budget;
  Index3 clo{d.nx, d.ny, d.nz}, chi{0, 0, 0};

  std::vector<float> f;
  std::vector<std::int32_t> label(np, -1);
  Progress mon(options.progress_hook);
  for (std::int32_t r = 1; r <= options.max_radius && rep.genus_after > 0; ++r) {
    mon.report("tunnels", static_cast<double>(r - 1) / options.max_radius);
    TunnelClosingStep step;
    step.radius = r;
    Index3 lo, hi;
    for (std::size_t a = 0; a < 3; ++a) {
      lo[a] = std::max<std::int64_t>(0, blo[a] - r - 1);
      hi[a] = std::min<std::int64_t>(lat.dims[a], bhi[a] + r + 1);
    }
    const std::vector<std::vector<std::int64_t>> sets = closing_sets(bits, d, lo, hi, r, f, label);
    step.candidates = sets.size();
    const std::vector<std::int64_t> delta = set_euler_changes(d, bits, sets, label);
    // Smallest first (ties by first voxel), within the budget.
    std::vector<std::size_t> order;
    for (std::size_t s = 0; s < sets.size(); ++s)
      if (delta[s] > 0) order.push_back(s);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return sets[a].size() != sets[b].size() ? sets[a].size() < sets[b].size()
                                              : sets[a].front() < sets[b].front();
    });
    for (const std::size_t s : order) {
      if (rep.changed_voxels + sets[s].size() > budget) {
        rep.budget_exhausted = true;
        break;
      }
      ++step.accepted;
      step.voxels += sets[s].size();
      rep.changed_voxels += sets[s].size();
      for (const std::int64_t p : sets[s]) {
        bits[static_cast<std::size_t>(p)] = 1;
        const std::int64_t q[3] = {p % d.nx, (p / d.nx) % d.ny, p / (d.nx * d.ny)};
        for (std::size_t a = 0; a < 3; ++a) {
          clo[a] = std::min(clo[a], q[a]);
          chi[a] = std::max(chi[a], q[a] + 1);
          blo[a] = std::min(blo[a], q[a]);
          bhi[a] = std::max(bhi[a], q[a] + 1);
        }
      }
    }
    if (step.accepted > 0)
      rep.genus_after = genus_of(bits, lat, options.mc, options.component, exists);
    step.genus_after = rep.genus_after;
    rep.steps.push_back(step);
    if (rep.budget_exhausted) break;
  }
  if (rep.changed_voxels > 0) rep.changed_box = Box{clo, chi};
  rep.seconds = detail::seconds_since(t0);
  if (report) *report = rep;
  return Volume(lat, Volume::Storage(std::move(bits)), mask.source() + " (tunnels closed)");
}

void HandleClosingOptions::validate() const {
  if (max_radius < 1 || max_radius > 16)
    throw InvalidInput("close handles: max_radius must be in [1, 16] voxels, got " +
                       std::to_string(max_radius));
  if (!(max_changed_fraction >= 0.0 && max_changed_fraction <= 1.0))
    throw InvalidInput("close handles: max_changed_fraction must be in [0, 1], got " +
                       format_double(max_changed_fraction));
  if (!fill && !carve)
    throw InvalidInput("close handles: neither fill nor carve is set, so nothing would change");
  if (max_search_voxels == 0)
    throw InvalidInput(
        "close handles: max_search_voxels must be at least 1 (no handle can be checked "
        "without a search)");
}

namespace {

/// Offsets of the lattice points within the ball of radius r (index units).
std::vector<std::array<std::int64_t, 3>> ball_offsets(std::int32_t r) {
  std::vector<std::array<std::int64_t, 3>> out;
  const std::int64_t rr = static_cast<std::int64_t>(r) * r;
  for (std::int64_t z = -r; z <= r; ++z)
    for (std::int64_t y = -r; y <= r; ++y)
      for (std::int64_t x = -r; x <= r; ++x)
        if (x * x + y * y + z * z <= rr) out.push_back({x, y, z});
  return out;
}

/// The grey closing (fill: min over the ball of the max over the ball) or opening (carve:
/// max of min) of g at the voxels `at`, both balls restricted to the box lo..hi. `inner` is
/// scratch of the lattice's size (the inner max / min, where needed).
std::vector<float> grey_closing_at(const std::vector<float>& g, const Dims& d, const Index3& lo,
                                   const Index3& hi, std::int32_t r, bool fill,
                                   const std::vector<std::int64_t>& at,
                                   std::vector<float>& inner) {
  const auto ball = ball_offsets(r);
  auto inside_box = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    return x >= lo[0] && y >= lo[1] && z >= lo[2] && x < hi[0] && y < hi[1] && z < hi[2];
  };
  // Where the inner value is needed: the ball around each voxel of `at` (serial marks).
  std::vector<std::uint8_t> need(g.size(), 0);
  std::vector<std::int64_t> where;
  for (const std::int64_t p : at) {
    const std::int64_t i = p % d.nx, j = (p / d.nx) % d.ny, k = p / (d.nx * d.ny);
    for (const auto& o : ball) {
      const std::int64_t x = i + o[0], y = j + o[1], z = k + o[2];
      if (!inside_box(x, y, z)) continue;
      const auto q = static_cast<std::size_t>(d.at(x, y, z));
      if (!need[q]) {
        need[q] = 1;
        where.push_back(static_cast<std::int64_t>(q));
      }
    }
  }
  const float lowest = -std::numeric_limits<float>::infinity();
  const float highest = std::numeric_limits<float>::infinity();
  inner.resize(g.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, where.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& rr) {
                      for (std::size_t n = rr.begin(); n < rr.end(); ++n) {
                        const std::int64_t q = where[n];
                        const std::int64_t i = q % d.nx, j = (q / d.nx) % d.ny,
                                           k = q / (d.nx * d.ny);
                        float v = fill ? lowest : highest;
                        for (const auto& o : ball) {
                          const std::int64_t x = i + o[0], y = j + o[1], z = k + o[2];
                          if (!inside_box(x, y, z)) continue;
                          const float s = g[static_cast<std::size_t>(d.at(x, y, z))];
                          v = fill ? std::max(v, s) : std::min(v, s);
                        }
                        inner[static_cast<std::size_t>(q)] = v;
                      }
                    });
  std::vector<float> out(at.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, at.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& rr) {
                      for (std::size_t n = rr.begin(); n < rr.end(); ++n) {
                        const std::int64_t p = at[n];
                        const std::int64_t i = p % d.nx, j = (p / d.nx) % d.ny,
                                           k = p / (d.nx * d.ny);
                        float v = fill ? highest : lowest;
                        for (const auto& o : ball) {
                          const std::int64_t x = i + o[0], y = j + o[1], z = k + o[2];
                          if (!inside_box(x, y, z)) continue;
                          const float s = inner[static_cast<std::size_t>(d.at(x, y, z))];
                          v = fill ? std::min(v, s) : std::max(v, s);
                        }
                        out[n] = v;
                      }
                    });
  return out;
}

}  // namespace

Volume close_handles(const Volume& field, double iso, const HandleClosingOptions& options,
                     HandleClosingReport* report) {
  options.validate();
  if (!std::isfinite(iso)) throw InvalidInput("close handles: iso must be finite");
  const auto t0 = std::chrono::steady_clock::now();
  const Lattice& lat = field.lattice();
  Box work = lat.box();
  if (!options.region.empty()) {
    for (std::size_t a = 0; a < 3; ++a)
      if (options.region.lo[a] < 0 || options.region.hi[a] > lat.dims[a] ||
          options.region.lo[a] >= options.region.hi[a])
        throw InvalidInput("close handles: the region " + options.region.to_string() +
                           " is not inside the lattice of " + field.describe());
    work = options.region;
  }
  // Everything below runs on the region's own lattice (d, indices local to it).
  const Dims d{work.hi[0] - work.lo[0], work.hi[1] - work.lo[1], work.hi[2] - work.lo[2]};
  const auto np = static_cast<std::size_t>(d.nx * d.ny * d.nz);
  const Index3 lo{0, 0, 0}, hi{d.nx, d.ny, d.nz};
  std::vector<float> g(np);
  field.sample(work, g);
  Bits bits(np);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, np, 1 << 16),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i < r.end(); ++i)
                        bits[i] = static_cast<double>(g[i]) > iso ? 1 : 0;
                    });
  HandleClosingReport rep;
  for (std::size_t p = 0; p < np; ++p) rep.inside_before += bits[p];
  // Euler characteristic of the surface extracted from the region (its cells only).
  auto value_of = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<double>(g[static_cast<std::size_t>(d.at(i, j, k))]) - iso;
  };
  rep.euler_before = grey_euler_sum(d, value_of);
  std::int64_t euler = rep.euler_before;  // plus the change of every voxel or set taken
  std::uint64_t budget = static_cast<std::uint64_t>(options.max_changed_fraction *
                                                    static_cast<double>(rep.inside_before));
  if (options.max_changed_voxels) budget = std::min(budget, options.max_changed_voxels);
  rep.budget = budget;
  Index3 clo = hi, chi{0, 0, 0};
  std::vector<float> f;
  std::vector<std::int32_t> label(np, -1);
  Bits side(np), changed(np, 0);
  std::vector<float> proposed;
  std::vector<std::uint32_t> stamp(np, 0);
  std::uint32_t tick = 0;
  Progress mon(options.progress_hook);
  const int sides = (options.fill ? 1 : 0) + (options.carve ? 1 : 0);
  int done = 0;
  for (std::int32_t r = 1; r <= options.max_radius && !rep.budget_exhausted; ++r)
    for (const bool fill : {true, false}) {
      if ((fill && !options.fill) || (!fill && !options.carve) || rep.budget_exhausted) continue;
      mon.report("handles", static_cast<double>(done++) / (options.max_radius * sides));
      HandleClosingStep step;
      step.radius = r;
      step.fill = fill;
      // The solid being closed: F > iso to fill, F <= iso to carve.
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, np, 1 << 16),
                        [&](const tbb::blocked_range<std::size_t>& rr) {
                          for (std::size_t i = rr.begin(); i < rr.end(); ++i)
                            side[i] = fill ? bits[i] : static_cast<std::uint8_t>(1 - bits[i]);
                        });
      const std::vector<std::vector<std::int64_t>> sets = closing_sets(side, d, lo, hi, r, f, label);
      step.candidates = sets.size();
      // The grey closing (opening) at every candidate voxel, from the field before this
      // step; a set is judged by the change of the grey surface's chi with those values.
      std::vector<std::int64_t> cand;
      for (const auto& set : sets) cand.insert(cand.end(), set.begin(), set.end());
      const std::vector<float> value = grey_closing_at(g, d, lo, hi, r, fill, cand, f);
      proposed.resize(np);
      for (std::size_t n = 0; n < cand.size(); ++n) {
        if ((static_cast<double>(value[n]) > iso) != fill)
          throw std::logic_error("close handles: the grey closing disagrees with the binary one");
        proposed[static_cast<std::size_t>(cand[n])] = value[n];
      }
      std::vector<std::int64_t> delta(sets.size(), 0);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, sets.size(), 1),
                        [&](const tbb::blocked_range<std::size_t>& rr) {
                          for (std::size_t s = rr.begin(); s < rr.end(); ++s)
                            delta[s] = grey_euler_change(
                                d, g, iso, sets[s],
                                [&, id = static_cast<std::int32_t>(s)](std::size_t p) {
                                  return label[p] == id;
                                },
                                proposed);
                        });
      std::vector<std::size_t> order;
      for (std::size_t s = 0; s < sets.size(); ++s)
        if (delta[s] > 0 && (!options.max_set_voxels || sets[s].size() <= options.max_set_voxels))
          order.push_back(s);
      std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return sets[a].size() != sets[b].size() ? sets[a].size() < sets[b].size()
                                                : sets[a].front() < sets[b].front();
      });
      auto take = [&](std::int64_t q0) {
        const auto p = static_cast<std::size_t>(q0);
        g[p] = proposed[p];
        bits[p] = fill ? 1 : 0;
        side[p] = 1;
        changed[p] = 1;
        const std::int64_t q[3] = {q0 % d.nx, (q0 / d.nx) % d.ny, q0 / (d.nx * d.ny)};
        for (std::size_t a = 0; a < 3; ++a) {
          clo[a] = std::min(clo[a], q[a]);
          chi[a] = std::max(chi[a], q[a] + 1);
        }
      };
      std::vector<std::uint8_t> whole(sets.size(), 0);
      for (const std::size_t s : order) {
        if (rep.changed_voxels + sets[s].size() > budget) {
          rep.budget_exhausted = true;
          break;
        }
        const auto id = static_cast<std::int32_t>(s);
        if (std::any_of(sets[s].begin(), sets[s].end(),
                        [&](std::int64_t p) { return changed[static_cast<std::size_t>(p)] != 0; }))
          continue;
        const auto in_set = [&](std::size_t p) { return label[p] == id; };
        if (!touches_solid(d, side, sets[s], in_set) ||
            !stays_connected(d, side, sets[s], in_set, options.max_search_voxels, stamp, &tick))
          continue;
        ++step.accepted;
        whole[s] = 1;
        euler += delta[s];
        step.voxels += sets[s].size();
        rep.changed_voxels += sets[s].size();
        for (const std::int64_t q0 : sets[s]) take(q0);
      }
      // Then voxel by voxel through the sets not taken whole (in raster order of their
      // first voxels, each in raster order), against the field as it stands: a fold that
      // a closing would fill whole keeps all but the voxel that plugs the tunnel in it.
      std::vector<std::int64_t> one(1);
      for (std::size_t s = 0; s < sets.size() && !rep.budget_exhausted; ++s) {
        if (whole[s]) continue;
        for (const std::int64_t q0 : sets[s]) {
          if (rep.changed_voxels + 1 > budget) {
            rep.budget_exhausted = true;
            break;
          }
          one[0] = q0;
          const auto p0 = static_cast<std::size_t>(q0);
          if (changed[p0]) continue;
          const std::int64_t dv =
              grey_euler_change(d, g, iso, one, [p0](std::size_t p) { return p == p0; }, proposed);
          if (dv <= 0 ||
              !touches_solid(d, side, one, [p0](std::size_t p) { return p == p0; }) ||
              !stays_connected(d, side, one, [p0](std::size_t p) { return p == p0; },
                               options.max_search_voxels, stamp, &tick))
            continue;
          ++step.single;
          euler += dv;
          ++step.voxels;
          ++rep.changed_voxels;
          take(q0);
        }
      }
      (fill ? rep.filled_voxels : rep.carved_voxels) += step.voxels;
      rep.steps.push_back(step);
    }
  rep.euler_after = euler;
  rep.handles_closed = (rep.euler_after - rep.euler_before) / 2;
  if (rep.changed_voxels > 0)
    for (std::size_t a = 0; a < 3; ++a) {
      rep.changed_box.lo[a] = clo[a] + work.lo[a];
      rep.changed_box.hi[a] = chi[a] + work.lo[a];
    }
  Volume out = field.visit([&](auto data) {
    using T = typename decltype(data)::element_type;
    std::vector<std::remove_const_t<T>> v(data.begin(), data.end());
    for (std::int64_t k = clo[2]; k < chi[2]; ++k)
      for (std::int64_t j = clo[1]; j < chi[1]; ++j)
        for (std::int64_t i = clo[0]; i < chi[0]; ++i) {
          const auto q = static_cast<std::size_t>(
              lat.linear(i + work.lo[0], j + work.lo[1], k + work.lo[2]));
          v[q] = static_cast<std::remove_const_t<T>>(g[static_cast<std::size_t>(d.at(i, j, k))]);
        }
    return Volume(lat, Volume::Storage(std::move(v)), field.source() + " (handles closed)");
  });
  rep.seconds = detail::seconds_since(t0);
  if (report) *report = rep;
  return out;
}

}  // namespace isoparam
