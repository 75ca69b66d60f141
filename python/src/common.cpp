// Arrays across the boundary and the long-call machinery (common.hpp).
#include "common.hpp"

#include <bit>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstddef>
#include <cstring>
#include <thread>

#include "isoparam/charts.hpp"
#include "isoparam/error.hpp"
#include "isoparam/flatten.hpp"
#include "results.hpp"

namespace isoparam::python {


py::array positions_array(std::shared_ptr<const void> owner, const MeshArray<Vec3>& p) {
  return shared_array<double>(std::move(owner), p.empty() ? nullptr : p.data()->data(),
                              {static_cast<py::ssize_t>(p.size()), 3});
}

py::array triangles_array(std::shared_ptr<const void> owner, const MeshArray<Triangle>& t) {
  return shared_array<std::uint32_t>(std::move(owner), t.empty() ? nullptr : t.data()->data(),
                                     {static_cast<py::ssize_t>(t.size()), 3});
}

py::array uv_array(std::shared_ptr<const void> owner,
                   const std::vector<std::array<double, 2>>& uv) {
  return shared_array<double>(std::move(owner), uv.empty() ? nullptr : uv.data()->data(),
                              {static_cast<py::ssize_t>(uv.size()), 2});
}

py::array index_array(std::shared_ptr<const void> owner, const std::vector<std::uint32_t>& v) {
  return shared_array<std::uint32_t>(std::move(owner), v.data(),
                                     {static_cast<py::ssize_t>(v.size())});
}

py::array tags_array(const MeshArray<VertexTag>& tags) {
  std::vector<std::int32_t> out(4 * tags.size());
  for (std::size_t v = 0; v < tags.size(); ++v) {
    const VertexTag& t = tags[v];
    out[4 * v] = t.i();
    out[4 * v + 1] = t.j();
    out[4 * v + 2] = t.k();
    out[4 * v + 3] = static_cast<std::int32_t>(t.kind());
  }
  return owned_array(std::move(out), {static_cast<py::ssize_t>(tags.size()), 4});
}

py::object json_dict(const std::string& text) {
  // Never destroyed: a static py::object would be released after the interpreter ends.
  static const auto* loads = new py::object(py::module_::import("json").attr("loads"));
  return (*loads)(text);
}

namespace {

std::string dtype_text(const py::array& a) { return py::str(a.dtype()).cast<std::string>(); }

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t d = 0; d < a.ndim(); ++d) s += (d ? ", " : "") + std::to_string(a.shape(d));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

}  // namespace

std::span<const std::array<double, 2>> uv_span(const py::array& a, const char* what,
                                               std::int64_t expected) {
  if (!py::isinstance<py::array_t<double>>(a) || !a.dtype().is(py::dtype::of<double>()))
    throw InvalidInput(std::string(what) + " must be a float64 array, got " + dtype_text(a) +
                       " (use numpy.asarray(" + what + ", dtype=numpy.float64))");
  if (a.ndim() != 2 || a.shape(1) != 2)
    throw InvalidInput(std::string(what) + " must have shape (V, 2), got " + shape_text(a));
  if (expected >= 0 && a.shape(0) != expected)
    throw InvalidInput(std::string(what) + " has " + std::to_string(a.shape(0)) +
                       " rows for a mesh of " + std::to_string(expected) + " vertices");
  if (!(a.flags() & py::array::c_style))
    throw InvalidInput(std::string(what) +
                       " must be C-contiguous (it is read in place, not copied): pass "
                       "numpy.ascontiguousarray(" +
                       what + ")");
  return {static_cast<const std::array<double, 2>*>(a.data()),
          static_cast<std::size_t>(a.shape(0))};
}

TriMesh mesh_from_arrays(const py::array& positions, const py::array& triangles) {
  if (!positions.dtype().is(py::dtype::of<double>()))
    throw InvalidInput("positions must be a float64 array, got " + dtype_text(positions));
  if (positions.ndim() != 2 || positions.shape(1) != 3)
    throw InvalidInput("positions must have shape (V, 3), got " + shape_text(positions));
  if (triangles.dtype().kind() != 'i' && triangles.dtype().kind() != 'u')
    throw InvalidInput("triangles must be an integer array, got " + dtype_text(triangles));
  if (triangles.ndim() != 2 || triangles.shape(1) != 3)
    throw InvalidInput("triangles must have shape (T, 3), got " + shape_text(triangles));
  TriMesh m;
  const auto p = positions.unchecked<double, 2>();
  m.positions.resize(static_cast<std::size_t>(p.shape(0)));
  for (py::ssize_t v = 0; v < p.shape(0); ++v)
    for (py::ssize_t a = 0; a < 3; ++a) {
      const double x = p(v, a);
      if (!std::isfinite(x))
        throw InvalidInput("positions[" + std::to_string(v) + "] is not finite");
      m.positions[static_cast<std::size_t>(v)][static_cast<std::size_t>(a)] = x;
    }
  const py::array_t<std::int64_t, py::array::forcecast> t64(triangles);
  const auto t = t64.unchecked<2>();
  m.triangles.resize(static_cast<std::size_t>(t.shape(0)));
  for (py::ssize_t f = 0; f < t.shape(0); ++f)
    for (py::ssize_t c = 0; c < 3; ++c) {
      const std::int64_t i = t(f, c);
      if (i < 0 || i >= p.shape(0))
        throw InvalidInput("triangles[" + std::to_string(f) + "] refers to vertex " +
                           std::to_string(i) + " of " + std::to_string(p.shape(0)));
      m.triangles[static_cast<std::size_t>(f)][static_cast<std::size_t>(c)] =
          static_cast<std::uint32_t>(i);
    }
  return m;
}

