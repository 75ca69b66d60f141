// Smoothed-aggregation AMG + BiCGSTAB for system (6).
//
// Why this design (issue: a solver whose cost grows linearly). Measured on Example 1 at
// alpha 0.5 with the default 1e-3 edge clamp, 1e-10, one thread (iterations at 1.1e4 /
// 1.1e5 / 4.4e5 unknowns):
//  - The matrix of (6) is a nonsymmetric M-matrix (unit diagonal, four negative weights
//    summing to -1). Plain sweeps (the paper's line Gauss-Seidel) damp only the high
//    frequencies, hence their O(N) sweep count; multigrid removes the smooth error on
//    coarser levels.
//  - Algebraic rather than geometric: the 4*-network of a coarser lattice is a different
//    surface (not nested in the fine one), and disks cut from real volumes have arbitrary
//    boundaries; aggregation on the matrix itself needs neither.
//  - The rows of (6) are badly scaled against each other: a vertex within the clamp of a
//    lattice point has edges 1e-3 long, so its row is an average over a tiny cluster
//    (weights 0.03 at alpha 0.5, 1e-3 at alpha 1) while its neighbours' rows weigh it
//    normally. Smoothed aggregation on (6) as it stands diverged as a stationary
//    iteration and needed 48 / 786 BiCGSTAB iterations; unsmoothed aggregation 20 / 34 /
//    57 (V) or 16 / 21 / 27 (W), K-cycles with GCR no better. Row r times
//    symmetric_scale (system.hpp) turns each plane's part of the row into -1/d per edge,
//    symmetric up to the ratio of the vertex's two planes (within 3-5x where the raw rows
//    differ by 1e3); on that system smoothed aggregation (Vanek, Mandel, Brezina; R = P^T,
//    Jacobi-smoothed prolongator, the symmetric strength |a_ij a_ji| >= theta^2 a_ii a_jj,
//    theta halving per level) needs 7 / 9 / 9 iterations of BiCGSTAB with one V-cycle.
//    MultigridSolver solves the scaled system and stops on (6)'s own residual.
//  - Smoothers: block Gauss-Seidel over fixed row blocks (Jacobi across blocks), parallel
//    and independent of the thread count, on every level; or, on level 0, the caller's
//    (MultigridSolver: the paper's red/black line sweeps). The line sweeps need fewer
//    cycles (8 / 10 / 11 / 11 against 11 / 13 / 15 / 17 at 1e4 .. 1e7 unknowns), with
//    V-cycles at a higher cost per cycle and a setup of their own (the tridiagonal
//    factors): one thread, 1.1e6 unknowns, 4.2 s against 3.0 s; 1e7, 38 s against 28 s
//    (bench/results/multigrid_scaling_2026-12-18.txt). After the faster sweep kernel
//    (lib/param/sweep.cpp), with W-cycles and the finest level smoothed once after the
//    coarse correction (no pre-smoothing there: the cycle restricts b at once), their
//    count stays flat (9 / 11 / 9 / 11) and on one thread they take the time of
//    Gauss-Seidel V-cycles up to 1e6 unknowns; Gauss-Seidel stays 5-18% faster on two
//    threads and at 1e7 (bench/results/multigrid_scaling_2026-12-18f.txt). They are
//    MultigridSolver's default since 2026-12-18: the flat count, and the paper's method.
//  - Why Gauss-Seidel's iterations creep (11 / 13 / 15 / 17; 18 at 1e7 without the
//    column balance):
//    bench/contraction_bench.cpp. The
//    two-level rate itself worsens with N (0.75 / 0.82 / 0.84 per cycle at 1e4 / 1e5 /
//    1e6; 0.37 at every size on 5-point Poisson): first on the clusters of three vertices
//    around a lattice point where F is near the iso value (an exact solve on them: 0.61 at
//    1e4, 0.80 at 1e6), then on smooth error over the shallow top of the surface. Tried
//    there without effect on the counts: smoothing P0 with the filtered operator (weak
//    couplings lumped into the diagonal; coarse levels ~20% sparser, the same iterations).
//    The level-0 aggregates' quality mu (Notay) is at worst 35 / 48 / 65 (Poisson: 5.2).
//    Splitting those of mu > 6 by their Fiedler vector flattens the two-level rate (0.56 /
//    0.60 at 1e5 / 1e6) but level 1 then contracts badly (the stationary V diverges at
//    1e6, worse with more or l1-weighted coarse sweeps: with R = P^T the coarse correction
//    of a nonsymmetric operator is an oblique projection; K-cycle 0.55). Splitting mu > 12:
//    two-level 0.67 / 0.70, V 0.67 / 0.78 (the coarse levels then set the rate; the same
//    split there changes nothing). In BiCGSTAB, splitting where a variant of mu on A's
//    symmetric part exceeds 10: 8 / 10 / 12 iterations instead of 11 / 13 / 15 at the same
//    time (the local eigenproblems cost what the solve saves).
//  - Column balance (MultigridOptions::balance, column_balance below). On a plane of
//    generic normal, whose local geometry is the same at every size, the two-level rate
//    still worsened (0.69 / 0.78 / 0.86 at 6.6e3 / 6.9e4 / 6.9e5 unknowns) and its slowest
//    error was the smoothest there is (e'Ae / e'De = 1e-5): the scaled rows' column sums
//    differ from their row sums by up to 10%, and R = P^T then restricts smooth residuals
//    with the wrong weights. Rows times y, A^T y = A 1: 0.68 / 0.77 / 0.78, slowest error
//    local again (3e-2); one Gauss-Seidel sweep for y does as well as the exact y (a
//    Jacobi sweep slightly worse: W 13 against 11). BiCGSTAB on the plane 10 / 12 / 15 ->
//    9 / 11 / 12, with W-cycles 10 / 14 / 20 -> 9 / 11 / 11; ch2better disk 10 -> 9;
//    Example 1 unchanged (its slowest error is not that one).
//  - Tried on 2026-12-18, none flatter than the default (Example 1 at 1e4 / 1e5 / 1e6;
//    default 11 / 13 / 15): Notay's pairwise aggregation with quality control (pairs kept
//    where mu <= 4..20, two or three passes on the Galerkin operators), plain with K-cycles
//    in GCR 23 / 28 at 1e4 / 1e5, smoothed 13 / 16 at 1e5 / 1e6 (three passes; two: 11 /
//    17 at operator complexity 2.5); classical Ruge-Stueben
//    coarsening with direct interpolation 7 / 10 / 13, operator complexity 2.0 against
//    1.5, 4.5 s against 3.4 s at 1e6; the hierarchy of the geometric-mean symmetrization
//    (-sqrt(a_ij a_ji)) as the preconditioner of A 13 / 14 / 15; prolongator damping
//    4 / (3 rho(D^-1 A)) per level 11 / 12 / 14 (no faster); Gauss-Seidel over all rows in
//    one block 12 / 13 / 14; exact solves on the finest aggregates as the smoother 10 / 11
//    / 13 at three times the solve time; a wider edge clamp (a different surface: 0.05)
//    10 / 10 / 12. The network's graph Laplacian (alpha 0) has a flat two-level rate (0.52
//    / 0.55 / 0.59) and its V-cycle slows on the coarse levels (0.57 / 0.69 / 0.78), as
//    5-point Poisson's does (0.42 / 0.51 / 0.58); at alpha 0.5 the finest level adds its
//    own growth. The lead for a flat count stays a quality control that holds on the
//    Galerkin levels too, with a flexible outer Krylov method around a K-cycle.
//  - With Gauss-Seidel, W- and K-cycles (two coarse visits) cut iterations by a quarter
//    and cost more than that. (Tried with the default: W-cycles on level 1 only, V below:
//    10 instead of 9 iterations at 1.1e6, no faster.) The nested start (coarse solution
//    prolongated) starts at a relative residual of ~0.5 instead of 1 but saves no iteration: an
//    option, off.
//  - Guards: a level whose aggregation stalls (fewer than 1.6 rows per aggregate) is
//    re-aggregated with every coupling strong; below an operator with more than 30
//    non-zeros per row, aggregation is plain (no fill growth).
#include "amg.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <Eigen/SparseLU>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace isoparam::detail {
namespace {

constexpr std::int64_t kRowBlock = 4096;   // rows per parallel task in SpMV-like loops
constexpr std::int64_t kSumBlock = 16384;  // pairs per partial sum in reductions
constexpr int kSortedRowProducts = 48;            // spgemm: rows of at most this many products sort

template <class F>
void parallel_rows(std::int64_t n, F&& f) {
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, n, kRowBlock),
                    [&](const tbb::blocked_range<std::int64_t>& r) { f(r.begin(), r.end()); });
}

