// JSON text with shortest round-trip doubles (detail/json_text.hpp).
#include "isoparam/detail/json_text.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

namespace isoparam::detail {

namespace {

void newline(std::string& out, int indent, int depth) {
  if (indent < 0) return;
  out += '\n';
  out.append(static_cast<std::size_t>(indent) * static_cast<std::size_t>(depth), ' ');
}

void write(const nlohmann::ordered_json& j, std::string& out, int indent, int depth) {
  switch (j.type()) {
    case nlohmann::ordered_json::value_t::object: {
      if (j.empty()) {
        out += "{}";
        return;
      }
      out += '{';
      bool first = true;
      for (auto it = j.begin(); it != j.end(); ++it) {
        if (!first) out += ',';
        first = false;
        newline(out, indent, depth + 1);
        out += nlohmann::ordered_json(it.key()).dump();
        out += indent < 0 ? ":" : ": ";
        write(it.value(), out, indent, depth + 1);
      }
      newline(out, indent, depth);
      out += '}';
      return;
    }
    case nlohmann::ordered_json::value_t::array: {
      if (j.empty()) {
        out += "[]";
        return;
      }
      // Arrays of plain values (dims, histogram counts) stay on one line.
      const bool flat = std::none_of(j.begin(), j.end(), [](const nlohmann::ordered_json& v) {
        return v.is_object() || v.is_array();
      });
      out += '[';
      bool first = true;
      for (const auto& v : j) {
        if (!first) out += (flat && indent >= 0) ? ", " : ",";
        first = false;
        if (!flat) newline(out, indent, depth + 1);
        write(v, out, indent, depth + 1);
      }
      if (!flat) newline(out, indent, depth);
      out += ']';
      return;
    }
    case nlohmann::ordered_json::value_t::number_float: {
      const double x = j.get<double>();
      if (!std::isfinite(x)) {
        out += "null";
        return;
      }
      char buf[32];
      const auto r = std::to_chars(buf, buf + sizeof buf, x);
      out.append(buf, r.ptr);
      return;
    }
    default:
      out += j.dump();  // null, bool, integers, strings, binary
      return;
  }
}

}  // namespace

std::string dump_json(const nlohmann::ordered_json& j, int indent) {
  std::string out;
  write(j, out, indent, 0);
  return out;
}

}  // namespace isoparam::detail
