// The distributed flatten (distributed.hpp, docs/distributed.md), after the extraction:
//   topology across ranks: an edge is counted by the owner of its end point with the
//     smaller global id, which holds every triangle at that vertex (the ghost cell layer),
//     so Euler characteristic, boundary, non-manifold and misoriented edges are sums;
//     components are a union over the ghost identifications (labels gathered to the root);
//     boundary edges are gathered and stitched into loops on the root;
//   the boundary map (eq. 1) on the root, broadcast (it is O(boundary));
//   each rank's rows of (6) by system_row() (lib/solve: the one-process rows' arithmetic),
//     columns numbered by an exclusive scan in the one-process unknown order;
//   hypre: a ParCSR matrix through HYPRE_IJMatrix, BoomerAMG (HMIS, extended+i truncated to
//     4, one level of aggressive coarsening) preconditioning GMRES(30); one setup, u and v
//     solved one after the other;
//   uv of the ghosts from their owners, cell vertices as means, gathered to the root.

#include <algorithm>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <numeric>
#include <span>
#include <sstream>

#include <sys/resource.h>

#include "collective.hpp"
#include "hypre_solve.hpp"
#include "isoparam/detail/json_text.hpp"
#include "isoparam/detail/timing.hpp"
#include "isoparam/distributed.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/network.hpp"
#include "isoparam/quality.hpp"
#include "isoparam/system.hpp"

