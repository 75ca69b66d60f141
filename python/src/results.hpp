#pragma once
// The Python objects that hold the library's results (shared, immutable once made): their
// arrays share the C++ buffers (common.hpp, shared_array).
#include <memory>

#include "isoparam/alpha_search.hpp"
#include "isoparam/charts.hpp"
#include "isoparam/flatten.hpp"
#include "isoparam/resample.hpp"

namespace isoparam::python {

struct PyFlattenResult {
  std::shared_ptr<FlattenResult> result;
};
struct PyDisksResult {
  std::shared_ptr<DisksResult> result;
};
/// One chart of a DisksResult; `owner` keeps the whole result alive.
struct PyChart {
  const Chart* chart = nullptr;
  std::shared_ptr<const void> owner;
};
struct PyGrid {
  std::shared_ptr<ResampledGrid> grid;
  std::shared_ptr<std::vector<std::array<std::uint32_t, 4>>> quads;
  std::string report;  ///< JSON, the keys of `isoparam resample --report`
};
struct PyAlphaSearch {
  std::shared_ptr<AlphaSearchResult> result;
};

}  // namespace isoparam::python
