// The multigrid's coarsening: aggregation by strong couplings, the smoothed prolongator
// of an aggregation, and the column balance of the row-scaled system (docs/design.md says
// why each is there and what was tried instead).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <utility>

#include "amg.hpp"
#include "amg_kernels.hpp"

namespace isoparam::detail {
using namespace amg_kernels;

// Aggregates by strong couplings (roots serially in row order, the strong graph and phase 2
// row-parallel: deterministic). Returns the aggregate of each row and the number of
// aggregates. Strong: |a_ij a_ji| >= theta^2 a_ii a_jj, the classical symmetric measure,
// for the nonsymmetric case through the geometric mean of the two couplings. (The measure
// and the chunked parallel aggregation tried instead: docs/design.md.)
namespace {

template <class V>
std::int64_t aggregate_values(const SparseRowMatrix& a, const V& val, double theta,
                              LargeVector<int>& agg, const WorkHook& on_work) {
  const std::int64_t n = a.rows();
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  LargeVector<double> diag(static_cast<std::size_t>(n), 0.0);
  parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i)
      for (int q = ap[i]; q < ap[i + 1]; ++q)
        if (ac[q] == i) diag[static_cast<std::size_t>(i)] = std::abs(val(i, q));
  });
  // Both directions need the transpose's values; A's pattern is structurally symmetric on
  // the fine level (network edges) and on Galerkin levels, so look a_ji up by search.
  auto value_at = [&](std::int64_t j, std::int64_t i) { return entry(a, val, j, i); };
  // The strong graph, rows in parallel: marks over A's pattern, then compacted.
  // Every mark is written by its row's task (no zeroing pass first).
  std::vector<char, LargeAllocator<char, true>> is_strong(static_cast<std::size_t>(a.nonZeros()));
  LargeVector<int> strong_ptr(static_cast<std::size_t>(n + 1), 0);
  std::vector<int, LargeAllocator<int, true>> strong;  // filled row-parallel below
  parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
  for (std::int64_t i = r0; i < r1; ++i) {
    int cnt = 0;
    for (int q = ap[i]; q < ap[i + 1]; ++q) {
      const std::int64_t j = ac[q];
      const bool strong_q =
          j != i && !(std::abs(val(i, q) * value_at(j, i)) <
                      theta * theta * diag[static_cast<std::size_t>(i)] *
                          diag[static_cast<std::size_t>(j)]);
      is_strong[static_cast<std::size_t>(q)] = strong_q ? 1 : 0;
      cnt += strong_q ? 1 : 0;
    }
    strong_ptr[static_cast<std::size_t>(i + 1)] = cnt;
  }
  });
  for (std::int64_t i = 0; i < n; ++i)
    strong_ptr[static_cast<std::size_t>(i + 1)] += strong_ptr[static_cast<std::size_t>(i)];
  work(on_work);
  strong.resize(static_cast<std::size_t>(strong_ptr[static_cast<std::size_t>(n)]));
  parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i) {
      int o = strong_ptr[static_cast<std::size_t>(i)];
      for (int q = a.outerIndexPtr()[i]; q < a.outerIndexPtr()[i + 1]; ++q)
        if (is_strong[static_cast<std::size_t>(q)]) strong[static_cast<std::size_t>(o++)] = a.innerIndexPtr()[q];
    }
  });
  agg.assign(static_cast<std::size_t>(n), -1);
  int count = 0;
  auto nbrs = [&](std::int64_t i) {
    return std::pair{strong.data() + strong_ptr[static_cast<std::size_t>(i)],
                     strong.data() + strong_ptr[static_cast<std::size_t>(i + 1)]};
  };
  // Phase 1: a root whose strong neighbours are all free takes them.
  for (std::int64_t i = 0; i < n; ++i) {
    if (i % kSerialRows == 0) work(on_work);
    if (agg[static_cast<std::size_t>(i)] >= 0) continue;
    auto [b, e] = nbrs(i);
    bool free = true;
    for (const int* p = b; p != e; ++p) free &= agg[static_cast<std::size_t>(*p)] < 0;
    if (!free) continue;
    agg[static_cast<std::size_t>(i)] = count;
    for (const int* p = b; p != e; ++p) agg[static_cast<std::size_t>(*p)] = count;
    ++count;
  }
  // Phase 2: free rows join a neighbouring aggregate from phase 1 (strongest coupling).
  // Each row reads phase 1's result and writes only its own entry: rows in parallel, the
  // same result as in row order.
  std::vector<int, LargeAllocator<int, true>> phase1(static_cast<std::size_t>(n));  // copied into
  parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
    std::copy(agg.begin() + r0, agg.begin() + r1, phase1.begin() + r0);
  });
  parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i) {
      if (phase1[static_cast<std::size_t>(i)] >= 0) continue;
      // Only through strong couplings: a weak one (a cluster vertex's outward edge) must
      // not pull the row into a neighbouring aggregate.
      double best = -1.0;
      int target = -1;
      auto [sb, se] = nbrs(i);
      for (const int* p = sb; p != se; ++p) {
        const int g = phase1[static_cast<std::size_t>(*p)];
        const double v = std::abs(value_at(i, *p));
        if (g >= 0 && v > best) {
          best = v;
          target = g;
        }
      }
      agg[static_cast<std::size_t>(i)] = target;
    }
  });
  // Phase 3: what is left (no aggregated neighbour) forms aggregates of its own.
  for (std::int64_t i = 0; i < n; ++i) {
    if (i % kSerialRows == 0) work(on_work);
    if (agg[static_cast<std::size_t>(i)] >= 0) continue;
    agg[static_cast<std::size_t>(i)] = count;
    auto [b, e] = nbrs(i);
    for (const int* p = b; p != e; ++p)
      if (agg[static_cast<std::size_t>(*p)] < 0) agg[static_cast<std::size_t>(*p)] = count;
    ++count;
  }
  return count;
}

