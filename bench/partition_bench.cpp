// What a distributed flatten would exchange (docs/distributed.md): the real surfaces of
// ../shared/data cut into R boxes of lattice points, one per rank, with each vertex owned by
// the rank of its lattice edge's lower end point (the ownership rule). Not a timing:
// the timed part is only the counting; the figures are the counters.
//
// Decompositions: "volume" cuts each axis into equal parts (a px x py x pz grid); "surface"
// bisects recursively (the longer box axis, at the lattice plane that halves the box's
// vertices), so every rank owns about the same number of unknowns.
//
// Counters, over ranks (max and mean): unknowns (owned edge vertices), ghost_vertices (the
// distinct vertices of other ranks that an owned vertex's row of (6) reads: its network
// neighbours), exchange_bytes (ghost vertices x 16: u and v as doubles, per matrix-vector
// product or sweep), neighbours (ranks it receives from), halo_voxel_bytes (one layer of
// points on each upper face inside the lattice: what a rank reads beyond its box from the
// file; read, not exchanged), imbalance (max unknowns / mean unknowns).
//
// Run: build/bench/partition_bench
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/volume_io.hpp"

namespace {

using isoparam::Box;
using isoparam::Index3;

struct Prepared {
  Index3 dims{};
  std::size_t voxel_bytes = 1;
  std::vector<Index3> point;  // per edge vertex: its edge's lower end point
  std::vector<std::pair<std::uint32_t, std::uint32_t>> net;  // network edges (indices into point)
};

bool share_plane(const isoparam::VertexTag& a, const isoparam::VertexTag& b) {
  if (!a.on_edge() || !b.on_edge()) return false;
  const std::int32_t ia[3] = {a.i(), a.j(), a.k()}, ib[3] = {b.i(), b.j(), b.k()};
  for (int p = 0; p < 3; ++p)
    if (p != a.axis() && p != b.axis() && ia[p] == ib[p]) return true;
  return false;
}

const Prepared& prepared(const std::string& file, double iso) {
  static std::map<std::string, Prepared> cache;
  auto it = cache.find(file);
  if (it != cache.end()) return it->second;
  Prepared p;
  const isoparam::Volume v = isoparam::read_nrrd(file);
  p.dims = v.lattice().dims;
  p.voxel_bytes = isoparam::voxel_size(v.type());
  const isoparam::IsoSurface s = isoparam::extract_isosurface(v, iso);
  std::vector<std::uint32_t> index(s.tags.size(), ~0u);
  for (std::size_t q = 0; q < s.tags.size(); ++q) {
    const auto& t = s.tags[q];
    if (!t.on_edge()) continue;
    index[q] = static_cast<std::uint32_t>(p.point.size());
    p.point.push_back({t.i(), t.j(), t.k()});
  }
  for (const auto& tri : s.mesh.triangles)
    for (int e = 0; e < 3; ++e) {
      std::uint32_t a = tri[e], b = tri[(e + 1) % 3];
      if (a > b) std::swap(a, b);
      if (share_plane(s.tags[a], s.tags[b])) p.net.push_back({index[a], index[b]});
    }
  std::sort(p.net.begin(), p.net.end());
  p.net.erase(std::unique(p.net.begin(), p.net.end()), p.net.end());
  return cache.emplace(file, std::move(p)).first->second;
}

// Rank boxes of a decomposition, and the owner of each vertex.
struct Decomposition {
  std::vector<Box> boxes;
  std::vector<std::uint32_t> owner;
};

Decomposition by_volume(const Prepared& p, const Index3& grid) {
  Decomposition d;
  std::array<std::vector<std::int64_t>, 3> cut;
  for (int a = 0; a < 3; ++a)
    for (std::int64_t q = 0; q <= grid[a]; ++q) cut[a].push_back(q * p.dims[a] / grid[a]);
  for (std::int64_t z = 0; z < grid[2]; ++z)
    for (std::int64_t y = 0; y < grid[1]; ++y)
      for (std::int64_t x = 0; x < grid[0]; ++x)
        d.boxes.push_back(
            Box{{cut[0][x], cut[1][y], cut[2][z]}, {cut[0][x + 1], cut[1][y + 1], cut[2][z + 1]}});
  d.owner.resize(p.point.size());
  for (std::size_t v = 0; v < p.point.size(); ++v) {
    std::int64_t r = 0, stride = 1;
    for (int a = 0; a < 3; ++a) {
      const auto c =
          std::upper_bound(cut[a].begin(), cut[a].end(), p.point[v][a]) - cut[a].begin() - 1;
      r += c * stride;
      stride *= grid[a];
    }
    d.owner[v] = static_cast<std::uint32_t>(r);
  }
  return d;
}

void bisect(const Prepared& p, std::vector<std::uint32_t>& verts, std::size_t lo, std::size_t hi,
            const Box& box, int parts, Decomposition& d) {
  if (parts == 1) {
    const auto r = static_cast<std::uint32_t>(d.boxes.size());
    d.boxes.push_back(box);
    for (std::size_t q = lo; q < hi; ++q) d.owner[verts[q]] = r;
    return;
  }
  int axis = 0;
  for (int a = 1; a < 3; ++a)
    if (box.size(a) > box.size(axis)) axis = a;
  std::sort(verts.begin() + static_cast<std::ptrdiff_t>(lo),
            verts.begin() + static_cast<std::ptrdiff_t>(hi),
            [&](std::uint32_t a, std::uint32_t b) { return p.point[a][axis] < p.point[b][axis]; });
  // The plane c (box.lo < c < box.hi) whose lower side holds closest to half the vertices.
  const std::size_t half = lo + (hi - lo) / 2;
  std::int64_t c = hi > lo ? p.point[verts[half]][axis] : (box.lo[axis] + box.hi[axis]) / 2;
  c = std::clamp<std::int64_t>(c, box.lo[axis] + 1, box.hi[axis] - 1);
  const auto mid = static_cast<std::size_t>(
      std::partition_point(verts.begin() + static_cast<std::ptrdiff_t>(lo),
                           verts.begin() + static_cast<std::ptrdiff_t>(hi),
                           [&](std::uint32_t v) { return p.point[v][axis] < c; }) -
      verts.begin());
  Box a = box, b = box;
  a.hi[axis] = c;
  b.lo[axis] = c;
  bisect(p, verts, lo, mid, a, parts / 2, d);
  bisect(p, verts, mid, hi, b, parts - parts / 2, d);
}

Decomposition by_surface(const Prepared& p, int ranks) {
  Decomposition d;
  d.owner.resize(p.point.size());
  std::vector<std::uint32_t> verts(p.point.size());
  std::iota(verts.begin(), verts.end(), 0u);
  bisect(p, verts, 0, verts.size(), Box{{0, 0, 0}, p.dims}, ranks, d);
  return d;
}

void figures(benchmark::State& state, const Prepared& p, const Decomposition& d) {
  const std::size_t R = d.boxes.size();
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> ghosts(
      R);  // (vertex, from rank)
  for (const auto& [a, b] : p.net) {
    const std::uint32_t ra = d.owner[a], rb = d.owner[b];
    if (ra == rb) continue;
    ghosts[ra].push_back({b, rb});
    ghosts[rb].push_back({a, ra});
  }
  std::vector<double> unknowns(R, 0.0), ghost(R), neigh(R), halo(R);
  for (std::uint32_t o : d.owner) unknowns[o] += 1.0;
  for (std::size_t r = 0; r < R; ++r) {
    auto& g = ghosts[r];
    std::sort(g.begin(), g.end());
    g.erase(std::unique(g.begin(), g.end()), g.end());
    ghost[r] = static_cast<double>(g.size());
    std::vector<std::uint32_t> from;
    for (const auto& e : g) from.push_back(e.second);
    std::sort(from.begin(), from.end());
    neigh[r] = static_cast<double>(std::unique(from.begin(), from.end()) - from.begin());
    const Box& b = d.boxes[r];
    double h = 0.0;
    for (int a = 0; a < 3; ++a)
      if (b.hi[a] < p.dims[a]) h += static_cast<double>(b.size((a + 1) % 3) * b.size((a + 2) % 3));
    halo[r] = h * static_cast<double>(p.voxel_bytes);
  }
  const auto max = [](const std::vector<double>& v) {
    return *std::max_element(v.begin(), v.end());
  };
  const auto mean = [](const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  };
  state.counters["ranks"] = static_cast<double>(R);
  state.counters["unknowns_max"] = max(unknowns);
  state.counters["unknowns_mean"] = mean(unknowns);
  state.counters["imbalance"] = max(unknowns) / mean(unknowns);
  state.counters["ghost_vertices_max"] = max(ghost);
  state.counters["ghost_vertices_mean"] = mean(ghost);
  state.counters["exchange_bytes_max"] = 16.0 * max(ghost);
  state.counters["exchange_bytes_mean"] = 16.0 * mean(ghost);
  state.counters["ghost_per_unknown"] = mean(ghost) / mean(unknowns);
  state.counters["neighbours_max"] = max(neigh);
  state.counters["halo_voxel_bytes_max"] = max(halo);
}

struct Case {
  std::string name, file;
  double iso;
};

Index3 grid_of(int ranks) {
  // The most cubic px <= py <= pz with px * py * pz = ranks (powers of two here).
  Index3 g{1, 1, 1};
  for (int r = ranks, a = 2; r > 1; r /= 2, a = (a + 2) % 3) g[a] *= 2;
  return g;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string data = ISOPARAM_SHARED_DATA;
  const std::vector<Case> cases{
      {"ch2better", data + "/mricron_ch2better_301x370x316.nrrd", 30.0},
      {"brainmask", data + "/mricron_ch2_brainmask_181x217x181.nrrd", 0.5}};
  for (const Case& c : cases)
    for (const char* kind : {"volume", "surface"})
      for (int ranks : {2, 8, 64, 512, 1024}) {
        const std::string name =
            std::string("partition/") + kind + "/" + c.name + "/ranks:" + std::to_string(ranks);
        benchmark::RegisterBenchmark(name.c_str(),
                                     [c, kind = std::string(kind), ranks](benchmark::State& st) {
                                       if (!std::filesystem::exists(c.file)) {
                                         st.SkipWithError(("absent: " + c.file).c_str());
                                         return;
                                       }
                                       const Prepared& p = prepared(c.file, c.iso);
                                       Decomposition d;
                                       for (auto _ : st) {
                                         d = kind == "volume" ? by_volume(p, grid_of(ranks))
                                                              : by_surface(p, ranks);
                                         benchmark::DoNotOptimize(d.owner.data());
                                       }
                                       figures(st, p, d);
                                     })
            ->Iterations(1)
            ->Unit(benchmark::kMillisecond);
      }
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
