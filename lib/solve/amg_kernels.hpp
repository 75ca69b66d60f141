#pragma once
// The multigrid's shared kernels (amg_*.cpp, krylov.cpp): row-parallel loops over fixed
// row blocks, the pair SpMV, entry lookup and deterministic block sums. Internal to
// lib/solve; in their own namespace so that no other file's helpers of the same name meet
// them.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <utility>
#include <vector>

#include "amg.hpp"

namespace isoparam::detail::amg_kernels {

inline constexpr std::int64_t kRowBlock = 4096;   // rows per parallel task in SpMV-like loops
inline constexpr std::int64_t kSumBlock = 16384;  // pairs per partial sum in reductions

inline constexpr std::int64_t kSerialRows = std::int64_t{1} << 16;  // rows between hook calls in serial loops
template <class F>
void parallel_rows(std::int64_t n, F&& f) {
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, n, kRowBlock),
                    [&](const tbb::blocked_range<std::int64_t>& r) { f(r.begin(), r.end()); });
}
// The setup's hook (amg.hpp: WorkHook), where one is set.
inline void work(const WorkHook& on_work) {
  if (on_work) on_work();
}
// parallel_rows for the setup's loops: the hook runs before each kRowBlock rows (a task's
// range may be longer than the grain size: the partitioner splits only as far as it needs).
template <class F>
void parallel_rows(std::int64_t n, const WorkHook& on_work, F&& f) {
  parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t b = r0; b < r1; b += kRowBlock) {
      work(on_work);
      f(b, std::min(r1, b + kRowBlock));
    }
  });
}

// A matrix's entry values: the stored ones, or a scaled view's (amg.hpp), value(i, q) for
// entry q of row i. with_values(a, f) calls f with the one that fits a, so each kernel is
// compiled for both and a plain matrix pays nothing for the views.
struct PlainValues {
  const double* v;
  double operator()(std::int64_t, std::int64_t q) const { return v[q]; }
};
struct ScaledValues {
  const double* v;
  const double* f1;
  const double* f2;  // may be null
  double operator()(std::int64_t i, std::int64_t q) const {
    const double x = v[q] * f1[i];
    return f2 ? x * f2[i] : x;
  }
};
struct FloatValues {  // SparseRowMatrix::values_to_float()'s
  const float* v;
  double operator()(std::int64_t, std::int64_t q) const { return v[q]; }
};
template <class F>
decltype(auto) with_values(const SparseRowMatrix& a, F&& f) {
  if (a.rowFactor1()) return f(ScaledValues{a.valuePtr(), a.rowFactor1(), a.rowFactor2()});
  if (a.floatValuePtr()) return f(FloatValues{a.floatValuePtr()});
  return f(PlainValues{a.valuePtr()});
}

// y = A x on rows [r0, r1); row i's pair goes to y[2 (i - y0)] (y0 = r0: a block of its own).
template <class V>
void spmv_rows(const SparseRowMatrix& a, const V& val, const double* x, double* y,
               std::int64_t r0, std::int64_t r1, std::int64_t y0 = 0) {
  const int* ptr = a.outerIndexPtr();
  const int* col = a.innerIndexPtr();
  for (std::int64_t i = r0; i < r1; ++i) {
    double su = 0.0, sv = 0.0;
    for (int q = ptr[i]; q < ptr[i + 1]; ++q) {
      const double w = val(i, q);
      su += w * x[2 * col[q]];
      sv += w * x[2 * col[q] + 1];
    }
    y[2 * (i - y0)] = su;
    y[2 * (i - y0) + 1] = sv;
  }
}
inline void spmv_rows(const SparseRowMatrix& a, const double* x, double* y, std::int64_t r0,
                      std::int64_t r1, std::int64_t y0 = 0) {
  with_values(a, [&](const auto& val) { spmv_rows(a, val, x, y, r0, r1, y0); });
}

// r = b - A x, rows in parallel; b is a pointer to pairs or anything read as b[2 i + c]
// (krylov.cpp's ScaledPairs: (6)'s rhs times the rows' factors, formed where it is read).
template <class B>
void residual_rows(const SparseRowMatrix& a, const B& b, const double* x, double* r) {
  const int* ptr = a.outerIndexPtr();
  const int* col = a.innerIndexPtr();
  with_values(a, [&](const auto& val) {
    parallel_rows(a.rows(), [&](std::int64_t r0, std::int64_t r1) {
      for (std::int64_t i = r0; i < r1; ++i) {
        double su = b[2 * i], sv = b[2 * i + 1];
        for (int q = ptr[i]; q < ptr[i + 1]; ++q) {
          const double w = val(i, q);
          su -= w * x[2 * col[q]];
          sv -= w * x[2 * col[q] + 1];
        }
        r[2 * i] = su;
        r[2 * i + 1] = sv;
      }
    });
  });
}

