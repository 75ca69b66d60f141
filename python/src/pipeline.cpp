// extract, flatten and the multi-chart chain for Python, and the objects holding their
// results (arrays share the C++ buffers; reports are the CLI's JSON as dicts).
#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/surface_ops.hpp"
#include "isoparam/topology.hpp"
#include "options.hpp"
#include "results.hpp"

namespace isoparam::python {
namespace {

const ScalarField& field_of(const py::object& f) {
  if (!py::isinstance<PyField>(f))
    throw InvalidInput(
        "expected an isoparam.Field or isoparam.Volume (isoparam.Volume(array), "
        "isoparam.read_field(path), isoparam.synthetic.*), got " +
        py::str(py::type::of(f)).cast<std::string>());
  return *f.cast<const PyField&>().field;
}

std::string stats_json(const McStats& s) {
  return "{\"cells\": " + std::to_string(s.cells) +
         ", \"active_cells\": " + std::to_string(s.active_cells) +
         ", \"edge_vertices\": " + std::to_string(s.edge_vertices) +
         ", \"cell_vertices\": " + std::to_string(s.cell_vertices) +
         ", \"ambiguous_faces\": " + std::to_string(s.ambiguous_faces) +
         ", \"bricks\": " + std::to_string(s.bricks) +
         ", \"bricks_skipped\": " + std::to_string(s.bricks_skipped) + "}";
}

py::dict topology_dict(const Topology& t) {
  py::dict d;
  d["vertices"] = t.vertices;
  d["edges"] = t.edges;
  d["triangles"] = t.triangles;
  d["boundary_edges"] = t.boundary_edges;
  d["nonmanifold_edges"] = t.nonmanifold_edges;
  d["nonmanifold_vertices"] = t.nonmanifold_vertices;
  d["misoriented_edges"] = t.misoriented_edges;
  d["euler"] = t.euler;
  d["boundary_loops"] = t.boundary_loops.size();
  d["summary"] = t.summary();
  py::list comps;
  for (const ComponentInfo& c : t.components) {
    py::dict cd;
    cd["vertices"] = c.vertices;
    cd["edges"] = c.edges;
    cd["triangles"] = c.triangles;
    cd["boundary_loops"] = c.boundary_loops;
    cd["euler"] = c.euler;
    cd["genus"] = c.genus;
    cd["area"] = c.area;
    cd["bbox_min"] = py::make_tuple(c.bbox_min[0], c.bbox_min[1], c.bbox_min[2]);
    cd["bbox_max"] = py::make_tuple(c.bbox_max[0], c.bbox_max[1], c.bbox_max[2]);
    cd["manifold"] = c.manifold;
    cd["oriented"] = c.oriented;
    comps.append(cd);
  }
  d["components"] = comps;
  return d;
}

PySurface wrap_surface(IsoSurface&& s) {
  return PySurface{std::make_shared<IsoSurface>(std::move(s))};
}

void write_mesh_file(const TriMesh& mesh, const MeshArray<VertexTag>* tags,
                     std::span<const std::array<double, 2>> uv, const std::string& path,
                     bool binary) {
  MeshWriteOptions w;
  w.binary = binary;
  w.uv = uv;
  if (tags) w.tags = *tags;
  Call(py::none()).run([&] {
    write_mesh(mesh, path, w);
    return 0;
  });
}

template <class Cls, class Get>
void mesh_properties(Cls& c, Get get) {
  c.def_property_readonly(
       "positions",
       [get](const typename Cls::type& o) {
         auto [mesh, tags, owner] = get(o);
         return positions_array(owner, mesh->positions);
       },
       "World positions, (V, 3) float64 (read-only, shares the result's buffer).")
      .def_property_readonly(
          "triangles",
          [get](const typename Cls::type& o) {
            auto [mesh, tags, owner] = get(o);
            return triangles_array(owner, mesh->triangles);
          },
          "Vertex indices, (T, 3) uint32, counter-clockwise seen from the low-F side.")
      .def_property_readonly(
          "tags",
          [get](const typename Cls::type& o) {
            auto [mesh, tags, owner] = get(o);
            return tags_array(*tags);
          },
          "Lattice tags (i, j, k, kind), (V, 4) int32 (a read-only copy, decoded per call): kind 0/1/2 a vertex on the x/y/z-edge from "
          "lattice point (i, j, k), 3 a vertex inside cell (i, j, k).");
}

}  // namespace

void bind_pipeline(py::module_& m) {
  py::class_<PySurface> surface(m, "Surface", "A tagged isosurface (extract's result).");
  mesh_properties(surface, [](const PySurface& s) {
    return std::tuple{&s.surface->mesh, &s.surface->tags, std::shared_ptr<const void>(s.surface)};
  });
  surface
      .def_property_readonly(
          "iso", [](const PySurface& s) { return s.surface->iso; },
          "The isovalue it was extracted at.")
      .def_property_readonly(
          "stats", [](const PySurface& s) { return json_dict(stats_json(s.surface->stats)); },
          "Marching cubes counts: cells, active_cells, edge_vertices, cell_vertices, "
          "ambiguous_faces, bricks, bricks_skipped.")
      .def(
          "topology",
          [](const PySurface& s) {
            const Topology t =
                Call(py::none()).run([&] { return analyze_topology(s.surface->mesh); });
            return topology_dict(t);
          },
          "Components (largest first), boundary loops, Euler characteristic, genus, manifoldness.")
      .def(
          "component",
          [](const PySurface& s, std::uint32_t k) {
            return Call(py::none()).run([&] {
              const Topology t = analyze_topology(s.surface->mesh);
              return wrap_surface(select_component(*s.surface, t, k));
            });
          },
          py::arg("index"), "Component `index` (largest first, by triangles) with its tags.")
      .def(
          "write",
          [](const PySurface& s, const std::string& path, bool binary) {
            write_mesh_file(s.surface->mesh, &s.surface->tags, {}, path, binary);
          },
          py::arg("path"), py::kw_only(), py::arg("binary") = true,
          "Writes .ply (with the tags i, j, k, kind) or .obj, as `isoparam extract` does.")
      .def("__len__", [](const PySurface& s) { return s.surface->mesh.num_vertices(); });

  m.def("_extract",
        [](const py::object& f, double iso, const py::dict& opts, const py::object& progress) {
          const ScalarField& field = field_of(f);
          McOptions mc = mc_options(opts);
          if (opts.contains("crop")) mc.region = crop_box(opts["crop"]);
          Call call(progress);
          call.wire_mc(mc);
          return call.run([&] { return wrap_surface(extract_isosurface(field, iso, mc)); });
        });

  py::class_<PyFlattenResult> fr(m, "FlattenResult", "What flatten() returns.");
  mesh_properties(fr, [](const PyFlattenResult& r) {
    return std::tuple{&r.result->surface.mesh, &r.result->surface.tags,
                      std::shared_ptr<const void>(r.result)};
  });
  fr.def_property_readonly(
        "uv", [](const PyFlattenResult& r) { return uv_array(r.result, r.result->uv); },
        "Parameter points, (V, 2) float64 (unit disk or unit square).")
      .def_property_readonly(
          "boundary",
          [](const PyFlattenResult& r) { return index_array(r.result, r.result->boundary); },
          "The boundary loop, (B,) uint32 vertex indices in order.")
      .def_property_readonly(
          "report", [](const PyFlattenResult& r) { return json_dict(r.result->report_json()); },
          "The CLI's JSON report (isoparam flatten --report) as a dict.")
      .def_property_readonly(
          "component", [](const PyFlattenResult& r) { return r.result->component; },
          "Index of the flattened component (largest first, by triangles).")
      .def_property_readonly(
          "unknowns", [](const PyFlattenResult& r) { return r.result->unknowns; },
          "Rows of system (6): the interior edge vertices.")
      .def_property_readonly(
          "converged", [](const PyFlattenResult& r) { return r.result->solve.converged; },
          "The solve reached its tolerance (see report['solve']['status'] otherwise).")
      .def_property_readonly(
          "surface",
          [](const PyFlattenResult& r) {
            return PySurface{std::shared_ptr<IsoSurface>(r.result, &r.result->surface)};
          },
          "The flattened component as a Surface (sharing the result's buffers).")
      .def(
          "write",
          [](const PyFlattenResult& r, const std::string& path, bool binary) {
            write_mesh_file(r.result->surface.mesh, &r.result->surface.tags, r.result->uv, path,
                            binary);
          },
          py::arg("path"), py::kw_only(), py::arg("binary") = true,
          "Writes the flattened mesh as the CLI does: .obj (v, one vt per v, f a/a b/b c/c) or "
          ".ply "
          "(tags and u, v).");

  m.def("_flatten", [](const py::object& f, const py::dict& opts, const py::object& progress) {
    const ScalarField& field = field_of(f);
    FlattenOptions o = flatten_options(opts);
    Call call(progress);
    call.wire_call(o);  // FlattenOptions::progress: every stage reports to it
    return call.run([&] {
      auto r = std::make_shared<FlattenResult>(flatten(field, o));
      return PyFlattenResult{std::move(r)};
    });
  });
  m.def("_flatten_defaults", &flatten_defaults);
  m.def("_disks_defaults", &disks_defaults);
  m.def("_param_defaults", &param_defaults);

  py::class_<PyChart> chart(m, "Chart", "One parameterized disk of a DisksResult.");
  mesh_properties(chart, [](const PyChart& c) {
    return std::tuple{&c.chart->surface.mesh, &c.chart->surface.tags, c.owner};
  });
  chart
      .def_property_readonly(
          "name", [](const PyChart& c) { return c.chart->name; },
          "Where the chart came from (\"component 0, x < 90\").")
      .def_property_readonly(
          "uv", [](const PyChart& c) { return uv_array(c.owner, c.chart->uv); },
          "The chart's own uv (unit disk or square), (V, 2) float64.")
      .def_property_readonly(
          "boundary", [](const PyChart& c) { return index_array(c.owner, c.chart->boundary); },
          "The chart's boundary loop, (B,) uint32 vertex indices in order.")
      .def_property_readonly(
          "unknowns", [](const PyChart& c) { return c.chart->unknowns; },
          "Rows of system (6): the interior edge vertices.")
      .def_property_readonly(
          "area", [](const PyChart& c) { return c.chart->area; },
          "3-D area of the chart (world units).")
      .def_property_readonly(
          "euler", [](const PyChart& c) { return c.chart->euler; },
          "Euler characteristic (1 for a disk).")
      .def_property_readonly(
          "boundary_loops", [](const PyChart& c) { return c.chart->boundary_loops; },
          "Boundary loops (1 for a disk).")
      .def_property_readonly(
          "flipped", [](const PyChart& c) { return c.chart->quality.flipped; },
          "Flipped triangles of the chart's uv.")
      .def_property_readonly(
          "quality", [](const PyChart& c) { return json_dict(to_json(c.chart->quality)); },
          "The chart's quality report (to_json(QualityReport) keys).");

  py::class_<PyDisksResult> dr(
      m, "DisksResult",
      "What flatten_disks() returns: the charts and their packing into the unit square.");
  mesh_properties(dr, [](const PyDisksResult& r) {
    return std::tuple{&r.result->packed.mesh, &r.result->packed.tags,
                      std::shared_ptr<const void>(r.result)};
  });
  dr.def_property_readonly(
        "uv", [](const PyDisksResult& r) { return uv_array(r.result, r.result->packed.uv); },
        "Packed uv of all charts in [0, 1]^2, (V, 2) float64.")
      .def_property_readonly(
          "vertex_offset",
          [](const PyDisksResult& r) {
            return index_array(r.result, r.result->packed.vertex_offset);
          },
          "Chart c owns vertices [vertex_offset[c], vertex_offset[c + 1]).")
      .def_property_readonly(
          "triangle_offset",
          [](const PyDisksResult& r) {
            return index_array(r.result, r.result->packed.triangle_offset);
          },
          "Chart c owns triangles [triangle_offset[c], triangle_offset[c + 1]).")
      .def_property_readonly(
          "charts",
          [](const PyDisksResult& r) {
            py::list l;
            for (const Chart& c : r.result->charts) l.append(PyChart{&c, r.result});
            return l;
          },
          "The charts, in the report's order (each shares this result's buffers).")
      .def_property_readonly(
          "report", [](const PyDisksResult& r) { return json_dict(r.result->report_json()); },
          "The CLI's JSON report (isoparam flatten --disks auto --report) as a dict.")
      .def(
          "write",
          [](const PyDisksResult& r, const std::string& path, bool binary) {
            Call(py::none()).run([&] {
              write_charts_mesh(r.result->packed, path, binary);
              return 0;
            });
          },
          py::arg("path"), py::kw_only(), py::arg("binary") = true,
          "Writes the packed charts as the CLI does (.obj with one vt per v, or .ply with tags and "
          "uv).");

  m.def("_flatten_disks",
        [](const py::object& f, double iso, const py::dict& opts, const py::object& progress) {
          const ScalarField& field = field_of(f);
          DisksOptions o = disks_options(opts);
          Call call(progress);
          call.wire_call(o);  // DisksOptions::progress: the chain and its stages
          return call.run([&] {
            auto r = std::make_shared<DisksResult>(flatten_disks(field, iso, o));
            return PyDisksResult{std::move(r)};
          });
        });
}

}  // namespace isoparam::python
