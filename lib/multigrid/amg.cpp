// Smoothed-aggregation AMG + BiCGSTAB for system (6).
//
// Why this design (issue: a solver whose cost grows linearly):
//  - The matrix of (6) is a nonsymmetric M-matrix: unit diagonal, four negative weights per
//    row summing to -1 on interior rows (a random-walk Laplacian of the 4*-network). Plain
//    sweeps (the paper's line Gauss-Seidel) damp only the high frequencies, hence their
//    O(N) sweep count. Multigrid removes the smooth error on coarser levels.
//  - Algebraic rather than geometric: the 4*-network of a coarser lattice is a different
//    surface (not nested in the fine one), and disks cut from real volumes have arbitrary
//    boundaries; aggregation on the matrix itself needs neither.
//  - Smoothed aggregation (Vanek, Mandel, Brezina) with R = P^T gives Galerkin coarse
//    operators that stay M-matrix-like; tentative aggregates follow strong couplings, so
//    anisotropic weights (large alpha, thin triangles) coarsen along the curves.
//  - As a stand-alone iteration the V-cycle of a nonsymmetric problem can stall on a few
//    modes; as a preconditioner of BiCGSTAB those are removed in a few extra iterations,
//    so the iteration count stays flat with N (measured in bench/multigrid_bench.cpp).
//  - Smoothers: on level 0 the caller's (the paper's red/black line sweeps), elsewhere
//    block Gauss-Seidel over fixed row blocks (Jacobi across blocks), which is parallel
//    and independent of the thread count.
#include "multigrid/amg.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/SparseLU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace isoparam::detail {
namespace {

constexpr std::int64_t kRowBlock = 4096;   // rows per parallel task in SpMV-like loops
constexpr std::int64_t kSumBlock = 16384;  // pairs per partial sum in reductions

template <class F>
void parallel_rows(std::int64_t n, F&& f) {
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, n, kRowBlock),
                    [&](const tbb::blocked_range<std::int64_t>& r) { f(r.begin(), r.end()); });
}

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

}  // namespace

void spmv_pairs(const SparseRowMatrix& a, const double* x, double* y) {
  const int* ptr = a.outerIndexPtr();
  const int* col = a.innerIndexPtr();
  const double* val = a.valuePtr();
  parallel_rows(a.rows(), [&](std::int64_t r0, std::int64_t r1) {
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
  });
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

// Deterministic sums over pairs: fixed blocks, partial sums added in block order.
template <class F>
std::array<double, 2> block_sums(std::int64_t n, F&& term) {
  const std::int64_t nb = (n + kSumBlock - 1) / kSumBlock;
  std::vector<std::array<double, 2>> part(static_cast<std::size_t>(nb));
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nb, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      double s0 = 0.0, s1 = 0.0;
      const std::int64_t e = std::min(n, (blk + 1) * kSumBlock);
      for (std::int64_t i = blk * kSumBlock; i < e; ++i) {
        const auto t = term(i);
        s0 += t[0];
        s1 += t[1];
      }
      part[static_cast<std::size_t>(blk)] = {s0, s1};
    }
  });
  std::array<double, 2> s{0.0, 0.0};
  for (const auto& p : part) {
    s[0] += p[0];
    s[1] += p[1];
  }
  return s;
}

std::array<double, 2> dots_pairs(const double* x, const double* y, std::int64_t n) {
  return block_sums(n, [&](std::int64_t i) {
    return std::array<double, 2>{x[2 * i] * y[2 * i], x[2 * i + 1] * y[2 * i + 1]};
  });
}

}  // namespace

std::array<double, 2> norms2_pairs(const double* x, std::int64_t n) { return dots_pairs(x, x, n); }

// ---------------------------------------------------------------------------------------
// Block Gauss-Seidel: rows in fixed blocks; inside a block the newest values, across
// blocks the values from before the sweep. The result depends on the blocks only.
namespace {

class BlockGaussSeidel final : public PairSmoother {
 public:
  BlockGaussSeidel(const SparseRowMatrix& a, std::int64_t block) : a_(a), block_(block) {
    const std::int64_t n = a.rows();
    inv_diag_.assign(static_cast<std::size_t>(n), 0.0);
    for (std::int64_t i = 0; i < n; ++i) {
      double d = 0.0;
      for (SparseRowMatrix::InnerIterator it(a, i); it; ++it)
        if (it.col() == i) d = it.value();
      if (d == 0.0) throw std::runtime_error("multigrid: zero diagonal in a coarse operator");
      inv_diag_[static_cast<std::size_t>(i)] = 1.0 / d;
    }
    old_.assign(static_cast<std::size_t>(2 * n), 0.0);
  }
  void pre(const double* b, double* x) const override { sweep(b, x, false); }
  void post(const double* b, double* x) const override { sweep(b, x, true); }
  std::string name() const override { return "block-gauss-seidel"; }

