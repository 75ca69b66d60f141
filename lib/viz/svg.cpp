// SVG picture of the parameter domain (render.hpp). The drawing sits in a group whose
// transform maps uv to the picture (y up), so every coordinate in the file is a uv value in
// shortest round-trip form; stroke widths are given in uv units (pixels / scale), which
// every SVG renderer honours. Elements: one <path> for the triangulation's edges, one
// <polygon> per flipped triangle, one <polyline> per network line.
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/render.hpp"
#include "detail/render_util.hpp"

namespace isoparam {

namespace {

std::string hex(const Rgb& c) {
  char buf[8];
  std::snprintf(buf, sizeof buf, "#%02x%02x%02x", c[0], c[1], c[2]);
  return buf;
}

void point(std::string& s, const Vec2& p) {
  s += format_double(p[0]);
  s += ' ';
  s += format_double(p[1]);
}

// Buffered writer that flushes in large chunks and reports the first failure.
class Out {
 public:
  explicit Out(const std::string& path)
      : path_(path), f_(path, std::ios::binary | std::ios::trunc) {
    if (!f_) fail("cannot open for writing");
  }
  std::string& buf() { return buf_; }
  void maybe_flush() {
    if (buf_.size() >= (1u << 20)) flush();
  }
  void flush() {
    f_.write(buf_.data(), static_cast<std::streamsize>(buf_.size()));
    buf_.clear();
    if (!f_) fail("write failed");
  }
  void close() {
    flush();
    f_.close();
    if (!f_) fail("close failed");
    done_ = true;
  }
  ~Out() {
    if (!done_) {
      f_.close();
      std::remove(path_.c_str());
    }
  }

 private:
  [[noreturn]] void fail(const char* what) {
    const int err = errno;
    throw IoError("domain SVG '" + path_ + "': " + what +
                  (err ? std::string(": ") + std::strerror(err) : "") +
                  "; check that the folder exists and is writable");
  }
  std::string path_;
  std::ofstream f_;
  std::string buf_;
  bool done_ = false;
};

}  // namespace

void write_domain_svg(const TriMesh& mesh, std::span<const Vec2> uv, const DomainLines& lines,
                      const std::string& path, const DomainPictureOptions& options) {
  options.validate();
  detail::check_picture_inputs(mesh, uv, lines, "domain SVG '" + path + "'");
  const DomainTransform tf = domain_transform(uv, options);
  const std::vector<std::uint32_t> flipped = detail::flipped_to_mark(mesh, uv, options);
  const std::string size = std::to_string(options.size);
  auto width = [&](double px) { return format_double(px / tf.scale); };

  errno = 0;
  Out out(path);
  std::string& s = out.buf();
  s += "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";
  s += "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"" + size +
       "\" height=\"" + size + "\" viewBox=\"0 0 " + size + " " + size + "\">\n";
  s += "<rect x=\"0\" y=\"0\" width=\"" + size + "\" height=\"" + size + "\" fill=\"" +
       hex(options.background) + "\"/>\n";
  s += "<g transform=\"matrix(" + format_double(tf.scale) + " 0 0 " + format_double(-tf.scale) +
       " " + format_double(tf.offset_x) + " " + format_double(tf.offset_y) +
       ")\" fill=\"none\" stroke-linecap=\"round\" stroke-linejoin=\"round\">\n";

  if (options.draw_triangulation) {
    const auto edges = detail::unique_edges(mesh);
    s += "<path id=\"triangulation\" stroke=\"" + hex(options.triangulation_color) +
         "\" stroke-width=\"" + width(options.triangulation_width) + "\" d=\"";
    for (std::size_t e = 0; e < edges.size(); ++e) {
      s += e == 0 ? "M" : " M";
      point(s, uv[edges[e][0]]);
      s += " L";
      point(s, uv[edges[e][1]]);
      out.maybe_flush();
    }
    s += "\"/>\n";
  }
  if (!flipped.empty()) {
    s += "<g id=\"flipped\" fill=\"" + hex(options.flipped_color) + "\" stroke=\"" +
         hex(options.flipped_color) + "\" stroke-width=\"" + width(1.0) + "\">\n";
    for (std::uint32_t t : flipped) {
      s += "<polygon points=\"";
      for (int c = 0; c < 3; ++c) {
        if (c) s += ' ';
        point(s, uv[mesh.triangles[t][c]]);
      }
      s += "\"/>\n";
      out.maybe_flush();
    }
    s += "</g>\n";
  }
  if (options.draw_lines && !lines.polylines.empty()) {
    s += "<g id=\"network\" stroke-width=\"" + width(options.line_width) + "\">\n";
    const std::string colors[3] = {hex(options.family_colors[0]), hex(options.family_colors[1]),
                                   hex(options.family_colors[2])};
    for (std::size_t p = 0; p < lines.polylines.size(); ++p) {
      const auto& line = lines.polylines[p];
      s += "<polyline stroke=\"" + colors[lines.family[p]] + "\" points=\"";
      for (std::size_t k = 0; k < line.size(); ++k) {
        if (k) s += ' ';
        point(s, uv[line[k]]);
      }
      if (lines.closed[p]) {
        s += ' ';
        point(s, uv[line[0]]);
      }
      s += "\"/>\n";
      out.maybe_flush();
    }
    s += "</g>\n";
  }
  s += "</g>\n</svg>\n";
  out.close();
}

}  // namespace isoparam
