// Smoothed-aggregation AMG for system (6), u and v together (amg.hpp): the hierarchy's
// setup and its V-, W- and K-cycles. The kernels, coarsening and Galerkin products are in
// amg_kernels.cpp, amg_aggregate.cpp and amg_galerkin.cpp, the Krylov methods in
// krylov.cpp; docs/design.md has the decisions and the measurements behind them.
#include "amg.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/SparseLU>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "amg_kernels.hpp"
#include "isoparam/detail/timing.hpp"

namespace isoparam::detail {
using namespace amg_kernels;

struct Amg::Level {
  SparseRowMatrix own;                  // level operator (coarse levels)
  const SparseRowMatrix* op = nullptr;  // the operator: &own, or level 0's the caller's
  const SparseRowMatrix& a() const { return *op; }
  SparseRowMatrix p;  // prolongation to this level from the next (rows: this level)
  // The restriction P^T: its pattern only, and for the Galerkin product where entry q's
  // value sits in p's arrays: r_off[q],
  // its place in its row of p (p's rows hold at most a few dozen entries), or where a row
  // of p holds more than 255, r_at[q], its index in p's arrays. Finding each value in p's
  // row at every restriction instead (no positions) made the solve 30-45 % slower
  // (multigrid_bench example1_240/multigrid/1/, 1 thread: 0.30-0.41 s -> 0.45-0.59 s); the
  // index took 4 B per entry of P (10 B per unknown on the finest level of the 1e6 relief,
  // whose P has 2.5 entries per row), the place in the row takes 1 (docs/benchmarks.md).
  SparseRowMatrix r;
  Places r_off;
  LargeVector<int> r_at;
  // Once the product has read them (r_off and r_at then freed): R's values in its own
  // order, P's single-precision ones. The cycle's restriction is an SpMV with them, the same
  // products in the same order as through the places (the same bits), without two dependent
  // scattered reads per entry (P's row start at the entry's fine row, then the value there):
  // the solve on example1_760 (one thread) 1.37-1.40 -> 1.27-1.31 s CPU, ch2better's
  // 0.246-0.253 -> 0.228-0.237, for 3 B more per entry of P (bytes_per_unknown 214.8 ->
  // 224.3 on example1_760; flatten's peak on the 1e6 relief 382.7 -> 392.3 B per vertex).
  std::vector<float, LargeAllocator<float, true>> rval;
  // P's values in single precision once the Galerkin product has read them in double (p then
  // keeps its pattern only): the cycle's transfers are then a fixed linear map a rounding
  // away from the Galerkin one, which a preconditioner may be (4 B per entry of P less: 10 B
  // per unknown on the finest level of the 1e6 relief).
  std::vector<float, LargeAllocator<float, true>> pval;
  std::unique_ptr<PairSmoother> own_smoother;
  const PairSmoother* smoother = nullptr;
  // Workspace, sized but not written by the setup: every cycle writes each before it reads
  // it (the residual, the restriction, the coarse solve or cycle), so their pages are
  // first touched by the cycles' parallel loops, not by a serial zeroing pass at setup.
  mutable RawPairs res, bc, xc;
  mutable RawPairs k_c1, k_v1, k_c2, k_v2, k_r1;  // K-cycle workspace (l >= 1)
};

struct Amg::Coarse {
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu;
  mutable Eigen::MatrixX2d rhs, sol;
};

void SparseRowMatrix::values_to_float() {
  fval_.resize(val_.size());
  const double* v = val_.data();
  float* f = fval_.data();
  parallel_rows(rows_, [&](std::int64_t r0, std::int64_t r1) {
    for (int q = ptr_[static_cast<std::size_t>(r0)]; q < ptr_[static_cast<std::size_t>(r1)]; ++q)
      f[q] = static_cast<float>(v[q]);
  });
  drop_values();
}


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
    if (opt.on_work) opt.on_work();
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
      nc = aggregate(A, opt.strength * std::pow(0.5, l), agg, opt.on_work);
      if (nc * 8 > n * 5) nc = aggregate(A, 0.0, agg, opt.on_work);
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
    // Its work arrays (A's size, written) are the Galerkin products' first chunks: their
    // pages are resident, where fresh ones cost their first touch.
    SpareBlocks spare;
    SparseRowMatrix p = smoothed_prolongator(A, agg, nc, omega, opt.on_work, &spare);
    LargeVector<int>().swap(agg);  // (not held through the products: 4 B per row of their peak)
    tick(1);
    // R = P^T without values: the product reads them from P where they sit, so the
    // setup's peak (the finest level's A P) does not hold them, 20 B per unknown on the 1e6
    // relief, where that peak had risen above the solve's.
    SparseRowMatrix r;
    restriction(p, r, lev.r_off, lev.r_at, opt.on_work);
    tick(2);
    next_op = galerkin(r, A, p, lev.r_off.empty() ? nullptr : lev.r_off.data(),
                       lev.r_at.empty() ? nullptr : lev.r_at.data(), opt.on_work, &spare);
    SpareBlocks().swap(spare);
    tick(3);
    lev.pval.resize(static_cast<std::size_t>(p.nonZeros()));
    {
      const double* pv = p.valuePtr();
      const int* pp = p.outerIndexPtr();
      float* out = lev.pval.data();
      parallel_rows(p.rows(), [&](std::int64_t r0, std::int64_t r1) {
        for (int q = pp[r0]; q < pp[r1]; ++q) out[q] = static_cast<float>(pv[q]);
      });
    }
    lev.rval = restriction_values(r, p, lev.r_off.empty() ? nullptr : lev.r_off.data(),
                                  lev.r_at.empty() ? nullptr : lev.r_at.data(), lev.pval.data());
    Places().swap(lev.r_off);
    LargeVector<int>().swap(lev.r_at);
    p.drop_values();
    lev.p = std::move(p);
    lev.r = std::move(r);
    // The residual after pre-smoothing, or, on a coarse level without it, the W-cycle's
    // second cycle's residual (that cycle starts from the first one's x); the finest level
    // without pre-smoothing restricts b itself (16 bytes per unknown less).
    if (opt.pre_at(static_cast<std::size_t>(l)) > 0 || (l > 0 && opt.cycle == 1))
      lev.res.resize(static_cast<std::size_t>(2 * n));
    lev.bc.resize(static_cast<std::size_t>(2 * nc));
    lev.xc.resize(static_cast<std::size_t>(2 * nc));
  }
  for (std::size_t l = 1; l < levels_.size(); ++l) {
    Level& lev = *levels_[l];
    if (l + 1 == levels_.size()) continue;
    const auto sz = static_cast<std::size_t>(2 * lev.a().rows());
    // r1, c1 serve the nested iteration too (made there when first needed); the rest only
    // the K-cycle (the W-cycle's second cycle starts from the first one's x).
    if (opt.cycle == 2)
      for (auto* v : {&lev.k_c1, &lev.k_r1, &lev.k_v1, &lev.k_c2, &lev.k_v2}) v->resize(sz);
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
      lev.own_smoother = make_block_gauss_seidel(lev.a(), opt.smoother_block);
      lev.smoother = lev.own_smoother.get();
    }
  }
  // The coarse operators' values in single precision once the setup has read them (the next
  // level's product, the smoother's diagonal, the LU): the cycle's coarse corrections are
  // then a fixed linear map a rounding away from the Galerkin one, as the prolongators'
  // values are. 4 B per entry: 9 B per unknown on the 1e6 relief, whose level 1 holds 1.8
  // entries per fine row. Iterations unchanged on relief and Example 1 at 1e5 and 1e6
  // (docs/benchmarks.md).
  for (std::size_t l = 1; l < levels_.size(); ++l) levels_[l]->own.values_to_float();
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
    b += mat(lev.p) + mat(lev.r) + lev.r_at.size() * sizeof(int) + lev.r_off.size() +
         (lev.pval.size() + lev.rval.size()) * sizeof(float);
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