namespace isoparam {

using detail::collectively;
using detail::comm_rank;
using detail::comm_size;
using detail::seconds_since;
using detail::solve_with_hypre;
using detail::HypreSolve;
using detail::check_hypre_rows;
using Clock = detail::Clock;

namespace {

struct UnionFind {
  std::vector<std::uint32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0u); }
  std::uint32_t find(std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(std::uint32_t a, std::uint32_t b) {
    a = find(a), b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

struct BoundaryEdge {
  std::uint64_t from, to;  // global ids, along the triangle that uses the edge
  std::uint64_t label;     // the local component label of `from` (see below)
  Vec3 position;           // of `from`
};

// Per local component label (the smallest global id of a connected piece of a rank's
// triangles): what the rank counts of it (owned vertices, the edges it counts, owned
// triangles), summed per component on the root.
struct LabelCounts {
  std::uint64_t label = 0;
  std::int64_t vertices = 0, edges = 0, triangles = 0;
};

// Keeps the local vertices with keep[v] and the triangles on them (a component: all or
// none of a triangle's corners), renumbered in the same order on every rank (owned ones by
// an exclusive scan, the ghosts' new ids from their owners), with the ghost lists filtered
// alike on both sides (a ghost and its owned original are in the same component). Returns
// the kept vertices' global ids before (collective).
std::vector<std::uint64_t> keep_vertices(MPI_Comm comm, DistributedSurface& ds,
                                         const std::vector<std::uint8_t>& keep) {
  const std::size_t nl = ds.global_id.size();
  std::uint64_t owned = 0, owned_tris = 0;
  for (std::uint32_t v = 0; v < ds.owned_vertices; ++v) owned += keep[v];
  for (std::uint32_t t = 0; t < ds.owned_triangles; ++t) owned_tris += keep[ds.local.mesh.triangles[t][0]];
  std::array<std::uint64_t, 2> mine{owned, owned_tris}, offset{0, 0}, total{0, 0};
  MPI_Exscan(mine.data(), offset.data(), 2, MPI_UINT64_T, MPI_SUM, comm);
  if (comm_rank(comm) == 0) offset = {0, 0};
  MPI_Allreduce(mine.data(), total.data(), 2, MPI_UINT64_T, MPI_SUM, comm);
  std::vector<std::uint64_t> fresh(nl, 0);
  std::uint64_t g = offset[0];
  for (std::uint32_t v = 0; v < ds.owned_vertices; ++v)
    if (keep[v]) fresh[v] = g++;
  ds.exchange(comm, fresh);  // the ghosts' new ids, through the old lists
  constexpr std::uint32_t kGone = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> index(nl, kGone);
  std::vector<std::uint64_t> before;
  std::uint32_t c = 0;
  TriMesh& m = ds.local.mesh;
  for (std::size_t v = 0; v < nl; ++v) {
    if (!keep[v]) continue;
    index[v] = c;
    m.positions[c] = m.positions[v];
    ds.local.tags[c] = ds.local.tags[v];
    before.push_back(ds.global_id[v]);
    ds.global_id[c] = fresh[v];
    if (v >= ds.owned_vertices)
      ds.ghost_owner[c - owned] = ds.ghost_owner[v - ds.owned_vertices];
    ++c;
  }
  m.positions.resize(c);
  ds.local.tags.resize(c);
  ds.global_id.resize(c);
  ds.ghost_owner.resize(c - owned);
  std::size_t kept_tris = 0;
  for (const Triangle& t : m.triangles)
    if (keep[t[0]]) m.triangles[kept_tris++] = {index[t[0]], index[t[1]], index[t[2]]};
  m.triangles.resize(kept_tris);
  for (auto* lists : {&ds.asked, &ds.served})
    for (std::vector<std::uint32_t>& l : *lists) {
      std::size_t o = 0;
      for (std::uint32_t v : l)
        if (keep[v]) l[o++] = index[v];
      l.resize(o);
    }
  ds.owned_vertices = static_cast<std::uint32_t>(owned);
  ds.owned_triangles = static_cast<std::uint32_t>(owned_tris);
  ds.vertex_offset = offset[0];
  ds.triangle_offset = offset[1];
  ds.global_vertices = total[0];
  ds.global_triangles = total[1];
  return before;
}

std::string vertex_text(const VertexTag& t) {
  static const char* kinds[] = {"x-edge", "y-edge", "z-edge", "cell"};
  return std::string(kinds[static_cast<int>(t.kind()) & 3]) + " at " + std::to_string(t.i()) + "," +
         std::to_string(t.j()) + "," + std::to_string(t.k());
}

// Sums over ranks of int64 counters.
template <std::size_t N>
std::array<std::int64_t, N> sum_all(MPI_Comm comm, const std::array<std::int64_t, N>& mine) {
  std::array<std::int64_t, N> out{};
  MPI_Allreduce(mine.data(), out.data(), static_cast<int>(N), MPI_INT64_T, MPI_SUM, comm);
  return out;
}

}  // namespace

FlattenResult flatten_distributed(MPI_Comm comm, const ScalarField& field,
                                  const FlattenOptions& options, std::vector<RankReport>* ranks,
                                  int root, DistributedMesh* local) {
  const int rank = comm_rank(comm), nranks = comm_size(comm);
  const Clock::time_point t_start = Clock::now();
  RankReport me;
  Box region;
  const ParamOptions& po = options.param;
  collectively(comm, [&] {
    if (root < 0 || root >= nranks)
      throw InvalidInput("flatten (distributed): root rank " + std::to_string(root) +
                         " is not a rank of the communicator (" + std::to_string(nranks) + ")");
    options.validate();
    const char* no = "is not supported over MPI ranks";
    if (options.max_bytes || options.mc.max_bytes || po.max_bytes)
      throw InvalidInput(std::string("flatten (distributed): a memory budget (max_bytes) ") +
                         no + "; leave it at 0");
    if (po.solver != SolverKind::Auto)
      throw InvalidInput("flatten (distributed): the solve is hypre's BoomerAMG inside GMRES; "
                         "leave ParamOptions::solver at auto (got " + to_string(po.solver) + ")");
    if (options.mc.progress || options.mc.progress_hook || po.progress || po.progress_hook ||
        options.quality.progress_hook)
      throw InvalidInput(std::string("flatten (distributed): the stages' progress hooks ") + no +
                         "; set FlattenOptions::progress, which every rank polls at the same "
                         "points");
    region = crop_region(options.crop, field.lattice(), "flatten", field.describe());
  });

  // Cancellation: every rank polls the hook at the same points (between the phases, and
  // at every GMRES iteration through the preconditioner) and they agree.
  detail::CollectiveCancel cancel(comm, options.progress);
  cancel.check("extract", 0.0);

  // Extract.
  Clock::time_point t0 = Clock::now();
  McOptions mc = options.mc;
  mc.region = region;
  DistributedSurface ds = extract_distributed(comm, field, options.iso, mc);
  me.extract = seconds_since(t0);
  cancel.check("extract", 1.0);
  if (ds.global_triangles == 0)
    throw InvalidInput("flatten: the surface at iso " + format_double(options.iso) +
                       " is empty: no lattice edge of " + field.describe() +
                       (options.crop.empty() ? "" : " inside the crop " + region.to_string()) +
                       " crosses it; pick an isovalue inside the data range" + (options.crop.empty() ? "" : " or a larger crop"));

  // Topology across ranks.
  t0 = Clock::now();
  const TriMesh& mesh = ds.local.mesh;
  const MeshArray<VertexTag>& tags = ds.local.tags;
  const std::vector<std::uint64_t>& gid = ds.global_id;
  std::size_t nl = tags.size();

  // Components: local labels (smallest global id of a piece of this rank's triangles),
  // identified across ranks at the ghosts.
  UnionFind uf(nl);
  for (const Triangle& tr : mesh.triangles) {
    uf.unite(tr[0], tr[1]);
    uf.unite(tr[1], tr[2]);
  }
  std::vector<std::uint64_t> label(nl, std::numeric_limits<std::uint64_t>::max());
  for (std::uint32_t v = 0; v < nl; ++v) {
    std::uint64_t& l = label[uf.find(v)];
    l = std::min(l, gid[v]);
  }
  for (std::uint32_t v = 0; v < nl; ++v) label[v] = label[uf.find(v)];
  std::vector<std::uint64_t> lab = label;  // the distinct local labels, sorted
  std::sort(lab.begin(), lab.end());
  lab.erase(std::unique(lab.begin(), lab.end()), lab.end());
  std::vector<LabelCounts> counts(lab.size());
  for (std::size_t i = 0; i < lab.size(); ++i) counts[i].label = lab[i];
  auto counts_of = [&](std::uint32_t v) -> LabelCounts& {
    return counts[static_cast<std::size_t>(std::lower_bound(lab.begin(), lab.end(), label[v]) -
                                           lab.begin())];
  };
  for (std::uint32_t v = 0; v < ds.owned_vertices; ++v) ++counts_of(v).vertices;

  struct HalfEdge {
    std::uint64_t lo, hi;
    std::uint32_t from, to;
    bool forward;
  };
  std::vector<HalfEdge> he;
  he.reserve(3 * mesh.triangles.size());
  std::int64_t degenerate = 0;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
    const Triangle& tr = mesh.triangles[t];
    if (tr[0] == tr[1] || tr[1] == tr[2] || tr[0] == tr[2]) {
      if (t < ds.owned_triangles) ++degenerate;
      continue;
    }
    if (t < ds.owned_triangles) ++counts_of(tr[0]).triangles;
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = tr[e], b = tr[(e + 1) % 3];
      const bool fwd = gid[a] < gid[b];
      if (!ds.owns(fwd ? a : b)) continue;  // counted by the smaller end's owner
      he.push_back({std::min(gid[a], gid[b]), std::max(gid[a], gid[b]), a, b, fwd});
    }
  }
  std::sort(he.begin(), he.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return std::tie(x.lo, x.hi, x.forward) < std::tie(y.lo, y.hi, y.forward);
  });
  std::int64_t edges = 0, nonmanifold = 0, misoriented = 0;
  std::vector<BoundaryEdge> bedges;
  for (std::size_t i = 0; i < he.size();) {
    std::size_t j = i;
    while (j < he.size() && he[j].lo == he[i].lo && he[j].hi == he[i].hi) ++j;
    ++edges;
    LabelCounts& lc = counts_of(he[i].from);
    ++lc.edges;
    const std::size_t uses = j - i;
    if (uses == 1) {
      bedges.push_back({gid[he[i].from], gid[he[i].to], lc.label, mesh.positions[he[i].from]});
    } else if (uses > 2) {
      ++nonmanifold;
    } else if (he[i].forward == he[i + 1].forward) {
      ++misoriented;
    }
    i = j;
  }
  he = {};
  const auto sums = sum_all<6>(
      comm, {static_cast<std::int64_t>(ds.owned_vertices), edges,
             static_cast<std::int64_t>(ds.owned_triangles) - degenerate,
             static_cast<std::int64_t>(bedges.size()), nonmanifold + degenerate, misoriented});
  const std::int64_t g_edges = sums[1], euler = sums[0] - sums[1] + sums[2];
  const std::uint64_t whole_vertices = ds.global_vertices, whole_triangles = ds.global_triangles;

  std::vector<std::uint64_t> owner_label = label;
  ds.exchange(comm, owner_label);
  std::vector<std::uint64_t> links;  // pairs: here, at the owner
  for (std::size_t v = ds.owned_vertices; v < nl; ++v)
    if (label[v] != owner_label[v]) links.insert(links.end(), {label[v], owner_label[v]});
  std::vector<std::uint64_t> owned_labels(label.begin(), label.begin() + ds.owned_vertices);
  std::sort(owned_labels.begin(), owned_labels.end());
  owned_labels.erase(std::unique(owned_labels.begin(), owned_labels.end()), owned_labels.end());
  counts.erase(std::remove_if(counts.begin(), counts.end(),
                              [](const LabelCounts& c) {
                                return c.vertices == 0 && c.edges == 0 && c.triangles == 0;
                              }),
               counts.end());
  const auto all_links = detail::gather_all(comm, links, root, &ds.bytes_sent);
  const auto all_labels = detail::gather_all(comm, owned_labels, root, &ds.bytes_sent);
  const auto all_counts = detail::gather_all(comm, counts, root, &ds.bytes_sent);
  const auto all_bedges = detail::gather_all(comm, bedges, root, &ds.bytes_sent);
  // On the root: the components (numbered as analyze_topology numbers them: by triangles,
  // descending, ties by smallest vertex), the one to flatten, and the boundary edges
  // stitched into loops.
  // found: components; the chosen one's loops, pinched and open boundary edges, vertices,
  // edges and triangles.
  std::array<std::int64_t, 7> found{};
  const std::int64_t wanted = options.component ? static_cast<std::int64_t>(*options.component) : 0;
  std::vector<std::uint64_t> loop_ids;  // the chosen component's first loop
  std::vector<Vec3> loop_pos;
  std::vector<std::uint64_t> keep_labels;          // the chosen component's local labels
  std::vector<ComponentInfo> infos;                // per component, on the root
  std::vector<std::vector<std::uint32_t>> loops_all;  // every loop (whole-surface ids)
  if (rank == root) {
    std::vector<std::uint64_t> names = all_labels;
    names.insert(names.end(), all_links.begin(), all_links.end());
    for (const LabelCounts& c : all_counts) names.push_back(c.label);
    std::sort(names.begin(), names.end());
    names.erase(std::unique(names.begin(), names.end()), names.end());
    auto index = [&](std::uint64_t x) {
      return static_cast<std::uint32_t>(std::lower_bound(names.begin(), names.end(), x) -
                                        names.begin());
    };
    UnionFind cu(names.size());
    for (std::size_t i = 0; i + 1 < all_links.size(); i += 2)
      cu.unite(index(all_links[i]), index(all_links[i + 1]));
    // A component per root that holds an owned label; the union keeps the smallest name as
    // root, so the root is the component's smallest vertex.
    std::vector<std::uint32_t> roots;
    for (std::uint64_t l : all_labels) roots.push_back(cu.find(index(l)));
    std::sort(roots.begin(), roots.end());
    roots.erase(std::unique(roots.begin(), roots.end()), roots.end());
    std::vector<LabelCounts> per(roots.size());
    auto component_of = [&](std::uint64_t name) {
      return static_cast<std::size_t>(
          std::lower_bound(roots.begin(), roots.end(), cu.find(index(name))) - roots.begin());
    };
    for (const LabelCounts& c : all_counts) {
      LabelCounts& p = per[component_of(c.label)];
      p.vertices += c.vertices;
      p.edges += c.edges;
      p.triangles += c.triangles;
    }
    std::vector<std::size_t> order(roots.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
      return per[x].triangles > per[y].triangles;  // roots ascending: ties by smallest vertex
    });
    std::vector<std::int64_t> number(roots.size());
    for (std::size_t c = 0; c < order.size(); ++c) number[order[c]] = static_cast<std::int64_t>(c);
    found[0] = static_cast<std::int64_t>(roots.size());
    const bool exists = wanted < found[0];
    const std::size_t chosen = exists ? order[static_cast<std::size_t>(wanted)] : roots.size();
    if (exists) {
      for (std::uint64_t nm : names)
        if (component_of(nm) == chosen) keep_labels.push_back(nm);
      found[4] = per[chosen].vertices;
      found[5] = per[chosen].edges;
      found[6] = per[chosen].triangles;
    }

    std::vector<BoundaryEdge> be = all_bedges;
    std::sort(be.begin(), be.end(),
              [](const BoundaryEdge& a, const BoundaryEdge& b) { return a.from < b.from; });
    std::vector<std::size_t> edge_component(be.size());
    for (std::size_t i = 0; i < be.size(); ++i) edge_component[i] = component_of(be[i].label);
    std::vector<std::uint64_t> tos;
    for (std::size_t i = 0; i < be.size(); ++i) {
      if (i && be[i].from == be[i - 1].from && edge_component[i] == chosen) ++found[2];
      if (edge_component[i] == chosen) tos.push_back(be[i].to);
    }
    std::sort(tos.begin(), tos.end());
    for (std::size_t i = 1; i < tos.size(); ++i)
      if (tos[i] == tos[i - 1]) ++found[2];
    std::vector<std::uint8_t> seen(be.size(), 0);
    auto find_from = [&](std::uint64_t v) -> std::size_t {
      const auto it = std::lower_bound(be.begin(), be.end(), v, [](const BoundaryEdge& e, std::uint64_t x) {
        return e.from < x;
      });
      return it != be.end() && it->from == v ? static_cast<std::size_t>(it - be.begin()) : be.size();
    };
    // Loops start at their smallest vertex and follow the triangles' boundary halfedges,
    // as analyze_topology's do.
    std::vector<std::int64_t> loops_per(roots.size(), 0);
    for (std::size_t s = 0; s < be.size(); ++s) {
      if (seen[s]) continue;
      const std::size_t comp = edge_component[s];
      ++loops_per[comp];
      const bool record = comp == chosen && ++found[1] == 1;
      loops_all.emplace_back();
      for (std::size_t e = s; e < be.size() && !seen[e];) {
        seen[e] = 1;
        loops_all.back().push_back(static_cast<std::uint32_t>(be[e].from));
        if (record) {
          loop_ids.push_back(be[e].from);
          loop_pos.push_back(be[e].position);
        }
        const std::size_t next = find_from(be[e].to);
        if (next == be.size() && comp == chosen) ++found[3];
        e = next;
      }
    }
    // Every component as analyze_topology describes it (area and box: the chosen one's,
    // below, from the gathered surface).
    infos.resize(roots.size());
    for (std::size_t r = 0; r < roots.size(); ++r) {
      ComponentInfo& ci = infos[static_cast<std::size_t>(number[r])];
      ci.vertices = static_cast<std::uint32_t>(per[r].vertices);
      ci.edges = static_cast<std::uint32_t>(per[r].edges);
      ci.triangles = static_cast<std::uint32_t>(per[r].triangles);
      ci.boundary_loops = static_cast<std::uint32_t>(loops_per[r]);
      ci.euler = per[r].vertices - per[r].edges + per[r].triangles;
      const std::int64_t g2 = 2 - ci.euler - loops_per[r];
      ci.genus = g2 >= 0 ? g2 / 2 : -((-g2 + 1) / 2);
      ci.first_vertex = static_cast<std::uint32_t>(names[roots[r]]);
    }
  }
  MPI_Bcast(found.data(), static_cast<int>(found.size()), MPI_INT64_T, root, comm);
  const std::int64_t components = found[0], loops = found[1];
  const std::int64_t chosen_euler = found[4] - found[5] + found[6];
  const std::string iso_text = format_double(options.iso);
  if (sums[4] > 0)
    throw TopologyError("flatten: the surface at iso " + iso_text + " is not a manifold (" +
                        std::to_string(sums[4]) + " edges in more than two triangles or "
                        "degenerate triangles); crop the volume (FlattenOptions::crop)");
  if (sums[5] > 0)
    throw TopologyError("flatten: the surface at iso " + iso_text +
                        " is not consistently oriented (" + std::to_string(sums[5]) +
                        " edges used twice in the same direction)");
  if (!options.component && components != 1)
    throw TopologyError(
        "flatten: the surface at iso " + iso_text + " has " + std::to_string(components) +
        " components and one is flattened at a time: pick one (FlattenOptions::component, 0 "
        "the largest by triangles) or crop the volume (FlattenOptions::crop)");
  if (wanted >= components)
    throw InvalidInput("flatten: component " + std::to_string(wanted) +
                       " does not exist: the surface at iso " + iso_text + " has " +
                       std::to_string(components) + " component" + (components == 1 ? "" : "s") +
                       ", numbered from 0, largest first (FlattenOptions::component)");
  if (loops != 1 || chosen_euler != 1 || found[2] || found[3]) {
    const std::int64_t g2 = 2 - chosen_euler - loops;
    const std::int64_t genus = g2 >= 0 ? g2 / 2 : -((-g2 + 1) / 2);
    std::string msg = std::string("flatten: ") +
                      (components == 1 ? "the surface" : "component " + std::to_string(wanted)) +
                      " is not a disk: " + std::to_string(found[6]) + " triangles, " +
                      std::to_string(loops) + " boundary loop" + (loops == 1 ? "" : "s") +
                      ", genus " + std::to_string(genus) + " (euler " +
                      std::to_string(chosen_euler) + ")" + (found[2] ? ", pinched boundary" : "") +
                      "; a disk has one boundary loop and euler characteristic 1 (genus 0). ";
    msg += loops == 0 ? "A closed surface needs a boundary: crop the volume (FlattenOptions::crop) "
                        "so the surface leaves it"
                      : "Crop the volume (FlattenOptions::crop) to a box where the surface is "
                        "one piece with one boundary loop";
    throw TopologyError(msg);
  }
  // Several components: only the chosen one's vertices and triangles stay, renumbered in
  // the one-process order of select_component (increasing old id).
  if (components > 1) {
    detail::broadcast(comm, keep_labels, root);
    std::vector<std::uint8_t> keep(nl);
    for (std::size_t v = 0; v < nl; ++v)
      keep[v] = std::binary_search(keep_labels.begin(), keep_labels.end(), label[v]) ? 1 : 0;
    label = {};
    owner_label = {};
    const std::vector<std::uint64_t> before = keep_vertices(comm, ds, keep);
    nl = tags.size();
    // The loop's vertices by their new ids: each filled in by its owner.
    std::vector<std::uint64_t> old_loop = loop_ids;
    detail::broadcast(comm, old_loop, root);
    const std::size_t loop_size = old_loop.size();
    std::vector<std::pair<std::uint64_t, std::uint32_t>> at(loop_size);
    for (std::uint32_t i = 0; i < loop_size; ++i) at[i] = {old_loop[i], i};
    std::sort(at.begin(), at.end());
    std::vector<std::uint64_t> fresh(loop_size, 0), summed(loop_size, 0);
    for (std::uint32_t v = 0; v < ds.owned_vertices; ++v) {
      const auto it = std::lower_bound(at.begin(), at.end(), std::make_pair(before[v], std::uint32_t{0}));
      if (it != at.end() && it->first == before[v]) fresh[it->second] = gid[v];
    }
    MPI_Allreduce(fresh.data(), summed.data(), static_cast<int>(loop_size), MPI_UINT64_T, MPI_SUM, comm);
    if (rank == root) loop_ids = summed;
  }
  me.topology = seconds_since(t0);
  cancel.check("topology", 1.0);

  // The boundary map on the root, broadcast.
  t0 = Clock::now();
  std::vector<Vec2> loop_uv;
  BoundaryMap bmap;
  collectively(comm, [&] {
    if (rank != root) return;
    TriMesh bm;
    bm.positions.assign(loop_pos.begin(), loop_pos.end());
    std::vector<std::uint32_t> idx(loop_pos.size());
    std::iota(idx.begin(), idx.end(), 0u);
    bmap = map_boundary(bm, idx, po.alpha, po.boundary, po.square_corners);
    loop_uv = bmap.uv;
  });
  detail::broadcast(comm, loop_ids, root);
  detail::broadcast(comm, loop_uv, root);
  if (rank == root)  // the loop's ids and uv, to every other rank
    ds.bytes_sent += static_cast<std::uint64_t>(nranks - 1) * loop_ids.size() * 24;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> on_loop(loop_ids.size());
  for (std::uint32_t i = 0; i < loop_ids.size(); ++i) on_loop[i] = {loop_ids[i], i};
  std::sort(on_loop.begin(), on_loop.end());
  auto loop_index = [&](std::uint64_t g) -> std::int64_t {
    const auto it = std::lower_bound(on_loop.begin(), on_loop.end(),
                                     std::make_pair(g, std::uint32_t{0}));
    return it != on_loop.end() && it->first == g ? static_cast<std::int64_t>(it->second)
                                                 : std::int64_t{-1};
  };
  Vec2 centre{0.0, 0.0};
  for (const Vec2& p : loop_uv) centre[0] += p[0], centre[1] += p[1];
  centre[0] /= static_cast<double>(loop_uv.size());
  centre[1] /= static_cast<double>(loop_uv.size());
  me.boundary = seconds_since(t0);
  cancel.check("boundary", 1.0);

  // The network and the rows of (6) this rank owns.
  t0 = Clock::now();
  FourStarNetwork net;
  std::vector<std::int64_t> ugid(nl, -1);
  std::vector<std::uint32_t> rows_v;  // local vertex of each owned row
  collectively(comm, [&] {
    net = build_network(ds.local);
    for (std::uint32_t v = 0; v < ds.owned_vertices; ++v) {
      if (!tags[v].on_edge()) continue;
      if (net.on_boundary[v]) {
        if (loop_index(gid[v]) < 0)
          throw InvalidInput("system (6): vertex " + std::to_string(gid[v]) + " (" +
                             vertex_text(tags[v]) + ") is on the mesh boundary but not on the "
                             "boundary loop (the surface has more than one boundary loop?)");
        continue;
      }
      ugid[v] = static_cast<std::int64_t>(rows_v.size());
      rows_v.push_back(v);
    }
  });
  std::uint64_t nrows = rows_v.size(), row0 = 0, total_rows = 0;
  MPI_Exscan(&nrows, &row0, 1, MPI_UINT64_T, MPI_SUM, comm);
  if (rank == 0) row0 = 0;
  MPI_Allreduce(&nrows, &total_rows, 1, MPI_UINT64_T, MPI_SUM, comm);
  check_hypre_rows(total_rows);
  for (std::uint32_t v : rows_v) ugid[v] += static_cast<std::int64_t>(row0);
  ds.exchange(comm, ugid);
  struct Row {
    SystemRow r;
    std::array<std::uint32_t, 5> local;  // the entries' local vertices
  };
  std::vector<Row> rows(rows_v.size());
  double min_weight = 1.0, max_log_ratio = 0.0;
  std::size_t worst = rows.size();
  collectively(comm, [&] {
    for (std::size_t r = 0; r < rows_v.size(); ++r) {
      const std::uint32_t v = rows_v[r];
      const auto& nb = net.neighbour[v];
      std::array<Vec3, 4> q{};
      std::array<std::uint64_t, 4> column{};
      std::array<Vec2, 4> fixed{};
      for (int s = 0; s < 4; ++s) {
        const auto plane = vertex_planes(tags[v])[static_cast<std::size_t>(s / 2)];
        const std::string where = std::string(" in the plane ") + "xyz"[plane.family] + " = " +
                                  std::to_string(plane.index);
        if (nb[s] == kNoVertex)
          throw InvalidInput("system (6): interior vertex " + std::to_string(gid[v]) + " (" +
                             vertex_text(tags[v]) + ") has no " + (s % 2 ? "next" : "previous") +
                             " network neighbour" + where +
                             " (Theorem 2 violated: interior vertices need valence 4)");
        q[s] = mesh.positions[nb[s]];
        if (ugid[nb[s]] >= 0) {
          column[s] = static_cast<std::uint64_t>(ugid[nb[s]]);
          continue;
        }
        column[s] = kFixedColumn;
        const std::int64_t li = loop_index(gid[nb[s]]);
        if (li < 0)
          throw InvalidInput("system (6): vertex " + std::to_string(gid[nb[s]]) + " (" +
                             vertex_text(tags[nb[s]]) +
                             ") is on the mesh boundary but not on the boundary loop given");
        fixed[s] = loop_uv[static_cast<std::size_t>(li)];
      }
      Row& row = rows[r];
      row.r = system_row(static_cast<std::uint64_t>(ugid[v]), mesh.positions[v], q, column, fixed,
                         po.alpha);
      if (row.r.bad_slot >= 0)
        throw InvalidInput("system (6): the network edge from vertex " + std::to_string(gid[v]) +
                           " (" + vertex_text(tags[v]) + ") to vertex " +
                           std::to_string(gid[nb[row.r.bad_slot]]) +
                           (row.r.not_finite ? " has a non-finite length"
                                             : " has zero length (coincident points)"));
      for (std::uint8_t k = 0; k < row.r.count; ++k) {
        const std::uint64_t c = row.r.columns[k];
        row.local[k] = v;
        for (int s = 0; s < 4; ++s)
          if (column[s] == c) row.local[k] = nb[s];
      }
      if (row.r.min_weight < min_weight) {
        min_weight = row.r.min_weight;
        if (min_weight < kMinWeight && worst == rows.size()) worst = r;
      }
      max_log_ratio = std::max(max_log_ratio, row.r.max_log_ratio);
    }
  });
  double mw = 0.0, mr = 0.0;
  MPI_Allreduce(&min_weight, &mw, 1, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(&max_log_ratio, &mr, 1, MPI_DOUBLE, MPI_MAX, comm);
  if (mw < kMinWeight) {
    std::ostringstream m;
    m << "system (6): alpha = " << po.alpha << " makes a weight |a,b,c| " << mw << ", below "
      << kMinWeight << ": (6) would be numerically singular. Use |alpha| <= "
      << std::log(1.0 / kMinWeight) / mr << " for this surface";
    throw InvalidInput(m.str());
  }
  me.assemble = seconds_since(t0);
  cancel.check("assemble", 1.0);

  // Solve with hypre.
  t0 = Clock::now();
  SolveReport rep;
  rep.solver = "boomeramg-gmres";
  std::vector<Vec2> x(rows.size(), centre);
  double setup_seconds = 0.0;
  int its[2] = {0, 0};
  const int max_it = static_cast<int>(std::min<std::int64_t>(po.max_iterations, 1 << 30));
  if (total_rows > 0) {
    const HypreSolve hs = solve_with_hypre(
        comm, row0, rows.size(), [&](std::size_t r) -> const SystemRow& { return rows[r].r; },
        po.tolerance, max_it, x, cancel);
    setup_seconds = hs.setup_seconds;
    its[0] = hs.iterations[0];
    its[1] = hs.iterations[1];
    if (hs.stopped) cancel.throw_cancelled("solve");
  }
  cancel.check("quality", 0.0);

  // uv of every local vertex: unknowns, the loop, the ghosts from their owners; then the
  // residual of (6) over all rows, and the cell vertices as means of their neighbours.
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<Vec2> uv(nl, Vec2{nan, nan});
  for (std::size_t r = 0; r < rows_v.size(); ++r) uv[rows_v[r]] = x[r];
  for (std::uint32_t v = 0; v < nl; ++v)
    if (const std::int64_t li = loop_index(gid[v]); li >= 0)
      uv[v] = loop_uv[static_cast<std::size_t>(li)];
  ds.exchange(comm, uv);
  double sq[2] = {0.0, 0.0}, gsq[2];
  for (const Row& row : rows) {
    double ru = row.r.rhs[0], rv = row.r.rhs[1];
    for (std::uint8_t k = 0; k < row.r.count; ++k) {
      ru -= row.r.values[k] * uv[row.local[k]][0];
      rv -= row.r.values[k] * uv[row.local[k]][1];
    }
    sq[0] += ru * ru + rv * rv;
    sq[1] += row.r.rhs[0] * row.r.rhs[0] + row.r.rhs[1] * row.r.rhs[1];
  }
  MPI_Allreduce(sq, gsq, 2, MPI_DOUBLE, MPI_SUM, comm);
  rep.relative_residual = gsq[1] > 0.0 ? std::sqrt(gsq[0]) / std::sqrt(gsq[1]) : std::sqrt(gsq[0]);
  std::vector<std::pair<std::uint32_t, std::uint64_t>> cell_nb;  // (cell vertex, neighbour gid)
  std::vector<std::uint32_t> local_of;                            // parallel: neighbour's local
  for (std::uint32_t t = 0; t < ds.owned_triangles; ++t) {
    const Triangle& tr = mesh.triangles[t];
    for (int e = 0; e < 3; ++e)
      if (!tags[tr[e]].on_edge() && ds.owns(tr[e]))
        for (int o = 1; o < 3; ++o) cell_nb.push_back({tr[e], gid[tr[(e + o) % 3]]});
  }
  std::sort(cell_nb.begin(), cell_nb.end());
  cell_nb.erase(std::unique(cell_nb.begin(), cell_nb.end()), cell_nb.end());
  {
    std::vector<std::pair<std::uint64_t, std::uint32_t>> by_gid(nl);
    for (std::uint32_t v = 0; v < nl; ++v) by_gid[v] = {gid[v], v};
    std::sort(by_gid.begin(), by_gid.end());
    for (std::size_t i = 0; i < cell_nb.size();) {
      const std::uint32_t c = cell_nb[i].first;
      Vec2 m{0.0, 0.0};
      std::size_t cnt = 0;
      for (; i < cell_nb.size() && cell_nb[i].first == c; ++i, ++cnt) {
        const auto it = std::lower_bound(by_gid.begin(), by_gid.end(),
                                         std::make_pair(cell_nb[i].second, std::uint32_t{0}));
        m[0] += uv[it->second][0];
        m[1] += uv[it->second][1];
      }
      const double inv = 1.0 / static_cast<double>(cnt);
      uv[c] = {m[0] * inv, m[1] * inv};
    }
  }
  rep.iterations = std::max(its[0], its[1]);
  rep.setup_seconds = setup_seconds;
  rep.solve_seconds = seconds_since(t0) - setup_seconds;
  rep.converged = std::isfinite(rep.relative_residual) && rep.relative_residual <= po.tolerance;
  rep.status = rep.converged                                   ? SolveStatus::Converged
               : !std::isfinite(rep.relative_residual)         ? SolveStatus::Breakdown
               : std::max(its[0], its[1]) >= max_it            ? SolveStatus::MaxIterations
                                                               : SolveStatus::Breakdown;
  rep.status_detail = "hypre BoomerAMG inside GMRES(30) on " + std::to_string(nranks) +
                      " ranks: " + std::to_string(its[0]) + " iterations for u, " +
                      std::to_string(its[1]) + " for v";
  me.solve = seconds_since(t0);

  // Only the owned triangles from here on (the ghost cell layer served the topology and
  // the rows). The quality, the area and the box: sums and extremes over the ranks.
  ds.local.mesh.triangles.resize(ds.owned_triangles);
  FlattenResult res;
  res.solve = rep;
  collectively(comm, [&] {
    const QualityReduce reduce = [comm](std::span<std::uint64_t> c, std::span<double> add,
                                        std::span<double> maxima) {
      if (!c.empty())
        MPI_Allreduce(MPI_IN_PLACE, c.data(), static_cast<int>(c.size()), MPI_UINT64_T, MPI_SUM,
                      comm);
      if (!add.empty())
        MPI_Allreduce(MPI_IN_PLACE, add.data(), static_cast<int>(add.size()), MPI_DOUBLE,
                      MPI_SUM, comm);
      if (!maxima.empty())
        MPI_Allreduce(MPI_IN_PLACE, maxima.data(), static_cast<int>(maxima.size()), MPI_DOUBLE,
                      MPI_MAX, comm);
    };
    t0 = Clock::now();
    res.quality = quality(ds.local.mesh, uv, options.quality, reduce);
    res.timings.quality = seconds_since(t0);
  });
  double area = 0.0;
  std::array<double, 6> box{};  // min x, y, z and -max x, y, z (one MPI_MIN)
  box.fill(std::numeric_limits<double>::infinity());
  {
    const auto& P = ds.local.mesh.positions;
    for (std::uint32_t v = 0; v < ds.owned_vertices; ++v)
      for (int a = 0; a < 3; ++a) {
        box[a] = std::min(box[a], P[v][a]);
        box[3 + a] = std::min(box[3 + a], -P[v][a]);
      }
    for (const Triangle& t : ds.local.mesh.triangles) {
      const Vec3 &a = P[t[0]], &b = P[t[1]], &c = P[t[2]];
      const Vec3 u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, w{c[0] - a[0], c[1] - a[1], c[2] - a[2]};
      area += 0.5 * std::hypot(u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2],
                               u[0] * w[1] - u[1] * w[0]);
    }
  }
  MPI_Allreduce(MPI_IN_PLACE, &area, 1, MPI_DOUBLE, MPI_SUM, comm);
  MPI_Allreduce(MPI_IN_PLACE, box.data(), 6, MPI_DOUBLE, MPI_MIN, comm);
  std::uint64_t cell_vertices = 0;
  for (std::uint32_t v = 0; v < ds.owned_vertices; ++v) cell_vertices += tags[v].on_edge() ? 0 : 1;
  MPI_Allreduce(MPI_IN_PLACE, &cell_vertices, 1, MPI_UINT64_T, MPI_SUM, comm);

  // The result: gathered on the root, or each rank's part where it is.
  t0 = Clock::now();
  IsoSurface all;
  std::vector<Vec2> all_uv;
  me.owned_vertices = ds.owned_vertices;
  me.ghost_vertices = nl - ds.owned_vertices;
  me.unknowns = nrows;
  if (local) {
    DistributedMesh& part = *local;
    part.vertex_offset = ds.vertex_offset;
    part.triangle_offset = ds.triangle_offset;
    part.global_vertices = ds.global_vertices;
    part.global_triangles = ds.global_triangles;
    part.global_cell_vertices = cell_vertices;
    part.triangles.resize(ds.owned_triangles);  // every element written below
    const auto& T = ds.local.mesh.triangles;
    for (std::uint32_t t = 0; t < ds.owned_triangles; ++t)
      for (int c = 0; c < 3; ++c) part.triangles[t][c] = static_cast<std::uint32_t>(gid[T[t][c]]);
    ds.local.mesh.positions.resize(ds.owned_vertices);
    ds.local.tags.resize(ds.owned_vertices);
    part.positions = std::move(ds.local.mesh.positions);
    part.tags = std::move(ds.local.tags);
    uv.resize(ds.owned_vertices);
    part.uv = std::move(uv);
    if (rank == root) {
      all.lattice = ds.local.lattice;
      all.iso = ds.local.iso;
      all.stats = ds.stats;
    }
  } else {
    std::vector<Vec2> own_uv(uv.begin(), uv.begin() + ds.owned_vertices);
    all = gather_surface(comm, ds, root);
    all_uv = detail::gather_all(comm, own_uv, root, &ds.bytes_sent);
  }
  me.gather = seconds_since(t0);
  me.bytes_sent = ds.bytes_sent;
  me.total = seconds_since(t_start);
  {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    me.peak_resident_bytes = static_cast<std::uint64_t>(u.ru_maxrss) * 1024;  // Linux: KiB
  }
  std::vector<RankReport> reports = detail::gather_all(comm, std::vector<RankReport>{me}, root);
  if (rank != root) return res;
  if (ranks) *ranks = reports;

  res.input_description = field.describe();
  res.input_lattice = field.lattice();
  res.options = options;
  res.surface = std::move(all);
  res.uv = std::move(all_uv);
  res.boundary.assign(loop_ids.begin(), loop_ids.end());
  res.unknowns = total_rows;
  // The topology of the whole extraction, as flatten() reports it: every component's
  // counts, loops and genus; area and box only of the flattened one; component_of_vertex
  // is not filled when there are several (the other components' vertices are not
  // gathered).
  res.component = static_cast<std::uint32_t>(wanted);
  Topology& topo = res.topology;
  topo.vertices = static_cast<std::uint32_t>(whole_vertices);
  topo.edges = static_cast<std::uint32_t>(g_edges);
  topo.triangles = static_cast<std::uint32_t>(whole_triangles);
  topo.boundary_edges = static_cast<std::uint32_t>(sums[3]);
  topo.euler = euler;
  ComponentInfo& ci = infos.at(static_cast<std::size_t>(wanted));
  ci.bbox_min = {box[0], box[1], box[2]};
  ci.bbox_max = {-box[3], -box[4], -box[5]};
  ci.area = area;
  topo.components = std::move(infos);
  if (components == 1) topo.component_of_vertex.assign(topo.vertices, 0);
  topo.boundary_loops = std::move(loops_all);
  res.timings.extract = me.extract;
  res.timings.topology = me.topology;
  res.timings.parameterize = me.boundary + me.assemble + me.solve;
  res.timings.total = seconds_since(t_start);
  return res;
}

