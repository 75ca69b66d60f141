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

// A product's rows where spgemm computed them: each block of rows from its own offset
// (an upper bound on the block's entries), row i at begin[i], nnz[i] entries; the gaps
// between blocks are never written. A P, read once by R (A P), stays in this form: no
// packed copy (at 1e7 unknowns 1.4 GB of fresh memory less, whose first touch is what it
// costs).
struct BlockedRows {
  std::int64_t rows = 0, cols = 0;
  // Sized by the products' count, written in part: on small pages (PartlyWrittenVector).
  PartlyWrittenVector<int> col_store;
  PartlyWrittenVector<double> val_store;
  LargeVector<std::int64_t> first;      // row i's first entry
  LargeVector<int> nnz;                 // row i's entries
  std::vector<std::int64_t> block_nnz;  // prefix sums of the blocks' entries
};

struct BlockedRowsView {
  const int* col;
  const double* val;
  const std::int64_t* first;
  const int* nnz;
  explicit BlockedRowsView(const BlockedRows& m)
      : col(m.col_store.data()),
        val(m.val_store.data()),
        first(m.first.data()),
        nnz(m.nnz.data()) {}
  std::int64_t begin(std::int64_t k) const { return first[k]; }
  std::int64_t end(std::int64_t k) const { return first[k] + nnz[k]; }
};

// C = A * B, A row-major CSR (its values through av: a scaled view's are formed here), B's rows through `b` (CsrRows or BlockedRowsView), parallel
// over row blocks. Each row accumulates in the fixed order of A's row and B's rows (a
// stable sort of few products, or a dense per-thread array), and its columns are sorted,
// so the result is the same for any number of threads. Blocks write their rows into one
// buffer at offsets from an upper bound on their entries (the products they form): no
// per-block vectors (their first touch on small pages was a third of the product's time at
// 1.1e6 unknowns). pack() makes it CSR.
template <class B, class V>
BlockedRows spgemm_blocked(const SparseRowMatrix& a, const V& av, const B& b, std::int64_t m) {
  const std::int64_t n = a.rows();
  const std::int64_t nblocks = (n + kRowBlock - 1) / kRowBlock;
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  BlockedRows out;
  out.rows = n;
  out.cols = m;
  // Upper bounds per block, then their offsets into the buffer.
  std::vector<std::int64_t> bound(static_cast<std::size_t>(nblocks) + 1, 0);
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      const std::int64_t lo = blk * kRowBlock, hi = std::min(n, lo + kRowBlock);
      std::int64_t k = 0;
      for (int q = ap[lo]; q < ap[hi]; ++q) k += b.end(ac[q]) - b.begin(ac[q]);
      bound[static_cast<std::size_t>(blk + 1)] = k;
    }
  });
  for (std::int64_t blk = 0; blk < nblocks; ++blk)
    bound[static_cast<std::size_t>(blk + 1)] += bound[static_cast<std::size_t>(blk)];
  out.col_store.resize(static_cast<std::size_t>(bound.back()));
  out.val_store.resize(static_cast<std::size_t>(bound.back()));
  out.first.resize(static_cast<std::size_t>(n));
  out.nnz.resize(static_cast<std::size_t>(n));
  out.block_nnz.assign(static_cast<std::size_t>(nblocks) + 1, 0);
  // Dense accumulators of B's width, one per thread (allocated once, reset row by row: a
  // row's result does not depend on which thread computes it).
  struct Scratch {
    std::vector<double> acc;
    std::vector<char> used;
    std::vector<int> touched;
  };
  tbb::enumerable_thread_specific<Scratch> scratch;
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    Scratch& sc = scratch.local();
    if (sc.acc.empty()) {
      sc.acc.assign(static_cast<std::size_t>(m), 0.0);
      sc.used.assign(static_cast<std::size_t>(m), 0);
    }
    std::vector<double>& acc = sc.acc;
    std::vector<char>& used = sc.used;
    std::vector<int>& touched = sc.touched;
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      const std::int64_t lo = blk * kRowBlock, hi = std::min(n, lo + kRowBlock);
      const std::int64_t base = bound[static_cast<std::size_t>(blk)];
      int* out_c = out.col_store.data() + base;
      double* out_v = out.val_store.data() + base;
      std::int64_t o = 0;
      for (std::int64_t i = lo; i < hi; ++i) {
        out.first[static_cast<std::size_t>(i)] = base + o;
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
          int cnt = 0;
          for (int x = 0; x < np;) {
            const int j = prod[x].first;
            double v = 0.0;
            for (; x < np && prod[x].first == j; ++x) v += prod[x].second;
            out_c[o] = j;
            out_v[o] = v;
            ++o;
            ++cnt;
          }
          out.nnz[static_cast<std::size_t>(i)] = cnt;
          continue;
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
        out.nnz[static_cast<std::size_t>(i)] = static_cast<int>(touched.size());
      }
      out.block_nnz[static_cast<std::size_t>(blk + 1)] = o;
    }
  });
  for (std::int64_t blk = 0; blk < nblocks; ++blk)
    out.block_nnz[static_cast<std::size_t>(blk + 1)] +=
        out.block_nnz[static_cast<std::size_t>(blk)];
  return out;
}

// The blocked rows packed into CSR (blocks in parallel).
SparseRowMatrix pack(const BlockedRows& m) {
  const std::int64_t n = m.rows;
  const std::int64_t nblocks = (n + kRowBlock - 1) / kRowBlock;
  const std::int64_t nnz = m.block_nnz.back();
  if (nnz > std::numeric_limits<int>::max()) throw std::runtime_error("multigrid: operator too large");
  SparseRowMatrix c(n, m.cols);
  c.resizeNonZeros(nnz);
  int* cp = c.outerIndexPtr();
  int* cc = c.innerIndexPtr();
  double* cv = c.valuePtr();
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      const std::int64_t lo = blk * kRowBlock, hi = std::min(n, lo + kRowBlock);
      const std::int64_t src = m.first[static_cast<std::size_t>(lo)];
      const std::int64_t dst = m.block_nnz[static_cast<std::size_t>(blk)];
      const std::int64_t len = m.block_nnz[static_cast<std::size_t>(blk + 1)] - dst;
      std::copy_n(m.col_store.data() + src, len, cc + dst);
      std::copy_n(m.val_store.data() + src, len, cv + dst);
      std::int64_t o = dst;
      for (std::int64_t i = lo; i < hi; ++i) {
        o += m.nnz[static_cast<std::size_t>(i)];
        cp[i + 1] = static_cast<int>(o);
      }
    }
  });
  return c;
}

}  // namespace

// The Galerkin operator R A P: A P stays in its blocked rows (above), R (A P) is packed.
SparseRowMatrix galerkin(const SparseRowMatrix& r, const SparseRowMatrix& a,
                         const SparseRowMatrix& p) {
  const BlockedRows ap = with_values(
      a, [&](const auto& val) { return spgemm_blocked(a, val, CsrRows(p), p.cols()); });
  return pack(spgemm_blocked(r, PlainValues{r.valuePtr()}, BlockedRowsView(ap), p.cols()));
}

}  // namespace isoparam::detail::amg_kernels
