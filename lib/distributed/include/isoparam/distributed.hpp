#pragma once
// The distributed extraction and flatten over the ranks of an MPI communicator
// (docs/distributed.md): every rank extracts the cells of its slab of brick layers (plus one
// ghost layer of cells below, read from the field, not sent), vertices are named by their
// lattice-edge key and owned by the rank of the edge's lower end point, numbered by an
// exclusive scan; the topology and the boundary loop are found across ranks, system (6) is
// assembled by row owners and solved by hypre's BoomerAMG inside GMRES; rank 0 gathers the
// result. Built only with -DISOPARAM_MPI=ON.
//
// Every function here is collective over `comm`: all ranks call it with the same arguments
// (the field: the same data on every rank, each reads only its slab). An error on any rank
// is thrown on every rank (the lowest failing rank's message and exception type), so no
// rank is left waiting in a collective.
#include <mpi.h>

#include <cstdint>
#include <string>
#include <vector>

#include "isoparam/flatten.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/volume.hpp"

namespace isoparam {

/// Slabs of whole brick layers along z, one per rank, balanced by the bricks that may hold
/// the surface (a brick summary of each rank's share of the layers, gathered): rank r owns
/// the lattice points with z[r] <= k < z[r + 1] (and the edges of those points, the cells
/// whose lowest corner they are). A rank may own none (more ranks than layers with surface).
struct SlabPartition {
  Box region;                     ///< the extraction region (lattice points)
  std::int64_t brick = 32;        ///< McOptions::brick: layers are brick cells thick
  std::vector<std::int64_t> z;    ///< ranks + 1 plane bounds, z.front() = region.lo[2]
  std::vector<std::uint64_t> layer_bricks;  ///< per brick layer: its bricks that may cross

  int ranks() const { return static_cast<int>(z.size()) - 1; }
  /// The rank that owns the points of plane k (region.lo[2] <= k < region.hi[2]).
  int owner(std::int64_t k) const;
  /// The cells rank r extracts: its own and one layer below (clipped to the region), as a
  /// box of lattice points; empty when the rank owns no cell.
  Box extract_box(int r) const;
};

/// The slabs for `comm`'s ranks (collective). Throws InvalidInput for a region that does not
/// meet the lattice or is thinner than two points.
SlabPartition partition_slabs(MPI_Comm comm, const ScalarField& field, double tau,
                              const Box& region, std::int64_t brick);

/// What one rank holds of a distributed surface.
struct DistributedSurface {
  SlabPartition partition;
  int rank = 0;
  /// Local vertices: the owned ones first, in the global order, then the ghosts (vertices of
  /// other ranks that the local triangles name), by key. Local triangles: the owned cells'
  /// first, in the global order, then those of the ghost cell layer below.
  IsoSurface local;
  std::uint32_t owned_vertices = 0, owned_triangles = 0;
  std::uint64_t vertex_offset = 0, triangle_offset = 0;  ///< global id of the first owned
  std::uint64_t global_vertices = 0, global_triangles = 0;
  std::vector<std::uint64_t> global_id;  ///< per local vertex
  std::vector<int> ghost_owner;          ///< per ghost (local id - owned_vertices)
  McStats stats;                         ///< of the whole surface (sums over ranks)
  std::uint64_t bytes_sent = 0;          ///< by this rank so far (ghost exchanges, gathers)

  bool owns(std::uint32_t local_vertex) const { return local_vertex < owned_vertices; }
  /// The owned vertices' values of a per-local-vertex array filled in on the ghosts from
  /// their owners (one message each way per neighbour rank). T: trivially copyable; any
  /// allocator (a mesh's MeshArray or a std::vector).
  template <class T, class A>
  void exchange(MPI_Comm comm, std::vector<T, A>& per_vertex);