// y = A x on rows [r0, r1).
void spmv_rows(const SparseRowMatrix& a, const double* x, double* y, std::int64_t r0, std::int64_t r1) {
  const int* ptr = a.outerIndexPtr();
  const int* col = a.innerIndexPtr();
  const double* val = a.valuePtr();
  for (std::int64_t i = r0; i < r1; ++i) {
    double su = 0.0, sv = 0.0;
    for (int q = ptr[i]; q < ptr[i + 1]; ++q) {
      const double w = val[q];
      su += w * x[2 * col[q]];
      sv += w * x[2 * col[q] + 1];
    }
    y[2 * i] = su;
    y[2 * i + 1] = sv;
  }
}

// a_ij by binary search in row i (columns sorted); 0 where the pattern has no entry.
double entry(const SparseRowMatrix& a, std::int64_t i, std::int64_t j) {
  const int* col = a.innerIndexPtr();
  const int* b = col + a.outerIndexPtr()[i];
  const int* e = col + a.outerIndexPtr()[i + 1];
  const int* f = std::lower_bound(b, e, static_cast<int>(j));
  return (f != e && *f == j) ? a.valuePtr()[f - col] : 0.0;
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

SparseRowMatrix from_eigen(const Eigen::SparseMatrix<double, Eigen::RowMajor, int>& m) {
  SparseRowMatrix r(m.rows(), m.cols());
  r.resizeNonZeros(m.nonZeros());
  std::int64_t o = 0;
  for (Eigen::Index i = 0; i < m.outerSize(); ++i) {
    std::vector<std::pair<int, double>> row;  // uncompressed input: entries in any order
    for (Eigen::SparseMatrix<double, Eigen::RowMajor, int>::InnerIterator it(m, i); it; ++it)
      row.emplace_back(static_cast<int>(it.col()), it.value());
    std::sort(row.begin(), row.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    for (const auto& [c, v] : row) {
      r.innerIndexPtr()[o] = c;
      r.valuePtr()[o] = v;
      ++o;
    }
    r.outerIndexPtr()[i + 1] = static_cast<int>(o);
  }
  return r;
}

Eigen::SparseMatrix<double> to_eigen(const SparseRowMatrix& m) {
  std::vector<Eigen::Triplet<double, int>> t;
  t.reserve(static_cast<std::size_t>(m.nonZeros()));
  for (std::int64_t i = 0; i < m.rows(); ++i)
    for (int q = m.outerIndexPtr()[i]; q < m.outerIndexPtr()[i + 1]; ++q)
      t.emplace_back(static_cast<int>(i), m.innerIndexPtr()[q], m.valuePtr()[q]);
  Eigen::SparseMatrix<double> e(m.rows(), m.cols());
  e.setFromTriplets(t.begin(), t.end());
  e.makeCompressed();
  return e;
}

// Counting sort by column: rows are visited in order, so each row of the transpose comes
// out with its columns sorted; serial (a fraction of the setup: 0.05 s of 1.4 s at 1.1e6).
SparseRowMatrix transpose(const SparseRowMatrix& m) {
  SparseRowMatrix t(m.cols(), m.rows());
  t.resizeNonZeros(m.nonZeros());
  int* tp = t.outerIndexPtr();
  const int* mp = m.outerIndexPtr();
  const int* mc = m.innerIndexPtr();
  const double* mv = m.valuePtr();
  for (std::int64_t q = 0; q < m.nonZeros(); ++q) ++tp[mc[q] + 1];
  for (std::int64_t c = 0; c < m.cols(); ++c) tp[c + 1] += tp[c];
  LargeVector<int> next(tp, tp + m.cols());
  for (std::int64_t i = 0; i < m.rows(); ++i)
    for (int q = mp[i]; q < mp[i + 1]; ++q) {
      const int o = next[static_cast<std::size_t>(mc[q])]++;
      t.innerIndexPtr()[o] = static_cast<int>(i);
      t.valuePtr()[o] = mv[q];
    }
  return t;
}

void spmv_pairs(const SparseRowMatrix& a, const double* x, double* y) {
  parallel_rows(a.rows(), [&](std::int64_t r0, std::int64_t r1) { spmv_rows(a, x, y, r0, r1); });
}

void residual_pairs(const SparseRowMatrix& a, const double* b, const double* x, double* r) {
  const int* ptr = a.outerIndexPtr();
  const int* col = a.innerIndexPtr();
  const double* val = a.valuePtr();
  parallel_rows(a.rows(), [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i) {
      double su = b[2 * i], sv = b[2 * i + 1];
      for (int q = ptr[i]; q < ptr[i + 1]; ++q) {
        const double w = val[q];
        su -= w * x[2 * col[q]];
        sv -= w * x[2 * col[q] + 1];
      }
      r[2 * i] = su;
      r[2 * i + 1] = sv;
    }
  });
}

namespace {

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


std::array<double, 2> dots_pairs(const double* x, const double* y, std::int64_t n) {
  return block_sums(n, [&](std::int64_t i) {
    return std::array<double, 2>{x[2 * i] * y[2 * i], x[2 * i + 1] * y[2 * i + 1]};
  });
}

}  // namespace

std::array<double, 2> norms2_pairs(const double* x, std::int64_t n, const double* w) {
  if (!w) return dots_pairs(x, x, n);
  return block_sums(n, [&](std::int64_t i) {
    const double u = w[i] * x[2 * i], v = w[i] * x[2 * i + 1];
    return std::array<double, 2>{u * u, v * v};
  });
}

// ---------------------------------------------------------------------------------------
// Block Gauss-Seidel: rows in fixed blocks; inside a block the newest values, across
// blocks the values from before the sweep. The result depends on the blocks only.
namespace {

class BlockGaussSeidel final : public PairSmoother {
 public:
  BlockGaussSeidel(const SparseRowMatrix& a, std::int64_t block) : a_(a), block_(block) {
    const std::int64_t n = a.rows();
    inv_diag_.assign(static_cast<std::size_t>(n), 0.0);
    const int* ptr = a.outerIndexPtr();
    const int* col = a.innerIndexPtr();
    const double* val = a.valuePtr();
    std::atomic<bool> zero{false};  // any zero diagonal (order-free: a flag)
    parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
      bool z = false;
      for (std::int64_t i = r0; i < r1; ++i) {
        double d = 0.0;
        for (int q = ptr[i]; q < ptr[i + 1]; ++q)
          if (col[q] == i) d = val[q];
        z |= d == 0.0;
        inv_diag_[static_cast<std::size_t>(i)] = d != 0.0 ? 1.0 / d : 0.0;
      }
      if (z) zero.store(true, std::memory_order_relaxed);
    });
    if (zero.load()) throw std::runtime_error("multigrid: zero diagonal in a coarse operator");
    old_.assign(static_cast<std::size_t>(2 * n), 0.0);
  }
  void pre(const double* b, double* x) const override { sweep<false>(b, x, false); }
  void post(const double* b, double* x) const override { sweep<false>(b, x, true); }
  void pre_from_zero(const double* b, double* x, std::int64_t) const override {
    sweep<true>(b, x, false);
  }
  std::string name() const override { return "block-gauss-seidel"; }

 private:
  // kZero: x is all zero before the sweep (it is not read: the block's rows not yet
  // updated and every other block count as zero), so neither x nor its copy is touched.
  template <bool kZero>
  void sweep(const double* b, double* x, bool reverse) const {
    const std::int64_t n = a_.rows();
    double* old = old_.data();
    if constexpr (!kZero) {
      tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, 2 * n, 1 << 15),
                        [&](const tbb::blocked_range<std::int64_t>& r) {
                          std::copy(x + r.begin(), x + r.end(), old + r.begin());
                        });
    }
    const int* ptr = a_.outerIndexPtr();
    const int* col = a_.innerIndexPtr();
    const double* val = a_.valuePtr();
    const std::int64_t nb = (n + block_ - 1) / block_;
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nb, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
      for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
        const std::int64_t lo = blk * block_, hi = std::min(n, lo + block_);
        for (std::int64_t s = 0; s < hi - lo; ++s) {
          const std::int64_t i = reverse ? hi - 1 - s : lo + s;
          double su = b[2 * i], sv = b[2 * i + 1];
          for (int q = ptr[i]; q < ptr[i + 1]; ++q) {
            const std::int64_t j = col[q];
            if (j == i) continue;
            const bool in_block = j >= lo && j < hi;
            if constexpr (kZero) {
              if (!in_block || (reverse ? j < i : j > i)) continue;  // still zero
            }
            const double* src = in_block ? x : old;
            su -= val[q] * src[2 * j];
            sv -= val[q] * src[2 * j + 1];
          }
          const double id = inv_diag_[static_cast<std::size_t>(i)];
          x[2 * i] = su * id;
          x[2 * i + 1] = sv * id;
        }
      }
    });
  }
  const SparseRowMatrix& a_;
  std::int64_t block_;
  LargeVector<double> inv_diag_;
  mutable Pairs old_;
};

}  // namespace