 private:
  void sweep(const double* b, double* x, bool reverse) const {
    const std::int64_t n = a_.rows();
    double* old = old_.data();
    std::copy(x, x + 2 * n, old);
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
            const double* src = (j >= lo && j < hi) ? x : old;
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
  std::vector<double> inv_diag_;
  mutable std::vector<double> old_;
};

// Aggregates by strong couplings (serial, in row order: deterministic). Returns the
// aggregate of each row and the number of aggregates.
std::int64_t aggregate(const SparseRowMatrix& a, double theta, std::vector<int>& agg) {
  const std::int64_t n = a.rows();
  std::vector<int> strong_ptr(static_cast<std::size_t>(n + 1), 0);
  std::vector<int> strong;
  strong.reserve(static_cast<std::size_t>(a.nonZeros()));
  for (std::int64_t i = 0; i < n; ++i) {
    double mx = 0.0;
    for (SparseRowMatrix::InnerIterator it(a, i); it; ++it)
      if (it.col() != i) mx = std::max(mx, std::abs(it.value()));
    for (SparseRowMatrix::InnerIterator it(a, i); it; ++it)
      if (it.col() != i && mx > 0.0 && std::abs(it.value()) >= theta * mx) strong.push_back(static_cast<int>(it.col()));
    strong_ptr[static_cast<std::size_t>(i + 1)] = static_cast<int>(strong.size());
  }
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
  const std::vector<int> phase1 = agg;
  for (std::int64_t i = 0; i < n; ++i) {
    if (phase1[static_cast<std::size_t>(i)] >= 0) continue;
    double best = -1.0;
    int target = -1;
    for (SparseRowMatrix::InnerIterator it(a, i); it; ++it) {
      if (it.col() == i) continue;
      const int g = phase1[static_cast<std::size_t>(it.col())];
      if (g >= 0 && std::abs(it.value()) > best) {
        best = std::abs(it.value());
        target = g;
      }
    }
    agg[static_cast<std::size_t>(i)] = target;
  }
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

// C = A * B for row-major CSR matrices, parallel over row blocks. Each row accumulates in
// a dense per-task array in the fixed order of A's row and B's rows, and its columns are
// sorted, so the result is the same for any number of threads.
SparseRowMatrix spgemm(const SparseRowMatrix& a, const SparseRowMatrix& b) {
  const std::int64_t n = a.rows();
  const std::int64_t m = b.cols();
  const std::int64_t nblocks = (n + kRowBlock - 1) / kRowBlock;
  struct Part {
    std::vector<int> cols;
    std::vector<double> vals;
    std::vector<int> row_nnz;
  };
  std::vector<Part> parts(static_cast<std::size_t>(nblocks));
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  const double* av = a.valuePtr();
  const int* bp = b.outerIndexPtr();
  const int* bc = b.innerIndexPtr();
  const double* bv = b.valuePtr();
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    std::vector<double> acc(static_cast<std::size_t>(m), 0.0);
    std::vector<char> used(static_cast<std::size_t>(m), 0);
    std::vector<int> touched;
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      Part& part = parts[static_cast<std::size_t>(blk)];
      const std::int64_t lo = blk * kRowBlock, hi = std::min(n, lo + kRowBlock);
      part.row_nnz.reserve(static_cast<std::size_t>(hi - lo));
      for (std::int64_t i = lo; i < hi; ++i) {
        touched.clear();
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const double w = av[q];
          const int k = ac[q];
          for (int z = bp[k]; z < bp[k + 1]; ++z) {
            const int j = bc[z];
            if (!used[static_cast<std::size_t>(j)]) {
              used[static_cast<std::size_t>(j)] = 1;
              touched.push_back(j);
            }
            acc[static_cast<std::size_t>(j)] += w * bv[z];
          }
        }
        std::sort(touched.begin(), touched.end());
        int cnt = 0;
        for (int j : touched) {
          const double v = acc[static_cast<std::size_t>(j)];
          acc[static_cast<std::size_t>(j)] = 0.0;
          used[static_cast<std::size_t>(j)] = 0;
          // Structural zeros are kept (callers rely on the pattern; prune() drops them).
          part.cols.push_back(j);
          part.vals.push_back(v);
          ++cnt;
        }
        part.row_nnz.push_back(cnt);
      }
    }
  });
  std::vector<std::int64_t> offset(static_cast<std::size_t>(nblocks) + 1, 0);
  for (std::int64_t blk = 0; blk < nblocks; ++blk)
    offset[static_cast<std::size_t>(blk + 1)] = offset[static_cast<std::size_t>(blk)] +
                                                 static_cast<std::int64_t>(parts[static_cast<std::size_t>(blk)].cols.size());
  const std::int64_t nnz = offset.back();
  if (nnz > std::numeric_limits<int>::max()) throw std::runtime_error("multigrid: operator too large");
  SparseRowMatrix c(n, m);
  c.resizeNonZeros(nnz);
  int* cp = c.outerIndexPtr();
  int* cc = c.innerIndexPtr();
  double* cv = c.valuePtr();
  cp[0] = 0;
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      const Part& part = parts[static_cast<std::size_t>(blk)];
      const std::int64_t lo = blk * kRowBlock;
      auto o = offset[static_cast<std::size_t>(blk)];
      std::copy(part.cols.begin(), part.cols.end(), cc + o);
      std::copy(part.vals.begin(), part.vals.end(), cv + o);
      for (std::size_t q = 0; q < part.row_nnz.size(); ++q) {
        o += part.row_nnz[q];
        cp[lo + static_cast<std::int64_t>(q) + 1] = static_cast<int>(o);
      }
    }
  });
  return c;
}

}  // namespace

