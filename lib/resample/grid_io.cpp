// Writers of a resampled grid: the quad mesh (OBJ, PLY) and the point grid (text). Each
// builds the whole file in memory first (numbers in shortest round-trip form) and writes it
// in one go, so a failure leaves no partial file.
#include <algorithm>
#include <bit>
#include <cctype>
#include <cstring>
#include <filesystem>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/resample.hpp"
#include "isoparam/detail/image_io.hpp"

namespace isoparam {

namespace {

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

void check_grid(const ResampledGrid& g, const std::string& what, const std::string& path) {
  const std::size_t np = static_cast<std::size_t>(g.rows) * g.cols;
  if (g.rows < 2 || g.cols < 2 || g.positions.size() != np || g.inside.size() != np)
    throw InvalidInput(what + " '" + path + "': the grid is inconsistent (" +
                       std::to_string(g.rows) + " x " + std::to_string(g.cols) + " with " +
                       std::to_string(g.positions.size()) + " positions, " +
                       std::to_string(g.inside.size()) + " flags); pass resample()'s result");
}

void append(std::string& s, double x) { s += format_double(x); }

std::string box_text(const UvBox& b) {
  return "u in [" + format_double(b.u0) + ", " + format_double(b.u1) + "], v in [" +
         format_double(b.v0) + ", " + format_double(b.v1) + "]";
}

template <class T>
void put_le(std::string& s, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));  // x86-64 and the other targets are little endian
  if constexpr (std::endian::native == std::endian::big) std::reverse(bytes, bytes + sizeof(T));
  s.append(bytes, sizeof(T));
}

}  // namespace

void write_grid_mesh(const ResampledGrid& grid, const std::string& path,
                     const GridWriteOptions& options) {
  const std::string ext = lower_extension(path);
  if (ext != ".obj" && ext != ".ply")
    throw InvalidInput("grid mesh '" + path + "': unknown extension '" + ext +
                       "'; use .obj or .ply");
  check_grid(grid, "grid mesh", path);
  const std::vector<Vec3> pos = placeholder_positions(grid);
  const std::vector<Vec2> uv = grid_uv(grid);
  const auto quads = grid_quads(grid);
  const TriMesh tri = options.quads ? TriMesh{} : grid_mesh(grid);
  const std::size_t np = pos.size();
  const std::size_t faces = options.quads ? quads.size() : tri.triangles.size();
  const std::string header_lines[] = {
      "isoparam resampled grid " + std::to_string(grid.rows) + " x " + std::to_string(grid.cols) +
          " (rows along v, columns along u): grid point (r, c) is vertex r * " +
          std::to_string(grid.cols) + " + c" + (ext == ".obj" ? " + 1" : ""),
      "uv box " + box_text(grid.box),
      std::to_string(grid.inside_count) + " points inside, " + std::to_string(grid.outside_count) +
          " outside the domain (placed at the nearest inside point, in no face)",
      std::to_string(faces) + (options.quads ? " quads" : " triangles") +
          " (cells with four inside corners)"};

  std::string s;
  if (ext == ".obj") {
    s.reserve(np * 64 + faces * 48);
    for (const std::string& line : header_lines) s += "# " + line + "\n";
    for (const Vec3& p : pos) {
      s += "v ";
      append(s, p[0]);
      s += ' ';
      append(s, p[1]);
      s += ' ';
      append(s, p[2]);
      s += '\n';
    }
    for (const Vec2& t : uv) {
      s += "vt ";
      append(s, t[0]);
      s += ' ';
      append(s, t[1]);
      s += '\n';
    }
    const auto corner = [&](std::uint32_t v) {
      const std::string k = std::to_string(v + 1);
      s += ' ';
      s += k;
      s += '/';
      s += k;
    };
    if (options.quads)
      for (const auto& q : quads) {
        s += 'f';
        for (std::uint32_t v : q) corner(v);
        s += '\n';
      }
    else
      for (const Triangle& t : tri.triangles) {
        s += 'f';
        for (std::uint32_t v : t) corner(v);
        s += '\n';
      }
  } else {
    s += "ply\nformat ";
    s += options.binary ? "binary_little_endian" : "ascii";
    s += " 1.0\n";
    for (const std::string& line : header_lines) s += "comment " + line + "\n";
    s += "element vertex " + std::to_string(np) +
         "\nproperty double x\nproperty double y\nproperty double z\nproperty double u\n"
         "property double v\nproperty uchar inside\n";
    s += "element face " + std::to_string(faces) +
         "\nproperty list uchar uint vertex_indices\n"
         "end_header\n";
    s.reserve(s.size() + np * 41 + faces * 17);
    for (std::size_t i = 0; i < np; ++i) {
      if (options.binary) {
        for (double x : pos[i]) put_le(s, x);
        put_le(s, uv[i][0]);
        put_le(s, uv[i][1]);
        put_le(s, static_cast<std::uint8_t>(grid.inside[i] ? 1 : 0));
      } else {
        for (double x : pos[i]) {
          append(s, x);
          s += ' ';
        }
        append(s, uv[i][0]);
        s += ' ';
        append(s, uv[i][1]);
        s += grid.inside[i] ? " 1\n" : " 0\n";
      }
    }
    const auto face = [&](std::span<const std::uint32_t> f) {
      if (options.binary) {
        put_le(s, static_cast<std::uint8_t>(f.size()));
        for (std::uint32_t v : f) put_le(s, v);
      } else {
        s += std::to_string(f.size());
        for (std::uint32_t v : f) s += ' ' + std::to_string(v);
        s += '\n';
      }
    };
    if (options.quads)
      for (const auto& q : quads) face(q);
    else
      for (const Triangle& t : tri.triangles) face(t);
  }
  detail::write_whole_file(path, s, "grid mesh");
}

void write_point_grid(const ResampledGrid& grid, const std::string& path) {
  check_grid(grid, "point grid", path);
  std::string s;
  s.reserve(static_cast<std::size_t>(grid.rows) * grid.cols * 64 + 512);
  s += "# isoparam point grid: the first non-comment line is 'N M' (rows along v, columns\n";
  s += "# along u), then N*M lines 'x y z valid' for grid point (r, c) in the order r*M + c;\n";
  s += "# valid is 1 inside the parameter domain, 0 outside (x y z are nan there).\n";
  s += "# grid point (r, c) is at u = lerp(u0, u1, c/(M-1)), v = lerp(v0, v1, r/(N-1)), " +
       box_text(grid.box) + "\n";
  s += "# " + std::to_string(grid.inside_count) + " inside, " + std::to_string(grid.outside_count) +
       " outside\n";
  s += std::to_string(grid.rows) + ' ' + std::to_string(grid.cols) + '\n';
  const std::size_t np = grid.positions.size();
  for (std::size_t i = 0; i < np; ++i) {
    if (grid.inside[i]) {
      const Vec3& p = grid.positions[i];
      append(s, p[0]);
      s += ' ';
      append(s, p[1]);
      s += ' ';
      append(s, p[2]);
      s += " 1\n";
    } else {
      s += "nan nan nan 0\n";
    }
  }
  detail::write_whole_file(path, s, "point grid");
}

}  // namespace isoparam
