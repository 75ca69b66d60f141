// Fuzz target: the OBJ reader (read_mesh on a scratch .obj; reachable from
// `isoparam resample IN`). Accepted meshes must be consistent (as for PLY).
#include <cmath>
#include <string>
#include <vector>

#include "fuzz/fuzz_target.hpp"
#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"

namespace isoparam::fuzz {

bool run_one(const std::uint8_t* data, std::size_t size) {
  static const ScratchFile file(".obj");
  file.write(data, size);
  try {
    const MeshWithUv m = read_mesh(file.path());
    const std::size_t nv = m.mesh.positions.size();
    for (const auto& t : m.mesh.triangles)
      for (std::uint32_t v : t) require(v < nv, "triangle index in range");
    for (const auto& p : m.mesh.positions)
      for (double c : p) require(std::isfinite(c), "finite coordinates");
    require(m.uv.empty() || m.uv.size() == nv, "one uv per vertex or none");
    return true;
  } catch (const InvalidInput&) {
    return false;
  } catch (const IoError&) {
    return false;
  }
}

std::vector<std::string> seeds() {
  TriMesh m;
  m.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0.5}, {0, 1, 0.25}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  const std::vector<Vec2> uv = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  const ScratchFile tmp(".seed.obj");
  std::vector<std::string> out;
  write_obj(m, tmp.path());
  out.push_back(read_file(tmp.path()));
  MeshWriteOptions o;
  o.uv = uv;
  write_obj(m, tmp.path(), o);
  out.push_back(read_file(tmp.path()));
  out.push_back(
      "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
      "f 1/1 2/2 3/3 4/4\nf -4//1 -3//1 -2//1\n# comment\ng x\nusemtl m\n");
  out.push_back(
      "v 0 0 0 1\r\nv 1 0 0\r\nv 0 1 0\r\nvt 0 0\r\nvt 1 0\r\nvt 0 1\r\nvn 0 0 1\r\n"
      "f 1/1/1 2/2/1 3/3/1\r\n");
  return out;
}

std::vector<std::string> dictionary() {
  return {"v ",         "vt ", "vn ", "f ",    "1",  "-1", "0",    "/", "//",
          "4294967296", "nan", "inf", "1e309", "-0", "\n", "\r\n", " ", "#"};
}

}  // namespace isoparam::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  isoparam::fuzz::run_one(data, size);
  return 0;
}
