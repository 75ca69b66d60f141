// Wavefront OBJ: writer and reader.
#include <charconv>
#include <cstring>
#include <cmath>
#include <limits>
#include <type_traits>

#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"
#include "format.hpp"
#include "number_text.hpp"

namespace isoparam {

void write_obj(const TriMesh& mesh, const std::string& path, const MeshWriteOptions& opt) {
  detail::validate_for_write(mesh, opt, path);
  detail::MeshOutputFile out(
      path, detail::MeshOutputFile::kDefaultCapacity, opt.progress_hook,
      72 * mesh.num_vertices() + 60 * opt.uv.size() + 40 * mesh.num_triangles());
  out.write("# isoparam mesh: ");
  out.write_uint(mesh.num_vertices());
  out.write(" vertices, ");
  out.write_uint(mesh.num_triangles());
  out.write(" triangles\n");
  using detail::kPutDoubleBytes;
  // The numbers' digits found a run of lines at a time (DoubleRun): the v lines'
  // coordinates and the vt lines' uv are consecutive doubles. `lines(s, v0, v1, x, d)` writes the lines of
  // x[d v0 ..] (d numbers a line after `key`).
  static_assert(sizeof(Vec3) == 3 * sizeof(double) && sizeof(Vec2) == 2 * sizeof(double));
  const auto lines = [](char* s, std::size_t v0, std::size_t v1, const double* x, auto d,
                        const char (&key)[4], int key_len) {
    constexpr int kD = decltype(d)::value;
    const auto line = [&](char* q, const auto& num) {
      std::memcpy(q, key, 4);  // "v " or "vt ", then a byte written over
      q += key_len;
      for (int a = 0; a < kD; ++a) {
        if (a > 0) *q++ = ' ';
        q = num(q, a);
      }
      *q++ = '\n';
      return q;
    };
    constexpr std::size_t kRun = detail::DoubleRun::kMax / kD;  // lines
    detail::DoubleRun run;
    for (std::size_t v = v0; v < v1; v += kRun) {
      const std::size_t count = std::min(kRun, v1 - v);
      const double* y = x + kD * v;
      run.fill(y, kD * count);
      for (std::size_t j = 0; j < count; ++j)
        s = line(s, [&](char* q, int a) { return run.put(q, y[kD * j + a]); });
    }
    return s;
  };
  out.write_ranges(mesh.num_vertices(), 4 + 3 * kPutDoubleBytes,
                   [&](std::size_t v0, std::size_t v1, char* s) {
                     return lines(s, v0, v1, mesh.positions.data()->data(),
                                  std::integral_constant<int, 3>{}, "v  ", 2);
                   });
  out.write_ranges(opt.uv.size(), 4 + 2 * kPutDoubleBytes,
                   [&](std::size_t v0, std::size_t v1, char* s) {
                     return lines(s, v0, v1, opt.uv.data()->data(),
                                  std::integral_constant<int, 2>{}, "vt ", 3);
                   });
  // "f a b c" or "f a/a b/b c/c", each index's text converted once (IndexText).
  const detail::IndexText index(mesh.num_vertices(), 1);
  out.write_ranges(mesh.num_triangles(), 8 + 6 * detail::kPutIntBytes,
                   [&](std::size_t f0, std::size_t f1, char* s) {
                     return index.put_faces(s, mesh.triangles.data() + f0, f1 - f0, 'f', !opt.uv.empty());
                   });
  out.finish();
}

namespace detail {

namespace {

constexpr std::uint32_t kNoVt = std::numeric_limits<std::uint32_t>::max();

class ObjParser {
 public:
  ObjParser(const std::string& path, std::string_view data)
      : path_(path), p_(data.data()), end_(data.data() + data.size()) {}