// Aggregates by strong couplings (roots serially in row order, the strong graph and phase 2
// row-parallel: deterministic). Returns the
// aggregate of each row and the number of aggregates. (Tried: the same three phases on
// fixed chunks of 32768 rows in parallel, couplings across chunks ignored: one iteration
// fewer at 1.1e5 unknowns, the same 15 at 1.1e6, but 33 instead of 18 at 1e7, where
// BiCGSTAB stalled near 1e-5 for ten iterations. Not kept.)
// Strong: |a_ij a_ji| >= theta^2 a_ii a_jj, the classical symmetric measure, for the
// nonsymmetric case through the geometric mean of the two couplings. (Tried first:
// |a_ij| >= 0.25 max_k |a_ik| in both rows' terms, on the same scaled system, Example 1:
// 9 / 10 / 10 iterations at 1.1e4 / 1.1e5 / 4.4e5 unknowns against 7 / 9 / 9, and 98
// against 52 at alpha 2 with 4.3e4 unknowns.)
std::int64_t aggregate(const SparseRowMatrix& a, double theta, LargeVector<int>& agg) {
  const std::int64_t n = a.rows();
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  const double* av = a.valuePtr();
  LargeVector<double> diag(static_cast<std::size_t>(n), 0.0);
  parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i)
      for (int q = ap[i]; q < ap[i + 1]; ++q)
        if (ac[q] == i) diag[static_cast<std::size_t>(i)] = std::abs(av[q]);
  });
  // Both directions need the transpose's values; A's pattern is structurally symmetric on
  // the fine level (network edges) and on Galerkin levels, so look a_ji up by search.
  auto value_at = [&](std::int64_t j, std::int64_t i) { return entry(a, j, i); };
  // The strong graph, rows in parallel: marks over A's pattern, then compacted.
  LargeVector<char> is_strong(static_cast<std::size_t>(a.nonZeros()), 0);
  LargeVector<int> strong_ptr(static_cast<std::size_t>(n + 1), 0);
  LargeVector<int> strong;
  parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
  for (std::int64_t i = r0; i < r1; ++i) {
    int cnt = 0;
    for (int q = ap[i]; q < ap[i + 1]; ++q) {
      const std::int64_t j = ac[q];
      if (j == i) continue;
      if (std::abs(av[q] * value_at(j, i)) <
          theta * theta * diag[static_cast<std::size_t>(i)] * diag[static_cast<std::size_t>(j)])
        continue;
      is_strong[static_cast<std::size_t>(q)] = 1;
      ++cnt;
    }
    strong_ptr[static_cast<std::size_t>(i + 1)] = cnt;
  }
  });
  for (std::int64_t i = 0; i < n; ++i)
    strong_ptr[static_cast<std::size_t>(i + 1)] += strong_ptr[static_cast<std::size_t>(i)];
  strong.resize(static_cast<std::size_t>(strong_ptr[static_cast<std::size_t>(n)]));
  parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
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
  LargeVector<int> phase1(static_cast<std::size_t>(n));
  parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
    std::copy(agg.begin() + r0, agg.begin() + r1, phase1.begin() + r0);
  });
  parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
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
    if (agg[static_cast<std::size_t>(i)] >= 0) continue;
    agg[static_cast<std::size_t>(i)] = count;
    auto [b, e] = nbrs(i);
    for (const int* p = b; p != e; ++p)
      if (agg[static_cast<std::size_t>(*p)] < 0) agg[static_cast<std::size_t>(*p)] = count;
    ++count;
  }
  return count;
}

