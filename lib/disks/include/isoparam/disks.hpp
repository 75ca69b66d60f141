#pragma once
// From any isosurface to topological disks: component selection, cuts along lattice planes
// and general planes, cut graphs for handles and extra boundary loops, compact regions
// (charts that fit the surface) and a local uv repair, and (volume side) closing tunnels in
// a binary mask before extraction. The one-call chain that ends in
// parameterized, packed charts is in charts.hpp (flatten_disks).
//
// Every cut here runs along existing mesh edges and adds no new positions: the vertices on
// the cut are duplicated, each copy keeping its position and its VertexTag, and becomes a
// boundary vertex (a Dirichlet vertex of system (6)). The plane cuts and the cut graphs run
// along 4*-network edges (mesh edges lying in a lattice plane; cut_along_edges itself takes
// any mesh edges), which keeps the network valid after the cut: every copy of a cut vertex
// keeps at least one network neighbour in each of its two planes (its wedge is bounded by
// network edges, and the four network edges around an edge vertex alternate between its two
// planes), and every vertex off the cut keeps all of its neighbours (splitting is per wedge
// of triangles around a vertex, so no edge is ever re-attached across the cut). Components
// and their figures (vertices, area, boundary loops, genus, bounding box) are those of
// analyze_topology; select_component (surface_ops.hpp) keeps the tags with a sub-mesh.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/vec.hpp"
#include "isoparam/network.hpp"  // LatticePlane
#include "isoparam/topology.hpp"
#include "isoparam/volume.hpp"

