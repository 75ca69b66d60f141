// Operations on tagged isosurfaces (surface_ops.hpp).
#include "isoparam/surface_ops.hpp"

#include <string>

#include "isoparam/error.hpp"

namespace isoparam {

IsoSurface select_component(const IsoSurface& surface, const Topology& topo,
                            std::uint32_t component) {
  if (surface.tags.size() != surface.mesh.positions.size())
    throw InvalidInput("select component: the surface has " + std::to_string(surface.tags.size()) +
                       " tags for " + std::to_string(surface.mesh.positions.size()) + " vertices");
  if (topo.vertices != surface.mesh.positions.size() ||
      topo.component_of_vertex.size() != surface.mesh.positions.size())
    throw InvalidInput("select component: the topology describes " + std::to_string(topo.vertices) +
                       " vertices, the surface has " +
                       std::to_string(surface.mesh.positions.size()) + "; analyze the same mesh");
  if (component >= topo.components.size())
    throw InvalidInput("select component: component " + std::to_string(component) +
                       " does not exist; the surface has " +
                       std::to_string(topo.components.size()) + " components (0 is the largest)");
  IsoSurface out;
  std::vector<std::uint32_t> old_index;
  out.mesh = extract_component(surface.mesh, topo, component, &old_index);
  out.tags.reserve(old_index.size());
  for (std::uint32_t v : old_index) out.tags.push_back(surface.tags[v]);
  out.lattice = surface.lattice;
  out.iso = surface.iso;
  out.stats = surface.stats;
  return out;
}

}  // namespace isoparam