struct Amg::Level {
  SparseRowMatrix a;  // level operator (level 0: a copy of the caller's matrix)
  SparseRowMatrix p;  // prolongation to this level from the next (rows: this level)
  SparseRowMatrix r;  // restriction = p^T
  std::unique_ptr<PairSmoother> own_smoother;
  const PairSmoother* smoother = nullptr;
  mutable std::vector<double> res, bc, xc;  // workspace
};

struct Amg::Coarse {
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  mutable Eigen::MatrixX2d rhs, sol;
};

Amg::Amg(const SparseRowMatrix& a, const AmgOptions& opt, std::shared_ptr<const PairSmoother> fine_smoother)
    : fine_(std::move(fine_smoother)), opt_(opt) {
  if (a.rows() != a.cols()) throw std::invalid_argument("multigrid: matrix is not square");
  SparseRowMatrix cur = a;
  for (int l = 0;; ++l) {
    auto lev = std::make_unique<Level>();
    lev->a = std::move(cur);
    lev->a.makeCompressed();
    const std::int64_t n = lev->a.rows();
    info_.push_back({n, lev->a.nonZeros()});
    if (n <= opt.coarse_size || l + 1 >= opt.max_levels) {
      coarse_ = std::make_unique<Coarse>();
      Eigen::SparseMatrix<double> col = lev->a;
      coarse_->lu.analyzePattern(col);
      coarse_->lu.factorize(col);
      if (coarse_->lu.info() != Eigen::Success)
        throw std::runtime_error("multigrid: coarse operator is singular");
      coarse_->rhs.resize(n, 2);
      coarse_->sol.resize(n, 2);
      levels_.push_back(std::move(lev));
      break;
    }
    std::vector<int> agg;
    const std::int64_t nc = aggregate(lev->a, opt.strength, agg);
    if (nc >= n) {  // no coarsening possible: solve directly here
      levels_.push_back(std::move(lev));
      Eigen::SparseMatrix<double> col = levels_.back()->a;
      coarse_ = std::make_unique<Coarse>();
      coarse_->lu.compute(col);
      coarse_->rhs.resize(n, 2);
      coarse_->sol.resize(n, 2);
      break;
    }
    // Tentative prolongator (piecewise constant), then one Jacobi smoothing step:
    // P = (I - omega D^-1 A) P0.
    SparseRowMatrix p0(n, nc);
    {
      std::vector<Eigen::Triplet<double, int>> t;
      t.reserve(static_cast<std::size_t>(n));
      for (std::int64_t i = 0; i < n; ++i) t.emplace_back(static_cast<int>(i), agg[static_cast<std::size_t>(i)], 1.0);
      p0.setFromTriplets(t.begin(), t.end());
    }
    Eigen::VectorXd dinv(n);
    for (std::int64_t i = 0; i < n; ++i) dinv[i] = 1.0 / lev->a.coeff(i, i);
    SparseRowMatrix ap0 = spgemm(lev->a, p0);
    // p = p0 - omega D^-1 (A p0): p0's pattern is contained in ap0's (unit diagonal).
    SparseRowMatrix p = ap0;
    {
      double* pv = p.valuePtr();
      const int* pp = p.outerIndexPtr();
      const int* pc = p.innerIndexPtr();
      parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
        for (std::int64_t i = r0; i < r1; ++i) {
          const int g = agg[static_cast<std::size_t>(i)];
          for (int q = pp[i]; q < pp[i + 1]; ++q)
            pv[q] = (pc[q] == g ? 1.0 : 0.0) - opt.prolongator_omega * dinv[i] * pv[q];
        }
      });
    }
    p.prune(0.0);
    p.makeCompressed();
    SparseRowMatrix r = p.transpose();
    r.makeCompressed();
    SparseRowMatrix ap = spgemm(lev->a, p);
    cur = spgemm(r, ap);
    lev->p = std::move(p);
    lev->r = std::move(r);
    lev->res.assign(static_cast<std::size_t>(2 * n), 0.0);
    lev->bc.assign(static_cast<std::size_t>(2 * nc), 0.0);
    lev->xc.assign(static_cast<std::size_t>(2 * nc), 0.0);
    levels_.push_back(std::move(lev));
  }
  for (std::size_t l = 0; l + 1 < levels_.size(); ++l) {
    Level& lev = *levels_[l];
    if (l == 0 && fine_) {
      lev.smoother = fine_.get();
    } else {
      lev.own_smoother = std::make_unique<BlockGaussSeidel>(lev.a, opt.smoother_block);
      lev.smoother = lev.own_smoother.get();
    }
  }
}

