// Cutting a tagged surface along its own mesh edges (disks.hpp): the generic split by
// wedges, lattice-plane cuts along the 4*-network, and general planes snapped to it.
//
// The split, per vertex (in parallel): the corners of the triangles at a vertex v start
// apart, and two are joined when their triangles share an edge (v, w) used by no third
// triangle and not cut (a small union-find over the vertex's corners). The sets are v's
// wedges. This never needs a walk around the vertex, so it works the same on boundary
// vertices, on vertices where several cut edges meet, and on bowties (which it separates).
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <string>

#include "detail/mesh_graph.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/vec.hpp"

namespace isoparam {

using detail::edge_key;
using detail::kNil;

CutSurface cut_along_edges(const IsoSurface& surface,
                           std::span<const std::array<std::uint32_t, 2>> edges) {
  const TriMesh& mesh = surface.mesh;
  if (surface.tags.size() != mesh.num_vertices())
    throw InvalidInput("cut: the surface has " + std::to_string(surface.tags.size()) +
                       " tags for " + std::to_string(mesh.num_vertices()) + " vertices");
  const std::size_t nv = mesh.num_vertices(), nt = mesh.num_triangles();
  if (nv >= kNil || nt > (std::size_t{kNil} - 1) / 3)
    throw InvalidInput("cut: too many vertices or triangles (at most 2^32 - 2 of each)");
  for (std::size_t t = 0; t < nt; ++t) {
    const Triangle& tri = mesh.triangles[t];
    if (tri[0] >= nv || tri[1] >= nv || tri[2] >= nv)
      throw InvalidInput("cut: triangle " + std::to_string(t) +
                         " refers to a vertex >= " + std::to_string(nv));
    if (tri[0] == tri[1] || tri[1] == tri[2] || tri[0] == tri[2])
      throw InvalidInput("cut: triangle " + std::to_string(t) +
                         " has a repeated vertex; remove degenerate triangles first");
  }
  // The corners at each vertex, in increasing corner id (h = 3 t + c).
  std::vector<std::uint32_t> corner_offset(nv + 1, 0);
  for (const Triangle& tri : mesh.triangles)
    for (std::uint32_t v : tri) ++corner_offset[v + 1];
  for (std::size_t v = 0; v < nv; ++v) corner_offset[v + 1] += corner_offset[v];
  std::vector<std::uint32_t> corners(corner_offset[nv]);
  {
    std::vector<std::uint32_t> fill(corner_offset.begin(), corner_offset.end() - 1);
    for (std::size_t t = 0; t < nt; ++t)
      for (std::uint32_t c = 0; c < 3; ++c)
        corners[fill[mesh.triangles[t][c]]++] = static_cast<std::uint32_t>(t * 3 + c);
  }
  auto other = [&](std::uint32_t h, int k) {  // the k-th other vertex of corner h's triangle
    const Triangle& tri = mesh.triangles[h / 3];
    return tri[(h % 3 + 1 + static_cast<std::uint32_t>(k)) % 3];
  };
  // The cut edges, sorted; each must be a mesh edge.
  std::vector<std::uint64_t> cut_keys;
  cut_keys.reserve(edges.size());
  std::vector<std::uint8_t> on_cut(nv, 0);
  for (const auto& e : edges) {
    bool found = e[0] < nv && e[1] < nv && e[0] != e[1];
    if (found) {
      found = false;
      for (std::uint32_t i = corner_offset[e[0]]; i < corner_offset[e[0] + 1] && !found; ++i)
        found = other(corners[i], 0) == e[1] || other(corners[i], 1) == e[1];
    }
    if (!found)
      throw InvalidInput("cut: (" + std::to_string(e[0]) + ", " + std::to_string(e[1]) +
                         ") is not an edge of the mesh");
    cut_keys.push_back(edge_key(e[0], e[1]));
    on_cut[e[0]] = on_cut[e[1]] = 1;
  }
  std::sort(cut_keys.begin(), cut_keys.end());
  cut_keys.erase(std::unique(cut_keys.begin(), cut_keys.end()), cut_keys.end());
  auto is_cut = [&](std::uint32_t a, std::uint32_t b) {
    return on_cut[a] && on_cut[b] &&
           std::binary_search(cut_keys.begin(), cut_keys.end(), edge_key(a, b));
  };

  // Wedges, per vertex and in parallel: two corners at v are joined when their triangles
  // share an edge (v, w) that no other triangle uses and that is not cut. local[h] is the
  // wedge of corner h at its vertex, numbered by first corner.
  std::vector<std::uint32_t> local(nt * 3, 0), wedges(nv, 0);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, nv, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
        std::vector<std::uint32_t> parent;
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
          const std::uint32_t b = corner_offset[v], m = corner_offset[v + 1] - b;
          parent.resize(m);
          for (std::uint32_t i = 0; i < m; ++i) parent[i] = i;
          auto find = [&](std::uint32_t x) {
            while (parent[x] != x) x = parent[x] = parent[parent[x]];
            return x;
          };
          for (std::uint32_t i = 0; i < m; ++i)
            for (int k = 0; k < 2; ++k) {
              const std::uint32_t w = other(corners[b + i], k);
              std::uint32_t match = kNil, count = 0;
              for (std::uint32_t j = 0; j < m; ++j)
                if (j != i && (other(corners[b + j], 0) == w || other(corners[b + j], 1) == w)) {
                  match = j;
                  ++count;
                }
              if (count != 1 || match < i || is_cut(static_cast<std::uint32_t>(v), w)) continue;
              const std::uint32_t x = find(i), y = find(match);
              if (x != y) parent[std::max(x, y)] = std::min(x, y);
            }
          // Number the wedges by their first corner.
          std::uint32_t n = 0;
          for (std::uint32_t i = 0; i < m; ++i) {
            const std::uint32_t root = find(i);
            if (root == i) {
              local[corners[b + i]] = n++;
            } else {
              local[corners[b + i]] = local[corners[b + root]];
            }
          }
          wedges[v] = n;
        }
      });

  CutSurface out;
  std::vector<std::uint32_t> first_new(nv + 1, 0);  // new ids of vertex v's extra wedges
  for (std::size_t v = 0; v < nv; ++v)
    first_new[v + 1] = first_new[v] + (wedges[v] > 0 ? wedges[v] - 1 : 0);
  if (std::uint64_t{nv} + first_new[nv] >= kNil)
    throw InvalidInput("cut: too many vertices after the cut");
  out.duplicated_vertices = first_new[nv];
  const auto total = static_cast<std::uint32_t>(nv + first_new[nv]);
  std::vector<std::uint32_t> new_id(nt * 3);
  out.original_vertex.resize(total);
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, nv, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
          out.original_vertex[v] = static_cast<std::uint32_t>(v);
          for (std::uint32_t k = 1; k < wedges[v]; ++k)
            out.original_vertex[nv + first_new[v] + k - 1] = static_cast<std::uint32_t>(v);
          for (std::uint32_t i = corner_offset[v]; i < corner_offset[v + 1]; ++i) {
            const std::uint32_t l = local[corners[i]];
            new_id[corners[i]] = l == 0 ? static_cast<std::uint32_t>(v)
                                        : static_cast<std::uint32_t>(nv + first_new[v] + l - 1);
          }
        }
      });

  // Statistics over the edges that the split actually separated (a cut edge whose two
  // triangles still share both end points, e.g. a slit with no end on the boundary, stays).
  bool have_box = false;
  for (const std::uint64_t key : cut_keys) {
    const std::uint32_t a = detail::key_lo(key), b = detail::key_hi(key);
    std::uint32_t h[2] = {kNil, kNil}, count = 0;
    for (std::uint32_t i = corner_offset[a]; i < corner_offset[a + 1]; ++i)
      if (other(corners[i], 0) == b || other(corners[i], 1) == b) {
        if (count < 2) h[count] = corners[i];
        ++count;
      }
    if (count != 2) continue;  // a boundary (or non-manifold) edge: nothing to separate
    auto corner_of = [&](std::uint32_t hh, std::uint32_t v) {
      const Triangle& tri = mesh.triangles[hh / 3];
      return hh / 3 * 3 + (tri[0] == v ? 0u : tri[1] == v ? 1u : 2u);
    };
    if (new_id[h[0]] == new_id[h[1]] && new_id[corner_of(h[0], b)] == new_id[corner_of(h[1], b)])
      continue;
    ++out.cut_edges;
    const Vec3& pa = mesh.positions[a];
    const Vec3& pb = mesh.positions[b];
    out.cut_length += detail::distance(pa, pb);
    for (const Vec3* p : {&pa, &pb})
      for (std::size_t f = 0; f < 3; ++f) {
        out.cut_bbox_min[f] = have_box ? std::min(out.cut_bbox_min[f], (*p)[f]) : (*p)[f];
        out.cut_bbox_max[f] = have_box ? std::max(out.cut_bbox_max[f], (*p)[f]) : (*p)[f];
      }
    have_box = true;
  }

  IsoSurface& s = out.surface;
  s.lattice = surface.lattice;
  s.iso = surface.iso;
  s.stats = surface.stats;
  s.mesh.positions.resize(total);
  s.tags.resize(total);
  for (std::uint32_t v = 0; v < total; ++v) {
    s.mesh.positions[v] = mesh.positions[out.original_vertex[v]];
    s.tags[v] = surface.tags[out.original_vertex[v]];
  }
  s.mesh.triangles.resize(nt);
  for (std::size_t t = 0; t < nt; ++t)
    for (std::size_t c = 0; c < 3; ++c) s.mesh.triangles[t][c] = new_id[t * 3 + c];
  return out;
}