namespace isoparam {

// ---------------------------------------------------------------------------------------
// Components.

/// How to choose components. Topology numbers components by triangle count, largest
/// first; `Rank` orders them by 3-D area instead (largest first, ties by index).
enum class ComponentRule : std::uint8_t {
  Largest,  ///< index 0 (the most triangles)
  Index,    ///< `index`, as numbered by analyze_topology
  Rank,     ///< the `index`-th largest by area
  Seed,     ///< the component around the lattice point `seed` (see select_by_seed)
  All,      ///< every component with at least min_area_fraction of the largest one's area
};

struct ComponentChoice {
  ComponentRule rule = ComponentRule::Largest;
  std::uint32_t index = 0;
  Index3 seed{0, 0, 0};
  double min_area_fraction = 0.01;  ///< All: in [0, 1]
  void validate() const;
  /// "largest", "index 3", "rank 1", "seed 90,108,90", "all (>= 1% of the largest)".
  std::string describe() const;
};

/// Parses the CLI form: "largest", "all", "K" (index), "rank:K", "seed:I,J,K"; throws
/// InvalidInput naming the text and the accepted forms.
ComponentChoice parse_component_choice(const std::string& text);

/// The component the lattice point `seed` belongs to: among the closed components whose
/// inside contains the point (odd number of crossings of a ray from its world position in a
/// fixed generic direction), the one with a vertex nearest to it (the innermost surface
/// around it); if no closed component contains it, the component with the nearest vertex.
/// Ties go to the smaller index. `how` (if given) gets "inside" or "nearest". Throws
/// InvalidInput if the surface has no component or topo does not describe it.
std::uint32_t select_by_seed(const IsoSurface& surface, const Topology& topo, const Index3& seed,
                             std::string* how = nullptr);

/// The component of rank `rank` by 3-D area (0: largest); throws InvalidInput naming the
/// number of components if there is no such rank.
std::uint32_t component_by_area_rank(const Topology& topo, std::uint32_t rank);

/// The components `choice` picks, as indices into topo.components (increasing for All).
/// Throws InvalidInput for an index or rank that does not exist.
std::vector<std::uint32_t> choose_components(const IsoSurface& surface, const Topology& topo,
                                             const ComponentChoice& choice);

// ---------------------------------------------------------------------------------------
// Cutting along mesh edges.

/// A surface cut open along a set of its mesh edges.
struct CutSurface {
  IsoSurface surface;  ///< the cut surface (possibly several components)
  /// For each vertex of `surface`, the vertex of the input it copies (copies of one input
  /// vertex have its position and tag). The first copy of every input vertex keeps its
  /// index, so original_vertex[v] == v for v < input vertices.
  std::vector<std::uint32_t> original_vertex;
  std::uint64_t cut_edges = 0;                        ///< distinct input edges the split separated
  std::uint32_t duplicated_vertices = 0;              ///< vertices added (copies beyond the first)
  double cut_length = 0.0;                            ///< sum of the cut edges' world lengths
  Vec3 cut_bbox_min{0, 0, 0}, cut_bbox_max{0, 0, 0};  ///< of the cut edges' end points
};

/// Splits the surface along `edges` (pairs of vertex indices of mesh edges; order and
/// repetitions do not matter). Around each vertex, the triangles are grouped into wedges:
/// two triangles sharing an edge at the vertex stay together unless that edge is cut (or
/// is not shared by exactly two triangles); each wedge gets its own copy of the vertex, the
/// wedge holding the vertex's lowest triangle corner keeps the original index, the others
/// get new indices in increasing (vertex, wedge) order. Triangles keep their order. A cut
/// edge used by one triangle (already boundary) changes nothing, nor does a cut edge whose
/// two ends keep one wedge each (a slit with no end on the boundary); cut_edges and
/// cut_length count only the edges the split separated. Deterministic.
/// Throws InvalidInput if a pair is not a mesh edge, or tags do not match the mesh.
CutSurface cut_along_edges(const IsoSurface& surface,
                           std::span<const std::array<std::uint32_t, 2>> edges);

/// Cuts along the lattice plane x = i (family 0), y = j (1) or z = k (2). The cut curve is
/// the plane's 4*-network lines: every mesh edge whose two end points are edge vertices on
/// the plane. No triangle lies in a lattice plane and every triangle lies in one cell, so
/// each triangle lies on one side; the vertices on the curve are duplicated per side. The
/// result has one component per piece (its components are those of analyze_topology).
CutSurface cut_along_lattice_plane(const IsoSurface& surface, const LatticePlane& plane);

/// Cuts near the general plane n . p = d (world coordinates; n need not be unit, must be
/// finite and non-zero). A plane in general position meets the mesh inside triangles, and a
/// cut there would need new vertices; instead the cut is snapped to the 4*-network: the
/// surface is split into its cell patches (the triangles of one cell's loop, joined across
/// their non-network edges), each patch goes to the side of its area-weighted centroid
/// (n . c > d or not), and the cut runs along the network edges between patches of
/// different sides. This is the staircase of network edges nearest the plane; it is the
/// exact lattice-plane cut when the plane is a lattice plane shifted by less than half a
/// cell.
CutSurface cut_along_plane(const IsoSurface& surface, const Vec3& normal, double offset);

/// A plane cut as the CLI spells it: "x=90" (lattice plane), or "n=a,b,c:d" (general
/// plane a x + b y + c z = d, world units).
struct PlaneCut {
  bool lattice = true;
  LatticePlane plane{};
  Vec3 normal{1, 0, 0};
  double offset = 0.0;
  std::string describe() const;  ///< "x = 90", "plane (1, 0, 0) . p = 90.5"
};
/// Parses "x=I", "y=J", "z=K" (integers) or "n=A,B,C:D"; throws InvalidInput naming the text.
PlaneCut parse_plane_cut(const std::string& text);
/// Applies a parsed cut (the lattice-plane or the general-plane function).
CutSurface apply_plane_cut(const IsoSurface& surface, const PlaneCut& cut);

// ---------------------------------------------------------------------------------------
// Cut graphs: handles and extra boundary loops.

struct CutGraphOptions {
  /// Base-point candidates (see compute_cut_graph): up to this many far ends of arcs per
  /// round, and this many farthest-point samples. >= 1 (a closed surface needs a base point).
  std::uint32_t root_candidates = 6;
  /// Rounds, each adding at most one base point (the best candidate, if it shortens the
  /// cut): at most this many base points. >= 1.
  std::uint32_t max_base_points = 3;
  /// The common hook (progress.hpp), stage "cut_graph", called per candidate evaluated.
  ProgressHook progress_hook{};
  void validate() const;
};

/// One arc of a cut graph: the path closed by one edge left over by the tree-cotree split,
/// from one root to another (a boundary vertex or a base point), through that edge.
struct CutArc {
  double length = 0.0;                      ///< world units, of the whole arc
  std::array<std::uint32_t, 2> ends{0, 0};  ///< the roots it ends at (input vertices)
};

struct CutGraph {
  /// Edges to cut (vertex pairs of the input, a < b, sorted).
  std::vector<std::array<std::uint32_t, 2>> edges;
  std::vector<CutArc> arcs;          ///< shortest first
  double length = 0.0;               ///< total world length of `edges` (shared stretches once)
  std::uint32_t genus = 0;           ///< handles of the input
  std::uint32_t boundary_loops = 0;  ///< of the input
  /// Interior roots used (input vertices), in the order they were added; pruning may leave
  /// one off the cut. arcs.size() == 2 genus + boundary_loops + base_points.size() - 1.
  std::vector<std::uint32_t> base_points;
  std::uint32_t candidates_tried = 0;
  /// True when the cut runs along 4*-network edges only (always, unless some cell patch is
  /// not a disk, e.g. a mesh that did not come from marching cubes: then along mesh edges).
  bool network_only = true;
  Vec3 bbox_min{0, 0, 0}, bbox_max{0, 0, 0};  ///< of the cut edges' end points
};

/// A cut graph that opens a connected, manifold, oriented surface into a disk. The rule
/// (tree-cotree, Eppstein 2003, with the greedy choice of Erickson and Whittlesey 2005):
///   - faces are the cell patches (the triangles of one cell's loop), the primal graph is
///     the 4*-network (network edges, world lengths); so the cut runs along network edges;
///   - roots: all boundary vertices and the base points, at distance 0; T is the
///     shortest-path forest from the roots (Dijkstra, ties by vertex index);
///   - every edge e = (u, v) not in T closes an arc of length d(u) + |e| + d(v); a maximum
///     spanning tree of the dual graph (patches joined across the edges not in T) is built
///     with these lengths (Kruskal, ties by edge), and the edges left over (2 genus +
///     boundary_loops + base points - 1 of them) close the shortest arcs that keep the
///     patches glued along a tree;
///   - the cut is the union of those arcs, pruned of dangling ends (an interior vertex with
///     one cut edge). Cutting along it leaves one disk: the patches stay glued along the
///     dual tree, and pruning only zips slits shut.
/// Base points: a closed surface needs one; with a boundary, arcs may all end on it. Each
/// round evaluates, in parallel, the current roots plus one candidate and keeps the
/// shortest cut if it is shorter than the current one. Candidates: the far ends of the
/// current arcs (the end points of their left-over edges, where the arcs cross the
/// handles), then the root_candidates farthest-point samples of the network (from the
/// boundary, or from the lowest network vertex when closed) not used yet. So a handle far
/// from the boundary can end up cut by two short loops through a point on it plus one path
/// to the boundary. Deterministic.
/// Throws TopologyError for a surface that is not one connected, manifold, oriented
/// component, or a closed sphere (no cut graph opens it without a slit: cut it along a
/// plane); the message says what was found. Returns an empty graph for a disk.
CutGraph compute_cut_graph(const IsoSurface& surface, const CutGraphOptions& options = {});

struct DiskCut {
  IsoSurface disk;
  CutGraph graph;
  std::uint64_t cut_edges = 0;
  std::uint32_t duplicated_vertices = 0;
  /// For each disk vertex, the input vertex it copies.
  std::vector<std::uint32_t> original_vertex;
};

/// compute_cut_graph, then cut_along_edges, then a check that the result is a disk (a
/// TopologyError otherwise, with what was found).
DiskCut cut_to_disk(const IsoSurface& surface, const CutGraphOptions& options = {});

// ---------------------------------------------------------------------------------------
// Compact regions: charts that fit the surface.

/// A split of a surface's triangles into regions (see partition_regions).
struct RegionPartition {
  std::vector<std::uint32_t> region;  ///< per triangle, in [0, count)
  std::uint32_t count = 0;
  std::vector<std::uint32_t> seeds;  ///< the seed cell patch of each region
  /// Mesh edges (vertex pairs, each once) between triangles of different regions; all are
  /// 4*-network edges for a marching cubes surface.
  std::vector<std::array<std::uint32_t, 2>> border;
  double border_length = 0.0;  ///< world length of `border`
};

/// Splits the surface into at most `regions` compact regions, unions of whole cell patches
/// (the triangles of one cell's loop): seeds by farthest-point sampling over the patches
/// (the first is patch 0; each next one the patch farthest from all seeds, along links
/// between patches that share a network edge, as long as their centroids are apart), each
/// region the geodesic Voronoi cell of its seed. Each region is connected through its own
/// edges; one of a noisy surface holds few of its handles, and its border is short against
/// its area (a geodesic disk), which is what keeps its chart's boundary a small share of
/// its vertices. Fewer regions when there are fewer patches. Deterministic. Throws
/// InvalidInput for regions == 0, a seed out of range or tags that do not match the mesh.
/// `seed_triangles`, if given, name the first seeds (their cell patches, in order, each
/// once; farthest points follow): two neighbouring seeds halve a surface along a border
/// through the place between them.
RegionPartition partition_regions(const IsoSurface& surface, std::uint32_t regions,
                                  std::span<const std::uint32_t> seed_triangles = {});

/// partition_regions, then cut_along_edges along the border: one component per region.
CutSurface cut_into_regions(const IsoSurface& surface, std::uint32_t regions,
                            RegionPartition* partition = nullptr,
                            std::span<const std::uint32_t> seed_triangles = {});

/// Local repair of a chart's uv: the interior vertices within `rings` mesh rings of the
/// given triangles (the chart's boundary vertices stay) are moved to the mean of their mesh
/// neighbours (uniform weights over all mesh edges, Gauss-Seidel from the current uv to
/// round-off or a sweep budget), so the map stays a convex combination, now over the
/// triangulation (a Tutte map there, which has no collapsed sub-network). Returns the number
/// of vertices it moved. Serial and deterministic. Throws InvalidInput for uv that does not
/// match the mesh or a triangle out of range.
std::uint64_t relax_uv(const TriMesh& mesh, std::span<Vec2> uv,
                       std::span<const std::uint32_t> triangles, std::uint32_t rings);

// ---------------------------------------------------------------------------------------
// Closing tunnels in a binary mask (volume side).

struct TunnelClosingOptions {
  double iso = 0.5;  ///< the mask is F > iso
  /// Radii (voxels, a Euclidean ball in index units) tried in turn, 1, 2, ... max_radius.
  std::int32_t max_radius = 4;
  /// The most voxels it may change in all, as a fraction of the inside voxels and as an
  /// absolute count; the smaller bound applies (0 = no absolute bound).
  double max_changed_fraction = 0.01;
  std::uint64_t max_changed_voxels = 0;
  /// The component whose handles are counted (as numbered by analyze_topology of the
  /// mask's surface at 0.5, largest first); 0 is the largest.
  std::uint32_t component = 0;
  McOptions mc{};  ///< for the extractions that count handles
  /// The common hook (progress.hpp), stage "tunnels", called per radius tried.
  ProgressHook progress_hook{};
  void validate() const;
};

struct TunnelClosingStep {
  std::int32_t radius = 0;
  std::uint64_t candidates = 0;  ///< connected sets the closing adds at this radius
  std::uint64_t accepted = 0;    ///< of those, the ones that remove a handle, within budget
  std::uint64_t voxels = 0;      ///< voxels added at this radius
  std::int64_t genus_after = 0;  ///< of the chosen component after this radius
};

struct TunnelClosingReport {
  std::int64_t genus_before = 0, genus_after = 0;
  std::uint64_t inside_before = 0;  ///< inside voxels of the mask
  std::uint64_t changed_voxels = 0;
  std::uint64_t budget = 0;
  bool budget_exhausted = false;  ///< a candidate was left out because of the budget
  Box changed_box{};              ///< bounding box of the changed voxels (empty if none)
  std::vector<TunnelClosingStep> steps;
  double seconds = 0.0;
};

/// Closes tunnels of the solid F > iso by adding voxels only. For r = 1, 2, ..., max_radius
/// (until the chosen component's genus is 0): the morphological closing of the current mask
/// by a ball of radius r (exact Euclidean distance transforms) proposes the voxels it
/// would add; they are split into 26-connected sets, and a set is kept only if adding it
/// raises the Euler characteristic of the extracted surface (computed locally: loops per
/// cell - segments per face + crossed edges, as the marching cubes of a binary mask at 0.5
/// triangulates it), i.e. it plugs a handle rather than filling a fold; sets are taken
/// smallest first while the budget lasts. Returns the new mask as uint8 {0, 1} (1 inside;
/// extract it at 0.5) on the same lattice. Non-binary input is binarized at iso. The report
/// (if given) says what changed. Throws InvalidInput for invalid options.
Volume close_tunnels(const Volume& mask, const TunnelClosingOptions& options = {},
                     TunnelClosingReport* report = nullptr);

// ---------------------------------------------------------------------------------------
// Closing small handles of a grey-value level set (volume side).

struct HandleClosingOptions {
  /// Radii (voxels, a Euclidean ball in index units) tried in turn, 1, 2, ... max_radius;
  /// at each, tunnels through the solid F > iso are filled, then tunnels through the
  /// outside (bridges of the solid) are carved.
  std::int32_t max_radius = 2;
  /// The most voxels it may change in all (filled and carved), as a fraction of the voxels
  /// F > iso (of the region) and as an absolute count; the smaller bound applies (0 = no
  /// absolute bound).
  double max_changed_fraction = 0.01;
  std::uint64_t max_changed_voxels = 0;
  /// A proposed set larger than this is left alone (0: no bound): a closing also proposes
  /// the whole of a narrow fold, and a set that plugs a handle somewhere along it would
  /// fill the fold with it; a small handle is plugged by a few voxels.
  std::uint64_t max_set_voxels = 32;
  /// A change is taken only if the voxels around it on the side it shrinks stay connected
  /// to each other without it (breadth-first fronts from all of them at once meet before
  /// they have visited this many voxels, and none dies out): it then closes a handle,
  /// rather than sealing off a cavity or cutting a piece off, which raise chi as well. The
  /// search bounds the length of the loop around a handle it closes.
  std::uint64_t max_search_voxels = 100000;
  bool fill = true;   ///< fill tunnels of F > iso
  bool carve = true;  ///< carve bridges (tunnels of F <= iso)
  /// Lattice box to work in (half-open; empty: the whole lattice). flatten_disks sets it to
  /// its crop grown by max_radius + 1 voxels.
  Box region{};
  /// The common hook (progress.hpp), stage "handles", called per radius and side.
  ProgressHook progress_hook{};
  void validate() const;
};

struct HandleClosingStep {
  std::int32_t radius = 0;
  bool fill = true;              ///< filled (true) or carved (false)
  std::uint64_t candidates = 0;  ///< 26-connected sets the closing proposes
  std::uint64_t accepted = 0;    ///< of those, the ones taken whole (they remove a handle)
  std::uint64_t single = 0;      ///< voxels of the other sets taken one by one
  std::uint64_t voxels = 0;      ///< voxels changed
};

struct HandleClosingReport {
  /// Euler characteristic of the grey-value surface F = iso extracted from the region
  /// (grey_surface_euler of the region's sub-volume) before and after; handles_closed =
  /// (after - before) / 2.
  std::int64_t euler_before = 0, euler_after = 0;
  std::int64_t handles_closed = 0;
  std::uint64_t inside_before = 0;  ///< voxels F > iso in the region
  std::uint64_t filled_voxels = 0, carved_voxels = 0, changed_voxels = 0;
  std::uint64_t budget = 0;
  bool budget_exhausted = false;
  Box changed_box{};  ///< bounding box of the changed voxels (empty if none)
  std::vector<HandleClosingStep> steps;
  double seconds = 0.0;
};

/// Closes small handles of the level set F = iso of a grey-value volume by changing field
/// values near it, keeping the grey values elsewhere (so marching cubes still interpolates
/// the scan). For r = 1 .. max_radius, first on the solid F > iso, then on the outside
/// F <= iso: the binary closing by a ball of radius r proposes the voxels it would add (as
/// close_tunnels does), split into 26-connected sets. Each proposed voxel would get the
/// value of the grey closing (filling: min over the ball of the max over the ball) or
/// opening (carving) of the current field by the same ball, restricted to the region:
/// thresholding commutes with flat morphology, so that value is on the other side of iso,
/// and it is one of the field's own values (exact in every voxel type). A set is taken only
/// if those values raise the Euler characteristic of the extracted grey-value surface
/// (computed locally, with the faces' asymptotic decisions: it plugs a tunnel or cuts a
/// bridge rather than filling a fold or joining two pieces), smallest first within the
/// budget; then the voxels of the sets not taken are tried one at a time (raster order,
/// each against the field as it stands), and one is taken if it alone raises the Euler
/// characteristic: a tunnel one voxel across is plugged by one voxel even where the
/// closing proposes the whole fold around it. Either is taken only if the side it shrinks
/// stays connected around it (max_search_voxels), so the rise of chi is a handle closed
/// and not a cavity sealed or a piece cut off; a voxel is changed at most once. Returns the new volume (same type and
/// lattice). Deterministic for any number of threads. Throws InvalidInput for invalid
/// options, a non-finite iso or a region outside the lattice.
Volume close_handles(const Volume& field, double iso, const HandleClosingOptions& options = {},
                     HandleClosingReport* report = nullptr);

/// Euler characteristic of the marching cubes surface of the field at iso (what
/// analyze_topology(extract_isosurface(field, iso)).euler gives: the cells' loops from their
/// corner signs and the asymptotic decisions on their ambiguous faces), from local counts.
std::int64_t grey_surface_euler(const ScalarField& field, double iso);

/// Euler characteristic of the marching cubes surface of the binary mask F > iso (what
/// analyze_topology(extract_isosurface(binarized mask, 0.5)).euler gives), from local
/// counts alone. For tests and for close_tunnels.
std::int64_t mask_surface_euler(const Volume& mask, double iso = 0.5);

}  // namespace isoparam
