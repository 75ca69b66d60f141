#pragma once
// Number formatting shared by the text writers (OBJ, PLY, SVG, NRRD headers, JSON).
#include <string>

namespace isoparam {

/// Shortest text that reads back to the same double (std::to_chars): "0.1", "1e+300",
/// "-0", "nan", "inf".
std::string format_double(double x);

}  // namespace isoparam
