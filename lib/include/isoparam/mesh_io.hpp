#pragma once
// Mesh writers. Numbers in text formats use the shortest form that reads back to the
// same double (std::to_chars), so other tools can check results to full precision.
#include <span>
#include <string>
#include <vector>

#include "isoparam/mesh.hpp"

namespace isoparam {

using Vec2 = std::array<double, 2>;

struct MeshWriteOptions {
  bool binary = true;                        ///< PLY only: binary little endian
  std::span<const VertexTag> tags = {};      ///< PLY: per-vertex i,j,k,kind properties
  std::span<const Vec2> uv = {};             ///< OBJ: one vt per v; PLY: u, v properties
};

/// Writes by extension (.ply or .obj); throws IoError naming the path on failure and
/// removes the partial file.
void write_mesh(const TriMesh& mesh, const std::string& path, const MeshWriteOptions& = {});
void write_ply(const TriMesh& mesh, const std::string& path, const MeshWriteOptions& = {});
void write_obj(const TriMesh& mesh, const std::string& path, const MeshWriteOptions& = {});

/// Reads OBJ (v, vt, f with v/vt/vn forms; one vt per v kept when faces use matching
/// indices) or PLY (ascii/binary). For tests and for `isoparam resample`.
struct MeshWithUv {
  TriMesh mesh;
  std::vector<Vec2> uv;  ///< empty if the file has none
};
MeshWithUv read_mesh(const std::string& path);

/// Shortest round-trip text of a double.
std::string format_double(double x);

}  // namespace isoparam
