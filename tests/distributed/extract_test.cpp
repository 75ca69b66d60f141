// The distributed extraction against the one-process one: for every rank count (the test
// runs under mpiexec -n 1..4), the gathered vertices (tags and positions) and triangles
// equal extract_isosurface's, in its order (so also as sets), on surfaces that cross the
// slab boundaries; and each rank's ghosts name vertices that exist at their owners.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <set>
#include <tuple>

#include "isoparam/distributed.hpp"
#include "world.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/streamed_volume.hpp"
#include "isoparam/volume_io.hpp"
#include "isoparam/synthetic.hpp"

namespace isoparam {
namespace {

using test::rank_of;
using test::ranks_of;

void expect_same_as_one_process(const ScalarField& field, double tau, const McOptions& opt) {
  DistributedSurface d = extract_distributed(MPI_COMM_WORLD, field, tau, opt);
  const IsoSurface got = gather_surface(MPI_COMM_WORLD, d, 0);
  if (rank_of() != 0) return;
  const IsoSurface want = extract_isosurface(field, tau, opt);
  ASSERT_GT(want.mesh.triangles.size(), 100u);
  ASSERT_EQ(got.tags.size(), want.tags.size());
  ASSERT_EQ(got.mesh.triangles.size(), want.mesh.triangles.size());
  EXPECT_EQ(d.global_vertices, want.tags.size());
  EXPECT_EQ(d.global_triangles, want.mesh.triangles.size());
  EXPECT_EQ(d.stats.edge_vertices, want.stats.edge_vertices);
  EXPECT_EQ(d.stats.cell_vertices, want.stats.cell_vertices);
  EXPECT_EQ(d.stats.active_cells, want.stats.active_cells);
  std::size_t bad_v = 0, bad_t = 0;
  for (std::size_t v = 0; v < want.tags.size(); ++v)
    if (!(got.tags[v] == want.tags[v]) || got.mesh.positions[v] != want.mesh.positions[v]) ++bad_v;
  for (std::size_t t = 0; t < want.mesh.triangles.size(); ++t)
    if (got.mesh.triangles[t] != want.mesh.triangles[t]) ++bad_t;
  EXPECT_EQ(bad_v, 0u) << "vertices not in the one-process order";
  EXPECT_EQ(bad_t, 0u) << "triangles not in the one-process order";
  // As sets of keys: triangles as key triples (rotated to their smallest key).
  using K = std::tuple<int, int, int, int>;
  auto key = [](const VertexTag& t) { return K{t.i(), t.j(), t.k(), static_cast<int>(t.kind())}; };
  auto tri_set = [&](const IsoSurface& s) {
    std::set<std::array<K, 3>> out;
    for (const Triangle& t : s.mesh.triangles) {
      std::array<K, 3> k{key(s.tags[t[0]]), key(s.tags[t[1]]), key(s.tags[t[2]])};
      std::rotate(k.begin(), std::min_element(k.begin(), k.end()), k.end());
      out.insert(k);
    }
    return out;
  };
  EXPECT_TRUE(tri_set(got) == tri_set(want));
}

TEST(DistributedExtract, GyroidEqualsOneProcess) {
  const auto f = synthetic::gyroid(40, 2.0);
  McOptions opt;
  opt.brick = 6;  // 7 layers: 1 to 4 ranks all get some
  expect_same_as_one_process(*f, 0.0, opt);
}

TEST(DistributedExtract, CroppedTorusEqualsOneProcess) {
  const auto f = synthetic::torus(48, 13.0, 6.0);
  McOptions opt;
  opt.brick = 5;
  opt.region = Box{{3, 2, 7}, {45, 44, 40}};
  expect_same_as_one_process(*f, 0.0, opt);
}

TEST(DistributedExtract, Example1WithDefaultBricks) {
  // One brick layer (32 cells): every rank but one owns nothing.
  const auto f = synthetic::example1(32);
  expect_same_as_one_process(*f, 0.0, McOptions{});
}

TEST(DistributedExtract, StreamedFileEqualsTheInMemoryVolume) {
  // Each rank streams its slab (and its share of the brick summary) from the file.
  const Volume v = materialize(*synthetic::mold(20, 60, 80));
  const int ranks = ranks_of();
  const std::string path =
      std::string(ISOPARAM_TEST_TMP) + "/distributed_mold_" + std::to_string(ranks) + ".nrrd";
  if (rank_of() == 0) {
    NrrdWriteOptions w;
    w.gzip = false;
    write_nrrd(v, path, w);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  const auto streamed = StreamedVolume::open(path);
  McOptions opt;
  opt.brick = 8;
  DistributedSurface d = extract_distributed(MPI_COMM_WORLD, *streamed, 0.0, opt);
  const IsoSurface got = gather_surface(MPI_COMM_WORLD, d, 0);
  EXPECT_GT(streamed->stats().bytes_read, 0u);
  if (rank_of() != 0) return;
  const IsoSurface want = extract_isosurface(v, 0.0, opt);
  ASSERT_GT(want.mesh.triangles.size(), 1000u);
  EXPECT_EQ(got.tags, want.tags);
  EXPECT_EQ(got.mesh.positions, want.mesh.positions);
  EXPECT_EQ(got.mesh.triangles, want.mesh.triangles);
}

TEST(DistributedExtract, SlabsBalanceCrossingBricks) {
  const auto f = synthetic::sphere(64, 24.0);
  McOptions opt;
  opt.brick = 4;
  DistributedSurface d = extract_distributed(MPI_COMM_WORLD, *f, 0.0, opt);
  const SlabPartition& p = d.partition;
  ASSERT_EQ(p.z.front(), 0);
  ASSERT_EQ(p.z.back(), 64);
  EXPECT_TRUE(std::is_sorted(p.z.begin(), p.z.end()));
  // Each slab holds about 1/R of the crossing bricks: within one layer's worth.
  std::uint64_t total = 0, max_layer = 0;
  for (auto b : p.layer_bricks) total += b, max_layer = std::max(max_layer, b);
  for (int r = 0; r < p.ranks(); ++r) {
    std::uint64_t mine = 0;
    for (std::int64_t L = (p.z[r] - 0) / 4; L < std::min<std::int64_t>((p.z[r + 1] + 3) / 4, 16); ++L)
      if (p.z[r] < p.z[r + 1]) mine += p.layer_bricks[static_cast<std::size_t>(L)];
    EXPECT_LE(mine, total / p.ranks() + max_layer) << "rank " << r;
  }
  // Ghost ids name real vertices of their owners (exchange of the owners' keys).
  MeshArray<VertexTag> tags = d.local.tags;
  d.exchange(MPI_COMM_WORLD, tags);
  for (std::size_t v = d.owned_vertices; v < tags.size(); ++v)
    EXPECT_EQ(tags[v], d.local.tags[v]);
}

}  // namespace
}  // namespace isoparam
