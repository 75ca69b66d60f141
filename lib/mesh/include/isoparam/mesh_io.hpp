#pragma once
// Mesh writers and readers. Numbers in text formats use the shortest form that reads back
// to the same double (std::to_chars), so other tools can check results to full precision;
// binary PLY stores doubles as they are. Writers go through a large buffer (meshes of
// millions of vertices) and validate before they create the file.
//
// PLY as written:
//   element vertex N: double x, y, z [int i, int j, int k, uchar kind] [double u, v]
//   element face F:   list uchar uint vertex_indices
// OBJ as written: "v x y z" lines, then one "vt u v" per vertex when uv is given, then
// "f a/a b/b c/c" (with uv) or "f a b c", 1-based.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "isoparam/format.hpp"  // format_double, for the writers' users
#include "isoparam/mesh.hpp"
#include "isoparam/progress.hpp"
#include "isoparam/vec.hpp"

namespace isoparam {

struct MeshWriteOptions {
  bool binary = true;                    ///< PLY only: binary little endian, else ascii
  std::span<const VertexTag> tags = {};  ///< PLY: per-vertex i,j,k,kind (OBJ: ignored)
  std::span<const Vec2> uv = {};         ///< OBJ: one vt per v; PLY: u, v properties
  /// The common hook (progress.hpp), stage "write", called as the output buffer is
  /// written out (every few MB); false: the write stops with Cancelled, the temporary is
  /// removed and an older file at the path stays as it was.
  ProgressHook progress_hook{};
};

/// Writes by extension (.ply or .obj, any case); another extension throws InvalidInput
/// listing the supported ones. Throws InvalidInput (before creating the file) if tags or
/// uv are given with a size other than the vertex count, a triangle refers to a missing
/// vertex, or a position or uv is not finite. Throws IoError naming the path if the file
/// cannot be written, and removes the partial file.
void write_mesh(const TriMesh& mesh, const std::string& path, const MeshWriteOptions& = {});
void write_ply(const TriMesh& mesh, const std::string& path, const MeshWriteOptions& = {});
void write_obj(const TriMesh& mesh, const std::string& path, const MeshWriteOptions& = {});

/// The binary PLY of write_ply in pieces, for writers that place the parts of one mesh at
/// their offsets in the file (the distributed writer): write_ply writes exactly the header
/// for the whole mesh's counts, then one vertex record per vertex, then one triangle record
/// per triangle (fixed sizes, little endian).
std::string ply_header(std::uint64_t vertices, std::uint64_t triangles, bool tags, bool uv,
                       bool binary = true);
constexpr std::size_t ply_vertex_record_bytes(bool tags, bool uv) {
  return 24 + (tags ? 13 : 0) + (uv ? 16 : 0);
}
constexpr std::size_t kPlyTriangleRecordBytes = 13;
/// Stores one binary vertex record (x, y, z [, i, j, k, kind] [, u, v]) at s; returns its
/// end. tag and uv: null when the file has no such properties.
char* store_ply_vertex(char* s, const Vec3& position, const VertexTag* tag, const Vec2* uv);
/// Stores one binary triangle record (3, a, b, c) at s; returns its end.
char* store_ply_triangle(char* s, const Triangle& triangle);

/// What read_mesh returns.
struct MeshWithUv {
  TriMesh mesh;
  std::vector<Vec2> uv;         ///< one per vertex, or empty if the file has none
  MeshArray<VertexTag> tags;  ///< PLY with i, j, k, kind properties; else empty
};

/// Reads by extension (.obj or .ply, any case).
///  - OBJ: v (extra numbers ignored), vt, f with the forms a, a/b, a/b/c, a//c, negative
///    (relative) indices; polygons are triangulated as fans; other statements ignored.
///    uv[k] belongs to v[k] when every face corner's vt index equals its v index (or no
///    face names a vt and there is one vt per v, in order), or, more generally, when the
///    corners give each vertex one consistent vt. Per-corner texture coordinates (seams)
///    read without uv.
///  - PLY: ascii, binary_little_endian and binary_big_endian; x, y, z of any numeric type;
///    optional u, v (or s, t, or texture_u, texture_v) and i, j, k, kind; face lists
///    (vertex_indices or vertex_index) triangulated as fans; other elements skipped.
/// Throws IoError if the file cannot be read, InvalidInput naming the file and the line
/// (text) or byte offset (binary) for malformed content: bad numbers, truncated data,
/// indices out of range, faces with fewer than 3 vertices, non-finite coordinates.
MeshWithUv read_mesh(const std::string& path);

}  // namespace isoparam
