// The multigrid's coarsening: aggregation by strong couplings, the smoothed prolongator
// of an aggregation, and the column balance of the row-scaled system (docs/design.md says
// why each is there and what was tried instead).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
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

// Where column i sits in row j (columns sorted), or -1: entry()'s search for the
// transposed entry a_ji, for rows of up to 16 entries by counting the columns below i (no
// branch to mispredict; the fine level's rows hold 5), longer ones by binary search. The
// same entry, so the same bits.
inline int find_in_row(const int* ap, const int* ac, std::int64_t j, std::int64_t i) {
  const int b = ap[j], e = ap[j + 1];
  int k = b;
  if (e - b <= 16) {
    for (int q = b; q < e; ++q) k += ac[q] < i ? 1 : 0;
  } else {
    k = static_cast<int>(std::lower_bound(ac + b, ac + e, static_cast<int>(i)) - ac);
  }
  return (k < e && ac[k] == i) ? k : -1;
}
template <class V>
double transposed(const int* ap, const int* ac, const V& val, std::int64_t j, std::int64_t i) {
  const int k = find_in_row(ap, ac, j, i);
  return k >= 0 ? val(j, k) : 0.0;
}
// Rows ahead whose neighbours' rows the strength and balance loops prefetch.
constexpr std::int64_t kAhead = 8;
// Row i's neighbours j: their rows' columns and values, and a per-row value of theirs
// (their row factor; the diagonal or the balance factor: `own`, may be null).
struct NeighbourRows {
  const int* ap;
  const int* ac;
  const double* av;  // the stored values (a view's before its factors; may be null)
  const double* f1;  // a view's row factors, or null
  const double* own;
  void prefetch(std::int64_t i, std::int64_t end) const {
    if (i >= end) return;
    for (int q = ap[i]; q < ap[i + 1]; ++q) {
      const int j = ac[q];
      __builtin_prefetch(ac + ap[j]);
      if (av) __builtin_prefetch(av + ap[j]);
      if (f1) __builtin_prefetch(f1 + j);
      if (own) __builtin_prefetch(own + j);
    }
  }
};

// For each entry q = (i, j) of a, where (j, i) sits (-1 on the diagonal), by one pass
// over the rows' lower parts: visiting rows j in order, the entries (i, j), j > i, of a row
// i come up in column order, so a cursor per row finds each one's mirror. False where the
// pattern is not structurally symmetric (the caller then searches).
bool mirror_positions(const SparseRowMatrix& a, std::vector<int, LargeAllocator<int, true>>& m,
                      const WorkHook& on_work) {
  const std::int64_t n = a.rows();
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  m.resize(static_cast<std::size_t>(a.nonZeros()));
  // cur[i]: row i's first entry right of the diagonal (then: its next unmatched one).
  std::vector<int, LargeAllocator<int, true>> cur(static_cast<std::size_t>(n));
  parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i) {
      int q = ap[i];
      while (q < ap[i + 1] && ac[q] < i) ++q;
      if (q < ap[i + 1] && ac[q] == i) m[static_cast<std::size_t>(q++)] = -1;
      cur[static_cast<std::size_t>(i)] = q;
    }
  });
  int* mp = m.data();
  int* cp = cur.data();
  for (std::int64_t j = 0; j < n; ++j) {
    if (j % kSerialRows == 0) work(on_work);
    for (int q = ap[j]; q < ap[j + 1]; ++q) {
      const int i = ac[q];
      if (i >= j) break;
      const int p = cp[i];
      if (p >= ap[i + 1] || ac[p] != j) return false;
      cp[i] = p + 1;
      mp[q] = p;
      mp[p] = q;
    }
  }
  for (std::int64_t i = 0; i < n; ++i)
    if (cp[i] != ap[i + 1]) return false;
  return true;
}

