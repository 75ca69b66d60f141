#pragma once
// Solvers of system (6) (system.hpp). Each is a class whose constructor does the setup
// (plan, factorization) and whose solve() iterates from the values in x to the tolerance;
// solve() returns a SolveReport: iterations, the relative residual of (6) computed by
// relative_residual() for every solver, setup and solve seconds, converged + status.
// Non-convergence (iteration or time cap, cancellation, breakdown) is a status, never an
// exception. The library runs in the caller's tbb::task_arena; results are bit-identical
// for any number of threads. A solver keeps a reference to its system (and network): they
// must outlive it.
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <utility>
#include <vector>

#include "isoparam/network.hpp"
#include "isoparam/parameterize.hpp"
#include "isoparam/system.hpp"

namespace isoparam {

struct SolveControl {
  double tolerance = 1e-10;  ///< stop at relative residual <= tolerance
  std::int64_t max_iterations = 1'000'000;
  double max_seconds = 600.0;
  /// Sweep: compute the residual (and call progress) every this many sweeps; the report's
  /// residual_history then has one entry per check. Must be >= 1.
  std::int64_t residual_every = 1;
  std::function<bool(std::int64_t iteration, double residual)> progress{};  ///< false: stop
  /// The common hook (progress.hpp), honoured by solve_system(): "solver_setup" before a
  /// solver's setup, "solve" per iteration (fraction: log residual over log tolerance);
  /// false: solve_system() throws Cancelled.
  ProgressHook progress_hook{};
  /// Memory budget of solve_system() in bytes (0: none): a solver whose estimate
  /// (estimate_solver_bytes()) exceeds it is refused with ResourceError before its setup.
  /// The sparse LU (Direct, LeastSquares5, Auto's fallback) cannot be interrupted: it is
  /// also refused when its estimated time exceeds max_seconds (what is left of it, for the
  /// fallback), and Auto then reports the multigrid's status instead.
  std::uint64_t max_bytes = 0;
  /// The multigrid solver's finest-level smoother, cycle and finest-level pre-smoothing
  /// steps, when solve_system runs it (defaults: MultigridOptions's).
  MultigridSmoother multigrid_smoother = kDefaultMultigridSmoother;
  MultigridCycle multigrid_cycle = kDefaultMultigridCycle;
  int multigrid_fine_pre_sweeps = kDefaultMultigridFinePreSweeps;  ///< MultigridOptions's
  MultigridKrylov multigrid_krylov = kDefaultMultigridKrylov;       ///< MultigridOptions's
  /// Called once by solve_system() inside the multigrid's setup, once its line sweeps are
  /// built and before its hierarchy (MultigridOptions::after_fine_smoother; other solvers
  /// do not call it). From then on the solve reads neither the network nor the system's
  /// neighbours, weights, vertex_unknown, vertex_boundary and symmetric_scale (the line
  /// sweeps hold their own rows, the multigrid its final scale), so the hook may release
  /// them; parameterize() does (105 B per vertex at 1e6 vertices, freed before the
  /// hierarchy's Galerkin products and the Krylov vectors).
  std::function<void()> after_setup{};
  void validate() const;  ///< InvalidInput for a non-finite or negative tolerance, etc.
};
SolveControl solve_control(const ParamOptions& options);

/// The paper's method (section 3): sweeps of tridiagonal solves along the 4*-network's
/// lines. One sweep is six phases, X-even, X-odd, Y-even, Y-odd, Z-even, Z-odd; in a phase
/// the lines of one family in planes of one parity are independent (a line in x = i reads
/// only lines in x = i +- 1 and vertices on x-edges) and are solved concurrently. A line
/// touching the boundary is cut at its boundary vertices into open pieces (Dirichlet ends);
/// a closed line that never touches it is one periodic piece (Sherman-Morrison). The row
/// of vertex j on a piece is 2 x_j - w-_j x_{j-1} - w+_j x_{j+1} = (the vertex's other-plane
/// combination at the current values): (6) times two. All factorizations are computed once
/// here; all solver memory is allocated here.
///
/// Convergence is that of a block Gauss-Seidel iteration: the sweep count to a fixed
/// residual grows about in proportion to the unknowns (1.6e4 sweeps for 1.1e4 unknowns on
/// Example 1 at alpha 0.5, as the paper's ~15,000 for 1e4; docs/design.md), and
/// ill-conditioned systems (large alpha with vertices close to lattice points, see
/// kMinWeight) converge much slower still.
class LineSweepSolver {
 public:
  /// smoother_scale: empty, or one positive factor d_i per unknown; smooth() then sweeps
  /// A x = D b (D = diag(d)), so a caller that holds a row-scaled right side S b passes
  /// d = 1 / S and needs no rescaling pass. Like the system, the scale's array is read
  /// where it is used: it must outlive the solver. on_work (may be empty) is called while
  /// the lines are factored, about every 2^14 rows of each of the six phases, from the
  /// threads that build them (possibly at once); if it throws (Cancelled), the other phases
  /// stop at their next call and the constructor rethrows it. single_precision_rows: the
  /// lines' factors held in float (24 bytes a row instead of 40), for smooth() as a
  /// multigrid's smoother (a fixed linear map on rounded factors, arithmetic in double);
  /// solve() and sweep() then throw InvalidInput. smoother_scale_divides: smoother_scale
  /// holds S and d = 1.0 / S is formed where it is read (the same bits as passing an array
  /// of 1.0 / S, without the array: the multigrid's 8 B per unknown).
  LineSweepSolver(const ConvexSystem& system, const FourStarNetwork& network,
                  std::span<const double> smoother_scale = {},
                  const std::function<void()>& on_work = {},
                  bool single_precision_rows = false, bool smoother_scale_divides = false);
  ~LineSweepSolver();
  LineSweepSolver(LineSweepSolver&&) noexcept;
  LineSweepSolver& operator=(LineSweepSolver&&) noexcept;

