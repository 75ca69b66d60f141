// quality, resample, alpha_search and the pictures for Python. Each takes a result
// (FlattenResult, Chart, DisksResult) or plain arrays (positions, triangles, uv).
#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "isoparam/detail/resample_json.hpp"
#include "isoparam/distance.hpp"
#include "isoparam/config.hpp"
#include "isoparam/error.hpp"
#if ISOPARAM_WITH_VIZ
#include "isoparam/pictures.hpp"
#include "isoparam/plot.hpp"
#include "isoparam/render.hpp"
#include "isoparam/render3d.hpp"
#endif
#include "options.hpp"
#include "results.hpp"

namespace isoparam::python {
namespace {

std::string lower_ext(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (char& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}

/// The report of `isoparam resample --report` (its keys; input, outputs, threads and the
/// read/write timings belong to the CLI's files and are left out).
std::string resample_report(const TriMesh& mesh, const ResampledGrid& grid,
                            const ResampleOptions& ro, std::size_t quads,
                            const std::optional<DistanceReport>& dist) {
  using Json = nlohmann::ordered_json;
  Json j = detail::resample_json(mesh, grid, ro, quads, dist);
  j["timings"] = {{"index", grid.stats.index_seconds},
                  {"query", grid.stats.query_seconds},
                  {"distance", dist ? dist->build_seconds + dist->query_seconds : 0.0}};
  return j.dump();
}

#if ISOPARAM_WITH_VIZ
CheckerStyle checker(std::uint32_t checks) {
  CheckerStyle s;
  s.checks = checks;
  s.validate();
  return s;
}
#else
/// A picture asked of a module built without the pictures (ISOPARAM_BUILD_VIZ=OFF).
[[noreturn]] void no_pictures(const std::string& what) {
  PyErr_SetString(PyExc_NotImplementedError,
                  (what + ": this isoparam was built without pictures (ISOPARAM_BUILD_VIZ=OFF); "
                          "rebuild with -DISOPARAM_BUILD_VIZ=ON (needs libcairo2-dev)")
                      .c_str());
  throw py::error_already_set();
}
#endif

template <class F>
void run_plain(F&& f) {
  Call(py::none()).run([&] {
    f();
    return 0;
  });
}

}  // namespace

void bind_analysis(py::module_& m) {
  m.def("_quality", [](const py::object& src, const py::object& tri, const py::object& uv,
                       const py::dict& opts) {
    MeshView v = mesh_view(src, tri, uv, true);
    const QualityOptions q = quality_options(opts);
    q.validate();
    const QualityReport r = Call(py::none()).run([&] { return quality(*v.mesh, v.uv, q); });
    py::dict d = json_dict(to_json(r));
    d["flipped_triangles"] = owned_array(std::vector<std::uint32_t>(r.flipped_triangles),
                                         {static_cast<py::ssize_t>(r.flipped_triangles.size())});
    d["degenerate_triangles"] =
        owned_array(std::vector<std::uint32_t>(r.degenerate_triangles),
                    {static_cast<py::ssize_t>(r.degenerate_triangles.size())});
    return d;
  });

  py::class_<PyGrid>(
      m, "Grid",
      "A resampled grid (resample()'s result): rows x cols points of the parameter domain.")
      .def_property_readonly(
          "rows", [](const PyGrid& g) { return g.grid->rows; }, "Grid points along v.")
      .def_property_readonly(
          "cols", [](const PyGrid& g) { return g.grid->cols; }, "Grid points along u.")
      .def_property_readonly(
          "positions",
          [](const PyGrid& g) {
            const auto n = static_cast<py::ssize_t>(g.grid->rows),
                       c = static_cast<py::ssize_t>(g.grid->cols);
            return shared_array<double>(g.grid, g.grid->positions.data()->data(), {n, c, 3});
          },
          "(rows, cols, 3) float64 positions; NaN outside the domain (a geometry image).")
      .def_property_readonly(
          "inside",
          [](const PyGrid& g) {
            const auto n = static_cast<py::ssize_t>(g.grid->rows),
                       c = static_cast<py::ssize_t>(g.grid->cols);
            return shared_array<bool>(g.grid, reinterpret_cast<const bool*>(g.grid->inside.data()),
                                      {n, c});
          },
          "(rows, cols) bool: the point lies in a uv triangle.")
      .def_property_readonly(
          "triangle",
          [](const PyGrid& g) {
            const auto n = static_cast<py::ssize_t>(g.grid->rows),
                       c = static_cast<py::ssize_t>(g.grid->cols);
            return shared_array<std::uint32_t>(g.grid, g.grid->triangle.data(), {n, c});
          },
          "(rows, cols) uint32: the containing triangle, 4294967295 outside.")
      .def_property_readonly(
          "weights",
          [](const PyGrid& g) {
            const auto n = static_cast<py::ssize_t>(g.grid->rows),
                       c = static_cast<py::ssize_t>(g.grid->cols);
            return shared_array<double>(g.grid, g.grid->weights.data()->data(), {n, c, 3});
          },
          "(rows, cols, 3) float64 barycentric weights in that triangle.")
      .def_property_readonly(
          "quads",
          [](const PyGrid& g) {
            return shared_array<std::uint32_t>(g.quads,
                                               g.quads->empty() ? nullptr : g.quads->data()->data(),
                                               {static_cast<py::ssize_t>(g.quads->size()), 4});
          },
          "(Q, 4) uint32 grid cells with four inside corners (vertex r * cols + c).")
      .def_property_readonly(
          "box",
          [](const PyGrid& g) {
            return py::make_tuple(g.grid->box.u0, g.grid->box.v0, g.grid->box.u1, g.grid->box.v1);
          },
          "(u0, v0, u1, v1) of the grid.")
      .def_property_readonly(
          "report", [](const PyGrid& g) { return json_dict(g.report); },
          "The keys of `isoparam resample --report` (grid, inside, outside, quads, "
          "hausdorff, rms, distance, ...).")
      .def(
          "write",
          [](const PyGrid& g, const std::string& path, bool quads, bool binary) {
            run_plain([&] { write_grid_mesh(*g.grid, path, {.quads = quads, .binary = binary}); });
          },
          py::arg("path"), py::kw_only(), py::arg("quads") = true, py::arg("binary") = true,
          "Writes the grid mesh (.obj or .ply) as `isoparam resample -o` does.")
      .def(
          "write_geometry_image",
          [](const PyGrid& g, const std::string& path) {
            run_plain([&] {
              if (lower_ext(path) == ".png")
                write_geometry_image_png(*g.grid, path);
              else
                write_geometry_image_tiff(*g.grid, path);
            });
          },
          py::arg("path"), "Float TIFF (.tif/.tiff) or its 16-bit PNG preview (.png).")
      .def(
          "write_points",
          [](const PyGrid& g, const std::string& path) {
            run_plain([&] { write_point_grid(*g.grid, path); });
          },
          py::arg("path"),
          "The point grid for tensor-product fitting ('N M', then 'x y z valid').");

  m.def("_resample", [](const py::object& src, const py::object& tri, const py::object& uv,
                        const py::dict& o, bool distance, std::uint32_t samples) {
    MeshView v = mesh_view(src, tri, uv, true);
    ResampleOptions ro;
    ro.rows = o["rows"].cast<std::uint32_t>();
    ro.cols = o["cols"].cast<std::uint32_t>();
    if (!o["box"].is_none()) {
      const auto b = o["box"].cast<std::array<double, 4>>();
      ro.domain = GridDomain::Custom;
      ro.box = {b[0], b[1], b[2], b[3]};
    } else {
      ro.domain = parse_grid_domain(o["domain"].cast<std::string>());
    }
    ro.inside_tolerance = o["inside_tolerance"].cast<double>();
    ro.buckets_per_triangle = o["buckets_per_triangle"].cast<double>();
    ro.validate();
    DistanceOptions dopt;
    dopt.triangle_samples = samples;
    dopt.validate();
    return Call(py::none()).run([&] {
      PyGrid g;
      g.grid = std::make_shared<ResampledGrid>(resample(*v.mesh, v.uv, ro));
      g.quads = std::make_shared<std::vector<std::array<std::uint32_t, 4>>>(grid_quads(*g.grid));
      std::optional<DistanceReport> dist;
      if (distance && !g.quads->empty()) dist = surface_distance(grid_mesh(*g.grid), *v.mesh, dopt);
      g.report = resample_report(*v.mesh, *g.grid, ro, g.quads->size(), dist);
      return g;
    });
  });

  py::class_<PyAlphaSearch>(m, "AlphaSearchResult", "What alpha_search() returns.")
      .def_property_readonly(
          "best_alpha", [](const PyAlphaSearch& a) { return a.result->best_alpha; },
          "The alpha with the smallest objective.")
      .def_property_readonly(
          "best_objective", [](const PyAlphaSearch& a) { return a.result->best_objective; },
          "The objective there (NaN if every evaluation failed).")
      .def_property_readonly(
          "converged", [](const PyAlphaSearch& a) { return a.result->converged; },
          "The final bracket is narrower than alpha_tolerance.")
      .def_property_readonly(
          "alphas",
          [](const PyAlphaSearch& a) {
            std::vector<double> x;
            for (const AlphaSample& s : a.result->curve) x.push_back(s.alpha);
            return owned_array(std::move(x), {static_cast<py::ssize_t>(a.result->curve.size())});
          },
          "Every alpha evaluated, increasing.")
      .def_property_readonly(
          "objectives",
          [](const PyAlphaSearch& a) {
            std::vector<double> y;
            for (const AlphaSample& s : a.result->curve) y.push_back(s.objective);
            return owned_array(std::move(y), {static_cast<py::ssize_t>(a.result->curve.size())});
          },
          "The objective at each alpha (NaN where the evaluation failed).")
      .def_property_readonly(
          "report", [](const PyAlphaSearch& a) { return json_dict(to_json(*a.result)); },
          "to_json(AlphaSearchResult) as a dict (objective, interval, best, curve, ...).")
      .def(
          "write_plot",
          [](const PyAlphaSearch& a, const std::string& path) {
#if ISOPARAM_WITH_VIZ
            run_plain([&] {
              if (lower_ext(path) == ".png")
                write_alpha_plot_png(*a.result, path);
              else if (lower_ext(path) == ".svg")
                write_alpha_plot_svg(*a.result, path);
              else
                throw InvalidInput("write_plot: '" + path + "' must end in .svg or .png");
            });
#else
            (void)a;
            no_pictures("write_plot('" + path + "')");
#endif
          },
          py::arg("path"), "The curve (alpha against the objective) as .svg or .png.");

  m.def("_alpha_search", [](const py::object& src, const py::dict& o, const py::object& progress) {
    AlphaObjectiveOptions ao;
    ao.criterion = parse_alpha_criterion(o["criterion"].cast<std::string>());
    ao.param = param_options(o);
    ao.quality = quality_options(o);
    ao.resample.rows = o["rows"].cast<std::uint32_t>();
    ao.resample.cols = o["cols"].cast<std::uint32_t>();
    ao.distance.triangle_samples = o["samples"].cast<std::uint32_t>();
    ao.relative = o["relative"].cast<bool>();
    ao.require_converged = o["require_converged"].cast<bool>();
    AlphaSearchOptions so;
    so.lo = o["lo"].cast<double>();
    so.hi = o["hi"].cast<double>();
    so.tolerance = o["alpha_tolerance"].cast<double>();
    so.scan_points = o["scan_points"].cast<std::uint32_t>();
    so.max_evaluations = o["max_evaluations"].cast<std::uint32_t>();
    so.validate();
    std::shared_ptr<IsoSurface> surface;
    if (py::isinstance<PySurface>(src))
      surface = src.cast<const PySurface&>().surface;
    else if (py::isinstance<PyFlattenResult>(src)) {
      const auto& r = src.cast<const PyFlattenResult&>().result;
      surface = std::shared_ptr<IsoSurface>(r, &r->surface);
    } else if (py::isinstance<PyChart>(src)) {
      const auto& c = src.cast<const PyChart&>();
      surface = std::make_shared<IsoSurface>(c.chart->surface);
    } else {
      throw InvalidInput("alpha_search takes a Surface (a disk), a FlattenResult or a Chart");
    }
    Call call(progress);
    call.wire_param(ao.param);
    return call.run([&] {
      const AlphaObjective inner = make_alpha_objective(*surface, ao);
      std::atomic<std::uint32_t> n{0};
      const AlphaObjective objective = [&](double alpha) {
        if (!call.report("alpha_search", static_cast<double>(n++) / so.max_evaluations))
          throw Cancelled("cancelled");
        return inner(alpha);
      };
      return PyAlphaSearch{std::make_shared<AlphaSearchResult>(
          search_alpha(objective, so, to_string(ao.criterion)))};
    });
  });

#if ISOPARAM_WITH_VIZ
  m.def("_write_domain_picture",
        [](const py::object& src, const py::object& tri, const py::object& uv,
           const std::string& path, std::uint32_t size, bool triangulation, bool lines) {
          MeshView v = mesh_view(src, tri, uv, true);
          if (!v.tags) throw InvalidInput("write_domain_picture needs a result with lattice tags");
          DomainPictureOptions po;
          po.size = size;
          po.draw_triangulation = triangulation;
          po.draw_lines = lines;
          po.validate();
          const std::string ext = lower_ext(path);
          if (ext != ".svg" && ext != ".png")
            throw InvalidInput("write_domain_picture: '" + path + "' must end in .svg or .png");
          const PackedCharts* packed = py::isinstance<PyDisksResult>(src)
                                           ? &src.cast<const PyDisksResult&>().result->packed
                                           : nullptr;
          run_plain([&] {
            if (packed) {
              write_charts_picture(*packed, path, po);
              return;
            }
            const DomainLines dl = domain_lines(*v.mesh, *v.tags);
            if (ext == ".svg")
              write_domain_svg(*v.mesh, v.uv, dl, path, po);
            else
              write_domain_png(*v.mesh, v.uv, dl, path, po);
          });
        });

  m.def("_write_checkerboard",
        [](const py::object& src, const py::object& tri, const py::object& uv,
           const std::string& path, std::uint32_t checks, std::uint32_t width, std::uint32_t height,
           const std::string& projection, const py::object& view) {
          MeshView v = mesh_view(src, tri, uv, true);
          SurfaceRenderOptions so;
          so.checker = checker(checks);
          so.width = width;
          so.height = height;
          if (projection == "perspective")
            so.projection = Projection::Perspective;
          else if (projection != "orthographic")
            throw InvalidInput("projection must be 'orthographic' or 'perspective', got '" +
                               projection + "'");
          if (!view.is_none()) {
            const auto d = view.cast<std::array<double, 3>>();
            so.view_direction = {d[0], d[1], d[2]};
          }
          so.validate();
          run_plain([&] { write_surface_png(*v.mesh, v.uv, path, so); });
        });

  m.def("_write_domain_checkerboard",
        [](const py::object& src, const py::object& tri, const py::object& uv,
           const std::string& path, std::uint32_t checks, std::uint32_t size) {
          MeshView v = mesh_view(src, tri, uv, true);
          DomainCheckerOptions dc;
          dc.checker = checker(checks);
          dc.size = size;
          dc.validate();
          run_plain([&] { write_domain_checker_png(*v.mesh, v.uv, path, dc); });
        });

  m.def("_write_quality_histograms", [](const py::object& src, const py::object& tri,
                                        const py::object& uv, const std::string& prefix, bool png) {
    MeshView v = mesh_view(src, tri, uv, true);
    return Call(py::none()).run([&] {
      return write_quality_histograms(quality(*v.mesh, v.uv), prefix, png);
    });
  });
#else
  for (const char* name : {"_write_domain_picture", "_write_checkerboard",
                           "_write_domain_checkerboard", "_write_quality_histograms"})
    m.def(name, [name](const py::args&) { no_pictures(std::string(name).substr(1)); });
#endif
}

}  // namespace isoparam::python
