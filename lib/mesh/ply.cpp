// Stanford PLY: writer (binary little endian or ascii) and reader (all three formats).
#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>

#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"
#include "format.hpp"
#include "number_text.hpp"

namespace isoparam {

std::string ply_header(std::uint64_t vertices, std::uint64_t triangles, bool tags, bool uv,
                       bool binary) {
  std::string h = "ply\n";
  h += binary ? "format binary_little_endian 1.0\n" : "format ascii 1.0\n";
  h += "comment written by isoparam\nelement vertex " + std::to_string(vertices);
  h += "\nproperty double x\nproperty double y\nproperty double z\n";
  if (tags) h += "property int i\nproperty int j\nproperty int k\nproperty uchar kind\n";
  if (uv) h += "property double u\nproperty double v\n";
  h += "element face " + std::to_string(triangles);
  h += "\nproperty list uchar uint vertex_indices\nend_header\n";
  return h;
}

char* store_ply_vertex(char* s, const Vec3& p, const VertexTag* tag, const Vec2* uv) {
  using F = detail::MeshOutputFile;
  F::store_le(s, p[0]);
  F::store_le(s + 8, p[1]);
  F::store_le(s + 16, p[2]);
  s += 24;
  if (tag) {
    F::store_le(s, tag->i());
    F::store_le(s + 4, tag->j());
    F::store_le(s + 8, tag->k());
    s[12] = static_cast<char>(tag->kind());
    s += 13;
  }
  if (uv) {
    F::store_le(s, (*uv)[0]);
    F::store_le(s + 8, (*uv)[1]);
    s += 16;
  }
  return s;
}

char* store_ply_triangle(char* s, const Triangle& tri) {
  using F = detail::MeshOutputFile;
  s[0] = 3;
  F::store_le(s + 1, tri[0]);
  F::store_le(s + 5, tri[1]);
  F::store_le(s + 9, tri[2]);
  return s + 13;
}

void write_ply(const TriMesh& mesh, const std::string& path, const MeshWriteOptions& opt) {
  detail::validate_for_write(mesh, opt, path);
  detail::MeshOutputFile out(
      path, detail::MeshOutputFile::kDefaultCapacity, opt.progress_hook,
      (opt.binary ? 40 : 96) * mesh.num_vertices() + 40 * mesh.num_triangles());
  out.write(ply_header(mesh.num_vertices(), mesh.num_triangles(), !opt.tags.empty(),
                       !opt.uv.empty(), opt.binary));
  const std::size_t nv = mesh.num_vertices();
  const bool tags = !opt.tags.empty(), uv = !opt.uv.empty();
  if (opt.binary) {
    // Fixed-size records, formatted in parallel chunks and written in order (write_items):
    // the bytes of the serial loop, for any thread count.
    const std::size_t rec = ply_vertex_record_bytes(tags, uv);
    out.write_items(nv, rec, [&](std::size_t v, char* s) {
      return store_ply_vertex(s, mesh.positions[v], tags ? &opt.tags[v] : nullptr,
                              uv ? &opt.uv[v] : nullptr);
    });
    out.write_items(mesh.num_triangles(), kPlyTriangleRecordBytes, [&](std::size_t f, char* s) {
      return store_ply_triangle(s, mesh.triangles[f]);
    });
  } else {
    using detail::kPutDoubleBytes;
    using detail::kPutIntBytes;
    constexpr std::size_t kLine = 5 * kPutDoubleBytes + 4 * kPutIntBytes + 8;
    // One vertex's line; num(s, a) writes its number a (0-2 the position, 3-4 the uv).
    const auto line = [&](char* s, std::size_t v, const auto& num) {
      s = num(s, 0);
      *s++ = ' ';
      s = num(s, 1);
      *s++ = ' ';
      s = num(s, 2);
      if (tags) {
        static_assert(kMaxTagIndex < 100000000);
        // i, j, k in [0, kMaxTagIndex] (< 10^8: one word each, i and j from one ascii16),
        // the kind one digit.
        const VertexTag& t = opt.tags[v];
        const auto i = static_cast<std::uint32_t>(t.i()), j = static_cast<std::uint32_t>(t.j()),
                   k = static_cast<std::uint32_t>(t.k());
        if (i < 10000 && j < 10000 && k < 10000) {  // lattices up to 10^4 a side: one load each
          for (const std::uint32_t n : {i, j, k}) {
            *s = ' ';
            s = detail::put_small_uint(s + 1, n);
          }
        } else {
          const detail::Words ij = detail::ascii16(i, j);
          for (const detail::DigitWord d :
               {detail::strip_zeros(ij.hi, i), detail::strip_zeros(ij.lo, j), detail::digit_word(k)}) {
            *s = ' ';
            detail::store_word(s + 1, d.word);
            s += d.len + 1;
          }
        }
        s[0] = ' ';
        s[1] = static_cast<char>('0' + static_cast<int>(t.kind()));
        s += 2;
      }
      if (uv) {
        *s++ = ' ';
        s = num(s, 3);
        *s++ = ' ';
        s = num(s, 4);
      }
      *s++ = '\n';
      return s;
    };
    static_assert(sizeof(Vec3) == 3 * sizeof(double) && sizeof(Vec2) == 2 * sizeof(double));
    out.write_ranges(nv, kLine, [&](std::size_t v0, std::size_t v1, char* s) {
      // The numbers' digits found a run of lines at a time (DoubleRun): the lines'
      // positions and their uv are consecutive doubles.
      constexpr std::size_t kRun = detail::DoubleRun::kMax / 3;
      detail::DoubleRun xyz, uvs;
      for (std::size_t v = v0; v < v1; v += kRun) {
        const std::size_t lines = std::min(kRun, v1 - v);
        const double* p = mesh.positions[v].data();
        xyz.fill(p, 3 * lines);
        if (uv) uvs.fill(opt.uv[v].data(), 2 * lines);
        for (std::size_t j = 0; j < lines; ++j)
          s = line(s, v + j, [&](char* q, int a) {
            return a < 3 ? xyz.put(q, p[3 * j + a]) : uvs.put(q, opt.uv[v + j][a - 3]);
          });
      }
      return s;
    });
    const detail::IndexText index(nv, 0);  // each index's text converted once
    out.write_ranges(mesh.num_triangles(), 8 + 6 * kPutIntBytes,
                     [&](std::size_t f0, std::size_t f1, char* s) {
                       return index.put_faces(s, mesh.triangles.data() + f0, f1 - f0, '3', false);
                     });
  }
  out.finish();
}

namespace detail {

namespace {

enum class PlyType : std::uint8_t { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

bool parse_type(std::string_view s, PlyType& t) {
  static constexpr struct {
    std::string_view name;
    PlyType type;
  } kNames[] = {
      {"char", PlyType::Int8},      {"int8", PlyType::Int8},       {"uchar", PlyType::UInt8},
      {"uint8", PlyType::UInt8},    {"short", PlyType::Int16},     {"int16", PlyType::Int16},
      {"ushort", PlyType::UInt16},  {"uint16", PlyType::UInt16},   {"int", PlyType::Int32},
      {"int32", PlyType::Int32},    {"uint", PlyType::UInt32},     {"uint32", PlyType::UInt32},
      {"float", PlyType::Float32},  {"float32", PlyType::Float32}, {"double", PlyType::Float64},
      {"float64", PlyType::Float64}};
  for (const auto& n : kNames)
    if (n.name == s) {
      t = n.type;
      return true;
    }
  return false;
}

std::size_t type_size(PlyType t) {
  switch (t) {
    case PlyType::Int8:
    case PlyType::UInt8:
      return 1;
    case PlyType::Int16:
    case PlyType::UInt16:
      return 2;
    case PlyType::Int32:
    case PlyType::UInt32:
    case PlyType::Float32:
      return 4;
    case PlyType::Float64:
      return 8;
  }
  return 0;
}

bool is_integer(PlyType t) { return t != PlyType::Float32 && t != PlyType::Float64; }

// What a vertex property means to us.
enum class Role : std::uint8_t { None, X, Y, Z, U, V, I, J, K, Kind, FaceList };

struct Property {
  std::string name;
  PlyType type = PlyType::Float64;
  bool list = false;
  PlyType count_type = PlyType::UInt8;
  Role role = Role::None;
};

struct Element {
  std::string name;
  std::uint64_t count = 0;
  std::vector<Property> props;
};

enum class Format { Ascii, BinaryLittle, BinaryBig };

struct Header {
  Format format = Format::Ascii;
  std::vector<Element> elements;
  std::size_t data_offset = 0;
  std::size_t lines = 0;  // header lines (ascii data line numbers continue from here)
};

std::vector<std::string_view> split_words(std::string_view line) {
  std::vector<std::string_view> w;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
    const std::size_t s = i;
    while (i < line.size() && line[i] != ' ' && line[i] != '\t') ++i;
    if (i > s) w.push_back(line.substr(s, i - s));
  }
  return w;
}

Header parse_header(const std::string& path, std::string_view data) {
  Header h;
  std::size_t pos = 0, line_no = 0;
  auto fail = [&](const std::string& what) -> void {
    throw InvalidInput(path + ":" + std::to_string(line_no) + ": " + what);
  };
  bool have_format = false;
  for (;;) {
    if (pos >= data.size()) {
      ++line_no;
      fail("the PLY header has no end_header line");
    }
    std::size_t e = pos;
    while (e < data.size() && data[e] != '\n') ++e;
    std::string_view line(data.data() + pos, e - pos);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos = e < data.size() ? e + 1 : e;
    ++line_no;
    if (line_no == 1) {
      if (line != "ply") {
        ++line_no;
        throw InvalidInput(path + ": not a PLY file (the first line is not 'ply')");
      }
      continue;
    }
    const auto w = split_words(line);
    if (w.empty()) continue;
    if (w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") break;
    if (w[0] == "format") {
      if (w.size() != 3)
        fail("expected 'format <ascii|binary_little_endian|binary_big_endian> 1.0'");
      if (w[1] == "ascii")
        h.format = Format::Ascii;
      else if (w[1] == "binary_little_endian")
        h.format = Format::BinaryLittle;
      else if (w[1] == "binary_big_endian")
        h.format = Format::BinaryBig;
      else
        fail("unknown PLY format '" + std::string(w[1]) + "'");
      have_format = true;
    } else if (w[0] == "element") {
      if (w.size() != 3) fail("expected 'element <name> <count>'");
      Element el;
      el.name = std::string(w[1]);
      const auto r = std::from_chars(w[2].data(), w[2].data() + w[2].size(), el.count);
      if (r.ec != std::errc() || r.ptr != w[2].data() + w[2].size())
        fail("cannot parse the count of element '" + el.name + "'");
      h.elements.push_back(std::move(el));
    } else if (w[0] == "property") {
      if (h.elements.empty()) fail("property before any element");
      Property p;
      if (w.size() == 5 && w[1] == "list") {
        p.list = true;
        if (!parse_type(w[2], p.count_type) || !is_integer(p.count_type))
          fail("list count type '" + std::string(w[2]) + "' is not an integer type");
        if (!parse_type(w[3], p.type)) fail("unknown property type '" + std::string(w[3]) + "'");
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        if (!parse_type(w[1], p.type)) fail("unknown property type '" + std::string(w[1]) + "'");
        p.name = std::string(w[2]);
      } else {
        fail("expected 'property <type> <name>' or 'property list <count type> <type> <name>'");
      }
      h.elements.back().props.push_back(std::move(p));
    } else {
      fail("unknown header keyword '" + std::string(w[0]) + "'");
    }
  }
  if (!have_format) throw InvalidInput(path + ": the PLY header has no format line");
  h.data_offset = pos;
  h.lines = line_no;
  return h;
}

// Reads the values of the data section, binary or ascii, with positions for messages.
class BinaryInput {
 public:
  static constexpr bool kBinary = true;
  BinaryInput(const std::string& path, std::string_view data, std::size_t offset, bool big)
      : path_(path),
        base_(data.data()),
        p_(data.data() + offset),
        end_(data.data() + data.size()),
        big_(big) {}
  double real(PlyType t) { return get<double>(t); }
  std::int64_t integer(PlyType t) { return get<std::int64_t>(t); }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }
  void skip(std::size_t n) {
    if (remaining() < n) truncated();
    p_ += n;
  }
  std::string where() const { return "byte offset " + std::to_string(p_ - base_); }
  // Direct access for the fast paths (records in the machine's byte order).
  bool native_order() const { return big_ == (std::endian::native == std::endian::big); }
  const char* pos() const { return p_; }
  const char* end() const { return end_; }
  void seek(const char* p) { p_ = p; }
  [[noreturn]] void truncated_here() const { truncated(); }
  [[noreturn]] void fail(const std::string& what) const {
    throw InvalidInput(path_ + ": " + where() + ": " + what);
  }
  const char* context = "";
  std::uint64_t item = 0;

 private:
  [[noreturn]] void truncated() const {
    fail(std::string("the file ends inside element '") + context + "' (item " +
         std::to_string(item) + "); it is truncated");
  }
  template <class T>
  T load() {
    if (remaining() < sizeof(T)) truncated();
    char b[sizeof(T)];
    std::memcpy(b, p_, sizeof(T));
    p_ += sizeof(T);
    const bool swap = big_ != (std::endian::native == std::endian::big);
    if (swap) std::reverse(b, b + sizeof(T));
    T x;
    std::memcpy(&x, b, sizeof(T));
    return x;
  }
  template <class R>
  R get(PlyType t) {
    switch (t) {
      case PlyType::Int8:
        return static_cast<R>(load<std::int8_t>());
      case PlyType::UInt8:
        return static_cast<R>(load<std::uint8_t>());
      case PlyType::Int16:
        return static_cast<R>(load<std::int16_t>());
      case PlyType::UInt16:
        return static_cast<R>(load<std::uint16_t>());
      case PlyType::Int32:
        return static_cast<R>(load<std::int32_t>());
      case PlyType::UInt32:
        return static_cast<R>(load<std::uint32_t>());
      case PlyType::Float32: {
        const float x = load<float>();
        if constexpr (std::is_integral_v<R>) {
          if (!(std::isfinite(x) && x == std::trunc(x) && std::fabs(x) < 9e15f))
            fail("a float value where an integer is needed");
        }
        return static_cast<R>(x);
      }
      case PlyType::Float64: {
        const double x = load<double>();
        if constexpr (std::is_integral_v<R>) {
          if (!(std::isfinite(x) && x == std::trunc(x) && std::fabs(x) < 9e15))
            fail("a double value where an integer is needed");
        }
        return static_cast<R>(x);
      }
    }
    return R{};
  }

  const std::string& path_;
  const char* base_;
  const char* p_;
  const char* end_;
  bool big_;
};

class AsciiInput {
 public:
  static constexpr bool kBinary = false;
  AsciiInput(const std::string& path, std::string_view data, std::size_t offset, std::size_t line)
      : path_(path), p_(data.data() + offset), end_(data.data() + data.size()), line_(line + 1) {}
  double real(PlyType t) {
    const std::string_view tok = token();
    if (is_integer(t)) return static_cast<double>(parse_int(tok));
    double x = 0.0;
    const char* s = tok.data() + (!tok.empty() && tok[0] == '+' ? 1 : 0);
    const auto r = std::from_chars(s, tok.data() + tok.size(), x);
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size())
      fail("cannot parse number '" + std::string(tok.substr(0, 40)) + "'");
    return x;
  }
  std::int64_t integer(PlyType t) {
    const std::string_view tok = token();
    if (!is_integer(t)) {
      double x = 0.0;
      const auto r = std::from_chars(tok.data(), tok.data() + tok.size(), x);
      if (r.ec != std::errc() || r.ptr != tok.data() + tok.size() || !std::isfinite(x) ||
          x != std::trunc(x) || std::fabs(x) >= 9e15)
        fail("expected an integer, found '" + std::string(tok.substr(0, 40)) + "'");
      return static_cast<std::int64_t>(x);
    }
    return parse_int(tok);
  }
  std::size_t remaining() const { return static_cast<std::size_t>(end_ - p_); }
  std::string where() const { return "line " + std::to_string(line_); }
  [[noreturn]] void fail(const std::string& what) const {
    throw InvalidInput(path_ + ":" + std::to_string(line_) + ": " + what);
  }
  const char* context = "";
  std::uint64_t item = 0;

