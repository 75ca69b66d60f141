// parameterize(): the paper's pipeline from a tagged disk to uv (parameterize.hpp).
//
//   topology check -> 4*-network (+ Theorem 2 check) -> boundary map (eq. 1) -> system (6)
//   -> solve -> cell vertices (means) -> uv per vertex.
//
// Start values of the iterative solvers: every unknown at the centroid of the boundary's
// uv (the disk's centre, the square's middle); (6) has a unique solution, so the start
// changes only the iteration count.
#include "isoparam/parameterize.hpp"

#include <cmath>
#include <optional>
#include <ostream>
#include <sstream>

#include "isoparam/detail/budget.hpp"
#include "isoparam/detail/large_alloc.hpp"
#include "isoparam/error.hpp"
#include "isoparam/network.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/system.hpp"
#include "isoparam/topology.hpp"

namespace isoparam {

std::string to_string(SolverKind k) {
  switch (k) {
    case SolverKind::Auto: return "auto";
    case SolverKind::Direct: return "direct";
    case SolverKind::Sweep: return "sweep";
    case SolverKind::Cgnr: return "cgnr";
    case SolverKind::LeastSquares5: return "lsq5";
    case SolverKind::Multigrid: return "multigrid";
  }
  return "auto";
}

std::string to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::NotRun: return "not_run";
    case SolveStatus::Converged: return "converged";
    case SolveStatus::MaxIterations: return "max_iterations";
    case SolveStatus::MaxSeconds: return "max_seconds";
    case SolveStatus::Cancelled: return "cancelled";
    case SolveStatus::Breakdown: return "breakdown";
  }
  return "not_run";
}

std::ostream& operator<<(std::ostream& os, SolveStatus s) { return os << to_string(s); }

SolverKind parse_solver(const std::string& name) {
  for (SolverKind k : {SolverKind::Auto, SolverKind::Direct, SolverKind::Sweep, SolverKind::Cgnr,
                       SolverKind::LeastSquares5, SolverKind::Multigrid})
    if (name == to_string(k)) return k;
  throw InvalidInput("unknown solver '" + name +
                     "'; expected one of: auto, direct, sweep, cgnr, lsq5");
}

void ParamOptions::validate() const {
  if (!std::isfinite(alpha)) {
    std::ostringstream s;
    s << "alpha = " << alpha
      << " is not a finite number; pass a finite real (the paper uses -0.25, 0, 0.5, 0.75, 1, 2)";
    throw InvalidInput(s.str());
  }
  if (!(std::isfinite(tolerance) && tolerance >= 0.0))
    throw InvalidInput("tolerance must be a finite number >= 0 (got " +
                       std::to_string(tolerance) + ")");
  if (max_iterations < 0) throw InvalidInput("max_iterations must be >= 0");
  if (!(max_seconds > 0.0)) throw InvalidInput("max_seconds must be > 0");
  if (residual_every < 1) throw InvalidInput("residual_every must be >= 1");
}

namespace {

// What both entry points check before the topology.
void check_input(const IsoSurface& surface, const ParamOptions& options) {
  options.validate();
  const TriMesh& mesh = surface.mesh;
  if (mesh.num_triangles() == 0) {
    std::ostringstream s;
    s << "parameterize: the surface is empty (" << mesh.num_vertices() << " vertices, no "
      << "triangles); is the isovalue " << surface.iso << " outside the data range?";
    throw InvalidInput(s.str());
  }
  if (surface.tags.size() != mesh.num_vertices())
    throw InvalidInput("parameterize: " + std::to_string(surface.tags.size()) + " tags for " +
                       std::to_string(mesh.num_vertices()) + " vertices");
}

// What analyze_topology allocates, at most (stars, union-find, loops), per vertex and triangle.
std::uint64_t topology_bytes(const TriMesh& mesh) {
  return 24 * std::uint64_t{mesh.num_vertices()} + 24 * std::uint64_t{mesh.num_triangles()};
}

}  // namespace

Parameterization parameterize(const IsoSurface& surface, const ParamOptions& options) {
  check_input(surface, options);
  const std::uint64_t topo_bytes = topology_bytes(surface.mesh);
  detail::check_budget(options.max_bytes, 0, topo_bytes, "parameterize: topology",
                       "ParamOptions::max_bytes");
  const Topology topo = analyze_topology(surface.mesh, options.progress_hook);
  ParamOptions rest = options;  // the topology is held through the rest of the call
  rest.max_bytes = detail::budget_left(options.max_bytes, topo_bytes);
  return parameterize(surface, rest, topo);
}