Amg::~Amg() = default;

std::int64_t Amg::rows() const { return levels_.front()->a.rows(); }

std::uint64_t Amg::bytes() const {
  std::uint64_t b = 0;
  auto mat = [](const SparseRowMatrix& m) {
    return static_cast<std::uint64_t>(m.nonZeros()) * (sizeof(double) + sizeof(int)) +
           static_cast<std::uint64_t>(m.outerSize() + 1) * sizeof(int);
  };
  for (std::size_t l = 0; l < levels_.size(); ++l) {
    const Level& lev = *levels_[l];
    if (l > 0) b += mat(lev.a);  // level 0's matrix is the system's own
    b += mat(lev.p) + mat(lev.r);
    b += (lev.res.size() + lev.bc.size() + lev.xc.size()) * sizeof(double);
    // Smoother state: inverse diagonal + one copy of x.
    if (lev.own_smoother) b += static_cast<std::uint64_t>(lev.a.rows()) * 3 * sizeof(double);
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

void Amg::apply(const double* b, double* x) const {
  std::fill(x, x + 2 * rows(), 0.0);
  cycle(0, b, x);
}

void Amg::cycle(std::size_t l, const double* b, double* x) const {
  const Level& lev = *levels_[l];
  const std::int64_t n = lev.a.rows();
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
  for (int s = 0; s < opt_.pre_sweeps; ++s) lev.smoother->pre(b, x);
  residual_pairs(lev.a, b, x, lev.res.data());
  spmv_pairs(lev.r, lev.res.data(), lev.bc.data());
  std::fill(lev.xc.begin(), lev.xc.end(), 0.0);
  cycle(l + 1, lev.bc.data(), lev.xc.data());
  // x += P xc
  const int* ptr = lev.p.outerIndexPtr();
  const int* col = lev.p.innerIndexPtr();
  const double* val = lev.p.valuePtr();
  const double* xc = lev.xc.data();
  parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i) {
      double su = 0.0, sv = 0.0;
      for (int q = ptr[i]; q < ptr[i + 1]; ++q) {
        su += val[q] * xc[2 * col[q]];
        sv += val[q] * xc[2 * col[q] + 1];
      }
      x[2 * i] += su;
      x[2 * i + 1] += sv;
    }
  });
  for (int s = 0; s < opt_.post_sweeps; ++s) lev.smoother->post(b, x);
}