 private:
  std::int64_t parse_int(std::string_view tok) const {
    std::int64_t x = 0;
    const char* s = tok.data() + (!tok.empty() && tok[0] == '+' ? 1 : 0);
    const auto r = std::from_chars(s, tok.data() + tok.size(), x);
    if (r.ec != std::errc() || r.ptr != tok.data() + tok.size())
      fail("expected an integer, found '" + std::string(tok.substr(0, 40)) + "'");
    return x;
  }
  std::string_view token() {
    while (p_ < end_ && (*p_ == ' ' || *p_ == '\t' || *p_ == '\n' || *p_ == '\r')) {
      if (*p_ == '\n') ++line_;
      ++p_;
    }
    if (p_ >= end_)
      fail(std::string("the file ends inside element '") + context + "' (item " +
           std::to_string(item) + "); it is truncated");
    const char* s = p_;
    while (p_ < end_ && *p_ != ' ' && *p_ != '\t' && *p_ != '\n' && *p_ != '\r') ++p_;
    return {s, static_cast<std::size_t>(p_ - s)};
  }

  const std::string& path_;
  const char* p_;
  const char* end_;
  std::size_t line_;
};

// A value stored in the machine's byte order at p.
double load_native(const char* p, PlyType t) {
  auto get = [p](auto x) {
    std::memcpy(&x, p, sizeof x);
    return static_cast<double>(x);
  };
  switch (t) {
    case PlyType::Int8:
      return get(std::int8_t{});
    case PlyType::UInt8:
      return get(std::uint8_t{});
    case PlyType::Int16:
      return get(std::int16_t{});
    case PlyType::UInt16:
      return get(std::uint16_t{});
    case PlyType::Int32:
      return get(std::int32_t{});
    case PlyType::UInt32:
      return get(std::uint32_t{});
    case PlyType::Float32:
      return get(float{});
    case PlyType::Float64:
      return get(double{});
  }
  return 0.0;
}

template <class In>
void read_body(In& in, Header& h, MeshWithUv& out, const std::string& path) {
  std::uint64_t nv = 0;
  bool have_vertex = false;
  for (const Element& el : h.elements)
    if (el.name == "vertex") {
      nv = el.count;
      have_vertex = true;
    }
  if (!have_vertex) throw InvalidInput(path + ": the PLY file has no vertex element");
  if (nv >= 0xffffffffu)
    throw InvalidInput(path + ": " + std::to_string(nv) +
                       " vertices; at most 2^32 - 2 are supported");

  for (Element& el : h.elements) {
    in.context = el.name.c_str();
    // Smallest bytes per item (binary) or tokens per item (ascii): bounds what a header
    // may promise against what the file holds, before anything is allocated.
    if (el.props.empty() && el.name != "vertex") continue;  // nothing to read
    std::size_t min_item = 0;
    for (const Property& p : el.props)
      min_item += !In::kBinary ? 1 : p.list ? type_size(p.count_type) : type_size(p.type);
    if (min_item > 0 && el.count > (in.remaining() + 1) / min_item)
      in.fail("element '" + el.name + "' declares " + std::to_string(el.count) +
              " items but only " + std::to_string(in.remaining()) +
              " bytes follow; the file is truncated");

    if (el.name == "vertex") {
      bool has[11] = {};
      for (Property& p : el.props) {
        if (p.list) continue;
        const std::string& n = p.name;
        Role r = Role::None;
        if (n == "x")
          r = Role::X;
        else if (n == "y")
          r = Role::Y;
        else if (n == "z")
          r = Role::Z;
        else if (n == "u" || n == "s" || n == "texture_u")
          r = Role::U;
        else if (n == "v" || n == "t" || n == "texture_v")
          r = Role::V;
        else if (n == "i")
          r = Role::I;
        else if (n == "j")
          r = Role::J;
        else if (n == "k")
          r = Role::K;
        else if (n == "kind")
          r = Role::Kind;
        if (r != Role::None && has[static_cast<int>(r)]) r = Role::None;  // first one wins
        p.role = r;
        has[static_cast<int>(r)] = true;
      }
      if (!has[static_cast<int>(Role::X)] || !has[static_cast<int>(Role::Y)] ||
          !has[static_cast<int>(Role::Z)])
        throw InvalidInput(path + ": the vertex element lacks an x, y or z property");
      const bool uv = has[static_cast<int>(Role::U)] && has[static_cast<int>(Role::V)];
      const bool tags = has[static_cast<int>(Role::I)] && has[static_cast<int>(Role::J)] &&
                        has[static_cast<int>(Role::K)] && has[static_cast<int>(Role::Kind)];
      const auto n = static_cast<std::size_t>(el.count);
      // Appended, not resized: no pass that zeroes the arrays first.
      out.mesh.positions.reserve(n);
      if (uv) out.uv.reserve(n);
      if (tags) out.tags.reserve(n);
      // One property value of vertex v, by role.
      // The tag is gathered as i, j, k, kind and made a VertexTag once its values are checked.
      using TagValues = std::array<std::int64_t, 4>;
      auto apply = [&](Role r, double x, Vec3& pos, Vec2& tex, TagValues& t, std::size_t v) {
        switch (r) {
          case Role::X:
            pos[0] = x;
            break;
          case Role::Y:
            pos[1] = x;
            break;
          case Role::Z:
            pos[2] = x;
            break;
          case Role::U:
            tex[0] = x;
            break;
          case Role::V:
            tex[1] = x;
            break;
          case Role::I:
          case Role::J:
          case Role::K:
          case Role::Kind: {
            if (!tags) break;
            if (!(x == std::trunc(x)))
              in.fail("vertex " + std::to_string(v) + ": tag value is not an integer");
            if (r == Role::Kind) {
              if (x < 0 || x > 3)
                in.fail("vertex " + std::to_string(v) + ": kind " + format_double(x) +
                        " is not 0..3");
              t[3] = static_cast<std::int64_t>(x);
            } else {
              // A VertexTag holds lattice indices 0..kMaxTagIndex (20 bits per axis).
              if (!(x >= 0 && x <= static_cast<double>(kMaxTagIndex)))
                in.fail("vertex " + std::to_string(v) + ": lattice index " + format_double(x) +
                        " is outside 0.." + std::to_string(kMaxTagIndex) +
                        ", the range a vertex tag holds");
              t[r == Role::I ? 0 : r == Role::J ? 1 : 2] = static_cast<std::int64_t>(x);
            }
            break;
          }
          default:
            break;
        }
      };
      auto finish_vertex = [&](const Vec3& pos, const Vec2& tex, const TagValues& t,
                               std::size_t v) {
        if (!std::isfinite(pos[0]) || !std::isfinite(pos[1]) || !std::isfinite(pos[2]))
          in.fail("vertex " + std::to_string(v) + " has a non-finite coordinate");
        if (uv && (!std::isfinite(tex[0]) || !std::isfinite(tex[1])))
          in.fail("vertex " + std::to_string(v) + " has a non-finite u or v");
        out.mesh.positions.push_back(pos);
        if (uv) out.uv.push_back(tex);
        if (tags) out.tags.push_back(VertexTag{t[0], t[1], t[2], static_cast<VertexKind>(t[3])});
      };
      bool done = false;
      if constexpr (In::kBinary) {
        // Fixed-size records in the machine's byte order: read them in place.
        const bool fixed = std::none_of(el.props.begin(), el.props.end(),
                                        [](const Property& p) { return p.list; });
        if (fixed && in.native_order()) {
          std::size_t rec = 0;
          std::vector<std::size_t> off;
          for (const Property& p : el.props) {
            off.push_back(rec);
            rec += type_size(p.type);
          }
          const char* base = in.pos();
          if (static_cast<std::size_t>(in.end() - base) / rec < n) in.truncated_here();
          for (std::size_t v = 0; v < n; ++v) {
            const char* r = base + v * rec;
            in.seek(r);
            in.item = v;
            Vec3 pos{0.0, 0.0, 0.0};
            Vec2 tex{0.0, 0.0};
            TagValues t{};
            for (std::size_t q = 0; q < el.props.size(); ++q)
              if (el.props[q].role != Role::None)
                apply(el.props[q].role, load_native(r + off[q], el.props[q].type), pos, tex, t, v);
            finish_vertex(pos, tex, t, v);
          }
          in.seek(base + n * rec);
          done = true;
        }
      }
      for (std::size_t v = 0; v < n && !done; ++v) {
        in.item = v;
        Vec3 pos{0.0, 0.0, 0.0};
        Vec2 tex{0.0, 0.0};
        TagValues t{};
        for (const Property& p : el.props) {
          if (p.list) {
            const std::int64_t c = in.integer(p.count_type);
            if (c < 0) in.fail("negative list length");
            for (std::int64_t q = 0; q < c; ++q) in.real(p.type);
            continue;
          }
          const double x = in.real(p.type);
          apply(p.role, x, pos, tex, t, v);
        }
        finish_vertex(pos, tex, t, v);
      }
    } else if (el.name == "face") {
      int list_prop = -1;
      for (std::size_t q = 0; q < el.props.size(); ++q)
        if (el.props[q].list &&
            (el.props[q].name == "vertex_indices" || el.props[q].name == "vertex_index") &&
            list_prop < 0)
          list_prop = static_cast<int>(q);
      if (list_prop < 0)
        throw InvalidInput(path + ": the face element has no 'vertex_indices' list property");
      if (!is_integer(el.props[static_cast<std::size_t>(list_prop)].type))
        throw InvalidInput(path + ": face vertex indices must have an integer type");
      const auto n = static_cast<std::size_t>(el.count);
      out.mesh.triangles.reserve(n);
      const Property& lp = el.props[static_cast<std::size_t>(list_prop)];
      bool done = false;
      if constexpr (In::kBinary) {
        // The common layout (only a uchar-counted list of 32-bit indices), read in place.
        if (el.props.size() == 1 && in.native_order() && lp.count_type == PlyType::UInt8 &&
            (lp.type == PlyType::Int32 || lp.type == PlyType::UInt32)) {
          const char* p = in.pos();
          const char* const end = in.end();
          const bool is_signed = lp.type == PlyType::Int32;
          std::uint32_t idx[256];
          for (std::size_t f = 0; f < n; ++f) {
            in.item = f;
            in.seek(p);
            if (p >= end) in.truncated_here();
            const auto c = static_cast<std::uint8_t>(*p);
            if (static_cast<std::size_t>(end - p - 1) < 4 * std::size_t{c}) in.truncated_here();
            if (c < 3)
              in.fail("face " + std::to_string(f) + " has " + std::to_string(c) +
                      " vertices; at least 3 are needed");
            std::memcpy(idx, p + 1, 4 * std::size_t{c});
            for (std::uint32_t i = 0; i < c; ++i) {
              const std::int64_t x = is_signed ? std::int64_t{static_cast<std::int32_t>(idx[i])}
                                               : std::int64_t{idx[i]};
              if (x < 0 || static_cast<std::uint64_t>(x) >= nv)
                in.fail("face " + std::to_string(f) + " refers to vertex " + std::to_string(x) +
                        " but there are " + std::to_string(nv) + " vertices");
            }
            for (std::uint32_t i = 1; i + 1 < c; ++i)
              out.mesh.triangles.push_back({idx[0], idx[i], idx[i + 1]});
            p += 1 + 4 * std::size_t{c};
          }
          in.seek(p);
          done = true;
        }
      }
      std::vector<std::uint32_t> poly;
      for (std::size_t f = 0; f < n && !done; ++f) {
        in.item = f;
        for (std::size_t q = 0; q < el.props.size(); ++q) {
          const Property& p = el.props[q];
          if (!p.list) {
            in.real(p.type);
            continue;
          }
          const std::int64_t c = in.integer(p.count_type);
          if (c < 0) in.fail("face " + std::to_string(f) + ": negative list length");
          if (static_cast<int>(q) != list_prop) {
            for (std::int64_t i = 0; i < c; ++i) in.real(p.type);
            continue;
          }
          if (c < 3)
            in.fail("face " + std::to_string(f) + " has " + std::to_string(c) +
                    " vertices; at least 3 are needed");
          poly.clear();
          for (std::int64_t i = 0; i < c; ++i) {
            const std::int64_t x = in.integer(p.type);
            if (x < 0 || static_cast<std::uint64_t>(x) >= nv)
              in.fail("face " + std::to_string(f) + " refers to vertex " + std::to_string(x) +
                      " but there are " + std::to_string(nv) + " vertices");
            poly.push_back(static_cast<std::uint32_t>(x));
          }
          for (std::size_t i = 1; i + 1 < poly.size(); ++i)
            out.mesh.triangles.push_back({poly[0], poly[i], poly[i + 1]});
        }
      }
    } else {
      const auto n = static_cast<std::size_t>(el.count);
      for (std::size_t i = 0; i < n; ++i) {
        in.item = i;
        for (const Property& p : el.props) {
          if (!p.list) {
            in.real(p.type);
            continue;
          }
          const std::int64_t c = in.integer(p.count_type);
          if (c < 0) in.fail("negative list length");
          for (std::int64_t q = 0; q < c; ++q) in.real(p.type);
        }
      }
    }
  }
}

}  // namespace

MeshWithUv read_ply(const std::string& path) {
  const MeshInputFile file(path);
  const std::string_view data = file.bytes();
  Header h = parse_header(path, data);
  MeshWithUv out;
  if (h.format == Format::Ascii) {
    AsciiInput in(path, data, h.data_offset, h.lines);
    read_body(in, h, out, path);
  } else {
    BinaryInput in(path, data, h.data_offset, h.format == Format::BinaryBig);
    read_body(in, h, out, path);
  }
  return out;
}

}  // namespace detail
}  // namespace isoparam
