#include "isoparam/format.hpp"

#include <array>
#include <charconv>

namespace isoparam {

std::string format_double(double x) {
  std::array<char, 32> b{};
  const auto r = std::to_chars(b.data(), b.data() + b.size(), x);  // shortest round trip
  return std::string(b.data(), r.ptr);
}

}  // namespace isoparam
