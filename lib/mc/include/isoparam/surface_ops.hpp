#pragma once
// Operations on tagged isosurfaces that keep the tags with the mesh.
#include <cstdint>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/topology.hpp"

namespace isoparam {

/// Component `component` (numbered as in `topo`, largest first) of `surface`, with its
/// vertex tags, lattice and isovalue; vertices renumbered in increasing old index (as
/// extract_component). The stats stay those of the whole extraction. Throws InvalidInput
/// if the component does not exist or `topo` does not describe `surface`.
IsoSurface select_component(const IsoSurface& surface, const Topology& topo,
                            std::uint32_t component);

}  // namespace isoparam
