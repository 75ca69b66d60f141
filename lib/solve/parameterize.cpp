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
#include <memory>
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

namespace {

// The disk check of both entry points and of PreparedSurface: TopologyError with what was
// found and what to do otherwise.
void require_disk(const IsoSurface& surface, const Topology& topo) {
  const TriMesh& mesh = surface.mesh;
  if (topo.vertices != mesh.num_vertices() || topo.triangles != mesh.num_triangles())
    throw InvalidInput("parameterize: the topology given is of another mesh (" +
                       std::to_string(topo.vertices) + " vertices, " +
                       std::to_string(topo.triangles) + " triangles; the surface has " +
                       std::to_string(mesh.num_vertices()) + " and " +
                       std::to_string(mesh.num_triangles()) + ")");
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
}

// Upper estimate of what the network and its temporaries take.
std::uint64_t network_bytes(const TriMesh& mesh) {
  return 96 * std::uint64_t{mesh.num_vertices()} + 24 * std::uint64_t{mesh.num_triangles()};
}

// The network of a disk and its checks against the boundary loop (the full validate_network
// re-derives every mesh edge: as long as building the network).
FourStarNetwork checked_network(const IsoSurface& surface, const std::vector<std::uint32_t>& loop,
                                const ProgressHook& hook) {
  FourStarNetwork net = build_network(surface, hook);
  const NetworkReport check = check_network(net, surface, loop, hook);
  if (!check.ok())
    throw InvalidInput("parameterize: the surface's 4*-network is broken: " + check.summary() +
                       " (the surface must come from this project's marching cubes, with "
                       "its vertex tags)");
  return net;
}

// From the network on: the boundary map (eq. 1), system (6), the solve, uv. `owned`, where
// given, holds `net` and is emptied once the solver's setup no longer needs it; `held` is
// what the caller already counted against options.max_bytes.
Parameterization solve_on_network(const IsoSurface& surface, const FourStarNetwork& net,
                                  std::optional<FourStarNetwork>* owned,
                                  const std::vector<std::uint32_t>& loop,
                                  const ParamOptions& options, std::uint64_t held) {
  const TriMesh& mesh = surface.mesh;
  Progress mon(options.progress_hook);
  const std::uint64_t nv = mesh.num_vertices();
  auto need = [&](std::uint64_t bytes, const char* stage) {
    detail::check_budget(options.max_bytes, held, bytes, std::string("parameterize: ") + stage,
                         "ParamOptions::max_bytes");
    held += bytes;
  };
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
  // Backed by all threads before the serial fill (16 B per unknown of fresh pages).
  std::vector<Vec2> x;
  detail::reserve_backed(x, sys.unknowns());
  x.assign(sys.unknowns(), centre);

  Parameterization out;
  SolveControl control = solve_control(options);
  control.max_bytes = detail::budget_left(options.max_bytes, held);
  // What only the line sweeps' setup reads goes once they are built, before the hierarchy's
  // products and the Krylov vectors are first touched: the network (41 B per vertex; unless
  // a PreparedSurface holds it for its next calls), the system's neighbours and weights
  // (48 B per unknown; the line sweeps hold their own rows), its vertex -> unknown and
  // vertex -> boundary maps (8 B per vertex) and its symmetric_scale (8 B per unknown; the
  // multigrid holds the final scale).
  control.after_setup = [&] {
    if (owned) owned->reset();
    std::vector<std::array<std::uint32_t, 4>>().swap(sys.neighbours);
    std::vector<std::array<double, 4>>().swap(sys.weights);
    std::vector<double>().swap(sys.symmetric_scale);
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

}  // namespace

Parameterization parameterize(const IsoSurface& surface, const ParamOptions& options,
                              const Topology& topo) {
  check_input(surface, options);
  require_disk(surface, topo);
  Progress mon(options.progress_hook);
  mon.report("network", 0.0);
  // Upper estimates of what each step allocates (bytes per vertex / unknown of their arrays
  // and temporaries), checked against the budget before the step; they add up.
  const std::uint64_t net_bytes = network_bytes(surface.mesh);
  detail::check_budget(options.max_bytes, 0, net_bytes, "parameterize: the 4*-network",
                       "ParamOptions::max_bytes");
  const auto& loop = topo.boundary_loops.front();
  // Held until the solver's setup is done (SolveControl::after_setup).
  std::optional<FourStarNetwork> net_held(
      checked_network(surface, loop, options.progress_hook));
  return solve_on_network(surface, *net_held, &net_held, loop, options, net_bytes);
}

// ---- PreparedSurface -------------------------------------------------------------------

namespace {

template <class V>
std::uint64_t vector_bytes(const V& v) {
  return std::uint64_t{v.capacity()} * sizeof(typename V::value_type);
}

}  // namespace

struct PreparedSurface::State {
  IsoSurface surface;
  std::vector<std::uint32_t> loop;
  FourStarNetwork network;
  std::uint64_t bytes = 0;
};

PreparedSurface::PreparedSurface(IsoSurface surface, const ParamOptions& options) {
  check_input(surface, options);
  const std::uint64_t topo_bytes = topology_bytes(surface.mesh);
  detail::check_budget(options.max_bytes, 0, topo_bytes, "prepare surface: topology",
                       "ParamOptions::max_bytes");
  const Topology topo = analyze_topology(surface.mesh, options.progress_hook);
  ParamOptions rest = options;  // the topology is held while the network is built
  rest.max_bytes = detail::budget_left(options.max_bytes, topo_bytes);
  *this = PreparedSurface(std::move(surface), rest, topo);
}

PreparedSurface::PreparedSurface(IsoSurface surface, const ParamOptions& options,
                                 const Topology& topo) {
  check_input(surface, options);
  require_disk(surface, topo);
  Progress mon(options.progress_hook);
  mon.report("network", 0.0);
  detail::check_budget(options.max_bytes, 0, network_bytes(surface.mesh),
                       "prepare surface: the 4*-network", "ParamOptions::max_bytes");
  auto st = std::make_shared<State>();
  st->loop = topo.boundary_loops.front();
  st->network = checked_network(surface, st->loop, options.progress_hook);
  st->surface = std::move(surface);
  st->bytes = vector_bytes(st->surface.mesh.positions) +
              vector_bytes(st->surface.mesh.triangles) + vector_bytes(st->surface.tags) +
              vector_bytes(st->loop) + vector_bytes(st->network.line_offsets) +
              vector_bytes(st->network.line_vertices) + vector_bytes(st->network.line_family) +
              vector_bytes(st->network.line_plane) + vector_bytes(st->network.line_closed) +
              vector_bytes(st->network.line_colour) + vector_bytes(st->network.neighbour) +
              vector_bytes(st->network.line_of) + vector_bytes(st->network.pos_in_line) +
              vector_bytes(st->network.on_boundary);
  state_ = std::move(st);
}

Parameterization PreparedSurface::parameterize(const ParamOptions& options) const {
  options.validate();
  return solve_on_network(state_->surface, state_->network, nullptr, state_->loop, options, 0);
}

const IsoSurface& PreparedSurface::surface() const { return state_->surface; }
const std::vector<std::uint32_t>& PreparedSurface::boundary_loop() const { return state_->loop; }
const FourStarNetwork& PreparedSurface::network() const { return state_->network; }
std::uint64_t PreparedSurface::bytes() const { return state_->bytes; }

}  // namespace isoparam
