#pragma once
// Reading back the pictures: PNG through libpng, and the drawing elements of Cairo's SVG
// (paths with their style and coordinates, glyph uses), for tests on their content.
#include <gtest/gtest.h>
#include <png.h>

#include <charconv>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "isoparam/render.hpp"

namespace isoparam::test {

inline std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

inline std::size_t count(const std::string& s, const std::string& what) {
  std::size_t n = 0;
  for (std::size_t p = s.find(what); p != std::string::npos; p = s.find(what, p + 1)) ++n;
  return n;
}

inline RgbImage read_png(const std::string& path) {
  png_image image;
  std::memset(&image, 0, sizeof image);
  image.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_file(&image, path.c_str())) {
    ADD_FAILURE() << "libpng cannot read " << path << ": " << image.message;
    return {};
  }
  image.format = PNG_FORMAT_RGB;
  RgbImage img;
  img.width = image.width;
  img.height = image.height;
  img.pixels.resize(PNG_IMAGE_SIZE(image));
  if (!png_image_finish_read(&image, nullptr, img.pixels.data(), 0, nullptr)) {
    ADD_FAILURE() << "libpng cannot decode " << path << ": " << image.message;
    png_image_free(&image);
    return {};
  }
  return img;
}

/// The numbers in a text, in order (anything else separates them).
inline std::vector<double> numbers_of(const std::string& text) {
  std::vector<double> out;
  const char* p = text.data();
  const char* end = p + text.size();
  while (p < end) {
    if ((*p >= '0' && *p <= '9') || *p == '-' || *p == '.') {
      double x = 0;
      const auto r = std::from_chars(p, end, x);
      if (r.ec == std::errc()) {
        out.push_back(x);
        p = r.ptr;
        continue;
      }
    }
    ++p;
  }
  return out;
}

/// One drawn <path> of the page (the glyph outlines in <defs> are left out).
struct SvgPath {
  std::map<std::string, std::string> style;  ///< "stroke" -> "rgb(...)", "fill" -> "none", ...
  std::string d;
  bool stroked() const { return style.count("stroke") && style.at("stroke") != "none"; }
  bool filled() const { return !style.count("fill") || style.at("fill") != "none"; }
  std::size_t subpaths() const { return count(d, "M"); }
};

inline std::string attribute(const std::string& tag, const std::string& name) {
  const std::string key = " " + name + "=\"";
  const std::size_t p = tag.find(key);
  if (p == std::string::npos) return {};
  const std::size_t b = p + key.size();
  return tag.substr(b, tag.find('"', b) - b);
}

/// The page's part of the document: after the glyph definitions.
inline std::string svg_page(const std::string& doc) {
  const std::size_t defs = doc.find("</defs>");
  return defs == std::string::npos ? doc : doc.substr(defs);
}

inline std::vector<SvgPath> svg_paths(const std::string& doc) {
  const std::string page = svg_page(doc);
  std::vector<SvgPath> out;
  for (std::size_t p = page.find("<path "); p != std::string::npos;
       p = page.find("<path ", p + 1)) {
    const std::string tag = page.substr(p, page.find('>', p) - p);
    SvgPath path;
    path.d = attribute(tag, "d");
    std::stringstream style(attribute(tag, "style"));
    for (std::string item; std::getline(style, item, ';');) {
      const std::size_t colon = item.find(':');
      if (colon == std::string::npos) continue;
      std::string key = item.substr(0, colon);
      key.erase(0, key.find_first_not_of(' '));
      path.style[key] = item.substr(colon + 1);
    }
    out.push_back(path);
  }
  return out;
}

/// A Cairo SVG colour "rgb(a%,b%,c%)" as 8-bit RGB.
inline Rgb svg_color(const std::string& text) {
  const std::vector<double> v = numbers_of(text);
  if (v.size() != 3) {
    ADD_FAILURE() << "not an rgb() colour: " << text;
    return {};
  }
  Rgb c{};
  for (int k = 0; k < 3; ++k) c[k] = static_cast<std::uint8_t>(v[k] * 2.55 + 0.5);
  return c;
}

/// Glyphs drawn on the page (each character of a text is one <use> of a glyph).
inline std::size_t svg_glyphs(const std::string& doc) {
  return count(svg_page(doc), "<use xlink:href=\"#glyph");
}

/// Checks that the tags nest properly; returns the root element's name.
inline std::string check_well_formed(const std::string& doc) {
  std::vector<std::string> stack;
  std::string root;
  std::size_t p = 0;
  while ((p = doc.find('<', p)) != std::string::npos) {
    const std::size_t e = doc.find('>', p);
    if (e == std::string::npos) {
      ADD_FAILURE() << "unterminated tag at " << p;
      return {};
    }
    const std::string tag = doc.substr(p + 1, e - p - 1);
    p = e + 1;
    if (count(tag, "\"") % 2 != 0) ADD_FAILURE() << "unbalanced quotes in <" << tag << ">";
    if (tag[0] == '?') continue;
    if (tag[0] == '/') {
      if (stack.empty() || stack.back() != tag.substr(1)) {
        ADD_FAILURE() << "mismatched </" << tag.substr(1) << ">";
        return {};
      }
      stack.pop_back();
      continue;
    }
    const std::string name = tag.substr(0, tag.find_first_of(" />"));
    if (stack.empty()) {
      if (!root.empty()) ADD_FAILURE() << "two root elements";
      root = name;
    }
    if (tag.back() != '/') stack.push_back(name);
  }
  EXPECT_TRUE(stack.empty()) << "unclosed <" << (stack.empty() ? "" : stack.back()) << ">";
  return root;
}

/// A PDF file: its header, its end, and one page.
inline void expect_pdf(const std::string& doc) {
  EXPECT_EQ(doc.rfind("%PDF-1.", 0), 0u);
  EXPECT_NE(doc.find("%%EOF"), std::string::npos);
  EXPECT_EQ(count(doc, "/Type /Page\n") + count(doc, "/Type /Page "), 1u);
}

/// Whether the PDF's title starts with `prefix` (ASCII), written as a literal string or as
/// UTF-16 hex (Cairo's choice depends on the characters).
inline bool pdf_title_starts(const std::string& doc, const std::string& prefix) {
  if (doc.find("/Title (" + prefix) != std::string::npos) return true;
  std::string hex = "/Title <FEFF";
  static const char* digits = "0123456789ABCDEF";
  for (unsigned char c : prefix) {
    hex += "00";
    hex += digits[c >> 4];
    hex += digits[c & 15];
  }
  return doc.find(hex) != std::string::npos;
}

}  // namespace isoparam::test