  /// x: one value per unknown, the start on entry (any values), the result on return.
  SolveReport solve(std::span<Vec2> x, const SolveControl& control);
  /// One sweep on x (no residual, no report), for tests and contraction measurements.
  void sweep(std::span<Vec2> x);
  /// One sweep on A x = D b for any right side b (A: the matrix of (6); the boundary values
  /// are then zero, b carries them; D: the smoother_scale, identity when empty), in place
  /// on x: the multigrid smoother. reverse: the six phases in the opposite order (Z-odd
  /// first), for post-smoothing. Uses no workspace: safe to call concurrently on distinct x.
  /// between_phases (may be empty) runs between the six phases (a caller's cancellation
  /// check: one phase is a sixth of a sweep); what it throws leaves smooth() with x partly
  /// swept.
  void smooth(std::span<const Vec2> b, std::span<Vec2> x, bool reverse,
              const std::function<void()>& between_phases = {}) const;

  double setup_seconds() const;
  std::size_t pieces() const;           ///< tridiagonal systems per sweep
  std::size_t periodic_pieces() const;  ///< of those, periodic ones
  std::size_t rows() const;             ///< line rows per sweep (twice the unknowns)
  /// Bytes held: 40 per row (24 in single precision), the periodic pieces' 8 per row,
  /// the pieces; after the first sweep() or solve(), 16 per unknown and boundary vertex.
  std::size_t bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Sparse LU of (6) (Eigen::SparseLU, COLAMD ordering), both right-hand sides at once;
/// up to three steps of iterative refinement if the residual is above the tolerance. The
/// factorization is the setup (constructor). It cannot be interrupted: neither the progress
/// hook nor the time cap reaches into Eigen's factorization (40 s and 3.4 GB at 1e6
/// unknowns), so solve_system() refuses it before it starts when the budgets
/// (SolveControl::max_seconds, max_bytes) forbid it.
class DirectSolver {
 public:
  explicit DirectSolver(const ConvexSystem& system);
  ~DirectSolver();
  DirectSolver(DirectSolver&&) noexcept;
  DirectSolver& operator=(DirectSolver&&) noexcept;
  SolveReport solve(std::span<Vec2> x, const SolveControl& control);
  double setup_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Conjugate gradients on the normal equations of (6) (Eigen's
/// LeastSquaresConjugateGradient, diagonal preconditioner), u and v as two solves.
/// Eigen stops on ||A^T r|| / ||A^T b||, not on (6)'s relative residual; so it runs in
/// chunks, each from the last iterate, tightening its inner tolerance until
/// relative_residual() reaches the tolerance (restarts cost a little convergence, and are
/// counted in the iterations). Iterations are CG iterations, the larger of u's and v's.
class CgnrSolver {
 public:
  explicit CgnrSolver(const ConvexSystem& system);
  ~CgnrSolver();
  CgnrSolver(CgnrSolver&&) noexcept;
  CgnrSolver& operator=(CgnrSolver&&) noexcept;
  SolveReport solve(std::span<Vec2> x, const SolveControl& control);
  double setup_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The least-squares solution of the over-determined system (5): two equations per
/// interior edge vertex (one per plane: x = w- x_{P-} + w+ x_{P+}), fixed boundary, solved
/// through the normal equations (Eigen::SimplicialLDLT). A reference: the paper's Theorem 3
/// says it equals the solution of (6); it does not in general (the normal equations of (5)
/// couple second neighbours along the lines, (6) does not), so the report's
/// relative_residual, that of (6) at this solution as for every solver, is not small on a
/// curved surface; own_relative_residual is that of the normal equations solved, and
/// `converged` refers to it. The gap on Example 1 and on a flat grid is in docs/design.md
/// and asserted by tests/solve/solver_test.cpp.
class LeastSquares5Solver {
 public:
  explicit LeastSquares5Solver(const ConvexSystem& system);
  ~LeastSquares5Solver();
  LeastSquares5Solver(LeastSquares5Solver&&) noexcept;
  LeastSquares5Solver& operator=(LeastSquares5Solver&&) noexcept;
  SolveReport solve(std::span<Vec2> x, const SolveControl& control);
  double setup_seconds() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Choices of the multigrid solver (bench/multigrid_bench.cpp compares them; docs/design.md
/// has the measurements behind the defaults).
struct MultigridOptions {
  /// LineSweep: the paper's red/black line sweeps on the finest level (needs the network);
  /// GaussSeidel: block Gauss-Seidel over fixed row blocks on every level.
  using Smoother = MultigridSmoother;
  using Cycle = MultigridCycle;
  using Krylov = MultigridKrylov;
  /// The default: the paper's line sweeps on the finest level, W-cycles, and on the
  /// finest level one line sweep after the coarse correction and none before. Its
  /// iteration count stays flat from 1e4 to 1e7 unknowns where Gauss-Seidel with V-cycles
  /// creeps; gauss_seidel_v() can be faster on two threads, and is the configuration
  /// without the network.
  Smoother smoother = kDefaultMultigridSmoother;
  Cycle cycle = kDefaultMultigridCycle;
  int sweeps = 1;  ///< pre- and post-smoothing steps on each level
  /// The finest level's pre- and post-smoothing steps (-1: sweeps). 0 pre-steps (the
  /// default): the cycle restricts the residual at once, and one smoothing step follows
  /// the coarse correction.
  int fine_pre_sweeps = kDefaultMultigridFinePreSweeps, fine_post_sweeps = -1;
  /// The coarse levels' pre-smoothing steps: -1 (the default) none with the W-cycle inside
  /// BiCGSTAB (the W-cycle's second cycle on a level then starts from the first one's
  /// result with its residual), `sweeps` otherwise; else 0..16. Without them the W-cycle's
  /// coarse visits cost about half (one Gauss-Seidel sweep and no residual after it) for
  /// a cycle or two more (docs/design.md, "Why BiCGSTAB around the cycle, and the coarse
  /// visits without pre-smoothing"). V-cycles
  /// need them (Gauss-Seidel V: 54 cycles instead of 22 at 1.1e5 unknowns), and GCR stalls
  /// without them on ill-conditioned systems (Example 1 at 160, alpha 2: thousands of
  /// iterations, against 16 BiCGSTAB iterations).
  int coarse_pre_sweeps = -1;
  /// The Krylov method around a V- or W-cycle (the K-cycle always has GCR). BiCGSTAB (the
  /// default) applies the cycle twice per iteration and stops half way where its s is
  /// below the tolerance; GCR keeping one previous direction applies it once, with one SpMV
  /// and three passes over the vectors, and needs one pair vector more (16 B per unknown).
  /// GCR was the faster with the coarse pre-smoothing (docs/design.md, "Why BiCGSTAB
  /// around the cycle"), but BiCGSTAB without it is as fast and does not stall.
  Krylov krylov = kDefaultMultigridKrylov;
  /// Nested iteration: solve on the coarse levels first and start the fine iteration from
  /// the prolongated solution (used when the initial guess is all zero; it holds no vector
  /// of its own). Off by default: it starts at a relative residual of ~0.5 instead of 1, and
  /// of the seven multigrid_bench cases saves an iteration only on the ch2better disk
  /// (docs/design.md, "Cycles").
  bool nested = false;
  /// Aggregation: couplings count as strong when |a_ij a_ji| >= strength^2 a_ii a_jj on
  /// the row-scaled system, the threshold halving per level.
  double strength = 0.08;
  /// Column balance: each row of the scaled system also times a factor that brings its
  /// column sums close to its row sums (one Gauss-Seidel sweep on the transposed system,
  /// detail::column_balance). Where they differ, the coarse levels (R = P^T) miss the
  /// smoothest error of the nonsymmetric matrix, more so the larger the surface. Costs one
  /// pass over (6).
  bool balance = true;
  /// The line sweeps' factors in single precision (24-byte rows, 32 B per unknown less;
  /// LineSweepSolver's single_precision_rows). Measured in docs/benchmarks.md.
  bool single_precision_sweeps = true;
  /// Called once during the setup, after the line sweeps are built and before the
  /// hierarchy: from then on the solver reads neither the network nor the system's
  /// neighbours, weights, vertex_unknown, vertex_boundary and symmetric_scale, so the hook
  /// may release them (solve_system() passes SolveControl::after_setup).
  std::function<void()> after_fine_smoother{};
  /// Called between the setup's phases (per level) and at each level of every cycle, so a
  /// caller's progress hook is reached every few ms of work (solve_system() passes its
  /// hook's tick; it may throw Cancelled, which then leaves the solver unusable).
  std::function<void()> on_work{};
  /// Block Gauss-Seidel on every level with V-cycles, one pre- and one post-step: needs no
  /// network (the constructor without it), the default before the line sweeps.
  static MultigridOptions gauss_seidel_v() {
    MultigridOptions o;
    o.smoother = Smoother::GaussSeidel;
    o.cycle = Cycle::V;
    o.fine_pre_sweeps = -1;
    return o;
  }
};

/// BiCGSTAB (or GCR: MultigridOptions::krylov) on (6), u and v together, preconditioned by a multigrid
/// cycle over a smoothed-aggregation hierarchy of (6) with each row times its
/// symmetric_scale and its balance factor (docs/design.md says why this design, with the
/// measurements that decided it); it stops on (6)'s own relative residual. The hierarchy
/// and the smoother are built in the constructor. Bit-identical for any number of threads.
/// The solver reads the system's arrays (its finest level is a view of (6), not a copy):
/// the system must outlive it, unchanged.
class MultigridSolver {
 public:
  /// With the network, options.smoother may be the paper's line sweeps.
  MultigridSolver(const ConvexSystem& system, const FourStarNetwork& network,
                  const MultigridOptions& options = {});
  /// Without: block Gauss-Seidel on every level (options.smoother must be GaussSeidel:
  /// by default MultigridOptions::gauss_seidel_v(); line-sweep options throw InvalidInput).
  explicit MultigridSolver(const ConvexSystem& system,
                           const MultigridOptions& options = MultigridOptions::gauss_seidel_v());
  ~MultigridSolver();
  MultigridSolver(MultigridSolver&&) noexcept;
  MultigridSolver& operator=(MultigridSolver&&) noexcept;
  /// Reuses the workspace made in the constructor: repeated solves allocate nothing, and
  /// one solver object is not for concurrent solve() calls (make one per thread).
  SolveReport solve(std::span<Vec2> x, const SolveControl& control);
  double setup_seconds() const;
  std::size_t levels() const;
  /// Unknowns per level, finest first.
  std::vector<std::int64_t> level_sizes() const;
  /// Setup seconds by phase: scaled_view, balance, line_sweep (the smoother's factorization,
  /// made before the hierarchy), aggregate, prolongator, transpose, galerkin, coarse_lu,
  /// smoothers, hierarchy_rest (the hierarchy's build outside those: freeing its
  /// temporaries), workspace. They tile the setup: their sum is setup_seconds() less the
  /// time of MultigridOptions::after_fine_smoother (the caller's).
  std::vector<std::pair<std::string, double>> setup_phases() const;
  /// Bytes of the whole solver per unknown: hierarchy, its view of (6) (row starts and row
  /// factors; the values are the system's), smoother and Krylov workspace.
  double bytes_per_unknown() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// An upper estimate of the bytes the solver allocates for `system` (its setup and
/// workspace; x not included), from measured bytes per unknown: what max_bytes is
/// checked against.
std::uint64_t estimate_solver_bytes(const ConvexSystem& system, SolverKind kind);

/// What SolverKind::Auto runs for a system of this size: multigrid above 2e4 unknowns,
/// the direct solve below, the sweep only beyond 32-bit indices (docs/design.md). In
/// solve_system, Auto's multigrid stops after 200 iterations and the LU finishes a solve it
/// left short of the tolerance (up to 3e6 unknowns); the report's status says so.
SolverKind choose_solver(const ConvexSystem& system, const SolveControl& control);

/// Setup + solve with the named solver (Auto: choose_solver); setup_seconds in the report.
SolveReport solve_system(const ConvexSystem& system, const FourStarNetwork& network,
                         SolverKind kind, std::span<Vec2> x, const SolveControl& control);

}  // namespace isoparam