namespace {

bool on_lattice_plane(const VertexTag& t, const LatticePlane& p) {
  return t.on_edge() && t.axis() != p.family && detail::tag_coord(t, p.family) == p.index;
}

}  // namespace

CutSurface cut_along_lattice_plane(const IsoSurface& surface, const LatticePlane& plane) {
  if (plane.family > 2)
    throw InvalidInput("cut: lattice plane family " + std::to_string(plane.family) +
                       " does not exist (0: x, 1: y, 2: z)");
  if (surface.tags.size() != surface.mesh.num_vertices())
    throw InvalidInput("cut: the surface has " + std::to_string(surface.tags.size()) +
                       " tags for " + std::to_string(surface.mesh.num_vertices()) + " vertices");
  std::vector<std::array<std::uint32_t, 2>> edges;
  const auto nv = static_cast<std::uint32_t>(surface.mesh.num_vertices());
  for (const Triangle& tri : surface.mesh.triangles)
    for (std::size_t c = 0; c < 3; ++c) {
      const std::uint32_t a = tri[c], b = tri[(c + 1) % 3];
      if (a >= nv || b >= nv || a > b) continue;  // each interior edge seen once this way
      if (on_lattice_plane(surface.tags[a], plane) && on_lattice_plane(surface.tags[b], plane))
        edges.push_back({a, b});
    }
  // Edges seen from the other triangle (a > b there) are the same edges; boundary edges
  // traversed only as a > b are already boundary and need no cut.
  return cut_along_edges(surface, edges);
}