// a_ij by binary search in row i (columns sorted); 0 where the pattern has no entry.
template <class V>
double entry(const SparseRowMatrix& a, const V& val, std::int64_t i, std::int64_t j) {
  const int* col = a.innerIndexPtr();
  const int* b = col + a.outerIndexPtr()[i];
  const int* e = col + a.outerIndexPtr()[i + 1];
  const int* f = std::lower_bound(b, e, static_cast<int>(j));
  return (f != e && *f == j) ? val(i, f - col) : 0.0;
}
inline double entry(const SparseRowMatrix& a, std::int64_t i, std::int64_t j) {
  return with_values(a, [&](const auto& val) { return entry(a, val, i, j); });
}

// Deterministic sums over pairs: fixed blocks of kSumBlock pairs, partial sums added in
// block order. `pre(i0, i1)` runs on a block's rows before its terms are summed: a pass that
// writes a vector (an SpMV, an update) and the sums that read it share one sweep over memory.
template <std::size_t K, class Pre, class F>
std::array<double, K> fused_block_sums(std::int64_t n, Pre&& pre, F&& term) {
  const std::int64_t nb = (n + kSumBlock - 1) / kSumBlock;
  std::vector<std::array<double, K>> part(static_cast<std::size_t>(nb));
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nb, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      const std::int64_t b = blk * kSumBlock, e = std::min(n, b + kSumBlock);
      pre(b, e);
      std::array<double, K> acc{};
      for (std::int64_t i = b; i < e; ++i) {
        const std::array<double, K> t = term(i);
        for (std::size_t k = 0; k < K; ++k) acc[k] += t[k];
      }
      part[static_cast<std::size_t>(blk)] = acc;
    }
  });
  std::array<double, K> sum{};
  for (const auto& p : part)
    for (std::size_t k = 0; k < K; ++k) sum[k] += p[k];
  return sum;
}

template <class F>
std::array<double, 2> block_sums(std::int64_t n, F&& term) {
  return fused_block_sums<2>(n, [](std::int64_t, std::int64_t) {}, std::forward<F>(term));
}

/// Dot products of the u and v columns of x and y, over fixed blocks in order.
std::array<double, 2> dots_pairs(const double* x, const double* y, std::int64_t n);

/// Block Gauss-Seidel over fixed blocks of `block` rows (Gauss-Seidel inside a block, Jacobi
/// across blocks): the coarse levels' smoother, and the finest one without a network.
std::unique_ptr<PairSmoother> make_block_gauss_seidel(const SparseRowMatrix& a, std::int64_t block);

/// Blocks one setup step has written and no longer needs, for the next to fill again
/// (their pages are resident: no first touch).
using SpareBlocks = std::vector<LargeBlock>;

/// The smoothed prolongator P = (I - omega D^-1 A) P0 of the aggregation `agg` (nc
/// aggregates); omega = 0 gives the piecewise constant P0. Its work arrays (A's size)
/// go to `spare` where given, else are freed.
SparseRowMatrix smoothed_prolongator(const SparseRowMatrix& A, const LargeVector<int>& agg,
                                     std::int64_t nc, double omega, const WorkHook& on_work = {},
                                     SpareBlocks* spare = nullptr);

/// The places of P's values for its transpose's pattern (amg.cpp: the restrictions keep no
/// values of their own): for each entry q of r = transpose(p) (row j, column i), where P_ij
/// sits. Into off, its place in row i of p, when no row of p holds more than 255 entries
/// (at is then emptied), else into at, its index in p's arrays (off emptied).
using Places = std::vector<std::uint8_t, LargeAllocator<std::uint8_t, true>>;
/// The restriction of p: r gets P^T's pattern (transpose(p)'s, columns sorted; no values)
/// and off / at the places of P's values in it. Parallel; the same for any thread count.
void restriction(const SparseRowMatrix& p, SparseRowMatrix& r, Places& off, LargeVector<int>& at,
                 const WorkHook& on_work = {});

/// R's values in its own order (r = transpose(p)'s pattern), each P_ij read from pval (P's
/// values in single precision) at its place (restriction: off, or at where off is null):
/// with them the cycle's restriction y = P^T x is an SpMV over r (amg.cpp), the same
/// products in the same order as with the stored transpose's values rounded to float.
/// Rows in parallel.
std::vector<float, LargeAllocator<float, true>> restriction_values(const SparseRowMatrix& r,
                                                                  const SparseRowMatrix& p,
                                                                  const std::uint8_t* off,
                                                                  const int* at,
                                                                  const float* pval);

/// The Galerkin operator R A P (deterministic for any thread count). The products fill the
/// `spare` blocks first (taken), then fresh ones.
SparseRowMatrix galerkin(const SparseRowMatrix& r, const SparseRowMatrix& a,
                         const SparseRowMatrix& p, const WorkHook& on_work = {});
/// The same with R = P^T given by its pattern r only, each of its values read from p where it
/// sits: at p's row start plus r_off[q] (r_off non-null), else at r_at[q] in p's arrays
/// (the same values, so the same bits as the product with R's own).
SparseRowMatrix galerkin(const SparseRowMatrix& r, const SparseRowMatrix& a,
                         const SparseRowMatrix& p, const std::uint8_t* r_off, const int* r_at,
                         const WorkHook& on_work = {}, SpareBlocks* spare = nullptr);

}  // namespace isoparam::detail::amg_kernels