template <class V>
std::vector<double> column_balance_values(const SparseRowMatrix& a, const V& val,
                                          const WorkHook& on_work) {
  constexpr std::int64_t kBlock = 4096;
  const std::int64_t n = a.rows();
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  std::vector<double> y(static_cast<std::size_t>(n), 1.0);
  const std::int64_t nb = (n + kBlock - 1) / kBlock;
  using Range = tbb::blocked_range<std::int64_t>;
  tbb::parallel_for(Range(0, nb, 1), [&](const Range& r) {
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      work(on_work);
      const std::int64_t lo = blk * kBlock, hi = std::min(n, lo + kBlock);
      for (std::int64_t i = lo; i < hi; ++i) {
        double s = 0.0, d = 0.0;
        for (int q = ap[i]; q < ap[i + 1]; ++q) s += val(i, q);  // (a 1)_i
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const std::int64_t j = ac[q];
          if (j == i) {
            d = val(i, q);
            continue;
          }
          // Rows of this block before i are updated; every other row counts as 1.
          s -= entry(a, val, j, i) * ((j >= lo && j < i) ? y[static_cast<std::size_t>(j)] : 1.0);
        }
        const double v = d != 0.0 ? s / d : 1.0;
        y[static_cast<std::size_t>(i)] = std::isfinite(v) ? std::clamp(v, 0.125, 8.0) : 1.0;
      }
    }
  });
  return y;
}

}  // namespace

// Both with the values a holds: a scaled view's rows are scaled where they are read. (Both
// results are independent of a row scaling in exact arithmetic -- the strength measure and
// the balanced rows' ratios are -- but the view gives the same bits as the scaled copy.)
std::int64_t aggregate(const SparseRowMatrix& a, double theta, LargeVector<int>& agg,
                       const WorkHook& on_work) {
  return with_values(a, [&](const auto& val) {
    return aggregate_values(a, val, theta, agg, on_work);
  });
}

std::vector<double> column_balance(const SparseRowMatrix& a, const WorkHook& on_work) {
  return with_values(a, [&](const auto& val) { return column_balance_values(a, val, on_work); });
}

