#pragma once
// The pieces of the paper's parameterization below parameterize(): the curve
// parameterization of eq. (1) and its weights, the boundary map, and system (6).
//
// Weights. For a vertex P with neighbours P- and P+ on a curve (or on one of its two
// 4*-network polygons), the paper's convex combination is
//     P = w- P- + w+ P+,  w- = |P-, P, P+| = |P - P+|^a / (|P - P-|^a + |P - P+|^a),
//                         w+ = |P+, P, P-| = |P - P-|^a / (|P - P-|^a + |P - P+|^a),
// i.e. w+ = 1 / (1 + (d+ / d-)^a) with d- = |P - P-|, d+ = |P - P+|. It is evaluated as a
// logistic function of a (ln d+ - ln d-), so |P|^a is never formed: no overflow or
// underflow to NaN for any finite a (a = 50 or -50 included). Weights lie in [0, 1] and
// sum to one; for extreme a and very unequal distances one of them can round to 0, which
// keeps the row a convex combination (and the system non-singular) but loses the strict
// positivity Floater's embedding theorem asks for.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "isoparam/network.hpp"
#include "isoparam/parameterize.hpp"
#include "isoparam/progress.hpp"

namespace isoparam {

/// The smallest weight (and boundary share) the parameterization accepts. Below it a weight
/// is lost against its partner (1 - w rounds to 1 for w < 1.1e-16) and (6) is numerically
/// singular (a cluster of vertices coupled to the rest by w has ||A^-1|| ~ 1/w); 1e-14
/// keeps two digits of margin. Reached only for large |alpha| (50 on any MC surface; the
/// paper's -0.25..2 stay far above it).
inline constexpr double kMinWeight = 1e-14;

struct CurveWeights {
  double minus = 0.5;  ///< weight of P- (the previous point)
  double plus = 0.5;   ///< weight of P+ (the next point)
};

/// The |a,b,c| weights from the two distances (world units). Throws InvalidInput if alpha
/// is not finite or a distance is not finite and > 0.
CurveWeights convex_weights(double d_minus, double d_plus, double alpha);

/// Eq. (1): t_0 = 0, t_i = (d_0 + ... + d_{i-1}) / D with d_i = |P_i - P_{i+1}|^alpha.
/// Open: n points give n values, t_{n-1} = 1. Closed: the polygon P_0..P_{n-1}, P_0; n
/// points give n values in [0, 1) (the closing segment is part of D). The powers are
/// formed relative to the largest one (exp(alpha ln d_i - max)), so any finite alpha works.
/// Throws InvalidInput for a non-finite alpha or point, fewer than 2 points, or two
/// consecutive coincident points (naming their indices).
std::vector<double> curve_parameters(std::span<const Vec3> points, double alpha, bool closed);

/// The boundary loop and where it goes in the parameter domain.
struct BoundaryMap {
  BoundaryShape shape = BoundaryShape::Disk;
  std::vector<std::uint32_t> loop;  ///< mesh vertices, in loop order
  std::vector<Vec2> uv;             ///< one per loop vertex
  std::vector<double> t;            ///< eq. (1) parameter of each loop vertex on the loop
  std::array<std::uint32_t, 4> corners{};  ///< square: loop indices of the four corners
};

/// The default corner rule for the square: corner 0 is the loop's first vertex, corner k
/// (k = 1, 2, 3) the loop vertex whose eq. (1) parameter t is nearest to k/4 (ties: the
/// earlier vertex), moved forward where needed so the four are distinct and in loop order.
/// So the square's sides get about equal shares of the loop's eq. (1) length. Needs at least
/// four loop vertices (InvalidInput otherwise).
std::array<std::uint32_t, 4> default_square_corners(std::span<const double> t);

/// Maps the loop (oriented along its triangles' boundary edges) counter-clockwise onto the
/// unit circle u^2 + v^2 = 1 (angle 2 pi t, loop vertex 0 at (1, 0)) or onto the unit square
/// [0,1]^2 (corners 0..3 at (0,0), (1,0), (1,1), (0,1); each side parameterized by eq. (1)
/// over its own part of the loop). A consistently oriented disk then maps with positive
/// signed areas. Square corners: `corners` if given (loop indices, in cyclic loop order,
/// distinct; InvalidInput otherwise), else default_square_corners. Throws InvalidInput if
/// alpha is so large that a boundary edge's share of the loop falls below kMinWeight (its
/// end points would coincide in uv), naming the largest usable |alpha| for this loop.
/// Note: a triangle with its
/// three vertices on one side of the square maps to a degenerate (zero-area) triangle; the
/// circle has no such case.
BoundaryMap map_boundary(const TriMesh& mesh, std::span<const std::uint32_t> loop, double alpha,
                         BoundaryShape shape,
                         const std::optional<std::array<std::uint32_t, 4>>& corners = {});

/// System (6) over the interior edge vertices, u and v together, plus what the solvers and
/// the final uv assembly need.
///
/// Row r (unknown r = mesh vertex unknown_vertex[r]) reads, as in (6),
///     x_r - 1/2 (w-_0 x_{P-_0} + w+_0 x_{P+_0}) - 1/2 (w-_1 x_{P-_1} + w+_1 x_{P+_1}) = 0,
/// slot s = 0, 1 being the vertex's two planes (vertex_planes), P-_s / P+_s its previous and
/// next network neighbours along that plane's line; terms of fixed (boundary) neighbours move
/// to the right-hand side. Matrix entries: 1 on the diagonal, -w/2 off it (columns sorted,
/// duplicate columns summed). Every row is a convex combination; the matrix is weakly
/// diagonally dominant and, the network being connected to the boundary, non-singular.
struct ConvexSystem {
  double alpha = 0.0;
  std::uint32_t num_vertices = 0;
  std::vector<std::uint32_t> unknown_vertex;  ///< unknown -> mesh vertex (increasing ids)
  std::vector<std::uint32_t> vertex_unknown;  ///< mesh vertex -> unknown, or kNoVertex