  MeshWithUv parse() {
    MeshWithUv out;
    std::vector<std::uint32_t> corner_vt;  // per triangle corner, kNoVt if none
    std::vector<std::int64_t> face_v, face_vt;
    std::uint64_t max_v = 0, max_vt = 0;  // largest positive (1-based) reference
    std::size_t max_v_line = 0, max_vt_line = 0;
    while (p_ < end_) {
      ++line_;
      line_end_ = p_;
      while (line_end_ < end_ && *line_end_ != '\n') ++line_end_;
      const char* next = line_end_ < end_ ? line_end_ + 1 : end_;
      if (line_end_ > p_ && line_end_[-1] == '\r') --line_end_;
      skip_space();
      const std::string_view key = word();
      if (key == "v") {
        Vec3 v;
        for (int a = 0; a < 3; ++a) v[a] = number("vertex coordinate");
        for (int a = 0; a < 3; ++a)
          if (!std::isfinite(v[a])) fail("vertex coordinate is not finite");
        if (out.mesh.positions.size() >= 0xfffffffeu) fail("more than 2^32 - 2 vertices");
        out.mesh.positions.push_back(v);
      } else if (key == "vt") {
        Vec2 t{0.0, 0.0};
        t[0] = number("texture coordinate");
        skip_space();
        if (p_ < line_end_) t[1] = number("texture coordinate");
        if (!std::isfinite(t[0]) || !std::isfinite(t[1])) fail("texture coordinate is not finite");
        vt_.push_back(t);
      } else if (key == "f") {
        face_v.clear();
        face_vt.clear();
        const auto nv = static_cast<std::int64_t>(out.mesh.positions.size());
        const auto nvt = static_cast<std::int64_t>(vt_.size());
        for (;;) {
          skip_space();
          if (p_ >= line_end_) break;
          const std::int64_t v = index(nv, "vertex");
          std::int64_t t = -1;
          if (p_ < line_end_ && *p_ == '/') {
            ++p_;
            if (p_ < line_end_ && *p_ != '/') t = index(nvt, "texture coordinate");
            if (p_ < line_end_ && *p_ == '/') {
              ++p_;
              index(std::numeric_limits<std::int64_t>::max(), "normal");  // checked, unused
            }
          }
          if (p_ < line_end_ && *p_ != ' ' && *p_ != '\t')
            fail("cannot parse face corner (expected a, a/b, a/b/c or a//c)");
          if (v >= nv && std::uint64_t(v + 1) > max_v) {
            max_v = std::uint64_t(v + 1);
            max_v_line = line_;
          }
          if (t >= nvt && std::uint64_t(t + 1) > max_vt) {
            max_vt = std::uint64_t(t + 1);
            max_vt_line = line_;
          }
          face_v.push_back(v);
          face_vt.push_back(t);
        }
        if (face_v.size() < 3)
          fail("face has " + std::to_string(face_v.size()) + " vertices; at least 3 are needed");
        for (std::size_t c = 1; c + 1 < face_v.size(); ++c) {
          const std::size_t fan[3] = {0, c, c + 1};
          Triangle tri;
          for (int q = 0; q < 3; ++q) {
            tri[q] = static_cast<std::uint32_t>(face_v[fan[q]]);
            corner_vt.push_back(face_vt[fan[q]] < 0 ? kNoVt
                                                    : static_cast<std::uint32_t>(face_vt[fan[q]]));
          }
          out.mesh.triangles.push_back(tri);
        }
      }
      // Everything else (vn, o, g, s, usemtl, mtllib, l, p, comments, ...) is ignored.
      p_ = next;
    }
    const std::size_t nv = out.mesh.positions.size();
    if (max_v > nv)
      throw InvalidInput(path_ + ":" + std::to_string(max_v_line) + ": face refers to vertex " +
                         std::to_string(max_v) + " but the file has " + std::to_string(nv) +
                         " vertices");
    if (max_vt > vt_.size())
      throw InvalidInput(path_ + ":" + std::to_string(max_vt_line) +
                         ": face refers to texture coordinate " + std::to_string(max_vt) +
                         " but the file has " + std::to_string(vt_.size()));
    out.uv = per_vertex_uv(out.mesh, corner_vt);
    return out;
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    throw InvalidInput(path_ + ":" + std::to_string(line_) + ": " + what);
  }
  void skip_space() {
    while (p_ < line_end_ && (*p_ == ' ' || *p_ == '\t')) ++p_;
  }
  std::string_view word() {
    const char* s = p_;
    while (p_ < line_end_ && *p_ != ' ' && *p_ != '\t') ++p_;
    return {s, static_cast<std::size_t>(p_ - s)};
  }
  double number(const char* what) {
    skip_space();
    if (p_ >= line_end_) fail(std::string("missing ") + what);
    const char* s = p_;
    if (*s == '+') ++s;
    double x = 0.0;
    const auto r = std::from_chars(s, line_end_, x);
    if (r.ec == std::errc::result_out_of_range) fail(std::string(what) + " out of range");
    if (r.ec != std::errc() || (r.ptr < line_end_ && *r.ptr != ' ' && *r.ptr != '\t'))
      fail(std::string("cannot parse ") + what + " '" + std::string(word_at(p_)) + "'");
    p_ = r.ptr;
    return x;
  }
  std::string_view word_at(const char* s) const {
    const char* e = s;
    while (e < line_end_ && *e != ' ' && *e != '\t' && e - s < 40) ++e;
    return {s, static_cast<std::size_t>(e - s)};
  }
  // A 1-based or negative (relative to `count` defined so far) reference; 0-based result.
  std::int64_t index(std::int64_t count, const char* what) {
    std::int64_t i = 0;
    const auto r = std::from_chars(p_, line_end_, i);
    if (r.ec != std::errc())
      fail(std::string("cannot parse ") + what + " index '" + std::string(word_at(p_)) + "'");
    p_ = r.ptr;
    if (i == 0) fail(std::string(what) + " index 0 is invalid (OBJ indices start at 1)");
    if (i < 0) {
      if (-i > count)
        fail(std::string("relative ") + what + " index " + std::to_string(i) +
             " reaches before the first one (" + std::to_string(count) + " defined so far)");
      return count + i;
    }
    if (i > 0xfffffffeLL) fail(std::string(what) + " index " + std::to_string(i) + " is too large");
    return i - 1;
  }