Parameterization parameterize(const IsoSurface& surface, const ParamOptions& options,
                              const Topology& topo) {
  check_input(surface, options);
  const TriMesh& mesh = surface.mesh;
  if (topo.vertices != mesh.num_vertices() || topo.triangles != mesh.num_triangles())
    throw InvalidInput("parameterize: the topology given is of another mesh (" +
                       std::to_string(topo.vertices) + " vertices, " +
                       std::to_string(topo.triangles) + " triangles; the surface has " +
                       std::to_string(mesh.num_vertices()) + " and " +
                       std::to_string(mesh.num_triangles()) + ")");
  Progress mon(options.progress_hook);
  // Upper estimates of what each step allocates (bytes per vertex / unknown of their arrays
  // and temporaries), checked against the budget before the step; they add up.
  const std::uint64_t nv = mesh.num_vertices(), nt = mesh.num_triangles();
  std::uint64_t held = 0;
  auto need = [&](std::uint64_t bytes, const char* stage) {
    detail::check_budget(options.max_bytes, held, bytes, std::string("parameterize: ") + stage,
                         "ParamOptions::max_bytes");
    held += bytes;
  };
  if (!topo.is_disk()) {
    std::ostringstream s;
    const std::int64_t genus =
        topo.components.size() == 1 ? topo.components.front().genus : 0;
    s << "parameterize: the surface is not a topological disk (one component, one boundary "
      << "loop, Euler characteristic 1, manifold): found components: " << topo.components.size()
      << ", boundary loops: " << topo.boundary_loops.size() << ", euler characteristic: "
      << topo.euler << ", genus: ";
    if (topo.components.size() == 1) {
      s << genus;
    } else {
      s << "per component";
      for (std::size_t c = 0; c < topo.components.size() && c < 4; ++c)
        s << (c ? "," : " ") << topo.components[c].genus;
      if (topo.components.size() > 4) s << ",...";
    }
    if (!topo.is_manifold())
      s << ", non-manifold edges: " << topo.nonmanifold_edges
        << ", non-manifold vertices: " << topo.nonmanifold_vertices;
    s << ". Pick a component (FlattenOptions::component) or crop the volume "
      << "(FlattenOptions::crop) so the surface leaves it";
    throw TopologyError(s.str());
  }

  mon.report("network", 0.0);
  need(96 * nv + 24 * nt, "the 4*-network");
  // Held until the solver's setup is done (SolveControl::after_setup, below).
  std::optional<FourStarNetwork> net_held(build_network(surface, options.progress_hook));
  const FourStarNetwork& net = *net_held;
  // The checks a built network can fail, against the boundary loop found above (the full
  // validate_network re-derives every mesh edge: as long as building the network).
  const NetworkReport check =
      check_network(net, surface, topo.boundary_loops.front(), options.progress_hook);
  if (!check.ok())
    throw InvalidInput("parameterize: the surface's 4*-network is broken: " + check.summary() +
                       " (the surface must come from this project's marching cubes, with "
                       "its vertex tags)");

  const auto& loop = topo.boundary_loops.front();
  mon.report("boundary", 0.0);
  const BoundaryMap bmap =
      map_boundary(mesh, loop, options.alpha, options.boundary, options.square_corners);
  mon.report("assemble", 0.0);
  need(240 * nv, "system (6)");
  ConvexSystem sys = assemble_system(surface, net, bmap, options.alpha, options.progress_hook);
  need(16 * sys.unknowns() + 16 * nv, "the solution");  // x, then uv

  Vec2 centre{0.0, 0.0};
  for (const Vec2& p : bmap.uv) {
    centre[0] += p[0];
    centre[1] += p[1];
  }
  centre[0] /= static_cast<double>(bmap.uv.size());
  centre[1] /= static_cast<double>(bmap.uv.size());
  std::vector<Vec2> x(sys.unknowns(), centre);

  Parameterization out;
  SolveControl control = solve_control(options);
  control.max_bytes = detail::budget_left(options.max_bytes, held);
  // What only the line sweeps' setup reads goes once they are built, before the hierarchy's
  // products and the Krylov vectors are first touched: the network (41 B per vertex), the
  // system's neighbours and weights (48 B per unknown; the line sweeps hold their own rows)
  // and its vertex -> unknown and vertex -> boundary maps (8 B per vertex).
  control.after_setup = [&] {
    net_held.reset();
    std::vector<std::array<std::uint32_t, 4>>().swap(sys.neighbours);
    std::vector<std::array<double, 4>>().swap(sys.weights);
    std::vector<std::uint32_t>().swap(sys.vertex_unknown);
    std::vector<std::uint32_t>().swap(sys.vertex_boundary);
    detail::release_free_memory();  // malloc kept them (below its mapping threshold)
  };
  out.solve = solve_system(sys, net, options.solver, x, control);
  if (out.solve.status == SolveStatus::Cancelled)
    throw Cancelled("parameterize: the " + out.solve.solver + " solve was cancelled by "
                    "ParamOptions::progress after " + std::to_string(out.solve.iterations) +
                    " iterations");
  out.uv = compose_uv(sys, x);
  out.boundary = bmap.loop;
  out.unknowns = sys.unknowns();
  return out;
}

}  // namespace isoparam
