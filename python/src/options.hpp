#pragma once
// Options from the keyword arguments of the Python functions (a dict built by the
// functions in python/isoparam/__init__.py) and their defaults, read from the C++ structs.
#include "common.hpp"
#include "isoparam/charts.hpp"
#include "isoparam/flatten.hpp"

namespace isoparam::python {

py::dict param_defaults();    ///< ParamOptions, McOptions, QualityOptions keys
py::dict flatten_defaults();  ///< every FlattenOptions field as a keyword
py::dict disks_defaults();    ///< the DisksOptions keywords

McOptions mc_options(const py::dict& d);
QualityOptions quality_options(const py::dict& d);
ParamOptions param_options(const py::dict& d);
/// Validated (FlattenOptions::validate / DisksOptions::validate: InvalidInput naming the option).
FlattenOptions flatten_options(const py::dict& d);
DisksOptions disks_options(const py::dict& d);

}  // namespace isoparam::python
