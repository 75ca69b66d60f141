// Fuzz target: the PLY reader (read_mesh on a scratch .ply; reachable from
// `isoparam resample IN`). Accepted meshes must be consistent: every index in range, every
// coordinate finite, uv and tags one per vertex or absent.
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "fuzz/fuzz_target.hpp"
#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"

namespace isoparam::fuzz {

void check_mesh(const MeshWithUv& m) {
  const std::size_t nv = m.mesh.positions.size();
  for (const auto& t : m.mesh.triangles)
    for (std::uint32_t v : t) require(v < nv, "triangle index in range");
  for (const auto& p : m.mesh.positions)
    for (double c : p) require(std::isfinite(c), "finite coordinates");
  require(m.uv.empty() || m.uv.size() == nv, "one uv per vertex or none");
  require(m.tags.empty() || m.tags.size() == nv, "one tag per vertex or none");
}

bool run_one(const std::uint8_t* data, std::size_t size) {
  static const ScratchFile file(".ply");
  file.write(data, size);
  try {
    check_mesh(read_mesh(file.path()));
    return true;
  } catch (const InvalidInput&) {
    return false;
  } catch (const IoError&) {
    return false;
  }
}

namespace {

// A small mesh (two triangles, a quad) written by the library in each PLY flavour.
TriMesh square() {
  TriMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.5}, {0, 1, 0.25}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

}  // namespace

std::vector<std::string> seeds() {
  std::vector<std::string> out;
  const TriMesh m = square();
  const std::vector<Vec2> uv = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const std::vector<VertexTag> tags(4);
  const ScratchFile tmp(".seed.ply");
  for (int variant = 0; variant < 3; ++variant) {
    MeshWriteOptions o;
    o.binary = variant != 0;
    if (variant == 2) {
      o.uv = uv;
      o.tags = tags;
    }
    write_ply(m, tmp.path(), o);
    out.push_back(read_file(tmp.path()));
  }
  out.push_back(
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nproperty float u\nproperty float v\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n0 0 0 0 0\n1 0 0 1 0\n0 1 0 0 1\n"
      "3 0 1 2\n");
  out.push_back(
      "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty double x\n"
      "property double y\nproperty double z\nelement face 1\nproperty list uchar uint "
      "vertex_index\nend_header\n" +
      std::string(72, '\0') + std::string("\x03\0\0\0\0\0\0\0\x01\0\0\0\x02", 13));
  return out;
}

std::vector<std::string> dictionary() {
  return {"ascii 1.0",
          "binary_little_endian 1.0",
          "binary_big_endian 1.0",
          "float",
          "double",
          "uchar",
          "int",
          "uint",
          "char",
          "short",
          "ushort",
          "list uchar int vertex_indices",
          "0",
          "-1",
          "4294967295",
          "2147483648",
          "99999999999",
          "nan",
          "inf",
          "1e309"};
}

}  // namespace isoparam::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  isoparam::fuzz::run_one(data, size);
  return 0;
}