// ---------------------------------------------------------------------------------------

KrylovReport bicgstab_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                            std::int64_t max_iterations, double max_seconds, const Amg* precond,
                            const std::function<bool(std::int64_t, double)>& progress) {
  const auto t0 = Clock::now();
  const std::int64_t n = a.rows();
  const auto sz = static_cast<std::size_t>(2 * n);
  std::vector<double> r(sz), rhat(sz), p(sz, 0.0), v(sz, 0.0), y(sz), s(sz), z(sz), t(sz);
  KrylovReport rep;
  const auto bn = norms2_pairs(b, n);
  const double bnorm = std::sqrt(bn[0] + bn[1]);
  if (bnorm == 0.0) {
    std::fill(x, x + sz, 0.0);
    rep.converged = true;
    rep.status = "converged";
    return rep;
  }
  residual_pairs(a, b, x, r.data());
  rhat = r;
  std::array<double, 2> rho{1.0, 1.0}, alpha{1.0, 1.0}, omega{1.0, 1.0};
  auto relres = [&](const std::vector<double>& rr) {
    const auto q = norms2_pairs(rr.data(), n);
    return std::sqrt(q[0] + q[1]) / bnorm;
  };
  double rel = relres(r);
  rep.history.push_back(rel);
  auto apply_m = [&](const std::vector<double>& in, std::vector<double>& out) {
    if (precond) precond->apply(in.data(), out.data());
    else out = in;
  };
  rep.status = "max_iterations";
  while (rel > tol) {
    if (rep.iterations >= max_iterations) break;
    if (seconds_since(t0) > max_seconds) {
      rep.status = "max_seconds";
      break;
    }
    if (progress && !progress(rep.iterations, rel)) {
      rep.status = "cancelled";
      break;
    }
    const auto rho_new = dots_pairs(rhat.data(), r.data(), n);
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
      rhat = r;
      std::fill(p.begin(), p.end(), 0.0);
      std::fill(v.begin(), v.end(), 0.0);
      rho = {1.0, 1.0};
      alpha = {1.0, 1.0};
      omega = {1.0, 1.0};
      const auto rr = dots_pairs(rhat.data(), r.data(), n);
      if (rr[0] + rr[1] == 0.0) {
        rep.status = "breakdown";
        break;
      }
      continue;
    }
    for (std::size_t i = 0; i < sz; ++i) p[i] = r[i] + beta[i & 1] * (p[i] - omega[i & 1] * v[i]);
    rho = rho_new;
    apply_m(p, y);
    spmv_pairs(a, y.data(), v.data());
    const auto rv = dots_pairs(rhat.data(), v.data(), n);
    for (int c = 0; c < 2; ++c) alpha[c] = rv[c] != 0.0 ? rho[c] / rv[c] : 0.0;
    for (std::size_t i = 0; i < sz; ++i) s[i] = r[i] - alpha[i & 1] * v[i];
    apply_m(s, z);
    spmv_pairs(a, z.data(), t.data());
    const auto ts = dots_pairs(t.data(), s.data(), n);
    const auto tt = dots_pairs(t.data(), t.data(), n);
    for (int c = 0; c < 2; ++c) omega[c] = tt[c] != 0.0 ? ts[c] / tt[c] : 0.0;
    for (std::size_t i = 0; i < sz; ++i) {
      x[i] += alpha[i & 1] * y[i] + omega[i & 1] * z[i];
      r[i] = s[i] - omega[i & 1] * t[i];
    }
    ++rep.iterations;
    rel = relres(r);
    rep.history.push_back(rel);
  }
  // Report the true residual, not the recurrence's.
  residual_pairs(a, b, x, r.data());
  rep.relative_residual = relres(r);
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
  std::vector<double> r(sz), e(sz);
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
    if (rep.iterations >= max_iterations) break;
    if (seconds_since(t0) > max_seconds) {
      rep.status = "max_seconds";
      break;
    }
    if (progress && !progress(rep.iterations, rel)) {
      rep.status = "cancelled";
      break;
    }
    amg.apply(r.data(), e.data());
    for (std::size_t i = 0; i < sz; ++i) x[i] += e[i];
    ++rep.iterations;
  }
  return rep;
}

}  // namespace isoparam::detail
