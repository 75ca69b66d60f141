#pragma once
// The built-in 5 x 7 pixel font of the raster plots.

namespace isoparam::detail {

inline constexpr int kGlyphWidth = 5;
inline constexpr int kGlyphHeight = 7;
inline constexpr int kGlyphAdvance = 6;  ///< cells from one character to the next

/// Whether cell (x, y) of the character's glyph is ink (y = 0 the top row). Characters
/// outside printable ASCII draw as '?'.
bool glyph_pixel(char ch, int x, int y);

}  // namespace isoparam::detail
