// The distributed flatten against the one-process flatten(): for every rank count (the test
// runs under mpiexec -n 1..4), the same surface in the same order, the same topology and
// boundary loop, and uv within 1e-8 of the domain's size; errors thrown on every rank alike.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <string>

#include "isoparam/distributed.hpp"
#include "world.hpp"
#include "isoparam/error.hpp"
#include "isoparam/flatten.hpp"
#include "isoparam/synthetic.hpp"

namespace isoparam {
namespace {

using test::rank_of;
using test::ranks_of;

void expect_same_flatten(const ScalarField& field, const FlattenOptions& o) {
  std::vector<RankReport> reports;
  const FlattenResult d = flatten_distributed(MPI_COMM_WORLD, field, o, &reports);
  EXPECT_TRUE(d.solve.converged) << d.solve.status_detail;
  EXPECT_LE(d.solve.relative_residual, o.param.tolerance);
  if (rank_of() != 0) return;
  ASSERT_EQ(reports.size(), static_cast<std::size_t>(ranks_of()));
  const FlattenResult one = flatten(field, o);
  ASSERT_EQ(d.surface.tags, one.surface.tags);
  ASSERT_EQ(d.surface.mesh.triangles, one.surface.mesh.triangles);
  EXPECT_EQ(d.surface.mesh.positions, one.surface.mesh.positions);
  EXPECT_EQ(d.boundary, one.boundary);
  EXPECT_EQ(d.unknowns, one.unknowns);
  EXPECT_EQ(d.topology.vertices, one.topology.vertices);
  EXPECT_EQ(d.topology.edges, one.topology.edges);
  EXPECT_EQ(d.topology.boundary_edges, one.topology.boundary_edges);
  EXPECT_EQ(d.topology.euler, one.topology.euler);
  EXPECT_EQ(d.surface.stats.edge_vertices, one.surface.stats.edge_vertices);
  EXPECT_EQ(d.surface.stats.cell_vertices, one.surface.stats.cell_vertices);
  std::uint64_t unknowns = 0, owned = 0;
  for (const RankReport& r : reports) unknowns += r.unknowns, owned += r.owned_vertices;
  EXPECT_EQ(unknowns, one.unknowns);
  EXPECT_EQ(owned, one.surface.tags.size());
  // uv within 1e-8 relative to the domain (the unit disk: 2 across; the unit square: 1).
  const double size = o.param.boundary == BoundaryShape::Disk ? 2.0 : 1.0;
  ASSERT_EQ(d.uv.size(), one.uv.size());
  double worst = 0.0;
  for (std::size_t v = 0; v < d.uv.size(); ++v)
    worst = std::max(worst, std::hypot(d.uv[v][0] - one.uv[v][0], d.uv[v][1] - one.uv[v][1]));
  EXPECT_LE(worst / size, 1e-8);
  EXPECT_EQ(d.quality.flipped, one.quality.flipped);
}

TEST(DistributedFlatten, Example1EqualsOneProcess) {
  const auto f = synthetic::example1(32);
  FlattenOptions o;
  o.iso = synthetic::example1_iso;
  o.mc.brick = 4;
  expect_same_flatten(*f, o);
}

TEST(DistributedFlatten, CroppedSphereOntoTheSquareEqualsOneProcess) {
  const auto f = synthetic::sphere(40, 15.0);
  FlattenOptions o;
  o.iso = synthetic::sphere_iso;
  o.crop = Box{{0, 0, 0}, {40, 40, 21}};
  o.mc.brick = 5;
  o.param.boundary = BoundaryShape::Square;
  o.param.alpha = 1.0;
  expect_same_flatten(*f, o);
}

TEST(DistributedFlatten, MoldEqualsOneProcess) {
  const auto f = synthetic::mold(20, 60, 80);
  FlattenOptions o;
  o.iso = synthetic::mold_iso;
  o.mc.brick = 8;
  o.param.tolerance = 1e-11;
  expect_same_flatten(*f, o);
}

template <class E>
std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("wrong type: ") + e.what();
  }
  return "no exception";
}

// Three pieces across the slabs: two bowls (spheres cut by the crop at z < 13, radii 9 and
// 6, each a disk reaching every slab) and a small closed sphere inside the lowest slabs.
std::unique_ptr<ProceduralField> bowls() {
  Lattice l;
  l.dims = {48, 32, 24};
  auto f = [](double i, double j, double k) {
    const double a = 9.0 - std::sqrt((i - 14) * (i - 14) + (j - 16) * (j - 16) + (k - 12) * (k - 12));
    const double b = 6.0 - std::sqrt((i - 36) * (i - 36) + (j - 16) * (j - 16) + (k - 12) * (k - 12));
    const double c = 2.5 - std::sqrt((i - 36) * (i - 36) + (j - 5) * (j - 5) + (k - 4) * (k - 4));
    return std::max({a, b, c});
  };
  return std::make_unique<ProceduralField>(l, f, "two bowls and a ball", std::nullopt, 1.0);
}

