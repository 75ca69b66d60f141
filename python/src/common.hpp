#pragma once
// Shared pieces of the Python module: numpy arrays over C++ buffers without copies, checks
// of arrays handed in, the Python objects that wrap fields and results, and one long call
// run with the GIL released, cancellable by a progress callback and by Ctrl-C.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/volume.hpp"

namespace isoparam::python {

namespace py = pybind11;

// ---- arrays out -------------------------------------------------------------------------

/// A read-only numpy array over `data` (shape and element strides in elements of T) whose
/// base is a capsule holding `owner`: the array shares the buffer and keeps it alive.
template <class T>
py::array shared_array(std::shared_ptr<const void> owner, const T* data,
                       std::vector<py::ssize_t> shape, std::vector<py::ssize_t> strides = {}) {
  auto* keep = new std::shared_ptr<const void>(std::move(owner));
  py::capsule base(keep, [](void* p) { delete static_cast<std::shared_ptr<const void>*>(p); });
  std::vector<py::ssize_t> bytes;
  for (py::ssize_t s : strides) bytes.push_back(s * static_cast<py::ssize_t>(sizeof(T)));
  py::array a = strides.empty() ? py::array(py::dtype::of<T>(), shape, {}, data, base)
                                : py::array(py::dtype::of<T>(), shape, bytes, data, base);
  py::detail::array_proxy(a.ptr())->flags &= ~py::detail::npy_api::NPY_ARRAY_WRITEABLE_;
  return a;
}

/// A numpy array that owns `v` (moved into the capsule that is its base): no copy.
template <class T>
py::array owned_array(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  auto holder = std::make_shared<std::vector<T>>(std::move(v));
  const T* data = holder->data();
  return shared_array<T>(std::shared_ptr<const void>(holder, data), data, std::move(shape));
}

/// Positions (V, 3) float64, triangles (T, 3) uint32 and a loop (B,) uint32 over buffers
/// owned by `owner`. Tags (V, 4) int32 (i, j, k, kind) are a decoded copy (read-only, made
/// per call): a VertexTag is one 64-bit word (20 bits per index), not four int32.
py::array positions_array(std::shared_ptr<const void> owner, const MeshArray<Vec3>& p);
py::array triangles_array(std::shared_ptr<const void> owner, const MeshArray<Triangle>& t);
py::array tags_array(const MeshArray<VertexTag>& tags);
py::array uv_array(std::shared_ptr<const void> owner, const std::vector<std::array<double, 2>>& uv);
py::array index_array(std::shared_ptr<const void> owner, const std::vector<std::uint32_t>& v);

/// json.loads(text): the reports as dicts with the CLI's JSON keys.
py::object json_dict(const std::string& text);

// ---- arrays in --------------------------------------------------------------------------

/// Throws InvalidInput naming `what` unless `a` is C-contiguous float64 of shape (n, cols)
/// (n == expected unless expected < 0); returns its rows as a span (no copy).
std::span<const std::array<double, 2>> uv_span(const py::array& a, const char* what,
                                               std::int64_t expected);
/// A TriMesh copied from positions (V, 3) float64 and triangles (T, 3) of an integer type,
/// any layout; throws InvalidInput for a wrong dtype, shape, a non-finite position or an
/// index out of range.
TriMesh mesh_from_arrays(const py::array& positions, const py::array& triangles);

/// A crop as Python gives it: None (no crop), "x0:x1,y0:y1,z0:z1" or ((x0, x1), (y0, y1),
/// (z0, z1)), half-open lattice indices; throws InvalidInput naming the accepted forms.
Box crop_box(const py::object& crop);

// ---- wrapped objects --------------------------------------------------------------------

/// A field as Python sees it (isoparam.Field): shared, immutable.
struct PyField {
  std::shared_ptr<const ScalarField> field;
  py::object array;  ///< the numpy array a Volume was made from (None otherwise)
};
/// isoparam.Volume: a dense field (from a numpy array, or read from a file).
struct PyVolume : PyField {};

/// isoparam.Surface: a tagged isosurface.
struct PySurface {
  std::shared_ptr<IsoSurface> surface;
};

/// The mesh and uv of a result, for the functions that take "a result or arrays".
struct MeshView {
  const TriMesh* mesh = nullptr;
  const MeshArray<VertexTag>* tags = nullptr;  ///< may be null
  std::span<const std::array<double, 2>> uv;
  std::shared_ptr<const void> owner;
  std::optional<TriMesh> copy;  ///< when made from arrays
};
/// From a FlattenResult, Chart, DisksResult (packed) or a (positions, triangles, uv) triple.
MeshView mesh_view(const py::object& source, const py::object& triangles, const py::object& uv,
                   bool need_uv);

// ---- one long call ----------------------------------------------------------------------

/// One long library call: f() runs on a worker thread with the GIL released while the
/// calling thread wakes every 20 ms to run Python's signal handlers (PyErr_CheckSignals, a
/// no-op off the main thread); a pending KeyboardInterrupt sets the stop flag, which the
/// library's hooks return, so the call ends at its next hook and the KeyboardInterrupt is
/// raised. The progress callback (stage: str, fraction: float) -> bool is called from the
/// library's threads with the GIL taken for the call; False (not None) stops the call,
/// which raises Cancelled; an exception in it stops the call and is re-raised.
class Call {
 public:
  explicit Call(py::object progress);
  Call(const Call&) = delete;
  Call& operator=(const Call&) = delete;