std::vector<double> column_balance(const SparseRowMatrix& a) {
  constexpr std::int64_t kBlock = 4096;
  const std::int64_t n = a.rows();
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  const double* av = a.valuePtr();
  std::vector<double> y(static_cast<std::size_t>(n), 1.0);
  const std::int64_t nb = (n + kBlock - 1) / kBlock;
  using Range = tbb::blocked_range<std::int64_t>;
  tbb::parallel_for(Range(0, nb, 1), [&](const Range& r) {
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      const std::int64_t lo = blk * kBlock, hi = std::min(n, lo + kBlock);
      for (std::int64_t i = lo; i < hi; ++i) {
        double s = 0.0, d = 0.0;
        for (int q = ap[i]; q < ap[i + 1]; ++q) s += av[q];  // (a 1)_i
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const std::int64_t j = ac[q];
          if (j == i) {
            d = av[q];
            continue;
          }
          // Rows of this block before i are updated; every other row counts as 1.
          s -= entry(a, j, i) * ((j >= lo && j < i) ? y[static_cast<std::size_t>(j)] : 1.0);
        }
        const double v = d != 0.0 ? s / d : 1.0;
        y[static_cast<std::size_t>(i)] = std::isfinite(v) ? std::clamp(v, 0.125, 8.0) : 1.0;
      }
    }
  });
  return y;
}

void scale_rows(SparseRowMatrix& a, const std::vector<double>& y) {
  if (static_cast<std::int64_t>(y.size()) != a.rows())
    throw std::invalid_argument("scale_rows: size mismatch");
  const int* ap = a.outerIndexPtr();
  double* av = a.valuePtr();
  parallel_rows(a.rows(), [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i)
      for (int q = ap[i]; q < ap[i + 1]; ++q) av[q] *= y[static_cast<std::size_t>(i)];
  });
}

namespace {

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
  std::vector<int, LargeAllocator<int, true>> col_store;
  std::vector<double, LargeAllocator<double, true>> val_store;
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

// C = A * B, A row-major CSR, B's rows through `b` (CsrRows or BlockedRowsView), parallel
// over row blocks. Each row accumulates in the fixed order of A's row and B's rows (a
// stable sort of few products, or a dense per-thread array), and its columns are sorted,
// so the result is the same for any number of threads. Blocks write their rows into one
// buffer at offsets from an upper bound on their entries (the products they form): no
// per-block vectors (their first touch on small pages was a third of the product's time at
// 1.1e6 unknowns). pack() makes it CSR.
template <class B>
BlockedRows spgemm_blocked(const SparseRowMatrix& a, const B& b, std::int64_t m) {
  const std::int64_t n = a.rows();
  const std::int64_t nblocks = (n + kRowBlock - 1) / kRowBlock;
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  const double* av = a.valuePtr();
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
            const double w = av[q];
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
          const double w = av[q];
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

// The Galerkin operator R A P: A P stays in its blocked rows (above), R (A P) is packed.
SparseRowMatrix galerkin(const SparseRowMatrix& r, const SparseRowMatrix& a,
                         const SparseRowMatrix& p) {
  const BlockedRows ap = spgemm_blocked(a, CsrRows(p), p.cols());
  return pack(spgemm_blocked(r, BlockedRowsView(ap), p.cols()));
}

// The smoothed prolongator P = (I - omega D^-1 A) P0 (P0 piecewise constant on the
// aggregates): row i is built directly from row i of A with its columns mapped to
// aggregates (A P0 needs no product).
SparseRowMatrix smoothed_prolongator(const SparseRowMatrix& A, const LargeVector<int>& agg, std::int64_t nc,
                                     double omega) {
  const std::int64_t n = A.rows();
  SparseRowMatrix p(n, nc);
    LargeVector<int> row_nnz(static_cast<std::size_t>(n));
    const int* ap = A.outerIndexPtr();
    const int* ac = A.innerIndexPtr();
    const double* av = A.valuePtr();
    // At most one entry per entry of A (the diagonal's aggregate is i's own).
    LargeVector<int> cols(static_cast<std::size_t>(A.nonZeros()));
    LargeVector<double> vals(static_cast<std::size_t>(A.nonZeros()));
    parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
      for (std::int64_t i = r0; i < r1; ++i) {
        int* c = cols.data() + ap[i];
        double* v = vals.data() + ap[i];
        int cnt = 0;
        double d = 0.0;
        for (int q = ap[i]; q < ap[i + 1]; ++q)
          if (ac[q] == i) d = av[q];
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
          v[k] -= f * av[q];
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
    parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
      for (std::int64_t i = r0; i < r1; ++i) {
        std::copy_n(cols.data() + ap[i], row_nnz[static_cast<std::size_t>(i)], p.innerIndexPtr() + pp[i]);
        std::copy_n(vals.data() + ap[i], row_nnz[static_cast<std::size_t>(i)], p.valuePtr() + pp[i]);
      }
    });
  return p;
}

}  // namespace

struct Amg::Level {
  SparseRowMatrix own;                  // level operator (coarse levels)
  const SparseRowMatrix* op = nullptr;  // the operator: &own, or level 0's the caller's
  const SparseRowMatrix& a() const { return *op; }
  SparseRowMatrix p;  // prolongation to this level from the next (rows: this level)
  SparseRowMatrix r;  // restriction = p^T
  std::unique_ptr<PairSmoother> own_smoother;
  const PairSmoother* smoother = nullptr;
  mutable Pairs res, bc, xc;  // workspace
  mutable Pairs k_c1, k_v1, k_c2, k_v2, k_r1;  // K-cycle workspace (l >= 1)
};