TEST(DistributedFlatten, ChosenComponentEqualsOneProcess) {
  const auto f = bowls();
  FlattenOptions o;
  o.iso = 0.0;
  o.crop = Box{{0, 0, 0}, {48, 32, 13}};
  o.mc.brick = 3;
  for (std::uint32_t k : {0u, 1u}) {
    o.component = k;
    expect_same_flatten(*f, o);
    // The whole extraction's topology, component by component, as one process reports it.
    const FlattenResult d = flatten_distributed(MPI_COMM_WORLD, *f, o);
    if (rank_of() != 0) continue;
    const FlattenResult one = flatten(*f, o);
    EXPECT_EQ(d.component, k);
    ASSERT_EQ(d.topology.components.size(), 3u);
    ASSERT_EQ(one.topology.components.size(), 3u);
    EXPECT_EQ(d.topology.boundary_loops.size(), one.topology.boundary_loops.size());
    EXPECT_EQ(d.topology.triangles, one.topology.triangles);
    for (std::size_t c = 0; c < 3; ++c) {
      const ComponentInfo &x = d.topology.components[c], &y = one.topology.components[c];
      EXPECT_EQ(x.vertices, y.vertices) << c;
      EXPECT_EQ(x.edges, y.edges) << c;
      EXPECT_EQ(x.triangles, y.triangles) << c;
      EXPECT_EQ(x.boundary_loops, y.boundary_loops) << c;
      EXPECT_EQ(x.euler, y.euler) << c;
      EXPECT_EQ(x.genus, y.genus) << c;
      EXPECT_EQ(x.first_vertex, y.first_vertex) << c;
    }
    EXPECT_NEAR(d.topology.components[k].area, one.topology.components[k].area,
                1e-9 * one.topology.components[k].area);
  }
}

TEST(DistributedFlatten, AClosedComponentIsRefusedOnEveryRank) {
  const auto f = bowls();
  FlattenOptions o;
  o.crop = Box{{0, 0, 0}, {48, 32, 13}};
  o.mc.brick = 3;
  std::string m = message_of<TopologyError>([&] { flatten_distributed(MPI_COMM_WORLD, *f, o); });
  EXPECT_NE(m.find("3 components"), std::string::npos) << m;
  EXPECT_NE(m.find("FlattenOptions::component"), std::string::npos) << m;
  o.component = 2;  // the ball
  m = message_of<TopologyError>([&] { flatten_distributed(MPI_COMM_WORLD, *f, o); });
  EXPECT_NE(m.find("component 2 is not a disk"), std::string::npos) << m;
  EXPECT_NE(m.find("0 boundary loops"), std::string::npos) << m;
  EXPECT_NE(m.find("euler 2"), std::string::npos) << m;
  if (rank_of() == 0) {
    EXPECT_THROW(flatten(*f, o), TopologyError);
  }
}

TEST(DistributedFlatten, ErrorsAreThrownOnEveryRank) {
  const auto sphere = synthetic::sphere(24, 8.0);
  FlattenOptions o;
  o.mc.brick = 4;
  std::string m = message_of<TopologyError>([&] { flatten_distributed(MPI_COMM_WORLD, *sphere, o); });
  EXPECT_NE(m.find("not a disk"), std::string::npos) << m;
  EXPECT_NE(m.find("0 boundary loops"), std::string::npos) << m;
  EXPECT_NE(m.find("euler 2"), std::string::npos) << m;

  const auto gyroid = synthetic::gyroid(24, 2.0);
  m = message_of<TopologyError>([&] { flatten_distributed(MPI_COMM_WORLD, *gyroid, o); });
  EXPECT_NE(m.find("components"), std::string::npos) << m;

  FlattenOptions c = o;
  c.component = 1;  // the sphere has one
  m = message_of<InvalidInput>([&] { flatten_distributed(MPI_COMM_WORLD, *sphere, c); });
  EXPECT_NE(m.find("component 1 does not exist"), std::string::npos) << m;
  EXPECT_NE(m.find("has 1 component, numbered from 0"), std::string::npos) << m;
  c = o;
  c.param.solver = SolverKind::Direct;
  m = message_of<InvalidInput>([&] { flatten_distributed(MPI_COMM_WORLD, *sphere, c); });
  EXPECT_NE(m.find("BoomerAMG"), std::string::npos) << m;
  c = o;
  c.iso = 100.0;
  m = message_of<InvalidInput>([&] { flatten_distributed(MPI_COMM_WORLD, *sphere, c); });
  EXPECT_NE(m.find("is empty"), std::string::npos) << m;
}

}  // namespace
}  // namespace isoparam