  // The ghost lists (set by extract_distributed): per peer rank, the local ghosts asked of
  // it and the local owned vertices it asked for, in message order.
  std::vector<std::vector<std::uint32_t>> asked, served;
  void exchange_bytes(MPI_Comm comm, void* per_vertex, std::size_t size);
};

template <class T, class A>
void DistributedSurface::exchange(MPI_Comm comm, std::vector<T, A>& per_vertex) {
  exchange_bytes(comm, per_vertex.data(), sizeof(T));
}

/// Extracts F = tau over the slabs (collective): `opt` as for extract_isosurface (region:
/// the box to extract, empty for the whole lattice; brick: the slab granularity).
/// Vertex and triangle ids are those of the one-process extract_isosurface(field, tau, opt).
DistributedSurface extract_distributed(MPI_Comm comm, const ScalarField& field, double tau,
                                       const McOptions& opt = {});

/// The whole surface on rank `root` (the one-process extraction's vertices, tags and
/// triangles in its order); other ranks get an empty one. Collective.
IsoSurface gather_surface(MPI_Comm comm, DistributedSurface& surface, int root = 0);

/// Seconds and bytes of one rank's distributed flatten.
struct RankReport {
  double extract = 0, topology = 0, boundary = 0, assemble = 0, solve = 0, gather = 0;
  double total = 0;
  std::uint64_t owned_vertices = 0, ghost_vertices = 0, unknowns = 0;
  std::uint64_t bytes_sent = 0;  ///< ghost exchanges, the boundary's gather, the output's
  /// The rank's peak resident memory (getrusage's maximum) at the end of the flatten.
  std::uint64_t peak_resident_bytes = 0;
};

/// One rank's part of a distributed flatten's surface, kept where it was made instead of
/// gathered: the rank's owned vertices (global ids vertex_offset, vertex_offset + 1, ...)
/// with their tags and uv, and its owned triangles (global vertex ids; global ids
/// triangle_offset, ...), in the one-process order. The parts of ranks 0, 1, ... one after
/// the other are the gathered surface.
struct DistributedMesh {
  std::uint64_t vertex_offset = 0, triangle_offset = 0;
  std::uint64_t global_vertices = 0, global_triangles = 0;
  std::uint64_t global_cell_vertices = 0;  ///< vertices inside cells, all ranks
  MeshArray<Vec3> positions;
  MeshArray<VertexTag> tags;
  std::vector<Vec2> uv;
  MeshArray<Triangle> triangles;
};

/// What write_ply_distributed writes.
struct DistributedWriteOptions {
  bool tags = true;  ///< the i, j, k, kind properties
  bool uv = true;    ///< the u, v properties
  /// Bytes a rank encodes and writes at a time (every rank writes in the same number of
  /// collective rounds); at least one record.
  std::size_t buffer_bytes = std::size_t{16} << 20;
  /// Polled on every rank (stage "write") before the temporary is made and before it is
  /// renamed, the ranks agreeing: a stop asked on any rank throws Cancelled on all, the
  /// temporary removed and an older file left as it was. Given on every rank or on none.
  ProgressHook progress_hook{};
};

/// Writes the ranks' parts as one binary PLY, the bytes write_ply writes for the gathered
/// mesh (collective): rank `root` writes the header from the global counts, every rank its
/// vertex and triangle records at their offsets with MPI-IO (MPI_File_write_at_all), so no
/// rank holds more than its part and one buffer. Whole or not at all: the file is a
/// temporary beside `path` (made by `root`), renamed over `path` by `root` only when every
/// rank wrote its part; any rank's failure throws IoError on every rank (the lowest failing
/// rank's message), removes the temporary and leaves an older file at `path` as it was.
/// Throws InvalidInput (before creating anything) for parts whose arrays disagree, a
/// non-finite position or uv, or more vertices than PLY's uint indices hold.
void write_ply_distributed(MPI_Comm comm, const DistributedMesh& part, const std::string& path,
                           const DistributedWriteOptions& options = {}, int root = 0);

/// flatten() over the ranks of `comm` (collective). Supported: FlattenOptions::iso, crop,
/// mc.edge_clamp and mc.brick, param.alpha, boundary, square_corners, tolerance and
/// max_iterations, quality; param.solver must be Auto (the solve is BoomerAMG inside
/// GMRES); component (as flatten() numbers them; the chosen one must be a disk); max_bytes
/// and the progress hooks are refused (InvalidInput says so).
/// The surface (or the chosen component) must be one disk. Rank `root` gets the whole
/// result (the component's surface, uv and boundary; the whole extraction's topology, as
/// flatten() gives it, without component_of_vertex when there are several components;
/// solve, quality, timings: its own), the others only the solve report; `ranks` (if given) gets every rank's RankReport on root.
/// The quality, and the chosen component's area and box, are sums and extremes over the
/// ranks' triangles (quality() with a QualityReduce), on every rank.
/// With `local` given nothing is gathered: every rank gets its part of the surface there
/// (for write_ply_distributed), and root's result has no surface arrays, uv or picture of
/// it (surface.stats, lattice and iso, the boundary loop's ids and the rest as above).
FlattenResult flatten_distributed(MPI_Comm comm, const ScalarField& field,
                                  const FlattenOptions& options,
                                  std::vector<RankReport>* ranks = nullptr, int root = 0,
                                  DistributedMesh* local = nullptr);

/// The ranks' reports as JSON (an array of objects with the fields above).
std::string ranks_json(const std::vector<RankReport>& ranks);

/// The report of a distributed flatten (on root): FlattenResult::report_json() with
/// extraction.ambiguous_faces null (not counted across ranks), a key `distributed {ranks,
/// per_rank: ranks_json}`, and, when the surface stayed on the ranks (`local` given to
/// flatten_distributed: pass it here too), the `mesh` counts from the global ones.
std::string distributed_report_json(const FlattenResult& result,
                                    const std::vector<RankReport>& ranks,
                                    const DistributedMesh* local = nullptr);

}  // namespace isoparam
