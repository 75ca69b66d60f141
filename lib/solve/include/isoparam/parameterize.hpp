#pragma once
// The paper's parameterization of a disk-shaped isosurface: boundary onto a circle or a
// square by eq. (1), interior by system (6) over the 4*-network, solved by one of the
// solvers below. This header is the contract between the solver stage and the callers
// (flatten(), the CLI, benchmarks).
#include <array>
#include <cstdint>
#include <functional>
#include <iosfwd>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/progress.hpp"
#include "isoparam/topology.hpp"
#include "isoparam/vec.hpp"  // Vec2

namespace isoparam {

enum class BoundaryShape : std::uint8_t { Disk, Square };
enum class SolverKind : std::uint8_t {
  Auto,           ///< the fastest solver that reaches the requested tolerance (rule:
                  ///< choose_solver() in solver.hpp)
  Direct,         ///< sparse LU of (6) (Eigen::SparseLU)
  Sweep,          ///< the paper's line sweeps: tridiagonal solves along the lines, red/black parallel
  Cgnr,           ///< conjugate gradients on the normal equations of (6) (Eigen LSCG)
  LeastSquares5,  ///< least-squares solution of the over-determined system (5) (reference)
  Multigrid,      ///< BiCGSTAB preconditioned by smoothed-aggregation AMG: O(N) (MultigridSolver)
};
std::string to_string(SolverKind);
/// "auto", "direct", "sweep", "cgnr", "lsq5", "multigrid"; throws InvalidInput listing the names.
SolverKind parse_solver(const std::string&);

/// The finest-level smoother of the multigrid solver (solver.hpp, MultigridOptions).
enum class MultigridSmoother {
  LineSweep,    ///< the paper's red/black line sweeps
  GaussSeidel,  ///< block Gauss-Seidel over fixed row blocks
};

/// How the multigrid solver visits its coarse levels (solver.hpp, MultigridOptions).
enum class MultigridCycle {
  V,  ///< one coarse cycle per level visit
  W,  ///< two (a linear preconditioner: BiCGSTAB outside)
  K,  ///< Notay's K-cycle, two GCR steps per coarse visit (nonlinear: GCR outside)
};

/// The Krylov method around the multigrid's V- or W-cycle (solver.hpp, MultigridOptions;
/// the K-cycle, a nonlinear preconditioner, always has GCR).
enum class MultigridKrylov {
  Bicgstab,  ///< BiCGSTAB: two cycles per iteration, stopping half way where it can
  Gcr,       ///< GCR keeping one previous direction: one cycle per iteration
};

/// The multigrid solver's default finest-level smoother, cycle and finest-level
/// pre-smoothing steps: MultigridOptions, SolveControl and ParamOptions all start from them
/// (solver.hpp says why).
inline constexpr MultigridSmoother kDefaultMultigridSmoother = MultigridSmoother::LineSweep;
inline constexpr MultigridCycle kDefaultMultigridCycle = MultigridCycle::W;
inline constexpr int kDefaultMultigridFinePreSweeps = 0;
inline constexpr MultigridKrylov kDefaultMultigridKrylov = MultigridKrylov::Bicgstab;

struct ParamOptions {
  double alpha = 0.5;  ///< any finite real; 0 uniform, 0.5 centripetal, 1 chord length
  BoundaryShape boundary = BoundaryShape::Disk;
  SolverKind solver = SolverKind::Auto;
  double tolerance = 1e-10;      ///< stop at relative residual ||b - Ax|| / ||b|| <= tolerance
  std::int64_t max_iterations = 1'000'000;
  double max_seconds = 600.0;
  /// Square boundary: indices (into the boundary loop, in loop order) of the four corners;
  /// default rule: default_square_corners() in system.hpp (quarter points of eq. (1)).
  std::optional<std::array<std::uint32_t, 4>> square_corners{};
  /// Per solver iteration; false: stop (parameterize() then throws Cancelled).
  std::function<bool(std::int64_t iteration, double residual)> progress{};
  /// The common hook (progress.hpp): stages "topology", "network", "boundary", "assemble",
  /// "solver_setup", "solve"; false: parameterize() throws Cancelled.
  ProgressHook progress_hook{};
  /// Memory budget in bytes (0: none): topology, network, system (6) and the solver are
  /// estimated before they are made (ResourceError when over it).
  std::uint64_t max_bytes = 0;
  /// Sweep solver: residual check (and progress call) every this many sweeps, >= 1.
  std::int64_t residual_every = 1;
  /// Multigrid solver: its finest-level smoother, cycle and finest-level pre-smoothing
  /// steps (-1: one, as on every level). The defaults are MultigridOptions's: the paper's
  /// line sweeps, W-cycles, no pre-smoothing on the finest level (flat iteration counts);
  /// Gauss-Seidel goes with V and -1 (MultigridOptions::gauss_seidel_v()).
  MultigridSmoother multigrid_smoother = kDefaultMultigridSmoother;
  MultigridCycle multigrid_cycle = kDefaultMultigridCycle;
  int multigrid_fine_pre_sweeps = kDefaultMultigridFinePreSweeps;
  /// Multigrid solver: the Krylov method around a V- or W-cycle (default BiCGSTAB).
  MultigridKrylov multigrid_krylov = kDefaultMultigridKrylov;
  /// Throws InvalidInput for a non-finite alpha, a tolerance that is not finite and >= 0,
  /// max_iterations < 0, max_seconds not > 0, or residual_every < 1.
  void validate() const;
};

/// How a solve ended. The names (to_string) are the report's and the JSON's "status".
enum class SolveStatus : std::uint8_t {
  NotRun,         ///< "not_run": no solve happened (a default report)
  Converged,      ///< "converged": relative residual <= tolerance
  MaxIterations,  ///< "max_iterations": the iteration cap was reached first
  MaxSeconds,     ///< "max_seconds": the time cap was reached first
  Cancelled,      ///< "cancelled": a progress callback asked to stop
  Breakdown,      ///< "breakdown": a factorization failed or the iteration stopped making sense
};
/// "not_run", "converged", "max_iterations", "max_seconds", "cancelled", "breakdown".
std::string to_string(SolveStatus);
std::ostream& operator<<(std::ostream&, SolveStatus);

struct SolveReport {
  std::string solver;
  std::int64_t iterations = 0;
  double relative_residual = 0.0;  ///< of system (6), u and v together
  double setup_seconds = 0.0;
  double solve_seconds = 0.0;
  bool converged = false;
  SolveStatus status = SolveStatus::NotRun;
  /// What else there is to say, or empty: why a factorization broke down, that Auto's
  /// direct fallback ran after the multigrid stopped (and on what), or why it did not.
  std::string status_detail;
  std::vector<double> residual_history;  ///< per iteration (sweep / cycle), where the solver has one
  /// Where the solver solves a system other than (6) (LeastSquares5: the normal equations
  /// of (5)), that system's relative residual, which `converged` then refers to; NaN else.
  double own_relative_residual = std::numeric_limits<double>::quiet_NaN();
};

struct Parameterization {
  std::vector<Vec2> uv;                 ///< one per mesh vertex
  std::vector<std::uint32_t> boundary;  ///< the boundary loop, in order
  SolveReport solve;
  std::uint64_t unknowns = 0;           ///< interior edge vertices (rows of (6))
};

/// Parameterizes a disk (one component, one boundary loop, chi = 1). Throws TopologyError
/// with what was found (components, boundary loops, genus) and what to do otherwise, and
/// Cancelled when a progress callback (either hook of the options) asked to stop.
Parameterization parameterize(const IsoSurface& surface, const ParamOptions& = {});

/// The same with the surface's topology already known (analyze_topology(surface.mesh), as
/// flatten() has it), so it is not computed again; it must be this mesh's (its vertex and
/// triangle counts are checked: InvalidInput otherwise).
Parameterization parameterize(const IsoSurface& surface, const ParamOptions& options,
                              const Topology& topology);

struct FourStarNetwork;  // network.hpp

/// A disk made ready to be parameterized many times: with several alphas, boundary shapes or
/// solvers (the alpha search, a server answering several requests on one surface). The
/// constructor does, once, what parameterize() does before the boundary map: it checks that
/// the surface is a disk (TopologyError as parameterize()), builds its 4*-network and checks
/// it (InvalidInput). Each parameterize(options) then maps the boundary, assembles system (6)
/// for that alpha and solves it: the same uv, bit for bit, as
/// isoparam::parameterize(surface(), options), without the topology pass and the network
/// (about a fifth of a 1e6-vertex call outside the solve).
///
/// It holds the surface (moved in) and the network (bytes()); copies share them (a copy is
/// cheap), and parameterize() is const and may run on several threads at once. The budget
/// options.max_bytes of the constructor bounds the topology and the network, that of
/// parameterize() what the call allocates besides (system (6), the solver, uv); the
/// progress hooks report "topology" and "network" from the constructor, the rest from
/// parameterize().
class PreparedSurface {
 public:
  explicit PreparedSurface(IsoSurface surface, const ParamOptions& options = {});
  /// With the surface's topology known (analyze_topology(surface.mesh)), as flatten() has it.
  PreparedSurface(IsoSurface surface, const ParamOptions& options, const Topology& topology);

  /// Boundary map, system (6) and solve for `options` (its alpha, boundary, square_corners,
  /// solver, tolerance, caps, hooks, max_bytes). Throws as isoparam::parameterize() does
  /// for bad options and Cancelled.
  Parameterization parameterize(const ParamOptions& options) const;

  const IsoSurface& surface() const;
  /// The disk's boundary loop, as Topology::boundary_loops.front().
  const std::vector<std::uint32_t>& boundary_loop() const;
  const FourStarNetwork& network() const;
  /// What it holds: the surface, the loop and the network's arrays.
  std::uint64_t bytes() const;

 private:
  struct State;
  std::shared_ptr<const State> state_;
};

}  // namespace isoparam