std::string distributed_report_json(const FlattenResult& res,
                                    const std::vector<RankReport>& ranks,
                                    const DistributedMesh* local) {
  auto j = nlohmann::ordered_json::parse(res.report_json());
  j["extraction"]["ambiguous_faces"] = nullptr;  // not counted across ranks
  if (local) {
    auto& m = j["mesh"];
    m["vertices"] = local->global_vertices;
    m["triangles"] = local->global_triangles;
    m["edge_vertices"] = local->global_vertices - local->global_cell_vertices;
    m["cell_vertices"] = local->global_cell_vertices;
  }
  j["distributed"] = {{"ranks", ranks.size()},
                      {"per_rank", nlohmann::ordered_json::parse(ranks_json(ranks))}};
  return detail::dump_json(j);
}

std::string ranks_json(const std::vector<RankReport>& ranks) {
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (std::size_t r = 0; r < ranks.size(); ++r) {
    const RankReport& m = ranks[r];
    a.push_back({{"rank", r},
                 {"owned_vertices", m.owned_vertices},
                 {"ghost_vertices", m.ghost_vertices},
                 {"unknowns", m.unknowns},
                 {"bytes_sent", m.bytes_sent},
                 {"peak_resident_bytes", m.peak_resident_bytes},
                 {"seconds",
                  {{"extract", m.extract},
                   {"topology", m.topology},
                   {"boundary", m.boundary},
                   {"assemble", m.assemble},
                   {"solve", m.solve},
                   {"gather", m.gather},
                   {"total", m.total}}}});
  }
  return detail::dump_json(a);
}

}  // namespace isoparam
