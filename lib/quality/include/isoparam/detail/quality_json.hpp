#pragma once
// JSON form of the quality report, for the library's own reports (flatten's report_json).
// Internal: nlohmann::ordered_json stays out of the public headers.
#include <nlohmann/json.hpp>

#include "isoparam/quality.hpp"

namespace isoparam::detail {

/// The object that to_json(const QualityReport&) prints.
nlohmann::ordered_json quality_json(const QualityReport& report);

}  // namespace isoparam::detail
