// Options from Python keyword arguments, and their defaults from the C++ structs, so the
// Python signatures (python/isoparam/__init__.py) carry exactly the library's defaults.
#include "options.hpp"

#include "isoparam/error.hpp"

namespace isoparam::python {
namespace {

const char* boundary_name(BoundaryShape b) { return b == BoundaryShape::Disk ? "disk" : "square"; }
const char* smoother_name(MultigridSmoother s) {
  return s == MultigridSmoother::LineSweep ? "line-sweep" : "gauss-seidel";
}
const char* cycle_name(MultigridCycle c) {
  return c == MultigridCycle::V ? "v" : c == MultigridCycle::W ? "w" : "k";
}

const char* krylov_name(MultigridKrylov k) { return k == MultigridKrylov::Gcr ? "gcr" : "bicgstab"; }
const char* energy_name(ShroudEnergy e) {
  return e == ShroudEnergy::Membrane ? "membrane" : "umbrella";
}

/// Takes d[key] into `out` if present (cast errors name the key), and marks the key used.
template <class T>
void take(const py::dict& d, const char* key, T& out) {
  if (!d.contains(key)) return;
  const py::object v = d[key];
  if (v.is_none()) return;
  try {
    out = v.cast<T>();
  } catch (const py::cast_error&) {
    throw InvalidInput(std::string(key) + ": cannot use " + py::repr(v).cast<std::string>());
  }
}

std::string text(const py::dict& d, const char* key, const std::string& fallback) {
  std::string s = fallback;
  take(d, key, s);
  return s;
}

}  // namespace

py::dict param_defaults() {
  const ParamOptions p;
  py::dict d;
  d["alpha"] = p.alpha;
  d["boundary"] = boundary_name(p.boundary);
  d["solver"] = to_string(p.solver);
  d["tolerance"] = p.tolerance;
  d["max_iterations"] = p.max_iterations;
  d["max_seconds"] = p.max_seconds;
  d["square_corners"] = py::none();
  d["residual_every"] = p.residual_every;
  d["multigrid_smoother"] = smoother_name(p.multigrid_smoother);
  d["multigrid_cycle"] = cycle_name(p.multigrid_cycle);
  d["multigrid_fine_pre_sweeps"] = p.multigrid_fine_pre_sweeps;
  d["multigrid_krylov"] = krylov_name(p.multigrid_krylov);
  const McOptions mc;
  d["edge_clamp"] = mc.edge_clamp;
  d["brick"] = mc.brick;
  const QualityOptions q;
  d["degenerate_relative_area"] = q.degenerate_relative_area;
  d["histogram_bins"] = q.histogram_bins;
  d["angle_histogram_lo"] = q.angle_histogram_lo;
  d["angle_histogram_hi"] = q.angle_histogram_hi;
  d["area_histogram_lo"] = q.area_histogram_lo;
  d["area_histogram_hi"] = q.area_histogram_hi;
  return d;
}

py::dict flatten_defaults() {
  py::dict d = param_defaults();
  const FlattenOptions f;
  d["iso"] = f.iso;
  d["crop"] = py::none();
  d["component"] = py::none();
  d["max_bytes"] = f.max_bytes;
  return d;
}

py::dict disks_defaults() {
  py::dict d = param_defaults();
  const DisksOptions o;
  d["crop"] = py::none();
  d["components"] = o.components.describe();
  d["cuts"] = py::tuple();
  d["close_tunnels"] = o.close_tunnels;
  d["close_radius"] = o.tunnels.max_radius;
  d["close_budget"] = o.tunnels.max_changed_fraction;
  d["close_handles"] = o.close_handles;
  d["handles_radius"] = o.handles.max_radius;
  d["handles_budget"] = o.handles.max_changed_fraction;
  d["handles_max_set"] = o.handles.max_set_voxels;
  d["smooth"] = o.smooth;
  d["smooth_energy"] = energy_name(o.shroud.energy);
  d["smooth_iterations"] = o.shroud.max_iterations;
  d["min_piece"] = o.min_piece_fraction;
  d["auto_cut"] = o.auto_cut_closed;
  d["cut_handles"] = o.cut_handles;
  d["exact_if_flipped"] = o.exact_if_flipped;
  d["pack_gap"] = o.pack.gap;
  d["equal_density"] = o.pack.equal_density;
  d["max_bytes"] = o.max_bytes;
  return d;
}

McOptions mc_options(const py::dict& d) {
  McOptions mc;
  take(d, "edge_clamp", mc.edge_clamp);
  take(d, "brick", mc.brick);
  return mc;
}

QualityOptions quality_options(const py::dict& d) {
  QualityOptions q;
  take(d, "degenerate_relative_area", q.degenerate_relative_area);
  take(d, "histogram_bins", q.histogram_bins);
  take(d, "angle_histogram_lo", q.angle_histogram_lo);
  take(d, "angle_histogram_hi", q.angle_histogram_hi);
  take(d, "area_histogram_lo", q.area_histogram_lo);
  take(d, "area_histogram_hi", q.area_histogram_hi);
  return q;
}

ParamOptions param_options(const py::dict& d) {
  ParamOptions p;
  take(d, "alpha", p.alpha);
  const std::string boundary = text(d, "boundary", boundary_name(p.boundary));
  if (boundary == "disk")
    p.boundary = BoundaryShape::Disk;
  else if (boundary == "square")
    p.boundary = BoundaryShape::Square;
  else
    throw InvalidInput("boundary must be 'disk' or 'square', got '" + boundary + "'");
  p.solver = parse_solver(text(d, "solver", to_string(p.solver)));
  take(d, "tolerance", p.tolerance);
  take(d, "max_iterations", p.max_iterations);
  take(d, "max_seconds", p.max_seconds);
  if (d.contains("square_corners") && !d["square_corners"].is_none()) {
    std::array<std::uint32_t, 4> c{};
    take(d, "square_corners", c);
    p.square_corners = c;
  }
  take(d, "residual_every", p.residual_every);
  const std::string smoother = text(d, "multigrid_smoother", smoother_name(p.multigrid_smoother));
  if (smoother == "line-sweep")
    p.multigrid_smoother = MultigridSmoother::LineSweep;
  else if (smoother == "gauss-seidel")
    p.multigrid_smoother = MultigridSmoother::GaussSeidel;
  else
    throw InvalidInput("multigrid_smoother must be 'line-sweep' or 'gauss-seidel', got '" +
                       smoother + "'");
  const std::string cycle = text(d, "multigrid_cycle", cycle_name(p.multigrid_cycle));
  if (cycle == "v")
    p.multigrid_cycle = MultigridCycle::V;
  else if (cycle == "w")
    p.multigrid_cycle = MultigridCycle::W;
  else if (cycle == "k")
    p.multigrid_cycle = MultigridCycle::K;
  else
    throw InvalidInput("multigrid_cycle must be 'v', 'w' or 'k', got '" + cycle + "'");
  take(d, "multigrid_fine_pre_sweeps", p.multigrid_fine_pre_sweeps);
  const std::string krylov = text(d, "multigrid_krylov", krylov_name(p.multigrid_krylov));
  if (krylov == "gcr")
    p.multigrid_krylov = MultigridKrylov::Gcr;
  else if (krylov == "bicgstab")
    p.multigrid_krylov = MultigridKrylov::Bicgstab;
  else
    throw InvalidInput("multigrid_krylov must be 'gcr' or 'bicgstab', got '" + krylov + "'");
  return p;
}

FlattenOptions flatten_options(const py::dict& d) {
  FlattenOptions f;
  take(d, "iso", f.iso);
  if (d.contains("crop")) f.crop = crop_box(d["crop"]);
  if (d.contains("component") && !d["component"].is_none()) {
    std::uint32_t c = 0;
    take(d, "component", c);
    f.component = c;
  }
  f.mc = mc_options(d);
  f.param = param_options(d);
  f.quality = quality_options(d);
  take(d, "max_bytes", f.max_bytes);
  f.validate();
  return f;
}

DisksOptions disks_options(const py::dict& d) {
  DisksOptions o;
  if (d.contains("crop")) o.crop = crop_box(d["crop"]);
  o.mc = mc_options(d);
  o.param = param_options(d);
  o.quality = quality_options(d);
  o.components = parse_component_choice(text(d, "components", "largest"));
  if (d.contains("cuts") && !d["cuts"].is_none()) {
    py::object cuts = d["cuts"];
    if (py::isinstance<py::str>(cuts)) cuts = py::make_tuple(cuts);
    for (const py::handle c : cuts)
      o.cuts.push_back(parse_plane_cut(py::str(c).cast<std::string>()));
  }
  take(d, "close_tunnels", o.close_tunnels);
  take(d, "close_radius", o.tunnels.max_radius);
  take(d, "close_budget", o.tunnels.max_changed_fraction);
  take(d, "close_handles", o.close_handles);
  take(d, "handles_radius", o.handles.max_radius);
  take(d, "handles_budget", o.handles.max_changed_fraction);
  take(d, "handles_max_set", o.handles.max_set_voxels);
  take(d, "smooth", o.smooth);
  const std::string energy = text(d, "smooth_energy", energy_name(o.shroud.energy));
  if (energy == "membrane")
    o.shroud.energy = ShroudEnergy::Membrane;
  else if (energy == "umbrella")
    o.shroud.energy = ShroudEnergy::Umbrella;
  else
    throw InvalidInput("smooth_energy must be 'umbrella' or 'membrane', got '" + energy + "'");
  take(d, "smooth_iterations", o.shroud.max_iterations);
  take(d, "min_piece", o.min_piece_fraction);
  take(d, "auto_cut", o.auto_cut_closed);
  take(d, "cut_handles", o.cut_handles);
  take(d, "exact_if_flipped", o.exact_if_flipped);
  take(d, "pack_gap", o.pack.gap);
  take(d, "equal_density", o.pack.equal_density);
  take(d, "max_bytes", o.max_bytes);
  o.validate();
  return o;
}

}  // namespace isoparam::python