struct Amg::Coarse {
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  mutable Eigen::MatrixX2d rhs, sol;
};

Amg::Amg(const SparseRowMatrix& a, const AmgOptions& opt,
         const std::function<std::shared_ptr<const PairSmoother>()>& make_fine_smoother)
    : opt_(opt) {
  if (a.rows() != a.cols()) throw std::invalid_argument("multigrid: matrix is not square");
  phases_ = {{"aggregate", 0.0}, {"prolongator", 0.0}, {"transpose", 0.0},
             {"galerkin", 0.0}, {"coarse_lu", 0.0}, {"fine_smoother", 0.0}, {"smoothers", 0.0}};
  auto t_phase = Clock::now();
  auto tick = [&](std::size_t k) {
    const auto now = Clock::now();
    phases_[k].second += std::chrono::duration<double>(now - t_phase).count();
    t_phase = now;
  };
  SparseRowMatrix next_op;  // the Galerkin operator of the level made next
  bool plain = false;       // unsmoothed aggregation from here down (fill guard)
  for (int l = 0;; ++l) {
    Level& lev = *levels_.emplace_back(std::make_unique<Level>());
    if (l > 0) lev.own = std::move(next_op);
    lev.op = l == 0 ? &a : &lev.own;
    const SparseRowMatrix& A = lev.a();
    const std::int64_t n = A.rows();
    info_.push_back({n, A.nonZeros()});
    LargeVector<int> agg;
    std::int64_t nc = n;
    if (n > opt.coarse_size && l + 1 < opt.max_levels) {
      // The strength threshold halves per level (coarse operators couple more weakly
      // and more widely); if aggregation then stalls (fewer than 1.6 rows per
      // aggregate), every coupling counts as strong for this level.
      nc = aggregate(A, opt.strength * std::pow(0.5, l), agg);
      if (nc * 8 > n * 5) nc = aggregate(A, 0.0, agg);
    }
    tick(0);
    if (nc >= n) {  // coarse enough, or no coarsening possible: solve directly here
      coarse_ = std::make_unique<Coarse>();
      Eigen::SparseMatrix<double> col = to_eigen(A);
      coarse_->lu.compute(col);
      if (coarse_->lu.info() != Eigen::Success)
        throw std::runtime_error("multigrid: coarse operator is singular");
      coarse_->rhs.resize(n, 2);
      coarse_->sol.resize(n, 2);
      tick(4);
      break;
    }
    // Tentative prolongator P0 (piecewise constant on the aggregates), then one Jacobi
    // smoothing step: P = (I - omega D^-1 A) P0, whose row i is built directly from row i
    // of A with its columns mapped to aggregates (A P0 needs no product).
    // Fill guard: once an operator averages more than kMaxRowNonzeros per row, the
    // levels below use plain aggregation (P0 keeps the stencil from growing).
    constexpr double kMaxRowNonzeros = 30.0;
    if (static_cast<double>(A.nonZeros()) > kMaxRowNonzeros * static_cast<double>(n)) plain = true;
    const double omega = plain ? 0.0 : opt.prolongator_omega;
    SparseRowMatrix p = smoothed_prolongator(A, agg, nc, omega);
    tick(1);
    SparseRowMatrix r = transpose(p);
    tick(2);
    next_op = galerkin(r, A, p);
    tick(3);
    lev.p = std::move(p);
    lev.r = std::move(r);
    // The residual after pre-smoothing; the finest level without pre-smoothing restricts b
    // itself (16 bytes per unknown less).
    if (opt.pre_at(static_cast<std::size_t>(l)) > 0) lev.res.assign(static_cast<std::size_t>(2 * n), 0.0);
    lev.bc.assign(static_cast<std::size_t>(2 * nc), 0.0);
    lev.xc.assign(static_cast<std::size_t>(2 * nc), 0.0);
  }
  for (std::size_t l = 1; l < levels_.size(); ++l) {
    Level& lev = *levels_[l];
    if (l + 1 == levels_.size()) continue;
    const auto sz = static_cast<std::size_t>(2 * lev.a().rows());
    // r1, c1 serve the W-cycle and nested iteration too; the rest only the K-cycle.
    for (auto* v : {&lev.k_c1, &lev.k_r1}) v->assign(sz, 0.0);
    if (opt.cycle == 2)
      for (auto* v : {&lev.k_v1, &lev.k_c2, &lev.k_v2}) v->assign(sz, 0.0);
  }
  if (make_fine_smoother && levels_.size() > 1) {
    tick(6);  // the coarse levels' cycle vectors above count with the smoothers
    fine_ = make_fine_smoother();
    tick(5);
  }
  for (std::size_t l = 0; l + 1 < levels_.size(); ++l) {
    Level& lev = *levels_[l];
    if (l == 0 && fine_) {
      lev.smoother = fine_.get();
    } else {
      lev.own_smoother = std::make_unique<BlockGaussSeidel>(lev.a(), opt.smoother_block);
      lev.smoother = lev.own_smoother.get();
    }
  }
  tick(6);
}

Amg::~Amg() = default;

std::int64_t Amg::rows() const { return levels_.front()->a().rows(); }

std::uint64_t Amg::bytes() const {
  std::uint64_t b = 0;
  auto mat = [](const SparseRowMatrix& m) { return m.bytes(); };
  for (std::size_t l = 0; l < levels_.size(); ++l) {
    const Level& lev = *levels_[l];
    if (l > 0) b += mat(lev.own);  // level 0's matrix is the caller's
    b += mat(lev.p) + mat(lev.r);
    b += (lev.res.size() + lev.bc.size() + lev.xc.size() + lev.k_c1.size() + lev.k_v1.size() +
          lev.k_c2.size() + lev.k_v2.size() + lev.k_r1.size()) *
         sizeof(double);
    // Smoother state: inverse diagonal + one copy of x.
    if (lev.own_smoother) b += static_cast<std::uint64_t>(lev.a().rows()) * 3 * sizeof(double);
  }
  if (coarse_) {
    // SparseLU's factors: counted through its L and U non-zeros.
    b += static_cast<std::uint64_t>(coarse_->lu.nnzL() + coarse_->lu.nnzU()) * (sizeof(double) + sizeof(int));
  }
  return b;
}

double Amg::operator_complexity() const {
  double s = 0.0;
  for (const auto& i : info_) s += static_cast<double>(i.nonzeros);
  return s / static_cast<double>(info_.front().nonzeros);
}

void Amg::apply(const double* b, double* x) const { cycle(0, b, x); }

