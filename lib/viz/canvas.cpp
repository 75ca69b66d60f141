// Cairo surfaces for the pictures (detail/canvas.hpp). Raster: an RGB24 image surface,
// converted to 3 bytes per pixel at the end. SVG and PDF: recorded into a string through
// Cairo's stream callback and written once, so a failed write leaves no partial file.
#include "detail/canvas.hpp"

#include <cairo-pdf.h>
#include <cairo-svg.h>

#include <algorithm>
#include <cctype>
#include <new>
#include <stdexcept>
#include <string_view>

#include "isoparam/detail/image_io.hpp"
#include "isoparam/error.hpp"

namespace isoparam {

PictureFormat picture_format(const std::string& path) {
  std::string ext;
  const std::size_t dot = path.rfind('.');
  const std::size_t slash = path.find_last_of("/\\");
  if (dot != std::string::npos && (slash == std::string::npos || dot > slash))
    for (char c : path.substr(dot))
      ext += static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".svg") return PictureFormat::Svg;
  if (ext == ".png") return PictureFormat::Png;
  if (ext == ".pdf") return PictureFormat::Pdf;
  throw InvalidInput("picture '" + path + "': unknown extension; use .svg, .png or .pdf");
}

namespace detail {

namespace {

cairo_status_t append(void* closure, const unsigned char* data, unsigned int length) {
  try {
    static_cast<std::string*>(closure)->append(reinterpret_cast<const char*>(data), length);
  } catch (...) {
    return CAIRO_STATUS_NO_MEMORY;
  }
  return CAIRO_STATUS_SUCCESS;
}

void set_font(cairo_t* cr) {
  cairo_select_font_face(cr, kFontFamily, CAIRO_FONT_SLANT_NORMAL, CAIRO_FONT_WEIGHT_NORMAL);
  // Unhinted outlines and metrics: the same advances on every surface and machine setting.
  cairo_font_options_t* fo = cairo_font_options_create();
  cairo_font_options_set_antialias(fo, CAIRO_ANTIALIAS_GRAY);
  cairo_font_options_set_hint_style(fo, CAIRO_HINT_STYLE_NONE);
  cairo_font_options_set_hint_metrics(fo, CAIRO_HINT_METRICS_OFF);
  cairo_set_font_options(cr, fo);
  cairo_font_options_destroy(fo);
}

}  // namespace

Canvas::Canvas(PictureFormat format, std::uint32_t width, std::uint32_t height, std::string what)
    : format_(format), width_(width), height_(height), what_(std::move(what)) {
  const double w = width, h = height;
  switch (format) {
    case PictureFormat::Png:
      surface_ = cairo_image_surface_create(CAIRO_FORMAT_RGB24, static_cast<int>(width),
                                            static_cast<int>(height));
      break;
    case PictureFormat::Svg:
      surface_ = cairo_svg_surface_create_for_stream(append, &bytes_, w, h);
      cairo_svg_surface_restrict_to_version(surface_, CAIRO_SVG_VERSION_1_1);
      cairo_svg_surface_set_document_unit(surface_, CAIRO_SVG_UNIT_USER);
      break;
    case PictureFormat::Pdf:
      surface_ = cairo_pdf_surface_create_for_stream(append, &bytes_, w, h);
      // No creation date: the same bytes on every run.
      cairo_pdf_surface_set_metadata(surface_, CAIRO_PDF_METADATA_CREATE_DATE, "");
      cairo_pdf_surface_set_metadata(surface_, CAIRO_PDF_METADATA_CREATOR, "isoparam");
      break;
  }
  if (cairo_surface_status(surface_) != CAIRO_STATUS_SUCCESS) {
    cairo_surface_destroy(surface_);
    throw std::bad_alloc();
  }
  cr_ = cairo_create(surface_);
  if (cairo_status(cr_) != CAIRO_STATUS_SUCCESS) {
    cairo_destroy(cr_);
    cairo_surface_destroy(surface_);
    throw std::bad_alloc();
  }
  set_font(cr_);
}

Canvas::~Canvas() {
  cairo_destroy(cr_);
  cairo_surface_destroy(surface_);
}

void Canvas::set_title(const std::string& title) {
  title_ = title;
  if (format_ == PictureFormat::Pdf)
    cairo_pdf_surface_set_metadata(surface_, CAIRO_PDF_METADATA_TITLE,
                                   printable_utf8(title).c_str());
}

void Canvas::set_color(const Rgb& c) const {
  cairo_set_source_rgb(cr_, c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
}

void Canvas::paint(const Rgb& c) const {
  set_color(c);
  cairo_paint(cr_);
}

void Canvas::text(double x, double y, const std::string& s, double size, const Rgb& c, int anchor,
                  bool vertical) const {
  if (s.empty()) return;
  const std::string u = printable_utf8(s);
  cairo_save(cr_);
  cairo_set_font_size(cr_, size);
  cairo_text_extents_t caps, ext;
  cairo_text_extents(cr_, "H", &caps);
  cairo_text_extents(cr_, u.c_str(), &ext);
  const double along = anchor < 0 ? 0.0 : (anchor == 0 ? -0.5 * ext.x_advance : -ext.x_advance);
  cairo_translate(cr_, x, y);
  if (vertical) cairo_rotate(cr_, -0.5 * 3.14159265358979323846);
  cairo_move_to(cr_, along, -0.5 * caps.y_bearing);  // y_bearing = -cap height
  set_color(c);
  cairo_show_text(cr_, u.c_str());
  cairo_new_path(cr_);
  cairo_restore(cr_);
}

void Canvas::check() const {
  cairo_status_t st = cairo_status(cr_);
  if (st == CAIRO_STATUS_SUCCESS) st = cairo_surface_status(surface_);
  if (st == CAIRO_STATUS_NO_MEMORY) throw std::bad_alloc();
  if (st != CAIRO_STATUS_SUCCESS) {
    std::string m = what_;
    m += ": drawing failed: ";
    m += cairo_status_to_string(st);
    throw std::runtime_error(m);
  }
}

RgbImage Canvas::image() const {
  if (format_ != PictureFormat::Png) throw std::logic_error(what_ + ": image() of a vector canvas");
  check();
  cairo_surface_flush(surface_);
  const unsigned char* data = cairo_image_surface_get_data(surface_);
  const auto stride = static_cast<std::size_t>(cairo_image_surface_get_stride(surface_));
  RgbImage img;
  img.width = width_;
  img.height = height_;
  img.pixels.resize(static_cast<std::size_t>(width_) * height_ * 3);
  for (std::uint32_t y = 0; y < height_; ++y) {
    // RGB24: one native-endian 32-bit word per pixel, 0x00RRGGBB.
    const auto* row = reinterpret_cast<const std::uint32_t*>(data + y * stride);
    std::uint8_t* out = img.pixels.data() + static_cast<std::size_t>(y) * width_ * 3;
    for (std::uint32_t x = 0; x < width_; ++x) {
      const std::uint32_t p = row[x];
      out[3 * x] = static_cast<std::uint8_t>(p >> 16);
      out[3 * x + 1] = static_cast<std::uint8_t>(p >> 8);
      out[3 * x + 2] = static_cast<std::uint8_t>(p);
    }
  }
  return img;
}

std::string Canvas::document() {
  if (format_ == PictureFormat::Png)
    throw std::logic_error(what_ + ": document() of a raster canvas");
  check();
  cairo_surface_finish(surface_);
  check();
  std::string out = std::move(bytes_);
  bytes_.clear();
  if (format_ == PictureFormat::Svg) {
    // The page group's id comes from Cairo's process-wide surface counter: fix it.
    const std::string_view key = "<g id=\"surface";
    const std::size_t p = out.find(key);
    if (p != std::string::npos) {
      std::size_t e = p + key.size();
      while (e < out.size() && std::isdigit(static_cast<unsigned char>(out[e]))) ++e;
      std::string fixed(out, 0, p + key.size());
      fixed += '1';
      fixed.append(out, e, std::string::npos);
      out = std::move(fixed);
    }
    if (!title_.empty()) {
      const std::size_t svg = out.find("<svg");
      const std::size_t end = svg == std::string::npos ? svg : out.find(">\n", svg);
      if (end != std::string::npos) {
        std::string t = "<title>";  // appended piecewise: GCC 12 warns falsely on chains
        t += xml_escape(printable_utf8(title_));
        t += "</title>\n";
        out.insert(end + 2, t);
      }
    }
  }
  return out;
}

void Canvas::write(const std::string& path) { write_whole_file(path, document(), what_); }

std::string printable_utf8(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  const auto* b = reinterpret_cast<const unsigned char*>(s.data());
  const std::size_t n = s.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = b[i];
    std::size_t len = 0;
    std::uint32_t cp = 0;
    if (c < 0x80) {
      len = 1;
      cp = c;
    } else if ((c & 0xe0) == 0xc0) {
      len = 2;
      cp = c & 0x1fu;
    } else if ((c & 0xf0) == 0xe0) {
      len = 3;
      cp = c & 0x0fu;
    } else if ((c & 0xf8) == 0xf0) {
      len = 4;
      cp = c & 0x07u;
    }
    bool ok = len > 0 && i + len <= n;
    for (std::size_t k = 1; ok && k < len; ++k) {
      ok = (b[i + k] & 0xc0) == 0x80;
      cp = (cp << 6) | (b[i + k] & 0x3fu);
    }
    // Overlong forms, surrogates and code points past U+10FFFF are not UTF-8.
    static constexpr std::uint32_t kMin[5] = {0, 0, 0x80, 0x800, 0x10000};
    ok = ok && cp >= kMin[len] && cp <= 0x10ffff && !(cp >= 0xd800 && cp <= 0xdfff);
    if (!ok) {
      out += '?';
      ++i;
    } else if (cp < 0x20 || cp == 0x7f) {
      out += '?';
      i += len;
    } else {
      out.append(s, i, len);
      i += len;
    }
  }
  return out;
}

double text_advance(const std::string& s, double size) {
  cairo_surface_t* surface = cairo_image_surface_create(CAIRO_FORMAT_A8, 1, 1);
  cairo_t* cr = cairo_create(surface);
  set_font(cr);
  cairo_set_font_size(cr, size);
  cairo_text_extents_t ext;
  cairo_text_extents(cr, printable_utf8(s).c_str(), &ext);
  cairo_destroy(cr);
  cairo_surface_destroy(surface);
  return ext.x_advance;
}

std::string xml_escape(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

}  // namespace detail
}  // namespace isoparam
