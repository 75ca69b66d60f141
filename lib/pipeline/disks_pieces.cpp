// flatten_disks() from the chosen components to disks: plane cuts, small pieces dropped,
// closed spheres cut through their middle, large pieces split into regions, cut graphs.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <exception>
#include <iterator>
#include <string>
#include <utility>

#include "disks_chain.hpp"
#include "isoparam/error.hpp"
#include "isoparam/surface_ops.hpp"
#include "isoparam/vec.hpp"

namespace isoparam::detail {

namespace {

/// The side of a piece relative to a plane cut: its area-weighted centroid.
std::string side_name(const IsoSurface& s, const PlaneCut& cut) {
  double a = 0, x = 0;
  Vec3 n = cut.normal;
  double d = cut.offset;
  if (cut.lattice) {
    n = {0, 0, 0};
    n[cut.plane.family] = 1.0;
    d = s.lattice.origin[cut.plane.family] +
        s.lattice.spacing[cut.plane.family] * static_cast<double>(cut.plane.index);
  }
  for (const Triangle& t : s.mesh.triangles) {
    const Vec3& p = s.mesh.positions[t[0]];
    const Vec3& q = s.mesh.positions[t[1]];
    const Vec3& r = s.mesh.positions[t[2]];
    const Vec3 u{q[0] - p[0], q[1] - p[1], q[2] - p[2]}, v{r[0] - p[0], r[1] - p[1], r[2] - p[2]};
    const Vec3 c{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    const double w = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    a += w;
    for (std::size_t f = 0; f < 3; ++f) x += w * n[f] * (p[f] + q[f] + r[f]) / 3.0;
  }
  const bool above = a > 0 && x / a > d;
  if (cut.lattice) {
    const char* nm = cut.plane.family == 0 ? "x" : cut.plane.family == 1 ? "y" : "z";
    return std::string(nm) + (above ? " > " : " < ") + std::to_string(cut.plane.index);
  }
  return std::string(above ? "above" : "below") + " " + cut.describe();
}

/// The names of the parts a plane cut made of piece `piece`: "<piece>, <side>", with " #k"
/// on the k-th part of the same side.
std::vector<std::string> part_names(const std::string& piece, const std::vector<IsoSurface>& parts,
                                    const PlaneCut& cut) {
  std::vector<std::string> plain, names;
  for (const IsoSurface& part : parts) {
    std::string nm = piece + ", " + side_name(part, cut);
    const auto same = static_cast<std::size_t>(std::count(plain.begin(), plain.end(), nm));
    plain.push_back(nm);
    names.push_back(same ? nm + " #" + std::to_string(same + 1) : nm);
  }
  return names;
}

/// The components of a cut surface as separate pieces (each with its tags), largest first.
std::vector<IsoSurface> split_components(const IsoSurface& s, Topology& topo) {
  topo = analyze_topology(s.mesh);
  std::vector<IsoSurface> out;
  if (topo.components.size() == 1 && topo.isolated_vertices == 0) {
    out.push_back(s);
    return out;
  }
  for (std::uint32_t c = 0; c < topo.components.size(); ++c)
    out.push_back(select_component(s, topo, c));
  return out;
}

/// The lattice plane through the middle of the piece's bounding box, across its shortest
/// side (in world units).
LatticePlane middle_plane(const IsoSurface& s, const ComponentInfo& info) {
  std::uint8_t axis = 0;
  for (std::uint8_t a = 1; a < 3; ++a)
    if (info.bbox_max[a] - info.bbox_min[a] < info.bbox_max[axis] - info.bbox_min[axis]) axis = a;
  const double mid = 0.5 * (info.bbox_min[axis] + info.bbox_max[axis]);
  const double idx = std::round((mid - s.lattice.origin[axis]) / s.lattice.spacing[axis]);
  return LatticePlane{axis, static_cast<std::int32_t>(idx)};
}

/// Opens a connected, oriented manifold piece with handles or extra boundary loops into one
/// disk along its cut graph; records the step.
Piece open_by_cut_graph(Piece p, const CutGraphOptions& options, std::vector<DisksStep>& steps) {
  DiskCut dc = cut_to_disk(p.surface, options);
  steps.push_back(cut_graph_step(p.name, dc));
  p.surface = std::move(dc.disk);
  return p;
}

}  // namespace

/// Opens the pieces by their cut graphs in parallel: each is a region (small, with a
/// boundary), so one round of base-point candidates is enough. Steps in piece order.
void open_regions(std::vector<Piece>& pieces, const CutGraphOptions& options,
                  std::vector<DisksStep>& steps) {
  CutGraphOptions co = options;
  co.max_base_points = 1;
  co.root_candidates = 1;
  std::vector<std::vector<DisksStep>> own(pieces.size());
  std::vector<std::exception_ptr> errors(pieces.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, pieces.size(), 1),
                    [&](const tbb::blocked_range<std::size_t>& range) {
                      for (std::size_t i = range.begin(); i < range.end(); ++i) {
                        try {
                          pieces[i] = open_by_cut_graph(std::move(pieces[i]), co, own[i]);
                        } catch (...) {
                          errors[i] = std::current_exception();
                        }
                      }
                    });
  for (std::size_t i = 0; i < pieces.size(); ++i) {
    if (errors[i]) std::rethrow_exception(errors[i]);
    for (DisksStep& st : own[i]) steps.push_back(std::move(st));
  }
}

/// Splits a piece into `regions` compact regions (partition_regions), one piece each,
/// largest first, named "<piece>, region K" (or "half K" for two); records the step.
std::vector<Piece> split_piece(Piece p, std::uint32_t regions, const std::string& action,
                               const std::string& why, std::vector<DisksStep>& steps,
                               std::span<const std::uint32_t> seeds) {
  RegionPartition rp;
  CutSurface cs = cut_into_regions(p.surface, regions, &rp, seeds);
  Topology t;
  std::vector<IsoSurface> parts = split_components(cs.surface, t);
  const bool halves = regions == 2;
  steps.push_back(split_step(action, p.name, why, rp, cs, parts.size()));
  std::vector<Piece> out;
  for (std::size_t k = 0; k < parts.size(); ++k) {
    Piece q;
    q.name = p.name + (halves ? ", half " : ", region ") + std::to_string(k + 1);
    q.surface = std::move(parts[k]);
    q.auto_cut = p.auto_cut;
    q.region = true;
    q.splits = p.splits;
    q.order = p.order;
    q.order.push_back(static_cast<std::uint32_t>(k));
    out.push_back(std::move(q));
  }
  return out;
}

std::vector<Piece> cut_into_disks(const IsoSurface& surface, const Topology& topo,
                                  std::span<const std::uint32_t> components,
                                  const DisksOptions& options, Progress& mon,
                                  std::vector<DisksStep>& steps) {
  std::vector<Piece> disks, to_open;
  for (const std::uint32_t c : components) {
    const ComponentInfo& info = topo.components[c];
    const std::string cname = "component " + std::to_string(c);
    if (!info.manifold || !info.oriented)
      throw TopologyError("disks: " + cname + " (" + describe(info) + ") is " +
                          (!info.manifold ? "not a manifold" : "not consistently oriented") +
                          ", so it cannot be cut into disks; choose another component "
                          "(DisksOptions::components) or another isovalue");
    std::vector<Piece> pieces;
    pieces.push_back({cname,
                      topo.components.size() == 1 && topo.isolated_vertices == 0
                          ? surface
                          : select_component(surface, topo, c),
                      false,
                      false,
                      0,
                      {}});
    for (const PlaneCut& cut : options.cuts) {
      std::vector<Piece> next;
      for (Piece& p : pieces) {
        CutSurface cs = apply_plane_cut(p.surface, cut);
        if (cs.cut_edges == 0) {
          steps.push_back(step("cut_plane", p.name, cut.describe() + " does not cross it"));
          next.push_back(std::move(p));
          continue;
        }
        Topology t;
        std::vector<IsoSurface> parts = split_components(cs.surface, t);
        steps.push_back(cut_plane_step(p.name, cut, cs, parts.size()));
        const std::vector<std::string> names = part_names(p.name, parts, cut);
        for (std::size_t k = 0; k < parts.size(); ++k)
          next.push_back({names[k], std::move(parts[k]), p.auto_cut, false, 0, {}});
      }
      pieces = std::move(next);
    }
    // Make each piece a disk (dropping the small ones).
    std::deque<Piece> work(std::make_move_iterator(pieces.begin()),
                           std::make_move_iterator(pieces.end()));
    while (!work.empty()) {
      Piece p = std::move(work.front());
      work.pop_front();
      mon.report("cut", 0.0);  // per piece (the fraction is unknown: pieces may split)
      const Topology t = analyze_topology(p.surface.mesh, options.progress);
      if (t.components.size() != 1) {
        Topology tt;
        std::vector<IsoSurface> parts = split_components(p.surface, tt);
        for (std::size_t k = 0; k < parts.size(); ++k)
          work.push_back({p.name + " #" + std::to_string(k + 1),
                          std::move(parts[k]),
                          p.auto_cut,
                          p.region,
                          p.splits,
                          {},
                          p.resplit});
        continue;
      }
      const double a = t.components.front().area;
      if (!p.region && a < options.min_piece_fraction * info.area) {
        steps.push_back(drop_piece_step(p, a, options.min_piece_fraction, cname, info.area));
        continue;
      }
      const ComponentInfo& pi = t.components.front();
      if (!t.is_manifold() || !t.is_oriented())
        throw TopologyError("disks: " + p.name + " (" + describe(pi) +
                            ") is not an oriented manifold: " + t.summary());
      if (t.is_disk()) {
        disks.push_back(std::move(p));
        continue;
      }
      if (pi.boundary_loops == 0 && pi.genus == 0) {
        if (!options.auto_cut_closed || p.auto_cut)
          throw TopologyError(
              "disks: " + p.name + " is closed with genus 0 (" + describe(pi) +
              "): no cut graph opens a sphere into a disk; cut it along a plane through its "
              "middle (DisksOptions::cuts)" +
              (p.auto_cut
                   ? std::string(" (the automatic middle cut did not open it)")
                   : std::string(
                         " or allow the automatic middle cut (DisksOptions::auto_cut_closed)")));
        const LatticePlane plane = middle_plane(p.surface, pi);
        PlaneCut cut;
        cut.plane = plane;
        CutSurface cs = cut_along_lattice_plane(p.surface, plane);
        Topology tt;
        std::vector<IsoSurface> parts = split_components(cs.surface, tt);
        steps.push_back(auto_cut_step(p.name, cut, cs, parts.size()));
        if (cs.cut_edges == 0)
          throw TopologyError("disks: " + p.name + " is closed with genus 0 and the middle plane " +
                              cut.describe() +
                              " does not cross it; give a plane that does (DisksOptions::cuts)");
        const std::vector<std::string> names = part_names(p.name, parts, cut);
        for (std::size_t k = 0; k < parts.size(); ++k)
          work.push_back({names[k], std::move(parts[k]), true, false, 0, {}});
        continue;
      }
      if (!options.cut_handles)
        throw TopologyError(
            "disks: " + p.name + " is not a disk (" + describe(pi) + "): it has " +
            (pi.genus > 0 ? std::to_string(pi.genus) + " handle(s)" : std::string()) +
            (pi.genus > 0 && pi.boundary_loops > 1 ? " and " : "") +
            (pi.boundary_loops > 1 ? std::to_string(pi.boundary_loops) + " boundary loops"
                                   : std::string()) +
            "; allow cut graphs (DisksOptions::cut_handles) or close the tunnels in the "
            "mask (DisksOptions::close_tunnels)");
      const std::size_t nv = p.surface.mesh.num_vertices();
      // A region more than twice the size asked for (geodesic Voronoi cells of farthest
      // points are uneven: 40237 vertices in the ch2 T1 crop at iso 60 with charts of
      // 15000) is split once more; its chart would otherwise be halved past one bad
      // triangle at a time, each round solving the whole of it again.
      const bool too_big =
          options.chart_vertices > 0 &&
          (p.region ? !p.resplit && nv > 2 * static_cast<std::size_t>(options.chart_vertices)
                    : nv > options.chart_vertices);
      if (too_big) {
        const bool again = p.region;
        const auto k =
            static_cast<std::uint32_t>((nv + options.chart_vertices - 1) / options.chart_vertices);
        mon.report("regions", 0.0);
        std::vector<Piece> parts =
            split_piece(std::move(p), k, "split_regions",
                        std::to_string(nv) + " vertices, " + describe(pi) + ", charts of about " +
                            std::to_string(options.chart_vertices) + " vertices",
                        steps);
        for (Piece& q : parts) {
          q.resplit = again;
          work.push_back(std::move(q));
        }
        continue;
      }
      if (p.region)
        to_open.push_back(std::move(p));
      else
        disks.push_back(open_by_cut_graph(std::move(p), options.cut_graph, steps));
    }
  }
  // The regions' cut graphs, in parallel.
  open_regions(to_open, options.cut_graph, steps);
  for (Piece& p : to_open) disks.push_back(std::move(p));
  return disks;
}

}  // namespace isoparam::detail
