// MultigridSolver (solver.hpp): system (6) handed to the AMG-preconditioned BiCGSTAB.
#include <chrono>
#include <cmath>
#include <limits>

#include "isoparam/error.hpp"
#include "isoparam/solver.hpp"
#include "multigrid/amg.hpp"

namespace isoparam {

struct MultigridSolver::Impl {
  const ConvexSystem* sys = nullptr;
  detail::SparseRowMatrix a;
  std::unique_ptr<detail::Amg> amg;
  double setup_seconds = 0.0;
};

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }
}  // namespace

MultigridSolver::MultigridSolver(const ConvexSystem& system) : impl_(std::make_unique<Impl>()) {
  const auto t0 = Clock::now();
  impl_->sys = &system;
  const std::size_t n = system.unknowns();
  if (system.nonzeros() >= static_cast<std::size_t>(std::numeric_limits<int>::max()) ||
      n >= static_cast<std::size_t>(std::numeric_limits<int>::max()))
    throw InvalidInput("multigrid: system too large for 32-bit indices (" + std::to_string(n) +
                       " unknowns); use --solver sweep");
  detail::SparseRowMatrix& a = impl_->a;
  a.resize(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
  a.resizeNonZeros(static_cast<Eigen::Index>(system.nonzeros()));
  for (std::size_t r = 0; r <= n; ++r) a.outerIndexPtr()[r] = static_cast<int>(system.row_offsets[r]);
  for (std::size_t q = 0; q < system.nonzeros(); ++q) {
    a.innerIndexPtr()[q] = static_cast<int>(system.columns[q]);
    a.valuePtr()[q] = system.values[q];
  }
  if (n > 0) impl_->amg = std::make_unique<detail::Amg>(a, detail::AmgOptions{}, nullptr);
  impl_->setup_seconds = since(t0);
}

MultigridSolver::~MultigridSolver() = default;
MultigridSolver::MultigridSolver(MultigridSolver&&) noexcept = default;
MultigridSolver& MultigridSolver::operator=(MultigridSolver&&) noexcept = default;

double MultigridSolver::setup_seconds() const { return impl_->setup_seconds; }
std::size_t MultigridSolver::levels() const { return impl_->amg ? impl_->amg->levels().size() : 0; }

double MultigridSolver::bytes_per_unknown() const {
  const auto n = static_cast<double>(impl_->sys->unknowns());
  if (!impl_->amg || n == 0) return 0.0;
  // Hierarchy + this solver's copy of (6) + BiCGSTAB's eight pair vectors.
  const double mat = static_cast<double>(impl_->a.nonZeros()) * 12.0 + (n + 1) * 4.0;
  return (static_cast<double>(impl_->amg->bytes()) + mat) / n + 8.0 * 2.0 * 8.0;
}

SolveReport MultigridSolver::solve(std::span<Vec2> x, const SolveControl& control) {
  control.validate();
  const ConvexSystem& sys = *impl_->sys;
  if (x.size() != sys.unknowns())
    throw InvalidInput("multigrid solver: " + std::to_string(x.size()) + " values for " +
                       std::to_string(sys.unknowns()) + " unknowns");
  SolveReport rep;
  rep.solver = "multigrid";
  rep.setup_seconds = impl_->setup_seconds;
  const auto t0 = Clock::now();
  if (sys.unknowns() == 0) {
    rep.converged = true;
    rep.status = "converged";
    return rep;
  }
  const std::size_t n = sys.unknowns();
  std::vector<double> b(2 * n), xp(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    b[2 * i] = sys.rhs[i][0];
    b[2 * i + 1] = sys.rhs[i][1];
    xp[2 * i] = x[i][0];
    xp[2 * i + 1] = x[i][1];
  }
  const auto k = detail::bicgstab_pairs(impl_->a, b.data(), xp.data(), control.tolerance,
                                        control.max_iterations, control.max_seconds,
                                        impl_->amg.get(), control.progress);
  for (std::size_t i = 0; i < n; ++i) x[i] = {xp[2 * i], xp[2 * i + 1]};
  rep.iterations = k.iterations;
  rep.residual_history = k.history;
  rep.relative_residual = relative_residual(sys, x);  // the common measure of every solver
  rep.converged = std::isfinite(rep.relative_residual) && rep.relative_residual <= control.tolerance;
  rep.status = rep.converged ? "converged" : (k.status == "converged" ? "max_iterations" : k.status);
  rep.solve_seconds = since(t0);
  return rep;
}

}  // namespace isoparam
