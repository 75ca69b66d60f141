// The multigrid's Galerkin products R A P: row-block parallel sparse products whose rows
// accumulate in a fixed order (the same bits for any thread count).
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include "amg.hpp"
#include "amg_kernels.hpp"

namespace isoparam::detail::amg_kernels {
namespace {

constexpr int kSortedRowProducts = 48;  // spgemm: rows of at most this many products sort

// Rows of a CSR matrix, for spgemm's right factor.
struct CsrRows {
  const int* ptr;
  const int* col;
  const double* val;
  explicit CsrRows(const SparseRowMatrix& m)
      : ptr(m.outerIndexPtr()), col(m.innerIndexPtr()), val(m.valuePtr()) {}
  std::int64_t begin(std::int64_t k) const { return ptr[k]; }
  std::int64_t end(std::int64_t k) const { return ptr[k + 1]; }
};

// C = A * B (A's values through av: a scaled view's are formed here), parallel over row
// blocks, in two passes. The counting pass finds each row's entries (its distinct columns,
// by a per-thread stamp array of B's width); their prefix sums are C's row starts, so C is
// allocated once at its exact size, on huge pages, and the numeric pass writes each row in
// place, first touching those pages from all threads. Each row accumulates in the fixed
// order of A's row and B's rows (a stable sort of few products, or a dense per-thread
// array), and its columns are sorted, so the result is the same for any number of threads.
// Measured (multigrid_bench example1_760/multigrid/1, 1.1e6 unknowns, one thread, against
// the buffers sized by the products' count on small pages it replaces, alternated on a
// loaded 2-core VM): Galerkin phase 0.66-0.73 -> 0.48-0.54 s, the process's page faults
// 148k -> 90k; flatten's peak unchanged (relief 1e6: 583 B per vertex). The counting
// passes are about 30 % of the products' CPU (perf). The caller's hook runs before each
// block of both passes.
SparseRowMatrix spgemm(const SparseRowMatrix& a, const auto& av, const CsrRows& b, std::int64_t m,
                       const WorkHook& on_work) {
  const std::int64_t n = a.rows();
  const std::int64_t nblocks = (n + kRowBlock - 1) / kRowBlock;
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  SparseRowMatrix c(n, m);
  int* cp = c.outerIndexPtr();
  // Counting pass: row i's entries into cp[i + 1], each block's total into block_nnz.
  std::vector<std::int64_t> block_nnz(static_cast<std::size_t>(nblocks) + 1, 0);
  tbb::enumerable_thread_specific<std::vector<int>> stamps;
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    std::vector<int>& stamp = stamps.local();
    if (stamp.empty()) stamp.assign(static_cast<std::size_t>(m), -1);
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      work(on_work);
      const std::int64_t lo = blk * kRowBlock, hi = std::min(n, lo + kRowBlock);
      std::int64_t total = 0;
      for (std::int64_t i = lo; i < hi; ++i) {
        int cnt = 0;
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const int k = ac[q];
          for (std::int64_t z = b.begin(k); z < b.end(k); ++z) {
            int& s = stamp[static_cast<std::size_t>(b.col[z])];
            if (s != static_cast<int>(i)) {
              s = static_cast<int>(i);
              ++cnt;
            }
          }
        }
        cp[i + 1] = cnt;
        total += cnt;
      }
      block_nnz[static_cast<std::size_t>(blk + 1)] = total;
    }
  });
  for (std::int64_t blk = 0; blk < nblocks; ++blk)
    block_nnz[static_cast<std::size_t>(blk + 1)] += block_nnz[static_cast<std::size_t>(blk)];
  if (block_nnz.back() > std::numeric_limits<int>::max())
    throw std::runtime_error("multigrid: operator too large");
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      const std::int64_t lo = blk * kRowBlock, hi = std::min(n, lo + kRowBlock);
      int o = static_cast<int>(block_nnz[static_cast<std::size_t>(blk)]);
      for (std::int64_t i = lo; i < hi; ++i) cp[i + 1] = o += cp[i + 1];
    }
  });
  c.resizeNonZeros(block_nnz.back());
  int* out_c = c.innerIndexPtr();
  double* out_v = c.valuePtr();
  // Numeric pass. Dense accumulators of B's width, one per thread (allocated once, reset
  // row by row: a row's result does not depend on which thread computes it).
  struct Scratch {
    std::vector<double> acc;
    std::vector<char> used;
    std::vector<int> touched;
  };
  tbb::enumerable_thread_specific<Scratch> scratch;
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    Scratch& sc = scratch.local();
    std::vector<double>& acc = sc.acc;
    std::vector<char>& used = sc.used;
    std::vector<int>& touched = sc.touched;
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      work(on_work);
      const std::int64_t lo = blk * kRowBlock, hi = std::min(n, lo + kRowBlock);
      for (std::int64_t i = lo; i < hi; ++i) {
        std::int64_t o = cp[i];
        // A row of few products (A P: ~12) is summed by a stable sort of its products by
        // column (equal columns keep the product order, as in the dense accumulator), which
        // stays in cache; longer rows use the dense accumulator.
        std::int64_t products = 0;
        for (int q = ap[i]; q < ap[i + 1]; ++q) products += b.end(ac[q]) - b.begin(ac[q]);
        if (products <= kSortedRowProducts) {
          std::pair<int, double> prod[kSortedRowProducts];
          int np = 0;
          for (int q = ap[i]; q < ap[i + 1]; ++q) {
            const double w = av(i, q);
            const int k = ac[q];
            for (std::int64_t z = b.begin(k); z < b.end(k); ++z) {
              std::pair<int, double> e{b.col[z], w * b.val[z]};
              int y = np++;
              for (; y > 0 && prod[y - 1].first > e.first; --y) prod[y] = prod[y - 1];
              prod[y] = e;
            }
          }
          for (int x = 0; x < np;) {
            const int j = prod[x].first;
            double v = 0.0;
            for (; x < np && prod[x].first == j; ++x) v += prod[x].second;
            out_c[o] = j;
            out_v[o] = v;
            ++o;
          }
          continue;
        }
        if (acc.empty()) {
          acc.assign(static_cast<std::size_t>(m), 0.0);
          used.assign(static_cast<std::size_t>(m), 0);
        }
        touched.clear();
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const double w = av(i, q);
          const int k = ac[q];
          for (std::int64_t z = b.begin(k); z < b.end(k); ++z) {
            const int j = b.col[z];
            if (!used[static_cast<std::size_t>(j)]) {
              used[static_cast<std::size_t>(j)] = 1;
              touched.push_back(j);
            }
            acc[static_cast<std::size_t>(j)] += w * b.val[z];
          }
        }
        if (touched.size() <= 32) {  // rows have a few dozen entries: insertion sort
          for (std::size_t x = 1; x < touched.size(); ++x)
            for (std::size_t y = x; y > 0 && touched[y - 1] > touched[y]; --y) std::swap(touched[y - 1], touched[y]);
        } else {
          std::sort(touched.begin(), touched.end());
        }
        for (int j : touched) {
          // Structural zeros are kept (callers rely on the pattern).
          out_c[o] = j;
          out_v[o] = acc[static_cast<std::size_t>(j)];
          ++o;
          acc[static_cast<std::size_t>(j)] = 0.0;
          used[static_cast<std::size_t>(j)] = 0;
        }
      }
    }
  });
  return c;
}

}  // namespace