namespace {
// x += P xc (P: a level's prolongation), rows in parallel.
void prolong_add(const SparseRowMatrix& p, const double* xc, double* x, bool add) {
  const int* ptr = p.outerIndexPtr();
  const int* col = p.innerIndexPtr();
  const double* val = p.valuePtr();
  parallel_rows(p.rows(), [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i) {
      double su = 0.0, sv = 0.0;
      for (int q = ptr[i]; q < ptr[i + 1]; ++q) {
        su += val[q] * xc[2 * col[q]];
        sv += val[q] * xc[2 * col[q] + 1];
      }
      x[2 * i] = add ? x[2 * i] + su : su;
      x[2 * i + 1] = add ? x[2 * i + 1] + sv : sv;
    }
  });
}
}  // namespace

void Amg::nested_start(const double* b, double* x) const {
  const std::size_t nl = levels_.size();
  if (nl == 1) {
    coarse_solve(0, b, x);
    return;
  }
  // Right sides: level l + 1's is levels_[l]->bc.
  const double* bl = b;
  for (std::size_t l = 0; l + 1 < nl; ++l) {
    spmv_pairs(levels_[l]->r, bl, levels_[l]->bc.data());
    bl = levels_[l]->bc.data();
  }
  coarse_solve(nl - 1, levels_[nl - 2]->bc.data(), levels_[nl - 2]->xc.data());
  // Up: level l's solution lives in levels_[l - 1]->xc.
  for (std::size_t l = nl - 2; l >= 1; --l) {
    const Level& lev = *levels_[l];
    double* xl = levels_[l - 1]->xc.data();
    const double* b_l = levels_[l - 1]->bc.data();
    prolong_add(lev.p, lev.xc.data(), xl, false);
    residual_pairs(lev.a(), b_l, xl, lev.k_r1.data());
    cycle(l, lev.k_r1.data(), lev.k_c1.data());
    const std::int64_t n2 = 2 * lev.a().rows();
    for (std::int64_t i = 0; i < n2; ++i) xl[i] += lev.k_c1[static_cast<std::size_t>(i)];
  }
  prolong_add(levels_[0]->p, levels_[0]->xc.data(), x, false);
}

void Amg::coarse_solve(std::size_t l, const double* b, double* x) const {
  const Level& lev = *levels_[l];
  const std::int64_t n = lev.a().rows();
  if (l + 1 == levels_.size()) {
    for (std::int64_t i = 0; i < n; ++i) {
      coarse_->rhs(i, 0) = b[2 * i];
      coarse_->rhs(i, 1) = b[2 * i + 1];
    }
    coarse_->sol = coarse_->lu.solve(coarse_->rhs);
    for (std::int64_t i = 0; i < n; ++i) {
      x[2 * i] = coarse_->sol(i, 0);
      x[2 * i + 1] = coarse_->sol(i, 1);
    }
    return;
  }
  if (opt_.cycle == 0) {
    cycle(l, b, x);
    return;
  }
  if (opt_.cycle == 1) {  // W: x = B b, then x += B (b - A x)
    cycle(l, b, x);
    double* r = lev.k_r1.data();
    double* e = lev.k_c1.data();
    residual_pairs(lev.a(), b, x, r);
    cycle(l, r, e);
    parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
      for (std::int64_t i = 2 * r0; i < 2 * r1; ++i) x[i] += e[i];
    });
    return;
  }
  // K-cycle: two steps of GCR on A_l x = b preconditioned by cycle(l), each column (u, v)
  // with its own coefficients.
  double* c1 = lev.k_c1.data();
  double* v1 = lev.k_v1.data();
  double* c2 = lev.k_c2.data();
  double* v2 = lev.k_v2.data();
  double* r1 = lev.k_r1.data();
  cycle(l, b, c1);
  spmv_pairs(lev.a(), c1, v1);
  const auto v1v1 = dots_pairs(v1, v1, n);
  const auto v1b = dots_pairs(v1, b, n);
  const auto bb = dots_pairs(b, b, n);
  std::array<double, 2> a1{};
  for (int c = 0; c < 2; ++c) a1[c] = v1v1[c] > 0.0 ? v1b[c] / v1v1[c] : 0.0;
  // ||b - a1 v1||^2 = ||b||^2 - a1^2 ||v1||^2 (v1 . b = a1 ||v1||^2).
  double left = 0.0, start = 0.0;
  for (int c = 0; c < 2; ++c) {
    left += std::max(0.0, bb[c] - a1[c] * v1b[c]);
    start += bb[c];
  }
  if (left <= opt_.kcycle_threshold * opt_.kcycle_threshold * start) {
    for (std::int64_t i = 0; i < 2 * n; ++i) x[i] = a1[i & 1] * c1[i];
    return;
  }
  for (std::int64_t i = 0; i < 2 * n; ++i) r1[i] = b[i] - a1[i & 1] * v1[i];
  cycle(l, r1, c2);
  spmv_pairs(lev.a(), c2, v2);
  const auto v2v1 = dots_pairs(v2, v1, n);
  std::array<double, 2> g{};
  for (int c = 0; c < 2; ++c) g[c] = v1v1[c] > 0.0 ? v2v1[c] / v1v1[c] : 0.0;
  for (std::int64_t i = 0; i < 2 * n; ++i) v2[i] -= g[i & 1] * v1[i];
  const auto v2v2 = dots_pairs(v2, v2, n);
  const auto v2r = dots_pairs(v2, r1, n);
  std::array<double, 2> a2{};
  for (int c = 0; c < 2; ++c) a2[c] = v2v2[c] > 0.0 ? v2r[c] / v2v2[c] : 0.0;
  for (std::int64_t i = 0; i < 2 * n; ++i)
    x[i] = a1[i & 1] * c1[i] + a2[i & 1] * (c2[i] - g[i & 1] * c1[i]);
}

void Amg::cycle(std::size_t l, const double* b, double* x) const {
  const Level& lev = *levels_[l];
  const std::int64_t n = lev.a().rows();
  if (l + 1 == levels_.size()) {
    coarse_solve(l, b, x);
    return;
  }
  const int npre = opt_.pre_at(l);
  const int npost = opt_.post_at(l);
  if (npre > 0) {
    lev.smoother->pre_from_zero(b, x, n);
    for (int s = 1; s < npre; ++s) lev.smoother->pre(b, x);
    residual_pairs(lev.a(), b, x, lev.res.data());
    spmv_pairs(lev.r, lev.res.data(), lev.bc.data());
  } else {
    // From x = 0 the residual is b: restrict it directly, and the prolongation sets x.
    spmv_pairs(lev.r, b, lev.bc.data());
  }
  coarse_solve(l + 1, lev.bc.data(), lev.xc.data());
  prolong_add(lev.p, lev.xc.data(), x, npre > 0);
  for (int s = 0; s < npost; ++s) lev.smoother->post(b, x);
}