void Amg::restrict_level(std::size_t l, const double* x, double* y) const {
  const Level& lev = *levels_[l];
  const FloatValues val{lev.rval.data()};
  parallel_rows(lev.r.rows(),
                [&](std::int64_t r0, std::int64_t r1) { spmv_rows(lev.r, val, x, y, r0, r1); });
}

namespace {
// x += P xc (P: a level's prolongation), rows in parallel.
void prolong_add(const SparseRowMatrix& p, const float* val, const double* xc, double* x, bool add) {
  const int* ptr = p.outerIndexPtr();
  const int* col = p.innerIndexPtr();
  parallel_rows(p.rows(), [&](std::int64_t r0, std::int64_t r1) {
    for (std::int64_t i = r0; i < r1; ++i) {
      double su = 0.0, sv = 0.0;
      for (int q = ptr[i]; q < ptr[i + 1]; ++q) {
        const double w = val[q];
        su += w * xc[2 * col[q]];
        sv += w * xc[2 * col[q] + 1];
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
    restrict_level(l, bl, levels_[l]->bc.data());
    bl = levels_[l]->bc.data();
  }
  coarse_solve(nl - 1, levels_[nl - 2]->bc.data(), levels_[nl - 2]->xc.data());
  // Up: level l's solution lives in levels_[l - 1]->xc.
  for (std::size_t l = nl - 2; l >= 1; --l) {
    const Level& lev = *levels_[l];
    const auto sz = static_cast<std::size_t>(2 * lev.a().rows());
    for (auto* v : {&lev.k_c1, &lev.k_r1})
      if (v->size() != sz) v->resize(sz);
    double* xl = levels_[l - 1]->xc.data();
    const double* b_l = levels_[l - 1]->bc.data();
    prolong_add(lev.p, lev.pval.data(), lev.xc.data(), xl, false);
    residual_pairs(lev.a(), b_l, xl, lev.k_r1.data());
    cycle(l, lev.k_r1.data(), lev.k_c1.data());
    const std::int64_t n2 = 2 * lev.a().rows();
    for (std::int64_t i = 0; i < n2; ++i) xl[i] += lev.k_c1[static_cast<std::size_t>(i)];
  }
  prolong_add(levels_[0]->p, levels_[0]->pval.data(), levels_[0]->xc.data(), x, false);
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
  if (opt_.cycle == 1) {
    // W: x = B b, then a second cycle from that x (its pre-smoothing, or without one its
    // residual, starts from x): the same linear map as x += B (b - A x) without that
    // residual and correction's vectors (two pair vectors per coarse level: 5.4 B per
    // unknown on the 1e6 relief).
    cycle(l, b, x);
    cycle(l, b, x, true);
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

void Amg::cycle(std::size_t l, const double* b, double* x, bool from_x) const {
  const Level& lev = *levels_[l];
  const std::int64_t n = lev.a().rows();
  if (l + 1 == levels_.size()) {
    coarse_solve(l, b, x);
    return;
  }
  const int npre = opt_.pre_at(l);
  const int npost = opt_.post_at(l);
  // The caller's hook between the level's steps (each one pass over the level: on the
  // finest level of 1.1e6 unknowns, the work from the coarse correction to the next
  // cycle's restriction was 0.11 s wall between two calls on the loaded 2-core VM).
  auto work = [&] {
    if (opt_.on_work) opt_.on_work();
  };
  work();
  if (npre > 0) {
    if (from_x)
      lev.smoother->pre(b, x);
    else
      lev.smoother->pre_from_zero(b, x, n);
    for (int s = 1; s < npre; ++s) {
      work();
      lev.smoother->pre(b, x);
    }
    work();
    residual_pairs(lev.a(), b, x, lev.res.data());
    restrict_level(l, lev.res.data(), lev.bc.data());
  } else if (from_x) {
    // No pre-smoothing, from the x given (the W-cycle's second cycle): its residual.
    residual_pairs(lev.a(), b, x, lev.res.data());
    restrict_level(l, lev.res.data(), lev.bc.data());
  } else {
    // From x = 0 the residual is b: restrict it directly, and the prolongation sets x.
    restrict_level(l, b, lev.bc.data());
  }
  coarse_solve(l + 1, lev.bc.data(), lev.xc.data());
  work();
  prolong_add(lev.p, lev.pval.data(), lev.xc.data(), x, npre > 0 || from_x);
  for (int s = 0; s < npost; ++s) {
    work();
    lev.smoother->post(b, x);
  }
}

}  // namespace isoparam::detail