void scale_rows(SparseRowMatrix& a, const std::vector<double>& y) {
  if (static_cast<std::int64_t>(y.size()) != a.rows())
    throw std::invalid_argument("scale_rows: size mismatch");
  if (a.is_view()) throw std::invalid_argument("scale_rows: a view's values are read only");
  const int* ap = a.outerIndexPtr();
  double* av = a.valuePtr();
  parallel_rows(a.rows(), [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i)
      for (int q = ap[i]; q < ap[i + 1]; ++q) av[q] *= y[static_cast<std::size_t>(i)];
  });
}

namespace amg_kernels {

// The smoothed prolongator P = (I - omega D^-1 A) P0 (P0 piecewise constant on the
// aggregates): row i is built directly from row i of A with its columns mapped to
// aggregates (A P0 needs no product).
namespace {
template <class V>
SparseRowMatrix smoothed_prolongator_values(const SparseRowMatrix& A, const V& val,
                                            const LargeVector<int>& agg, std::int64_t nc,
                                            double omega, const WorkHook& on_work) {
  const std::int64_t n = A.rows();
  SparseRowMatrix p(n, nc);
    // Written before they are read (each row's entries and count by its own task): left
    // unwritten by the allocation, so the rows' tasks first touch their pages.
    std::vector<int, LargeAllocator<int, true>> row_nnz(static_cast<std::size_t>(n));
    const int* ap = A.outerIndexPtr();
    const int* ac = A.innerIndexPtr();
    // At most one entry per entry of A (the diagonal's aggregate is i's own).
    std::vector<int, LargeAllocator<int, true>> cols(static_cast<std::size_t>(A.nonZeros()));
    std::vector<double, LargeAllocator<double, true>> vals(static_cast<std::size_t>(A.nonZeros()));
    parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
      for (std::int64_t i = r0; i < r1; ++i) {
        int* c = cols.data() + ap[i];
        double* v = vals.data() + ap[i];
        int cnt = 0;
        double d = 0.0;
        for (int q = ap[i]; q < ap[i + 1]; ++q)
          if (ac[q] == i) d = val(i, q);
        if (d == 0.0) d = 1.0;  // (checked again by the smoother)
        const double f = omega / d;
        const int own = agg[static_cast<std::size_t>(i)];
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const int g = agg[static_cast<std::size_t>(ac[q])];
          int k = 0;
          while (k < cnt && c[k] != g) ++k;
          if (k == cnt) {
            c[cnt] = g;
            v[cnt] = g == own ? 1.0 : 0.0;
            ++cnt;
          }
          v[k] -= f * val(i, q);
        }
        // Sort the few entries by column; drop exact zeros (omega = 0: plain P0).
        for (int x = 1; x < cnt; ++x)
          for (int y = x; y > 0 && c[y - 1] > c[y]; --y) {
            std::swap(c[y - 1], c[y]);
            std::swap(v[y - 1], v[y]);
          }
        int keep = 0;
        for (int x = 0; x < cnt; ++x)
          if (v[x] != 0.0) {
            c[keep] = c[x];
            v[keep] = v[x];
            ++keep;
          }
        row_nnz[static_cast<std::size_t>(i)] = keep;
      }
    });
    std::int64_t nnz = 0;
    for (int k : row_nnz) nnz += k;
    p.resizeNonZeros(static_cast<Eigen::Index>(nnz));
    int* pp = p.outerIndexPtr();
    pp[0] = 0;
    for (std::int64_t i = 0; i < n; ++i) pp[i + 1] = pp[i] + row_nnz[static_cast<std::size_t>(i)];
    parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
      for (std::int64_t i = r0; i < r1; ++i) {
        std::copy_n(cols.data() + ap[i], row_nnz[static_cast<std::size_t>(i)], p.innerIndexPtr() + pp[i]);
        std::copy_n(vals.data() + ap[i], row_nnz[static_cast<std::size_t>(i)], p.valuePtr() + pp[i]);
      }
    });
  return p;
}
}  // namespace

SparseRowMatrix smoothed_prolongator(const SparseRowMatrix& A, const LargeVector<int>& agg,
                                     std::int64_t nc, double omega, const WorkHook& on_work) {
  return with_values(A, [&](const auto& val) {
    return smoothed_prolongator_values(A, val, agg, nc, omega, on_work);
  });
}

}  // namespace amg_kernels
}  // namespace isoparam::detail