  // uv per vertex when the file's texture coordinates can be read that way (see header).
  std::vector<Vec2> per_vertex_uv(const TriMesh& mesh,
                                  const std::vector<std::uint32_t>& corner_vt) const {
    const std::size_t nv = mesh.num_vertices();
    bool any_ref = false, identity = true, consistent = true;
    std::vector<std::uint32_t> map(nv, kNoVt);
    for (std::size_t q = 0; q < corner_vt.size(); ++q) {
      const std::uint32_t t = corner_vt[q];
      if (t == kNoVt) continue;
      any_ref = true;
      const std::uint32_t v = mesh.triangles[q / 3][q % 3];
      if (t != v) identity = false;
      if (map[v] == kNoVt)
        map[v] = t;
      else if (map[v] != t)
        consistent = false;
    }
    if (vt_.size() == nv && nv > 0 && (!any_ref || identity)) return vt_;
    if (!any_ref || !consistent) return {};
    std::vector<Vec2> uv(nv);
    for (std::size_t v = 0; v < nv; ++v) {
      if (map[v] == kNoVt) return {};
      uv[v] = vt_[map[v]];
    }
    return uv;
  }

  const std::string& path_;
  const char* p_;
  const char* end_;
  const char* line_end_ = nullptr;
  std::size_t line_ = 0;
  std::vector<Vec2> vt_;
};

}  // namespace

MeshWithUv read_obj(const std::string& path) {
  const MeshInputFile file(path);
  return ObjParser(path, file.bytes()).parse();
}

}  // namespace detail
}  // namespace isoparam
