#include "isoparam/mesh_io.hpp"

#include <charconv>

#include "isoparam/error.hpp"
#include "format.hpp"

namespace isoparam {

void write_mesh(const TriMesh& mesh, const std::string& path, const MeshWriteOptions& opt) {
  const std::string ext = detail::extension_of(path);
  if (ext == ".ply") return write_ply(mesh, path, opt);
  if (ext == ".obj") return write_obj(mesh, path, opt);
  throw InvalidInput(path + ": unsupported mesh file extension '" + ext +
                     "'; supported: .ply (binary or ascii), .obj");
}

MeshWithUv read_mesh(const std::string& path) {
  const std::string ext = detail::extension_of(path);
  if (ext == ".ply") return detail::read_ply(path);
  if (ext == ".obj") return detail::read_obj(path);
  throw InvalidInput(path + ": unsupported mesh file extension '" + ext +
                     "'; supported: .ply (ascii, binary little or big endian), .obj");
}

}  // namespace isoparam