// ---------------------------------------------------------------------------------------
// Shared by the Krylov methods and the stationary iteration.
namespace {

// ||W b||_F; for a zero right side x = 0 is the solution and rep says converged.
double rhs_norm(const double* b, double* x, std::int64_t n, const double* measure, KrylovReport& rep) {
  const auto bn = norms2_pairs(b, n, measure);
  const double bnorm = std::sqrt(bn[0] + bn[1]);
  if (bnorm == 0.0) {
    std::fill(x, x + 2 * n, 0.0);
    rep.converged = true;
    rep.status = "converged";
  }
  return bnorm;
}

// The checks at the top of an iteration: the caps and the caller's progress callback;
// sets rep.status for the time cap and cancellation (max_iterations is preset).
bool should_stop(KrylovReport& rep, Clock::time_point t0, std::int64_t max_iterations,
                 double max_seconds, const std::function<bool(std::int64_t, double)>& progress,
                 double rel) {
  if (rep.iterations >= max_iterations) return true;
  if (seconds_since(t0) > max_seconds) {
    rep.status = "max_seconds";
    return true;
  }
  if (progress && !progress(rep.iterations, rel)) {
    rep.status = "cancelled";
    return true;
  }
  return false;
}

}  // namespace

KrylovReport bicgstab_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                            std::int64_t max_iterations, double max_seconds, const Amg* precond,
                            const std::function<bool(std::int64_t, double)>& progress,
                            const double* measure, KrylovWorkspace* workspace) {
  const auto t0 = Clock::now();
  const std::int64_t n = a.rows();
  const auto sz = static_cast<std::size_t>(2 * n);
  KrylovWorkspace local;
  KrylovWorkspace& ws = workspace ? *workspace : local;
  // Every vector is written before it is read (r by the residual, rhat from r, p and v
  // zeroed, y and z by the preconditioner, t by the product).
  for (auto* vec : {&ws.r, &ws.rhat, &ws.p, &ws.v, &ws.y, &ws.z, &ws.t})
    if (vec->size() != sz) vec->resize(sz);
  // s = r - alpha v is kept in r (r is not read again before r = s - omega t).
  RawPairs &r = ws.r, &rhat = ws.rhat, &p = ws.p, &v = ws.v, &y = ws.y, &z = ws.z, &t = ws.t;
  // Fills and copies row-parallel (they first touch fresh pages).
  auto fill_zero = [&](RawPairs& q) {
    double* d = q.data();
    parallel_rows(
        n, [&](std::int64_t r0, std::int64_t r1) { std::fill(d + 2 * r0, d + 2 * r1, 0.0); });
  };
  auto copy = [&](const RawPairs& from, RawPairs& to) {
    const double* f = from.data();
    double* d = to.data();
    parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
      std::copy(f + 2 * r0, f + 2 * r1, d + 2 * r0);
    });
  };
  fill_zero(p);  // the recurrences start from p = v = 0
  fill_zero(v);
  KrylovReport rep;
  const double bnorm = rhs_norm(b, x, n, measure, rep);
  if (bnorm == 0.0) return rep;
  residual_pairs(a, b, x, r.data());
  copy(r, rhat);
  std::array<double, 2> rho{1.0, 1.0}, alpha{1.0, 1.0}, omega{1.0, 1.0};
  auto relres = [&](const RawPairs& rr) {
    const auto q = norms2_pairs(rr.data(), n, measure);
    return std::sqrt(q[0] + q[1]) / bnorm;
  };
  double rel = relres(r);
  rep.history.push_back(rel);
  auto apply_m = [&](const RawPairs& in, RawPairs& out) {
    if (precond)
      precond->apply(in.data(), out.data());
    else
      copy(in, out);
  };
  // rhat . r for the next iteration, computed with the update of r (fused_block_sums).
  std::array<double, 2> rho_next = dots_pairs(rhat.data(), r.data(), n);
  rep.status = "max_iterations";
  while (rel > tol) {
    if (should_stop(rep, t0, max_iterations, max_seconds, progress, rel)) break;
    const auto rho_new = rho_next;
    std::array<double, 2> beta{};
    bool restart = false;
    for (int c = 0; c < 2; ++c) {
      if (rho_new[c] == 0.0 || rho[c] == 0.0 || omega[c] == 0.0) {
        beta[c] = 0.0;
        restart |= rho_new[c] == 0.0;
      } else {
        beta[c] = (rho_new[c] / rho[c]) * (alpha[c] / omega[c]);
      }
    }
    if (restart) {  // Lost bi-orthogonality: restart with the current residual as shadow.
      copy(r, rhat);
      fill_zero(p);
      fill_zero(v);
      rho = {1.0, 1.0};
      alpha = {1.0, 1.0};
      omega = {1.0, 1.0};
      rho_next = dots_pairs(rhat.data(), r.data(), n);
      if (rho_next[0] + rho_next[1] == 0.0) {
        rep.status = "breakdown";
        break;
      }
      continue;
    }
    {
      double* pp = p.data();
      const double* rp = r.data();
      const double* vp = v.data();
      const std::array<double, 2> bo{beta[0] * omega[0], beta[1] * omega[1]};
      parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
        for (std::int64_t i = r0; i < r1; ++i) {
          pp[2 * i] = rp[2 * i] + beta[0] * pp[2 * i] - bo[0] * vp[2 * i];
          pp[2 * i + 1] = rp[2 * i + 1] + beta[1] * pp[2 * i + 1] - bo[1] * vp[2 * i + 1];
        }
      });
    }
    rho = rho_new;
    apply_m(p, y);
    const double* rh = rhat.data();
    double* vp = v.data();
    const auto rv = fused_block_sums<2>(
        n, [&](std::int64_t i0, std::int64_t i1) { spmv_rows(a, y.data(), vp, i0, i1); },
        [&](std::int64_t i) { return std::array<double, 2>{rh[2 * i] * vp[2 * i], rh[2 * i + 1] * vp[2 * i + 1]}; });
    for (int c = 0; c < 2; ++c) alpha[c] = rv[c] != 0.0 ? rho[c] / rv[c] : 0.0;
    double* sp = r.data();  // s, in place of r
    parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
      for (std::int64_t i = r0; i < r1; ++i) {
        sp[2 * i] -= alpha[0] * vp[2 * i];
        sp[2 * i + 1] -= alpha[1] * vp[2 * i + 1];
      }
    });
    apply_m(r, z);
    double* tp = t.data();
    // t = A z with t . s and t . t (columns u, v) in the same pass.
    const auto tst = fused_block_sums<4>(
        n, [&](std::int64_t i0, std::int64_t i1) { spmv_rows(a, z.data(), tp, i0, i1); },
        [&](std::int64_t i) {
          return std::array<double, 4>{tp[2 * i] * sp[2 * i], tp[2 * i + 1] * sp[2 * i + 1],
                                       tp[2 * i] * tp[2 * i], tp[2 * i + 1] * tp[2 * i + 1]};
        });
    for (int c = 0; c < 2; ++c) omega[c] = tst[2 + c] != 0.0 ? tst[c] / tst[2 + c] : 0.0;
    // x and r updated, with ||W r||^2 and rhat . r of the new r in the same pass.
    double* rp = r.data();
    const double *yp = y.data(), *zp = z.data();
    const auto upd = fused_block_sums<4>(
        n,
        [&](std::int64_t i0, std::int64_t i1) {
          for (std::int64_t i = i0; i < i1; ++i)
            for (int c = 0; c < 2; ++c) {
              const std::int64_t k = 2 * i + c;
              x[k] += alpha[c] * yp[k] + omega[c] * zp[k];
              rp[k] = sp[k] - omega[c] * tp[k];  // rp == sp: in place
            }
        },
        [&](std::int64_t i) {
          const double w = measure ? measure[i] : 1.0;
          const double u = w * rp[2 * i], vv = w * rp[2 * i + 1];
          return std::array<double, 4>{u * u, vv * vv, rh[2 * i] * rp[2 * i], rh[2 * i + 1] * rp[2 * i + 1]};
        });
    rho_next = {upd[2], upd[3]};
    ++rep.iterations;
    rel = std::sqrt(upd[0] + upd[1]) / bnorm;
    rep.history.push_back(rel);
  }
  // Report the true residual, not the recurrence's.
  residual_pairs(a, b, x, r.data());
  rep.relative_residual = relres(r);
  rep.converged = rep.relative_residual <= tol;
  if (rep.converged) rep.status = "converged";
  return rep;
}