  std::vector<std::uint32_t> boundary;   ///< fixed vertices (the boundary loop, in order)
  std::vector<Vec2> boundary_uv;         ///< their uv
  std::vector<std::uint32_t> vertex_boundary;  ///< mesh vertex -> index in boundary, or kNoVertex

  /// Per unknown, in network slot order {P-_0, P+_0, P-_1, P+_1}: mesh vertex ids and the
  /// curve weights (each pair sums to one; not halved).
  std::vector<std::array<std::uint32_t, 4>> neighbours;
  std::vector<std::array<double, 4>> weights;

  /// (6) as CSR over the unknowns.
  std::vector<std::uint64_t> row_offsets{0};
  std::vector<std::uint32_t> columns;
  std::vector<double> values;
  std::vector<Vec2> rhs;
  double rhs_norm = 0.0;  ///< Frobenius norm of rhs (u and v together)

  /// Cell vertices and their mesh neighbours (all edge vertices; CSR): each is set to the
  /// plain mean of its neighbours after the edge vertices are solved (block triangular).
  std::vector<std::uint32_t> cell_vertices;
  std::vector<std::uint32_t> cell_offsets{0};
  std::vector<std::uint32_t> cell_neighbours;

  double min_weight = 1.0;  ///< the smallest of all weights (>= kMinWeight)

  /// Per unknown: s_r = sqrt(c_0 c_1), c_k = 2 (1/d-_k + 1/d+_k) over plane k's two
  /// network edges (d = chord^alpha). Row r of (6) times c_k is, on plane k's entries,
  /// -1/d of each edge: symmetric (d is the edge's, the same from both ends). Row r times
  /// s_r is symmetric up to the ratio of the vertex's two planes (measured within ~5x on
  /// Example 1, where the rows themselves differ by 1e3): what smoothed aggregation needs
  /// (docs/design.md). Empty for systems not built by assemble_system (scale 1).
  std::vector<double> symmetric_scale;

  std::size_t unknowns() const { return unknown_vertex.size(); }
  std::size_t nonzeros() const { return columns.size(); }
};

/// One row of (6) from its vertex's position p and its four network neighbours' positions
/// q (slot order {P-_0, P+_0, P-_1, P+_1}), each an unknown (column[s]) or fixed
/// (column[s] == kFixedColumn, at fixed_uv[s]): the arithmetic of assemble_system's rows, in
/// one place, so that a distributed assembly (lib/distributed, global columns) makes the
/// same bits. Entries: `diagonal` with 1, then -w/2 per unknown neighbour (a column met twice
/// summed), sorted by column; fixed neighbours' w/2 uv go to rhs.
inline constexpr std::uint64_t kFixedColumn = ~std::uint64_t{0};
struct SystemRow {
  std::array<double, 4> weights{};  ///< curve weights per slot (each plane's pair sums to one)
  std::array<std::uint64_t, 5> columns{};
  std::array<double, 5> values{};
  std::uint8_t count = 0;  ///< entries used
  Vec2 rhs{0.0, 0.0};
  double min_weight = 1.0;     ///< the row's smallest weight
  double max_log_ratio = 0.0;  ///< max over both planes of |ln d+ - ln d-|
  double symmetric_scale = 1.0;  ///< ConvexSystem::symmetric_scale's entry
  /// The first slot whose distance is not finite (not_finite) or not > 0; -1: none (the
  /// other fields are then valid).
  int bad_slot = -1;
  bool not_finite = false;
};
SystemRow system_row(std::uint64_t diagonal, const Vec3& p, const std::array<Vec3, 4>& q,
                     const std::array<std::uint64_t, 4>& column,
                     const std::array<Vec2, 4>& fixed_uv, double alpha);

/// Assembles (6). Throws InvalidInput naming the vertex if an interior edge vertex lacks a
/// network neighbour (Theorem 2 broken), a network edge has zero length (coincident
/// points), a position is not finite, a boundary vertex of the network is not on the
/// loop of `boundary`, or a cell vertex is adjacent to another cell vertex; and if alpha
/// makes a weight smaller than kMinWeight (naming the largest usable |alpha|).
/// `progress` (progress.hpp) gets stage "assemble" between blocks of rows.
ConvexSystem assemble_system(const IsoSurface& surface, const FourStarNetwork& network,
                             const BoundaryMap& boundary, double alpha,
                             const ProgressHook& progress = {});

/// ||rhs - A x||_F / ||rhs||_F over u and v together (0 if rhs is zero and x solves it).
/// The same measure for every solver. Deterministic: fixed blocks of rows, partial sums
/// added in block order, whatever the number of threads.
double relative_residual(const ConvexSystem& system, std::span<const Vec2> x);

/// uv of every mesh vertex from the unknowns' values: unknowns, boundary, then cell
/// vertices as means of their neighbours.
std::vector<Vec2> compose_uv(const ConvexSystem& system, std::span<const Vec2> x);

/// Distance between two uv sets (per vertex Euclidean): max and root mean square.
struct UvDistance {
  double max = 0.0;
  double rms = 0.0;
};
UvDistance uv_distance(std::span<const Vec2> a, std::span<const Vec2> b);

}  // namespace isoparam
