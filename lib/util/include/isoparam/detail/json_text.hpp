#pragma once
// JSON text with doubles in shortest round-trip form. nlohmann's own dump() reads back
// to the same double but is not always the shortest such text (about 1 number in 1000 gets
// a 17th digit it does not need); this writer prints doubles with std::to_chars instead and
// everything else (strings, integers, layout) the way dump() does.
#include <nlohmann/json.hpp>
#include <string>

namespace isoparam::detail {

/// Like j.dump(indent) (indent < 0: compact), but doubles in shortest round-trip form,
/// non-finite doubles written as null, and arrays of plain values on one line.
std::string dump_json(const nlohmann::ordered_json& j, int indent = 2);

}  // namespace isoparam::detail
