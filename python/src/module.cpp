// The extension module isoparam._core: the exception classes and the bindings of each part.
// The public names, signatures and defaults are in python/isoparam/__init__.py.
#include "common.hpp"
#include "isoparam/alpha_search.hpp"
#include "isoparam/config.hpp"
#include "isoparam/error.hpp"

namespace isoparam::python {
void bind_fields(py::module_& m);
void bind_pipeline(py::module_& m);
void bind_analysis(py::module_& m);
}  // namespace isoparam::python

namespace {

namespace py = pybind11;

/// A new exception class isoparam.NAME with the given bases, added to the module.
PyObject* new_exception(py::module_& m, const char* name, py::tuple bases, const char* doc) {
  const std::string full = std::string("isoparam.") + name;
  PyObject* type = PyErr_NewExceptionWithDoc(full.c_str(), doc, bases.ptr(), nullptr);
  if (!type) throw py::error_already_set();
  m.add_object(name, py::handle(type));
  return type;
}

}  // namespace

PYBIND11_MODULE(_core, m) {
  m.doc() = "isoparam's C++ core (use the package isoparam).";
  m.attr("__version__") = ISOPARAM_VERSION;
  // Whether the pictures (write_domain_picture, write_checkerboard, AlphaSearch.write_plot,
  // ...) are built; without them those raise NotImplementedError.
  m.attr("pictures_built") = static_cast<bool>(ISOPARAM_WITH_VIZ);

  py::handle base(PyExc_Exception);
  PyObject* error =
      new_exception(m, "Error", py::make_tuple(base), "Base of every isoparam error.");
  py::handle err(error);
  // Types live as long as the module; the translator reads them through these statics.
  static PyObject* invalid =
      new_exception(m, "InvalidInput", py::make_tuple(err, py::handle(PyExc_ValueError)),
                    "Bad input data or arguments (the library's InvalidInput).");
  static PyObject* io = new_exception(m, "IoError", py::make_tuple(err, py::handle(PyExc_OSError)),
                                      "A file could not be opened, read or written.");
  static PyObject* topology =
      new_exception(m, "TopologyError", py::make_tuple(err, py::handle(PyExc_RuntimeError)),
                    "The surface does not have the topology a stage needs (e.g. not a disk).");
  static PyObject* cancelled =
      new_exception(m, "Cancelled", py::make_tuple(err, py::handle(PyExc_RuntimeError)),
                    "The progress callback asked to stop.");
  static PyObject* resource = new_exception(
      m, "ResourceError", py::make_tuple(err, py::handle(PyExc_MemoryError)),
      "A call would exceed its memory budget (max_bytes) or an uninterruptible solve its time "
      "budget; the message gives the estimate and the budget.");
  static PyObject* alpha =
      new_exception(m, "AlphaEvaluationFailed", py::make_tuple(err, py::handle(PyExc_RuntimeError)),
                    "An alpha search objective failed.");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const isoparam::InvalidInput& e) {
      PyErr_SetString(invalid, e.what());
    } catch (const isoparam::IoError& e) {
      PyErr_SetString(io, e.what());
    } catch (const isoparam::TopologyError& e) {
      PyErr_SetString(topology, e.what());
    } catch (const isoparam::Cancelled& e) {
      PyErr_SetString(cancelled, e.what());
    } catch (const isoparam::ResourceError& e) {
      PyErr_SetString(resource, e.what());
    } catch (const isoparam::AlphaEvaluationFailed& e) {
      PyErr_SetString(alpha, e.what());
    }
  });

  isoparam::python::bind_fields(m);
  isoparam::python::bind_pipeline(m);
  isoparam::python::bind_analysis(m);
}
