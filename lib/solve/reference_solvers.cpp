// Reference solvers of (6): sparse LU, CG on the normal equations, and the least-squares
// solution of (5); and the dispatch (solver.hpp).
#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCholesky>
#include <Eigen/SparseCore>
#include <Eigen/SparseLU>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

#include "isoparam/detail/budget.hpp"
#include "isoparam/error.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/detail/timing.hpp"
#include "residual.hpp"

namespace isoparam {

namespace {

using detail::Clock;
using detail::seconds_since;

using RowMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor, int>;
using ColMatrix = Eigen::SparseMatrix<double, Eigen::ColMajor, int>;

/// (6) as an Eigen row-major matrix (copies the CSR arrays).
RowMatrix to_eigen(const ConvexSystem& sys) {
  const std::size_t n = sys.unknowns();
  if (sys.nonzeros() >= static_cast<std::size_t>(std::numeric_limits<int>::max()) ||
      n >= static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw InvalidInput("reference solvers: system (6) has " + std::to_string(sys.nonzeros()) +
                       " non-zeros, more than Eigen's 32-bit indices hold; use the sweep solver");
  RowMatrix a(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  a.resizeNonZeros(static_cast<Eigen::Index>(sys.nonzeros()));
  for (std::size_t r = 0; r <= n; ++r) a.outerIndexPtr()[r] = static_cast<int>(sys.row_offsets[r]);
  for (std::size_t k = 0; k < sys.nonzeros(); ++k) {
    a.innerIndexPtr()[k] = static_cast<int>(sys.columns[k]);
    a.valuePtr()[k] = sys.values[k];
  }
  return a;
}

Eigen::MatrixX2d rhs_matrix(const ConvexSystem& sys) {
  Eigen::MatrixX2d b(static_cast<Eigen::Index>(sys.unknowns()), 2);
  for (std::size_t r = 0; r < sys.unknowns(); ++r) {
    b(static_cast<Eigen::Index>(r), 0) = sys.rhs[r][0];
    b(static_cast<Eigen::Index>(r), 1) = sys.rhs[r][1];
  }
  return b;
}

void to_span(const Eigen::MatrixX2d& m, std::span<Vec2> x) {
  for (std::size_t r = 0; r < x.size(); ++r)
    x[r] = {m(static_cast<Eigen::Index>(r), 0), m(static_cast<Eigen::Index>(r), 1)};
}
void check_size(const ConvexSystem& sys, std::span<const Vec2> x, const char* who) {
  if (x.size() != sys.unknowns())
    throw InvalidInput(std::string(who) + ": " + std::to_string(x.size()) + " values for " +
                       std::to_string(sys.unknowns()) + " unknowns");
}

}  // namespace

// ---------------------------------------------------------------------------------------
void SolveControl::validate() const {
  if (!(std::isfinite(tolerance) && tolerance >= 0.0))
    throw InvalidInput("solver: tolerance " + std::to_string(tolerance) +
                       " must be a finite number >= 0");
  if (max_iterations < 0)
    throw InvalidInput("solver: max_iterations must be >= 0");
  if (!(max_seconds > 0.0))
    throw InvalidInput("solver: max_seconds must be > 0");
  if (residual_every < 1) throw InvalidInput("solver: residual_every must be >= 1");
}

SolveControl solve_control(const ParamOptions& o) {
  SolveControl c;
  c.tolerance = o.tolerance;
  c.max_iterations = o.max_iterations;
  c.max_seconds = o.max_seconds;
  c.residual_every = o.residual_every;
  c.progress = o.progress;
  c.progress_hook = o.progress_hook;
  c.max_bytes = o.max_bytes;
  c.multigrid_smoother = o.multigrid_smoother;
  c.multigrid_cycle = o.multigrid_cycle;
  c.multigrid_fine_pre_sweeps = o.multigrid_fine_pre_sweeps;
  c.multigrid_krylov = o.multigrid_krylov;
  return c;
}

// ---------------------------------------------------------------------------------------
// Direct.

struct DirectSolver::Impl {
  const ConvexSystem* sys = nullptr;
  ColMatrix a;
  Eigen::SparseLU<ColMatrix, Eigen::COLAMDOrdering<int>> lu;
  bool ok = false;
  double setup_seconds = 0.0;
};

namespace {
// The common start of a factorizing solver's report, and the report of a factorization
// that failed in the setup (x is left as it came).
SolveReport start_report(const char* solver, double setup_seconds) {
  SolveReport rep;
  rep.solver = solver;
  rep.setup_seconds = setup_seconds;
  return rep;
}
SolveReport breakdown(SolveReport rep, const ConvexSystem& sys, std::span<const Vec2> x,
                      Clock::time_point t0) {
  rep.status = SolveStatus::Breakdown;
  rep.relative_residual = relative_residual(sys, x);
  rep.solve_seconds = seconds_since(t0);
  return rep;
}
}  // namespace

DirectSolver::DirectSolver(const ConvexSystem& sys) : impl_(std::make_unique<Impl>()) {
  const auto t0 = Clock::now();
  impl_->sys = &sys;
  impl_->a = to_eigen(sys);
  if (sys.unknowns() > 0) {
    impl_->lu.analyzePattern(impl_->a);
    impl_->lu.factorize(impl_->a);
    impl_->ok = impl_->lu.info() == Eigen::Success;
  } else {
    impl_->ok = true;
  }
  impl_->setup_seconds = seconds_since(t0);
}
DirectSolver::~DirectSolver() = default;
DirectSolver::DirectSolver(DirectSolver&&) noexcept = default;
DirectSolver& DirectSolver::operator=(DirectSolver&&) noexcept = default;
double DirectSolver::setup_seconds() const { return impl_->setup_seconds; }

SolveReport DirectSolver::solve(std::span<Vec2> x, const SolveControl& control) {
  control.validate();
  const ConvexSystem& sys = *impl_->sys;
  check_size(sys, x, "direct solver");
  const auto t0 = Clock::now();
  SolveReport rep = start_report("direct", impl_->setup_seconds);
  if (!impl_->ok) return breakdown(rep, sys, x, t0);
  if (sys.unknowns() > 0) {
    const Eigen::MatrixX2d b = rhs_matrix(sys);
    Eigen::MatrixX2d xm = impl_->lu.solve(b);
    to_span(xm, x);
    rep.iterations = 1;
    rep.relative_residual = relative_residual(sys, x);
    rep.residual_history.push_back(rep.relative_residual);
    // Iterative refinement: a few steps where round-off left the residual above the
    // tolerance (each costs one sparse product and one pair of triangular solves).
    for (int step = 0; step < 3 && rep.relative_residual > control.tolerance &&
                       rep.iterations < std::max<std::int64_t>(1, control.max_iterations);
         ++step) {
      const Eigen::MatrixX2d r = b - impl_->a * xm;
      const Eigen::MatrixX2d dx = impl_->lu.solve(r);
      const Eigen::MatrixX2d trial = xm + dx;
      std::vector<Vec2> xt(x.size());
      to_span(trial, xt);
      const double res = relative_residual(sys, xt);
      ++rep.iterations;
      rep.residual_history.push_back(res);
      if (!(res < rep.relative_residual)) break;  // no more progress
      xm = trial;
      std::copy(xt.begin(), xt.end(), x.begin());
      rep.relative_residual = res;
    }
  } else {
    rep.relative_residual = 0.0;
  }
  rep.converged = rep.relative_residual <= control.tolerance;
  rep.status = rep.converged ? SolveStatus::Converged : std::isfinite(rep.relative_residual)
                                                 ? SolveStatus::MaxIterations
                                                 : SolveStatus::Breakdown;
  rep.solve_seconds = seconds_since(t0);
  return rep;
}

// ---------------------------------------------------------------------------------------
// CG on the normal equations.

struct CgnrSolver::Impl {
  const ConvexSystem* sys = nullptr;
  RowMatrix a;
  Eigen::LeastSquaresConjugateGradient<RowMatrix> cg;
  std::vector<double> partial;
  std::vector<Vec2> xs;
  double setup_seconds = 0.0;
};

CgnrSolver::CgnrSolver(const ConvexSystem& sys) : impl_(std::make_unique<Impl>()) {
  const auto t0 = Clock::now();
  impl_->sys = &sys;
  impl_->a = to_eigen(sys);
  impl_->cg.compute(impl_->a);
  impl_->partial.assign(detail::residual_blocks(sys), 0.0);
  impl_->xs.resize(sys.unknowns());
  impl_->setup_seconds = seconds_since(t0);
}
CgnrSolver::~CgnrSolver() = default;
CgnrSolver::CgnrSolver(CgnrSolver&&) noexcept = default;
CgnrSolver& CgnrSolver::operator=(CgnrSolver&&) noexcept = default;
double CgnrSolver::setup_seconds() const { return impl_->setup_seconds; }

SolveReport CgnrSolver::solve(std::span<Vec2> x, const SolveControl& control) {
  control.validate();
  Impl& s = *impl_;
  const ConvexSystem& sys = *s.sys;
  check_size(sys, x, "cgnr solver");
  SolveReport rep;
  rep.solver = "cgnr";
  rep.setup_seconds = s.setup_seconds;
  const auto t0 = Clock::now();
  const auto n = static_cast<Eigen::Index>(sys.unknowns());
  Eigen::VectorXd b[2], xv[2];
  for (int c = 0; c < 2; ++c) {
    b[c].resize(n);
    xv[c].resize(n);
    for (Eigen::Index r = 0; r < n; ++r) {
      b[c][r] = sys.rhs[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
      xv[c][r] = x[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
    }
  }
  auto residual = [&] {
    for (Eigen::Index r = 0; r < n; ++r) s.xs[static_cast<std::size_t>(r)] = {xv[0][r], xv[1][r]};
    return detail::relative_residual(sys, s.xs, s.partial);
  };
  double res = residual();
  rep.status = SolveStatus::MaxIterations;
  // Chunks: Eigen's LSCG has no time cap or hook and stops on its own criterion, so it runs
  // in chunks, each restarted from the last iterate. A restart discards the Krylov space
  // (measured: restarting every few thousand iterations costs 2-20x in iterations), so
  // after a short probe chunk that measures the time per iteration, a chunk is as long as
  // a quarter of the remaining time allows: restarts happen, in practice, only where the
  // inner tolerance has to be tightened. The time cap is looked at between chunks. With a
  // progress callback a chunk lasts at most ~50 ms, so that a cancel is seen in time (more
  // restarts: more iterations).
  const bool watched = static_cast<bool>(control.progress);
  const double min_chunk = watched ? 10.0 : 200.0;
  std::int64_t chunk = watched ? 10 : 200;
  double inner_tol = std::max(control.tolerance, std::numeric_limits<double>::epsilon());
  std::int64_t it = 0;
  if (res <= control.tolerance) {
    rep.converged = true;
    rep.status = SolveStatus::Converged;
  }
  while (!rep.converged && it < control.max_iterations) {
    const std::int64_t step = std::min(chunk, control.max_iterations - it);
    s.cg.setMaxIterations(static_cast<Eigen::Index>(step));
    s.cg.setTolerance(inner_tol);
    std::int64_t done = 0;
    bool inner_met = true;
    const auto tc = Clock::now();
    for (int c = 0; c < 2; ++c) {
      xv[c] = s.cg.solveWithGuess(b[c], xv[c]);
      done = std::max<std::int64_t>(done, static_cast<std::int64_t>(s.cg.iterations()));
      if (s.cg.info() != Eigen::Success) inner_met = false;
    }
    it += std::max<std::int64_t>(done, 1);
    {
      const double per_iteration = seconds_since(tc) / static_cast<double>(std::max<std::int64_t>(done, 1));
      const double left = control.max_seconds - seconds_since(t0);
      const double span = watched ? std::min(0.25 * left, 0.05) : 0.25 * left;
      chunk = static_cast<std::int64_t>(
          std::clamp(span / std::max(per_iteration, 1e-12), min_chunk, 1e12));
    }
    res = residual();
    if (detail::residual_says_stop(rep, res, it, control)) break;
    if (seconds_since(t0) > control.max_seconds) {
      rep.status = SolveStatus::MaxSeconds;
      break;
    }
    if (inner_met) {
      // Eigen's criterion (normal-equation residual) was met before ours: tighten it.
      if (inner_tol <= 1e-30) {
        rep.status = SolveStatus::Breakdown;  // stagnation at round-off
        break;
      }
      inner_tol *= 0.01;
    }
  }
  for (Eigen::Index r = 0; r < n; ++r) x[static_cast<std::size_t>(r)] = {xv[0][r], xv[1][r]};
  rep.iterations = it;
  rep.relative_residual = res;
  rep.solve_seconds = seconds_since(t0);
  return rep;
}

// ---------------------------------------------------------------------------------------
// Least squares of (5).

struct LeastSquares5Solver::Impl {
  const ConvexSystem* sys = nullptr;
  ColMatrix normal;           // M^T M
  Eigen::MatrixX2d normal_rhs;  // M^T c
  Eigen::SimplicialLDLT<ColMatrix> ldlt;
  bool ok = false;
  double setup_seconds = 0.0;
};

LeastSquares5Solver::LeastSquares5Solver(const ConvexSystem& sys)
    : impl_(std::make_unique<Impl>()) {
  const auto t0 = Clock::now();
  impl_->sys = &sys;
  const std::size_t n = sys.unknowns();
  // M: row 2r + s is x_r - w-_s x_{P-_s} - w+_s x_{P+_s} = (fixed neighbours' terms).
  std::vector<Eigen::Triplet<double>> trip;
  trip.reserve(n * 6);
  Eigen::MatrixX2d c = Eigen::MatrixX2d::Zero(static_cast<Eigen::Index>(2 * n), 2);
  for (std::size_t r = 0; r < n; ++r)
    for (int s = 0; s < 2; ++s) {
      const auto row = static_cast<int>(2 * r + static_cast<std::size_t>(s));
      trip.emplace_back(row, static_cast<int>(r), 1.0);
      for (int k = 0; k < 2; ++k) {
        const std::uint32_t v = sys.neighbours[r][static_cast<std::size_t>(2 * s + k)];
        const double w = sys.weights[r][static_cast<std::size_t>(2 * s + k)];
        if (sys.vertex_unknown[v] != kNoVertex) {
          trip.emplace_back(row, static_cast<int>(sys.vertex_unknown[v]), -w);
        } else {
          const Vec2& uv = sys.boundary_uv[sys.vertex_boundary[v]];
          c(row, 0) += w * uv[0];
          c(row, 1) += w * uv[1];
        }
      }
    }
  ColMatrix m(static_cast<Eigen::Index>(2 * n), static_cast<Eigen::Index>(n));
  m.setFromTriplets(trip.begin(), trip.end());
  impl_->normal = ColMatrix(m.transpose() * m);
  impl_->normal_rhs = m.transpose() * c;
  if (n > 0) {
    impl_->ldlt.compute(impl_->normal);
    impl_->ok = impl_->ldlt.info() == Eigen::Success;
  } else {
    impl_->ok = true;
  }
  impl_->setup_seconds = seconds_since(t0);
}
LeastSquares5Solver::~LeastSquares5Solver() = default;
LeastSquares5Solver::LeastSquares5Solver(LeastSquares5Solver&&) noexcept = default;
LeastSquares5Solver& LeastSquares5Solver::operator=(LeastSquares5Solver&&) noexcept = default;
double LeastSquares5Solver::setup_seconds() const { return impl_->setup_seconds; }

SolveReport LeastSquares5Solver::solve(std::span<Vec2> x, const SolveControl& control) {
  control.validate();
  const ConvexSystem& sys = *impl_->sys;
  check_size(sys, x, "lsq5 solver");
  const auto t0 = Clock::now();
  SolveReport rep = start_report("lsq5", impl_->setup_seconds);
  if (!impl_->ok) return breakdown(rep, sys, x, t0);
  if (sys.unknowns() > 0) {
    const Eigen::MatrixX2d xm = impl_->ldlt.solve(impl_->normal_rhs);
    to_span(xm, x);
    const double bn = impl_->normal_rhs.norm();
    const double rn = (impl_->normal_rhs - impl_->normal * xm).norm();
    rep.own_relative_residual = bn > 0.0 ? rn / bn : rn;
    rep.iterations = 1;
  } else {
    rep.own_relative_residual = 0.0;
  }
  rep.relative_residual = relative_residual(sys, x);
  rep.converged = rep.own_relative_residual <= std::max(control.tolerance, 1e-12);
  rep.status = rep.converged ? SolveStatus::Converged : SolveStatus::Breakdown;
  rep.solve_seconds = seconds_since(t0);
  return rep;
}

// ---------------------------------------------------------------------------------------

namespace {
// SolverKind::Auto: the multigrid (MultigridSolver with the control's smoother, cycle and
// finest-level counts: by default the paper's line sweeps with W-cycles) above
// kAutoMultigridUnknowns, the sparse LU below, where it is exact and takes milliseconds.
// In Auto the multigrid stops after kAutoMultigridCycles applications of its cycle
// (BiCGSTAB, the default, needs about 10 iterations of two at alpha 0.5 and 1;
// ill-conditioned systems, alpha 2 with the 1e-3 edge clamp, can need hundreds): 200
// BiCGSTAB iterations, 400 of GCR around a V- or W-cycle (auto_multigrid_iterations); if it
// stops short of the tolerance, or its hierarchy cannot be built (InvalidInput), the LU
// finishes the solve, up to kAutoDirectFallbackUnknowns. The measurements behind the
// threshold: docs/design.md ("Which solver").
constexpr std::size_t kAutoMultigridUnknowns = 20'000;
constexpr std::int64_t kAutoMultigridCycles = 400;
std::int64_t auto_multigrid_iterations(const SolveControl& c) {
  const bool one_cycle_each =
      c.multigrid_krylov == MultigridKrylov::Gcr && c.multigrid_cycle != MultigridCycle::K;
  return one_cycle_each ? kAutoMultigridCycles : kAutoMultigridCycles / 2;
}
constexpr std::size_t kAutoDirectFallbackUnknowns = 3'000'000;

// The sparse LU's time on Example 1 at alpha 0.5 (table in choose_solver(): 1.5 s at
// 1.1e5, 46 s at 1.1e6 unknowns, 2-core VM), grown like unknowns^1.5: what Auto expects the
// fallback to take before it starts it.
double estimate_direct_seconds(std::size_t unknowns) {
  return 46.0 * std::pow(static_cast<double>(unknowns) / 1.1e6, 1.5);
}

// Refuses the sparse LU (which cannot be interrupted) before it starts when the time or
// memory budget forbids it.
void check_direct_budgets(const ConvexSystem& system, const SolveControl& control,
                          double seconds_left, const char* who) {
  const double s = estimate_direct_seconds(system.unknowns());
  if (s > seconds_left)
    throw ResourceError(std::string(who) + ": the sparse LU of " +
                        std::to_string(system.unknowns()) + " unknowns would take an estimated " +
                        std::to_string(s) + " s and cannot be interrupted; " +
                        std::to_string(std::max(seconds_left, 0.0)) +
                        " s are left of SolveControl::max_seconds (use the multigrid solver)");
  detail::check_budget(control.max_bytes, 0, estimate_solver_bytes(system, SolverKind::Direct), who,
                       "SolveControl::max_bytes", "raise the budget or use the multigrid solver");
}
}  // namespace

std::uint64_t estimate_solver_bytes(const ConvexSystem& system, SolverKind kind) {
  const auto n = static_cast<double>(system.unknowns());
  const auto nnz = static_cast<double>(system.nonzeros());
  double per_unknown = 0.0;
  switch (kind) {
    case SolverKind::Multigrid:
    case SolverKind::Auto:
      // The hierarchy, its view of (6), the line sweeps and the Krylov vectors: 216 B per
      // unknown counted at 1.1e5 with the default BiCGSTAB's four pair vectors, 232 with
      // GCR's five (MultigridSolver::bytes_per_unknown(), Example 1; the restrictions hold
      // their pattern and each value's place in P's row, the prolongators' and coarse
      // operators' values and the sweeps' factors are single precision, S b is formed where
      // it is read, the W-cycle's second coarse visit needs no vectors), with a margin of 10 %.
      // The setup's own peak (the Galerkin products at their exact size, after the sweeps'
      // inputs and R's values are freed) stays under the solve's (docs/benchmarks.md).
      per_unknown = 256.0;
      break;
    case SolverKind::Sweep:
      per_unknown = 160.0;
      break;  // 40-48 B per row, two rows each
    case SolverKind::Cgnr:
      per_unknown = 320.0;
      break;  // Eigen's copy of (6), its vectors
    case SolverKind::Direct:
    case SolverKind::LeastSquares5:
      // Eigen's SparseLU: 3.4 GB at 1e6 unknowns on Example 1 (the fill grows a little
      // faster than the unknowns), plus the matrix copy.
      per_unknown =
          3400.0 * std::pow(std::max(n, 1.0) / 1e6, 0.2) + 2.0 * nnz / std::max(n, 1.0) * 12.0;
      break;
  }
  return static_cast<std::uint64_t>(per_unknown * n) + (1u << 20);
}

SolverKind choose_solver(const ConvexSystem& system, const SolveControl& control) {
  // The paper's sweep only where Eigen's 32-bit indices (the LU, and the multigrid's
  // matrices) cannot hold the system; otherwise by size, as above.
  (void)control;
  if (system.nonzeros() >= static_cast<std::size_t>(std::numeric_limits<int>::max()))
    return SolverKind::Sweep;
  if (system.unknowns() > kAutoMultigridUnknowns) return SolverKind::Multigrid;
  return SolverKind::Direct;
}

namespace {
SolveReport solve_with(const ConvexSystem& system, const FourStarNetwork& network, SolverKind kind,
                       std::span<Vec2> x, const SolveControl& control, Progress* mon);
}  // namespace

SolveReport solve_system(const ConvexSystem& system, const FourStarNetwork& network,
                         SolverKind kind, std::span<Vec2> x, const SolveControl& control) {
  control.validate();
  if (!control.progress_hook) return solve_with(system, network, kind, x, control, nullptr);
  // The common hook rides on the solvers' per-iteration callback: the fraction is how far
  // the residual has come from 1 toward the tolerance, on a log scale.
  Progress mon(control.progress_hook);
  mon.report("solver_setup", 0.0);
  SolveControl c = control;
  c.progress_hook = {};
  const double log_tol = std::log(std::max(control.tolerance, 1e-300));
  c.progress = [&](std::int64_t iteration, double residual) {
    const bool go_on = !control.progress || control.progress(iteration, residual);
    const double f = residual > 0 && std::isfinite(residual) ? std::log(residual) / log_tol : 0.0;
    mon.report("solve", std::isfinite(f) ? f : 0.0);
    return go_on;
  };
  SolveReport rep = solve_with(system, network, kind, x, c, &mon);
  mon.done("solve");
  return rep;
}

namespace {
SolveReport solve_with(const ConvexSystem& system, const FourStarNetwork& network, SolverKind kind,
                       std::span<Vec2> x, const SolveControl& control, Progress* mon) {
  const auto t_start = Clock::now();
  const bool automatic = kind == SolverKind::Auto;
  if (automatic) kind = choose_solver(system, control);
  if (kind == SolverKind::Direct || kind == SolverKind::LeastSquares5)
    check_direct_budgets(system, control, control.max_seconds, "solver");
  else
    detail::check_budget(control.max_bytes, 0, estimate_solver_bytes(system, kind),
                         "solver (" + to_string(kind) + ")", "SolveControl::max_bytes");
  switch (kind) {
    case SolverKind::Multigrid: {
      SolveReport rep;
      try {
        MultigridOptions mo;
        mo.smoother = control.multigrid_smoother;
        mo.cycle = control.multigrid_cycle;
        mo.fine_pre_sweeps = control.multigrid_fine_pre_sweeps;
        mo.krylov = control.multigrid_krylov;
        if (mon) mo.on_work = [mon] { mon->tick("multigrid"); };
        mo.after_fine_smoother = control.after_setup;
        MultigridSolver s(system, network, mo);
        SolveControl c = control;
        if (automatic) c.max_iterations = std::min(c.max_iterations, auto_multigrid_iterations(c));
        rep = s.solve(x, c);
      } catch (const InvalidInput& e) {
        // The hierarchy could not be built: an error when asked for by name, otherwise
        // the LU below takes over.
        if (!automatic || system.unknowns() > kAutoDirectFallbackUnknowns) throw;
        rep.solver = "multigrid";
        rep.status = SolveStatus::Breakdown;
        rep.status_detail = e.what();
      }
      if (rep.converged || !automatic || rep.status == SolveStatus::Cancelled ||
          system.unknowns() > kAutoDirectFallbackUnknowns)
        return rep;
      // Auto promised the tolerance: finish with the exact solve, unless the time cap is
      // spent or the LU (which cannot be interrupted) would not finish within what is left.
      const double left = control.max_seconds - seconds_since(t_start);
      const double lu_seconds = estimate_direct_seconds(system.unknowns());
      const bool memory_ok = control.max_bytes == 0 ||
                             estimate_solver_bytes(system, SolverKind::Direct) <= control.max_bytes;
      if (!memory_ok) {
        rep.status_detail =
            "the direct fallback was not run: an estimated " +
            detail::mib_text(estimate_solver_bytes(system, SolverKind::Direct)) +
            " against SolveControl::max_bytes = " + detail::mib_text(control.max_bytes);
        return rep;
      }
      if (rep.status == SolveStatus::MaxSeconds || lu_seconds > left) {
        rep.status_detail = "the direct fallback was not run: an estimated " +
                            std::to_string(lu_seconds) + " s against " +
                            std::to_string(std::max(left, 0.0)) +
                            " s left of SolveControl::max_seconds";
        return rep;
      }
      DirectSolver d(system);
      SolveReport dr = d.solve(x, control);
      dr.setup_seconds += rep.setup_seconds + rep.solve_seconds;
      dr.status_detail = "after multigrid: " + to_string(rep.status) +
                         (rep.status_detail.empty() ? "" : " (" + rep.status_detail + ")");
      return dr;
    }
    case SolverKind::Sweep: {
      LineSweepSolver s(system, network);
      return s.solve(x, control);
    }
    case SolverKind::Cgnr: {
      CgnrSolver s(system);
      return s.solve(x, control);
    }
    case SolverKind::LeastSquares5: {
      LeastSquares5Solver s(system);
      return s.solve(x, control);
    }
    case SolverKind::Direct:
    case SolverKind::Auto: break;
  }
  DirectSolver s(system);
  return s.solve(x, control);
}

}  // namespace

}  // namespace isoparam