// The Galerkin operator R A P: A P, then R (A P), each at its exact size.
SparseRowMatrix galerkin(const SparseRowMatrix& r, const SparseRowMatrix& a,
                         const SparseRowMatrix& p, const WorkHook& on_work) {
  const SparseRowMatrix ap = with_values(
      a, [&](const auto& val) { return spgemm(a, val, CsrRows(p), p.cols(), on_work); });
  return spgemm(r, PlainValues{r.valuePtr()}, CsrRows(ap), p.cols(), on_work);
}

namespace {
// R's values read from P where they sit (TransposeValues' positions): the same doubles.
struct TransposedValues {
  const int* rcol;
  const int* pptr;
  const std::uint8_t* off;
  const int* at;
  const double* pv;
  double operator()(std::int64_t, std::int64_t q) const {
    return off ? pv[pptr[rcol[q]] + off[q]] : pv[at[q]];
  }
};
}  // namespace

SparseRowMatrix galerkin(const SparseRowMatrix& r, const SparseRowMatrix& a,
                         const SparseRowMatrix& p, const std::uint8_t* r_off, const int* r_at,
                         const WorkHook& on_work) {
  const SparseRowMatrix ap = with_values(
      a, [&](const auto& val) { return spgemm(a, val, CsrRows(p), p.cols(), on_work); });
  const TransposedValues rv{r.innerIndexPtr(), p.outerIndexPtr(), r_off, r_at, p.valuePtr()};
  return spgemm(r, rv, CsrRows(ap), p.cols(), on_work);
}

}  // namespace isoparam::detail::amg_kernels