  /// For the library's hooks: thread-safe, called without the GIL. True: go on.
  bool report(std::string_view stage, double fraction);
  bool stopped() const { return stop_.load(std::memory_order_relaxed); }

  /// The library's one hook type, (stage, fraction) -> bool.
  using StageHook = std::function<bool(std::string_view, double)>;

  /// The call-wide hook (FlattenOptions::progress, DisksOptions::progress): one hook that
  /// the call hands to each of its stages.
  template <class Options>
  void wire_call(Options& o) {
    o.progress = [this](std::string_view stage, double fraction) {
      return report(stage, fraction);
    };
  }
  /// Marching cubes' hook: (bricks done, total), or the one hook type.
  template <class Mc>
  void wire_mc(Mc& mc, const char* stage = "extract") {
    if constexpr (requires { mc.progress = std::function<bool(std::int64_t, std::int64_t)>{}; }) {
      mc.progress = [this, stage](std::int64_t done, std::int64_t total) {
        return report(stage,
                      total > 0 ? static_cast<double>(done) / static_cast<double>(total) : 1.0);
      };
    } else {
      wire_call(mc);
    }
  }
  /// The solvers' hook: (iteration, residual), the fraction estimated from the residual's
  /// progress toward the tolerance; or the one hook type.
  template <class Param>
  void wire_param(Param& param) {
    if constexpr (requires { param.progress = std::function<bool(std::int64_t, double)>{}; }) {
      const double tol = param.tolerance;
      param.progress = [this, tol](std::int64_t, double residual) {
        return report("solve", solve_fraction(residual, tol));
      };
    } else {
      wire_call(param);
    }
  }
  static double solve_fraction(double residual, double tolerance);

  /// Runs f (see the class comment). Throws the pending Python error, then f's exception
  /// (translated by the module), then Cancelled if the call was stopped.
  template <class F>
  auto run(F&& f) -> decltype(f()) {
    using R = decltype(f());
    std::optional<R> result;
    std::exception_ptr failure;
    run_erased([&] {
      try {
        result.emplace(f());
      } catch (...) {
        failure = std::current_exception();
      }
    });
    finish(failure);
    return std::move(*result);
  }

 private:
  void run_erased(const std::function<void()>& body);
  void finish(const std::exception_ptr& failure);
  void record(py::error_already_set&& e);

  py::object progress_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;  // guards error_
  std::optional<py::error_already_set> error_;
};

}  // namespace isoparam::python