template <class V>
std::int64_t aggregate_values(const SparseRowMatrix& a, const V& val, double theta,
                              LargeVector<int>& agg, const WorkHook& on_work) {
  const std::int64_t n = a.rows();
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  // Every entry written by its row's task (0 where the row has no diagonal): no serial
  // zeroing pass first, the pages first touched by the tasks.
  std::vector<double, LargeAllocator<double, true>> diag(static_cast<std::size_t>(n));
  parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i) {
      double d = 0.0;
      for (int q = ap[i]; q < ap[i + 1]; ++q)
        if (ac[q] == i) d = std::abs(val(i, q));
      diag[static_cast<std::size_t>(i)] = d;
    }
  });
  // Both directions need the transpose's values; A's pattern is structurally symmetric on
  // the fine level (network edges) and on Galerkin levels. On rows of a few entries (the
  // fine level's 5) a_ji is found in row j by counting, row j prefetched a few rows ahead;
  // on longer ones (Galerkin levels: 12 per row on Example 1's level 1), where a search per
  // entry costs more the longer the row, by the transpose's positions (mirror_positions:
  // O(1) each). Example 1 at 1.1e5, one thread: level 1's strong marks took 4.6 ms by
  // binary search, 1.8 with the positions (0.5 of them to find them); on level 0 the
  // positions' serial pass costs what it saves (1.4 + 1.7 ms against 3.2; 21 ms at 1.1e6).
  const bool long_rows = a.nonZeros() > 8 * n;
  std::vector<int, LargeAllocator<int, true>> mirror;
  if (long_rows && !mirror_positions(a, mirror, on_work)) mirror.clear();
  // The strong graph: a mark per entry of A. The measure is symmetric, so each pair (i, j),
  // j > i, is looked up once, by row i's task, which marks both of its entries (each with
  // its own row's threshold, theta^2 a_ii a_jj in its own order: the bits of marking each
  // entry from its row); diagonal entries are marked weak by their own row. Every entry
  // below a diagonal has then been marked by its mirror's row, which the count of mirrors
  // found checks; where the pattern is not symmetric, every row marks its own entries.
  std::vector<char, LargeAllocator<char, true>> is_strong(static_cast<std::size_t>(a.nonZeros()));
  const double theta2 = theta * theta;
  std::atomic<std::int64_t> unmatched{0};  // entries below the diagonal less mirrors found
  parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
    // Locals: the mark stores (char) may alias anything reached through a reference.
    const double* dg = diag.data();
    const int* mp = mirror.empty() ? nullptr : mirror.data();
    char* mark = is_strong.data();
    const NeighbourRows ahead{ap, ac, a.valuePtr(), a.rowFactor1(), dg};
    std::int64_t left = 0;
    for (std::int64_t i = r0; i < r1; ++i) {
      if (!mp) ahead.prefetch(i + kAhead, r1);
      const double di = dg[i];
      for (int q = ap[i]; q < ap[i + 1]; ++q) {
        const std::int64_t j = ac[q];
        if (j < i) {
          ++left;
          continue;
        }
        if (j == i) {
          mark[q] = 0;
          continue;
        }
        const int k = mp ? mp[q] : find_in_row(ap, ac, j, i);
        const double aij = val(i, q);
        const double aji = k >= 0 ? val(j, k) : 0.0;
        mark[q] = !(std::abs(aij * aji) < theta2 * di * dg[j]) ? 1 : 0;
        if (k >= 0) {
          mark[k] = !(std::abs(aji * aij) < theta2 * dg[j] * di) ? 1 : 0;
          --left;
        }
      }
    }
    unmatched.fetch_add(left, std::memory_order_relaxed);
  });
  if (unmatched.load() != 0) {
    // Not structurally symmetric: each row marks its own entries, a_ji by search.
    parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
      const double* dg = diag.data();
      char* mark = is_strong.data();
      for (std::int64_t i = r0; i < r1; ++i)
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const std::int64_t j = ac[q];
          mark[q] = j != i && !(std::abs(val(i, q) * transposed(ap, ac, val, j, i)) <
                                theta2 * dg[i] * dg[j])
                        ? 1
                        : 0;
        }
    });
  }
  // Phases 1 and 3 read the marks where they lie, beside A's columns (a compacted list of
  // the strong neighbours took a pass and a prefix sum of its own: 0.6 ms at 1.1e5).
  agg.assign(static_cast<std::size_t>(n), -1);
  int count = 0;
  const char* mark = is_strong.data();
  int* ag = agg.data();
  // Phase 1: a root whose strong neighbours are all free takes them.
  for (std::int64_t i = 0; i < n; ++i) {
    if (i % kSerialRows == 0) work(on_work);
    if (ag[i] >= 0) continue;
    bool free = true;
    for (int q = ap[i]; q < ap[i + 1]; ++q) free &= !mark[q] || ag[ac[q]] < 0;
    if (!free) continue;
    ag[i] = count;
    for (int q = ap[i]; q < ap[i + 1]; ++q)
      if (mark[q]) ag[ac[q]] = count;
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
      // Row i's strong entries in column order.
      for (int q = ap[i]; q < ap[i + 1]; ++q) {
        if (!is_strong[static_cast<std::size_t>(q)]) continue;
        const int g = phase1[static_cast<std::size_t>(ac[q])];
        const double v = std::abs(val(i, q));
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
    if (ag[i] >= 0) continue;
    ag[i] = count;
    for (int q = ap[i]; q < ap[i + 1]; ++q)
      if (mark[q] && ag[ac[q]] < 0) ag[ac[q]] = count;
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
      const NeighbourRows ahead{ap, ac, a.valuePtr(), a.rowFactor1(), y.data()};
      for (std::int64_t i = lo; i < hi; ++i) {
        ahead.prefetch(i + kAhead, hi);
        double s = 0.0, d = 0.0;
        for (int q = ap[i]; q < ap[i + 1]; ++q) s += val(i, q);  // (a 1)_i
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const std::int64_t j = ac[q];
          if (j == i) {
            d = val(i, q);
            continue;
          }
          // Rows of this block before i are updated; every other row counts as 1.
          s -= transposed(ap, ac, val, j, i) * ((j >= lo && j < i) ? y[static_cast<std::size_t>(j)] : 1.0);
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
                                            double omega, const WorkHook& on_work,
                                            SpareBlocks* spare) {
  const std::int64_t n = A.rows();
  SparseRowMatrix p(n, nc);
    // Written before they are read (each row's entries and count by its own task): left
    // unwritten by the allocation, so the rows' tasks first touch their pages.
    std::vector<int, LargeAllocator<int, true>> row_nnz(static_cast<std::size_t>(n));
    const int* ap = A.outerIndexPtr();
    const int* ac = A.innerIndexPtr();
    // At most one entry per entry of A (the diagonal's aggregate is i's own). Handed on to
    // the Galerkin products (`spare`), which fill them again.
    const auto nnz_a = static_cast<std::size_t>(A.nonZeros());
    LargeBlock col_block(std::max<std::size_t>(nnz_a, 1) * sizeof(int));
    LargeBlock val_block(std::max<std::size_t>(nnz_a, 1) * sizeof(double));
    int* const cols = col_block.as<int>();
    double* const vals = val_block.as<double>();
    parallel_rows(n, on_work, [&](std::int64_t r0, std::int64_t r1) {
      for (std::int64_t i = r0; i < r1; ++i) {
        if (i + kAhead < r1)
          for (int q = ap[i + kAhead]; q < ap[i + kAhead + 1]; ++q)
            __builtin_prefetch(agg.data() + ac[q]);
        int* c = cols + ap[i];
        double* v = vals + ap[i];
        int cnt = 0;
        double d = 0.0;
        for (int q = ap[i]; q < ap[i + 1]; ++q)
          if (ac[q] == i) d = val(i, q);
        if (d == 0.0) d = 1.0;  // (checked again by the smoother)
        const double f = omega / d;
        // Row i's own aggregate first (most of its columns are in it): 1 minus its terms
        // in column order, the others from 0 likewise (the same sums as merging in column
        // order). Without a column in it (no diagonal, no neighbour in it) it has no entry.
        const int own = agg[static_cast<std::size_t>(i)];
        c[0] = own;
        v[0] = 1.0;
        cnt = 1;
        bool own_seen = false;
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const int g = agg[static_cast<std::size_t>(ac[q])];
          const double t = f * val(i, q);
          if (g == own) {
            v[0] -= t;
            own_seen = true;
            continue;
          }
          int k = 1;
          while (k < cnt && c[k] != g) ++k;
          if (k == cnt) {
            c[cnt] = g;
            v[cnt] = 0.0;
            ++cnt;
          }
          v[k] -= t;
        }
        if (!own_seen) {
          --cnt;
          for (int x = 0; x < cnt; ++x) {
            c[x] = c[x + 1];
            v[x] = v[x + 1];
          }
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
        std::copy_n(cols + ap[i], row_nnz[static_cast<std::size_t>(i)], p.innerIndexPtr() + pp[i]);
        std::copy_n(vals + ap[i], row_nnz[static_cast<std::size_t>(i)], p.valuePtr() + pp[i]);
      }
    });
  if (spare) {
    spare->push_back(std::move(val_block));
    spare->push_back(std::move(col_block));
  }
  return p;
}
}  // namespace

SparseRowMatrix smoothed_prolongator(const SparseRowMatrix& A, const LargeVector<int>& agg,
                                     std::int64_t nc, double omega, const WorkHook& on_work,
                                     SpareBlocks* spare) {
  return with_values(A, [&](const auto& val) {
    return smoothed_prolongator_values(A, val, agg, nc, omega, on_work, spare);
  });
}

}  // namespace amg_kernels
}  // namespace isoparam::detail