KrylovReport gcr_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                       std::int64_t max_iterations, double max_seconds, const Amg& precond,
                       int keep, const std::function<bool(std::int64_t, double)>& progress,
                       const double* measure, GcrWorkspace* workspace) {
  const auto t0 = Clock::now();
  const std::int64_t n = a.rows();
  const auto sz = static_cast<std::size_t>(2 * n);
  const auto m = static_cast<std::size_t>(std::max(1, keep));
  GcrWorkspace local;
  GcrWorkspace& ws = workspace ? *workspace : local;
  // (Re)sized only when the shape changes: every vector is written before it is read.
  for (auto* set : {&ws.c, &ws.v}) {
    if (set->size() != m) set->resize(m);
    for (Pairs& p : *set)
      if (p.size() != sz) p.assign(sz, 0.0);
  }
  if (ws.r.size() != sz) ws.r.assign(sz, 0.0);
  std::vector<Pairs>& c = ws.c;
  std::vector<Pairs>& v = ws.v;
  Pairs& r = ws.r;
  std::vector<std::array<double, 2>> vv(m);
  KrylovReport rep;
  const double bnorm = rhs_norm(b, x, n, measure, rep);
  if (bnorm == 0.0) return rep;
  residual_pairs(a, b, x, r.data());
  auto relres = [&] {
    const auto q = norms2_pairs(r.data(), n, measure);
    return std::sqrt(q[0] + q[1]) / bnorm;
  };
  double rel = relres();
  rep.history.push_back(rel);
  rep.status = "max_iterations";
  std::int64_t k = 0;  // directions made so far (the last min(k, m) are kept)
  while (rel > tol) {
    if (should_stop(rep, t0, max_iterations, max_seconds, progress, rel)) break;
    const std::size_t slot = static_cast<std::size_t>(k % static_cast<std::int64_t>(m));
    double* z = c[slot].data();
    double* w = v[slot].data();
    precond.apply(r.data(), z);
    spmv_pairs(a, z, w);
    // Orthogonalize w against the kept directions, oldest first (fixed order).
    const std::int64_t first = std::max<std::int64_t>(0, k - static_cast<std::int64_t>(m) + 1);
    for (std::int64_t j = first; j < k; ++j) {
      const std::size_t sj = static_cast<std::size_t>(j % static_cast<std::int64_t>(m));
      const auto wv = dots_pairs(w, v[sj].data(), n);
      std::array<double, 2> beta{};
      for (int q = 0; q < 2; ++q) beta[q] = vv[sj][q] > 0.0 ? wv[q] / vv[sj][q] : 0.0;
      const double* vj = v[sj].data();
      const double* cj = c[sj].data();
      parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
        for (std::int64_t i = 2 * r0; i < 2 * r1; ++i) {
          w[i] -= beta[i & 1] * vj[i];
          z[i] -= beta[i & 1] * cj[i];
        }
      });
    }
    vv[slot] = dots_pairs(w, w, n);
    const auto wr = dots_pairs(w, r.data(), n);
    std::array<double, 2> al{};
    for (int q = 0; q < 2; ++q) al[q] = vv[slot][q] > 0.0 ? wr[q] / vv[slot][q] : 0.0;
    if (al[0] == 0.0 && al[1] == 0.0) {
      rep.status = "breakdown";
      break;
    }
    parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
      for (std::int64_t i = 2 * r0; i < 2 * r1; ++i) {
        x[i] += al[i & 1] * z[i];
        r[static_cast<std::size_t>(i)] -= al[i & 1] * w[i];
      }
    });
    ++k;
    ++rep.iterations;
    rel = relres();
    rep.history.push_back(rel);
  }
  residual_pairs(a, b, x, r.data());
  rep.relative_residual = relres();
  rep.converged = rep.relative_residual <= tol;
  if (rep.converged) rep.status = "converged";
  return rep;
}

KrylovReport vcycles_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                           std::int64_t max_iterations, double max_seconds, const Amg& amg,
                           const std::function<bool(std::int64_t, double)>& progress) {
  const auto t0 = Clock::now();
  const std::int64_t n = a.rows();
  const auto sz = static_cast<std::size_t>(2 * n);
  Pairs r(sz), e(sz);
  KrylovReport rep;
  const auto bn = norms2_pairs(b, n);
  const double bnorm = std::sqrt(bn[0] + bn[1]);
  rep.status = "max_iterations";
  for (;;) {
    residual_pairs(a, b, x, r.data());
    const auto q = norms2_pairs(r.data(), n);
    const double rel = bnorm > 0.0 ? std::sqrt(q[0] + q[1]) / bnorm : 0.0;
    rep.history.push_back(rel);
    rep.relative_residual = rel;
    if (rel <= tol) {
      rep.converged = true;
      rep.status = "converged";
      break;
    }
    if (should_stop(rep, t0, max_iterations, max_seconds, progress, rel)) break;
    amg.apply(r.data(), e.data());
    for (std::size_t i = 0; i < sz; ++i) x[i] += e[i];
    ++rep.iterations;
  }
  return rep;
}

}  // namespace isoparam::detail
