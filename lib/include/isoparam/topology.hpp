#pragma once
// Combinatorial topology of a triangle mesh: edges, boundary loops, components, Euler
// characteristic, genus, manifoldness and orientation.
#include <cstdint>
#include <string>
#include <vector>

#include "isoparam/mesh.hpp"

namespace isoparam {

struct ComponentInfo {
  std::uint32_t vertices = 0;
  std::uint32_t edges = 0;
  std::uint32_t triangles = 0;
  std::uint32_t boundary_loops = 0;
  std::int64_t euler = 0;  ///< V - E + F
  std::int64_t genus = 0;  ///< (2 - euler - boundary_loops) / 2 for an orientable manifold
  double area = 0.0;
  Vec3 bbox_min{0, 0, 0}, bbox_max{0, 0, 0};
};

struct Topology {
  std::uint32_t vertices = 0, edges = 0, triangles = 0;
  std::uint32_t boundary_edges = 0;
  std::uint32_t nonmanifold_edges = 0;     ///< edges with more than two triangles
  std::uint32_t nonmanifold_vertices = 0;  ///< vertices whose star is not one fan
  std::uint32_t misoriented_edges = 0;     ///< interior edges used twice in the same direction
  std::uint32_t isolated_vertices = 0;     ///< in no triangle
  std::uint32_t degenerate_triangles = 0;  ///< repeated vertex index
  std::int64_t euler = 0;
  std::vector<ComponentInfo> components;   ///< largest (by triangles) first
  std::vector<std::uint32_t> component_of_vertex;  ///< index into components (sorted order)
  /// Each boundary loop as a vertex cycle, oriented along the triangles' boundary edges.
  std::vector<std::vector<std::uint32_t>> boundary_loops;

  bool is_manifold() const {
    return nonmanifold_edges == 0 && nonmanifold_vertices == 0 && degenerate_triangles == 0;
  }
  bool is_oriented() const { return misoriented_edges == 0; }
  bool is_closed() const { return boundary_edges == 0; }
  /// One component, one boundary loop, chi = 1, manifold.
  bool is_disk() const;
  /// "2 components, 3 boundary loops, euler -1 (largest: genus 1, 2 loops)"
  std::string summary() const;
};

Topology analyze_topology(const TriMesh& mesh);

/// Undirected edges (a < b), sorted, and per edge the number of incident triangles.
struct EdgeList {
  std::vector<std::array<std::uint32_t, 2>> edges;
  std::vector<std::uint32_t> face_count;
};
EdgeList build_edges(const TriMesh& mesh);

/// The sub-mesh of the triangles whose vertices are in component `c` (as numbered by
/// `topo`); vertices renumbered in increasing old index; `old_index` gets the map.
TriMesh extract_component(const TriMesh& mesh, const Topology& topo, std::uint32_t c,
                          std::vector<std::uint32_t>* old_index = nullptr);

}  // namespace isoparam