Box crop_box(const py::object& crop) {
  if (crop.is_none()) return Box{};
  if (py::isinstance<py::str>(crop)) return parse_box(crop.cast<std::string>());
  const char* forms =
      "crop must be None, \"x0:x1,y0:y1,z0:z1\" or ((x0, x1), (y0, y1), (z0, z1)) (half-open "
      "lattice indices)";
  std::vector<std::vector<std::int64_t>> pairs;
  try {
    pairs = crop.cast<std::vector<std::vector<std::int64_t>>>();
  } catch (const py::cast_error&) {
    throw InvalidInput(forms);
  }
  if (pairs.size() != 3) throw InvalidInput(forms);
  Box b;
  for (std::size_t a = 0; a < 3; ++a) {
    if (pairs[a].size() != 2) throw InvalidInput(forms);
    b.lo[a] = pairs[a][0];
    b.hi[a] = pairs[a][1];
  }
  return b;
}

MeshView mesh_view(const py::object& source, const py::object& triangles, const py::object& uv,
                   bool need_uv) {
  MeshView v;
  if (py::isinstance<PyFlattenResult>(source)) {
    const auto& r = source.cast<const PyFlattenResult&>().result;
    v = {&r->surface.mesh, &r->surface.tags, r->uv, r, std::nullopt};
  } else if (py::isinstance<PyChart>(source)) {
    const auto& c = source.cast<const PyChart&>();
    v = {&c.chart->surface.mesh, &c.chart->surface.tags, c.chart->uv, c.owner, std::nullopt};
  } else if (py::isinstance<PyDisksResult>(source)) {
    const auto& r = source.cast<const PyDisksResult&>().result;
    v = {&r->packed.mesh, &r->packed.tags, r->packed.uv, r, std::nullopt};
  } else if (py::isinstance<PySurface>(source)) {
    const auto& s = source.cast<const PySurface&>().surface;
    v = {&s->mesh, &s->tags, {}, s, std::nullopt};
    if (!uv.is_none())
      v.uv = uv_span(uv.cast<py::array>(), "uv", static_cast<std::int64_t>(s->mesh.num_vertices()));
  } else {
    if (triangles.is_none())
      throw InvalidInput(
          "give a result (FlattenResult, Chart, DisksResult, Surface with uv) or "
          "positions, triangles and uv arrays");
    v.copy = mesh_from_arrays(source.cast<py::array>(), triangles.cast<py::array>());
    v.mesh = &*v.copy;
    if (!uv.is_none())
      v.uv = uv_span(uv.cast<py::array>(), "uv", static_cast<std::int64_t>(v.copy->num_vertices()));
  }
  if (need_uv && v.uv.empty() && v.mesh->num_vertices() > 0)
    throw InvalidInput("uv is needed: pass a flattened result or a (V, 2) uv array");
  return v;
}

// ---- Call -------------------------------------------------------------------------------

Call::Call(py::object progress) : progress_(std::move(progress)) {
  if (!progress_.is_none() && !PyCallable_Check(progress_.ptr()))
    throw InvalidInput(
        "progress must be a callable (stage: str, fraction: float) -> bool, or None");
}

double Call::solve_fraction(double residual, double tolerance) {
  if (!(residual > 0) || !(tolerance > 0) || tolerance >= 1) return 1.0;
  if (residual >= 1) return 0.0;
  return std::fmin(1.0, std::log(residual) / std::log(tolerance));
}

void Call::record(py::error_already_set&& e) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!error_) error_.emplace(std::move(e));
  stop_.store(true);
}

bool Call::report(std::string_view stage, double fraction) {
  if (stopped()) return false;
  if (progress_.is_none()) return true;
  py::gil_scoped_acquire gil;
  if (stopped()) return false;
  try {
    py::object r = progress_(py::str(stage.data(), stage.size()), fraction);
    if (!r.is_none() && !r.cast<bool>()) stop_.store(true);
  } catch (py::error_already_set& e) {
    record(std::move(e));
  } catch (const py::cast_error&) {
    PyErr_SetString(PyExc_TypeError, "progress callback must return a bool or None");
    record(py::error_already_set());
  }
  return !stopped();
}

void Call::run_erased(const std::function<void()>& body) {
  std::mutex m;
  std::condition_variable cv;
  bool done = false;
  py::gil_scoped_release release;
  std::thread worker([&] {
    body();
    std::lock_guard<std::mutex> lock(m);
    done = true;
    cv.notify_all();
  });
  std::unique_lock<std::mutex> lock(m);
  while (!cv.wait_for(lock, std::chrono::milliseconds(20), [&] { return done; })) {
    lock.unlock();
    {
      py::gil_scoped_acquire gil;
      if (PyErr_CheckSignals() != 0) record(py::error_already_set());
    }
    lock.lock();
  }
  lock.unlock();
  worker.join();
}

void Call::finish(const std::exception_ptr& failure) {
  if (error_) {
    py::error_already_set e = std::move(*error_);
    error_.reset();
    throw e;
  }
  if (failure) {
    // A hook that returned false surfaces as the library's Cancelled: say why.
    try {
      std::rethrow_exception(failure);
    } catch (const Cancelled&) {
      if (stopped()) throw Cancelled("cancelled by the progress callback");
      throw;
    }
  }
  if (stopped()) throw Cancelled("cancelled by the progress callback");
}

}  // namespace isoparam::python