CutSurface cut_along_plane(const IsoSurface& surface, const Vec3& normal, double offset) {
  const double nn = normal[0] * normal[0] + normal[1] * normal[1] + normal[2] * normal[2];
  if (!std::isfinite(nn) || !(nn > 0.0) || !std::isfinite(offset))
    throw InvalidInput("cut: the plane needs a finite, non-zero normal and a finite offset (got (" +
                       format_double(normal[0]) + ", " + format_double(normal[1]) + ", " +
                       format_double(normal[2]) + ") . p = " + format_double(offset) + ")");
  if (surface.tags.size() != surface.mesh.num_vertices())
    throw InvalidInput("cut: the surface has " + std::to_string(surface.tags.size()) +
                       " tags for " + std::to_string(surface.mesh.num_vertices()) + " vertices");
  const TriMesh& mesh = surface.mesh;
  const detail::EdgeTable table = detail::build_edge_table(mesh, "cut");
  const detail::Patches patches = detail::build_patches(surface, table);
  std::vector<double> area(patches.count, 0.0);
  std::vector<Vec3> centre(patches.count, Vec3{0, 0, 0});
  for (std::size_t t = 0; t < mesh.num_triangles(); ++t) {
    const Triangle& tri = mesh.triangles[t];
    const Vec3& a = mesh.positions[tri[0]];
    const Vec3& b = mesh.positions[tri[1]];
    const Vec3& c = mesh.positions[tri[2]];
    const Vec3 u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    const Vec3 x{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    // A tiny weight keeps zero-area triangles from dividing by zero below.
    const double w = 0.5 * std::sqrt(x[0] * x[0] + x[1] * x[1] + x[2] * x[2]) + 1e-300;
    const std::uint32_t p = patches.patch[t];
    area[p] += w;
    for (std::size_t f = 0; f < 3; ++f) centre[p][f] += w * (a[f] + b[f] + c[f]) / 3.0;
  }
  std::vector<std::uint8_t> side(patches.count, 0);
  for (std::uint32_t p = 0; p < patches.count; ++p) {
    const double s =
        (normal[0] * centre[p][0] + normal[1] * centre[p][1] + normal[2] * centre[p][2]) / area[p];
    side[p] = s > offset ? 1 : 0;
  }
  std::vector<std::array<std::uint32_t, 2>> edges;
  for (std::size_t e = 0; e < table.size(); ++e) {
    if (table.count(e) != 2) continue;
    const std::uint32_t t0 = table.halfedge(e, 0) / 3, t1 = table.halfedge(e, 1) / 3;
    if (side[patches.patch[t0]] != side[patches.patch[t1]])
      edges.push_back({detail::key_lo(table.keys[e]), detail::key_hi(table.keys[e])});
  }
  return cut_along_edges(surface, edges);
}

std::string PlaneCut::describe() const {
  if (lattice) {
    const char* n = plane.family == 0 ? "x" : plane.family == 1 ? "y" : "z";
    return std::string(n) + " = " + std::to_string(plane.index);
  }
  return "plane (" + format_double(normal[0]) + ", " + format_double(normal[1]) + ", " +
         format_double(normal[2]) + ") . p = " + format_double(offset);
}

namespace {

bool parse_double(const std::string& s, double& out) {
  if (s.empty()) return false;
  const char* b = s.data();
  const char* e = s.data() + s.size();
  if (*b == '+') ++b;
  const auto r = std::from_chars(b, e, out);
  return r.ec == std::errc() && r.ptr == e && std::isfinite(out);
}

}  // namespace

PlaneCut parse_plane_cut(const std::string& text) {
  const std::string forms =
      "expected x=I, y=J or z=K (a lattice plane, integer index) or n=A,B,C:D (the plane "
      "A x + B y + C z = D in world units)";
  std::string t;
  for (char ch : text)
    if (ch != ' ') t += ch;
  const auto eq = t.find('=');
  if (eq == std::string::npos || eq == 0) throw InvalidInput("cut plane '" + text + "': " + forms);
  const std::string name = t.substr(0, eq), value = t.substr(eq + 1);
  PlaneCut c;
  if (name == "x" || name == "y" || name == "z") {
    long long idx = 0;
    const auto r = std::from_chars(value.data(), value.data() + value.size(), idx);
    if (value.empty() || r.ec != std::errc() || r.ptr != value.data() + value.size() ||
        idx < -2147483647LL || idx > 2147483647LL)
      throw InvalidInput("cut plane '" + text + "': the index '" + value + "' is not an integer; " +
                         forms);
    c.lattice = true;
    c.plane.family = static_cast<std::uint8_t>(name == "x" ? 0 : name == "y" ? 1 : 2);
    c.plane.index = static_cast<std::int32_t>(idx);
    return c;
  }
  if (name == "n") {
    const auto colon = value.find(':');
    if (colon == std::string::npos) throw InvalidInput("cut plane '" + text + "': " + forms);
    std::string nums = value.substr(0, colon);
    double v[3];
    std::size_t start = 0;
    for (int i = 0; i < 3; ++i) {
      const auto comma = nums.find(',', start);
      const std::string part = nums.substr(
          start, i < 2 ? (comma == std::string::npos ? std::string::npos : comma - start)
                       : std::string::npos);
      if ((i < 2 && comma == std::string::npos) || !parse_double(part, v[i]))
        throw InvalidInput("cut plane '" + text + "': the normal '" + nums +
                           "' is not three numbers A,B,C; " + forms);
      start = comma + 1;
    }
    double d = 0;
    if (!parse_double(value.substr(colon + 1), d))
      throw InvalidInput("cut plane '" + text + "': the offset '" + value.substr(colon + 1) +
                         "' is not a number; " + forms);
    if (v[0] == 0.0 && v[1] == 0.0 && v[2] == 0.0)
      throw InvalidInput("cut plane '" + text + "': the normal is zero; " + forms);
    c.lattice = false;
    c.normal = {v[0], v[1], v[2]};
    c.offset = d;
    return c;
  }
  throw InvalidInput("cut plane '" + text + "': unknown name '" + name + "'; " + forms);
}

CutSurface apply_plane_cut(const IsoSurface& surface, const PlaneCut& cut) {
  return cut.lattice ? cut_along_lattice_plane(surface, cut.plane)
                     : cut_along_plane(surface, cut.normal, cut.offset);
}

}  // namespace isoparam
