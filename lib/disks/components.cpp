// Choosing components (disks.hpp): by index, by area rank, by a seed lattice point, or all
// above an area fraction.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <numeric>
#include <string>

#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/vec.hpp"

namespace isoparam {

void ComponentChoice::validate() const {
  if (!(min_area_fraction >= 0.0 && min_area_fraction <= 1.0))
    throw InvalidInput("component choice: min_area_fraction must be in [0, 1], got " +
                       format_double(min_area_fraction));
}

std::string ComponentChoice::describe() const {
  switch (rule) {
    case ComponentRule::Largest:
      return "largest";
    case ComponentRule::Index:
      return "index " + std::to_string(index);
    case ComponentRule::Rank:
      return "rank " + std::to_string(index) + " by area";
    case ComponentRule::Seed:
      return "seed " + std::to_string(seed[0]) + "," + std::to_string(seed[1]) + "," +
             std::to_string(seed[2]);
    case ComponentRule::All:
      return "all (>= " + format_double(min_area_fraction * 100.0) + "% of the largest's area)";
  }
  return "largest";
}

namespace {

bool parse_u32(const std::string& s, std::uint32_t& out) {
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool parse_i64(const std::string& s, std::int64_t& out) {
  if (s.empty()) return false;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), out);
  return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

void check_topology(const IsoSurface& surface, const Topology& topo, const char* what) {
  if (topo.vertices != surface.mesh.num_vertices() ||
      topo.component_of_vertex.size() != surface.mesh.num_vertices())
    throw InvalidInput(std::string(what) + ": the topology describes " +
                       std::to_string(topo.vertices) + " vertices, the surface has " +
                       std::to_string(surface.mesh.num_vertices()) + "; analyze the same mesh");
  if (topo.components.empty())
    throw InvalidInput(std::string(what) + ": the surface has no component (no triangles)");
}

}  // namespace

ComponentChoice parse_component_choice(const std::string& text) {
  const std::string forms =
      "expected 'largest', 'all', an index K (components are numbered largest first by "
      "triangles), 'rank:K' (K-th largest by area) or 'seed:I,J,K' (the component around "
      "that lattice point)";
  ComponentChoice c;
  if (text == "largest") return c;
  if (text == "all") {
    c.rule = ComponentRule::All;
    return c;
  }
  if (text.rfind("rank:", 0) == 0) {
    c.rule = ComponentRule::Rank;
    if (!parse_u32(text.substr(5), c.index))
      throw InvalidInput("component '" + text + "': the rank is not a non-negative integer; " +
                         forms);
    return c;
  }
  if (text.rfind("seed:", 0) == 0) {
    c.rule = ComponentRule::Seed;
    const std::string rest = text.substr(5);
    std::size_t start = 0;
    for (int i = 0; i < 3; ++i) {
      const auto comma = rest.find(',', start);
      const bool last = i == 2;
      if (!last && comma == std::string::npos)
        throw InvalidInput("component '" + text + "': the seed needs three integers I,J,K; " +
                           forms);
      const std::string part = rest.substr(start, last ? std::string::npos : comma - start);
      if (!parse_i64(part, c.seed[static_cast<std::size_t>(i)]))
        throw InvalidInput("component '" + text + "': '" + part + "' is not an integer; " + forms);
      start = comma + 1;
    }
    return c;
  }
  c.rule = ComponentRule::Index;
  if (!parse_u32(text, c.index)) throw InvalidInput("component '" + text + "': " + forms);
  return c;
}

std::uint32_t component_by_area_rank(const Topology& topo, std::uint32_t rank) {
  const std::size_t n = topo.components.size();
  if (rank >= n)
    throw InvalidInput("component rank " + std::to_string(rank) +
                       " does not exist: the surface has " + std::to_string(n) +
                       " components (rank 0 is the largest by area)");
  std::vector<std::uint32_t> order(n);
  std::iota(order.begin(), order.end(), 0u);
  std::stable_sort(order.begin(), order.end(), [&](std::uint32_t a, std::uint32_t b) {
    return topo.components[a].area > topo.components[b].area;
  });
  return order[rank];
}

std::uint32_t select_by_seed(const IsoSurface& surface, const Topology& topo, const Index3& seed,
                             std::string* how) {
  check_topology(surface, topo, "select by seed");
  const TriMesh& mesh = surface.mesh;
  const Vec3 p = surface.lattice.world(static_cast<double>(seed[0]), static_cast<double>(seed[1]),
                                       static_cast<double>(seed[2]));
  const std::size_t nc = topo.components.size();
  // Nearest vertex per component.
  std::vector<double> nearest(nc, std::numeric_limits<double>::infinity());
  for (std::size_t v = 0; v < mesh.num_vertices(); ++v) {
    const std::uint32_t c = topo.component_of_vertex[v];
    if (c == kNoComponent) continue;
    const Vec3& q = mesh.positions[v];
    const double d = (q[0] - p[0]) * (q[0] - p[0]) + (q[1] - p[1]) * (q[1] - p[1]) +
                     (q[2] - p[2]) * (q[2] - p[2]);
    nearest[c] = std::min(nearest[c], d);
  }
  // Ray parity per closed component: the ray p + s r, s > 0, in a fixed direction chosen
  // to avoid the lattice's planes and diagonals (it meets no vertex or edge generically).
  const Vec3 r{0.8067498968, 0.4762871, 0.3498632211};
  std::vector<std::uint32_t> crossings(nc, 0);
  for (const Triangle& tri : mesh.triangles) {
    const std::uint32_t c = topo.component_of_vertex[tri[0]];
    if (c == kNoComponent || topo.components[c].boundary_loops != 0) continue;
    const Vec3& a = mesh.positions[tri[0]];
    const Vec3& b = mesh.positions[tri[1]];
    const Vec3& d = mesh.positions[tri[2]];
    // Moller-Trumbore.
    const Vec3 e1{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, e2{d[0] - a[0], d[1] - a[1], d[2] - a[2]};
    const Vec3 h{r[1] * e2[2] - r[2] * e2[1], r[2] * e2[0] - r[0] * e2[2],
                 r[0] * e2[1] - r[1] * e2[0]};
    const double det = e1[0] * h[0] + e1[1] * h[1] + e1[2] * h[2];
    if (det == 0.0) continue;
    const double inv = 1.0 / det;
    const Vec3 s{p[0] - a[0], p[1] - a[1], p[2] - a[2]};
    const double u = (s[0] * h[0] + s[1] * h[1] + s[2] * h[2]) * inv;
    if (u < 0.0 || u > 1.0) continue;
    const Vec3 q{s[1] * e1[2] - s[2] * e1[1], s[2] * e1[0] - s[0] * e1[2],
                 s[0] * e1[1] - s[1] * e1[0]};
    const double v = (r[0] * q[0] + r[1] * q[1] + r[2] * q[2]) * inv;
    if (v < 0.0 || u + v > 1.0) continue;
    const double t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) * inv;
    if (t > 0.0) ++crossings[c];
  }
  std::uint32_t best = kNoComponent;
  for (std::uint32_t c = 0; c < nc; ++c)
    if (crossings[c] % 2 == 1 && (best == kNoComponent || nearest[c] < nearest[best])) best = c;
  if (best != kNoComponent) {
    if (how) *how = "inside";
    return best;
  }
  best = 0;
  for (std::uint32_t c = 1; c < nc; ++c)
    if (nearest[c] < nearest[best]) best = c;
  if (how) *how = "nearest";
  return best;
}

std::vector<std::uint32_t> choose_components(const IsoSurface& surface, const Topology& topo,
                                             const ComponentChoice& choice) {
  choice.validate();
  check_topology(surface, topo, "choose components");
  const std::size_t n = topo.components.size();
  switch (choice.rule) {
    case ComponentRule::Largest:
      return {0};
    case ComponentRule::Index:
      if (choice.index >= n)
        throw InvalidInput("component " + std::to_string(choice.index) +
                           " does not exist: the surface has " + std::to_string(n) +
                           " components, numbered from 0, largest first (by triangles)");
      return {choice.index};
    case ComponentRule::Rank:
      return {component_by_area_rank(topo, choice.index)};
    case ComponentRule::Seed:
      return {select_by_seed(surface, topo, choice.seed)};
    case ComponentRule::All: {
      double largest = 0.0;
      for (const ComponentInfo& c : topo.components) largest = std::max(largest, c.area);
      std::vector<std::uint32_t> out;
      for (std::uint32_t c = 0; c < n; ++c)
        if (topo.components[c].area >= choice.min_area_fraction * largest) out.push_back(c);
      return out;
    }
  }
  return {0};
}

}  // namespace isoparam
