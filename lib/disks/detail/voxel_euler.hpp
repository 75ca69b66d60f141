#pragma once
// Internal to the disks stage (tunnels.cpp, handles.cpp): the Euler characteristic of a
// voxel level set's surface as a sum of local lattice terms, the elements a voxel set
// touches, exact distance transforms and the closing's candidate sets. The derivation is at
// the top of voxel_euler.cpp. Templates here, so the inside tests of the callers' inner
// loops are inlined (no type erasure).
#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <array>
#include <cstdint>
#include <vector>

#include "isoparam/vec.hpp"

namespace isoparam::detail {

using Bits = std::vector<std::uint8_t>;

/// Loops of a binary-mask cell per corner configuration (256 entries), and of a grey-value
/// cell per configuration and decisions of its six faces (256 * 64 entries).
const std::array<std::uint8_t, 256>& loop_table();
const std::vector<std::uint8_t>& grey_loop_table();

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

template <class In>
std::int64_t euler_sum(const Dims& d, const In& in) {
  return euler_sum(d, in, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return cell_term(d, i, j, k, in);
  });
}

/// The cells, faces and edges (keys: linear, and linear * 3 + axis) with a corner in `set`.
void touched_elements(const Dims& d, const std::vector<std::int64_t>& set,
                      std::vector<std::int64_t>& cells, std::vector<std::int64_t>& faces,
                      std::vector<std::int64_t>& edges);

inline constexpr float kFar = 1e20f;

/// In-place squared EDT of f (0 at features, kFar elsewhere) over the box `lo`..`hi` of the
/// lattice `d`, one axis at a time.
void edt(std::vector<float>& f, const Dims& d, const Index3& lo, const Index3& hi);

/// The voxels that the closing of `bits` by the ball of radius r (exact Euclidean, index
/// units) adds inside the box lo..hi, as 26-connected sets labelled in raster order (each
/// sorted); label[p] is the set of voxel p (-1 elsewhere). `f` is scratch. Only the box's
/// voxels count as features: the same as the grey closing restricted to the box.
std::vector<std::vector<std::int64_t>> closing_sets(const Bits& bits, const Dims& d,
                                                    const Index3& lo, const Index3& hi,
                                                    std::int32_t r, std::vector<float>& f,
                                                    std::vector<std::int32_t>& label);

}  // namespace isoparam::detail
