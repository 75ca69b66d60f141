// Exact point-to-triangle distances, the triangle tree against brute force, and the
// Hausdorff / RMS distances of known configurations.
#include "isoparam/distance.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

#include "isoparam/error.hpp"
#include "isoparam/resample.hpp"
#include "resample/resample_test_util.hpp"

namespace isoparam {
namespace {

double dist(const Vec3& a, const Vec3& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

TEST(Distance, ClosestPointInEveryRegion) {
  const Vec3 a{0, 0, 0}, b{2, 0, 0}, c{0, 2, 0};
  EXPECT_EQ(closest_point_on_triangle({0.5, 0.5, 3}, a, b, c), (Vec3{0.5, 0.5, 0}));  // face
  EXPECT_EQ(closest_point_on_triangle({-1, -1, 1}, a, b, c), a);  // vertex regions
  EXPECT_EQ(closest_point_on_triangle({3, -1, 0}, a, b, c), b);
  EXPECT_EQ(closest_point_on_triangle({-1, 3, 0}, a, b, c), c);
  EXPECT_EQ(closest_point_on_triangle({1, -2, 0}, a, b, c), (Vec3{1, 0, 0}));  // edge ab
  EXPECT_EQ(closest_point_on_triangle({-2, 1, 5}, a, b, c), (Vec3{0, 1, 0}));  // edge ca
  const Vec3 q = closest_point_on_triangle({2, 2, 0}, a, b, c);                // edge bc
  EXPECT_NEAR(q[0], 1.0, 1e-15);
  EXPECT_NEAR(q[1], 1.0, 1e-15);
  // Degenerate triangles: collinear corners, and all three equal.
  EXPECT_EQ(closest_point_on_triangle({1, 1, 0}, a, b, Vec3{1, 0, 0}), (Vec3{1, 0, 0}));
  EXPECT_EQ(closest_point_on_triangle({1, 1, 0}, a, a, a), a);
}

TEST(Distance, TreeMatchesBruteForce) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(-2.0, 2.0);
  for (const std::uint32_t leaf : {1u, 2u, 4u, 7u}) {
    for (const std::uint32_t rings : {1u, 2u, 5u, 9u}) {
      const test::UvMesh m = test::hemisphere(1.0, rings, 3 + 2 * rings);
      const TriangleTree tree(m.mesh, leaf);
      EXPECT_EQ(tree.triangles(), m.mesh.num_triangles());
      for (int k = 0; k < 40; ++k) {
        const Vec3 p{U(rng), U(rng), U(rng)};
        double best = std::numeric_limits<double>::infinity();
        for (const Triangle& t : m.mesh.triangles)
          best = std::min(best, dist(p, closest_point_on_triangle(p, m.mesh.positions[t[0]],
                                                                  m.mesh.positions[t[1]],
                                                                  m.mesh.positions[t[2]])));
        const TriangleTree::Hit h = tree.closest(p);
        EXPECT_DOUBLE_EQ(h.distance, best) << "leaf " << leaf << " rings " << rings;
        ASSERT_LT(h.triangle, m.mesh.num_triangles());
        EXPECT_NEAR(dist(p, h.point), best, 1e-15);
      }
    }
  }
  // Small meshes of every size up to a few leaves (all subtree layouts).
  for (std::uint32_t n = 1; n <= 40; ++n) {
    TriMesh strip;
    for (std::uint32_t i = 0; i <= n + 1; ++i) {
      strip.positions.push_back({static_cast<double>(i), 0.0, 0.0});
      strip.positions.push_back({static_cast<double>(i), 1.0, 0.1 * i});
    }
    for (std::uint32_t i = 0; i < n; ++i) strip.triangles.push_back({2 * i, 2 * i + 2, 2 * i + 1});
    for (const std::uint32_t leaf : {1u, 3u, 4u}) {
      const TriangleTree tree(strip, leaf);
      for (std::uint32_t i = 0; i < n; ++i) {
        const Vec3 p{i + 0.3, 0.2, 5.0};
        double best = std::numeric_limits<double>::infinity();
        for (const Triangle& t : strip.triangles)
          best = std::min(best, dist(p, closest_point_on_triangle(p, strip.positions[t[0]],
                                                                  strip.positions[t[1]],
                                                                  strip.positions[t[2]])));
        EXPECT_DOUBLE_EQ(tree.closest(p).distance, best) << n << ' ' << leaf;
      }
    }
  }
}

TEST(Distance, PointsOnTheSurfaceHaveDistanceZero) {
  const test::UvMesh m = test::hemisphere(3.0, 12, 36);
  DistanceOptions opt;
  opt.triangle_samples = 3;
  const std::vector<Vec3> samples = surface_samples(m.mesh, opt);
  EXPECT_EQ(samples.size(), m.mesh.num_vertices() + 9 * m.mesh.num_triangles());
  const TriangleTree tree(m.mesh);
  const std::vector<double> d = distances_to_surface(tree, samples);
  for (double x : d) EXPECT_LT(x, 1e-14 * 6.0);
  const DistanceReport self = surface_distance(m.mesh, m.mesh, opt);
  EXPECT_LT(self.hausdorff, 1e-14 * 6.0);
  EXPECT_LT(self.rms, 1e-14 * 6.0);
}

TEST(Distance, PlaneOffsetByHHasDistanceH) {
  const double h = 0.375;
  const test::UvMesh a = test::plane_grid(7, 5, {0, 0, 0}, {2, 0, 0}, {0, 1.5, 0});
  const test::UvMesh b =
      test::plane_grid(4, 9, {0, 0, h}, {2, 0, 0}, {0, 1.5, 0});  // another triangulation
  const DistanceReport r = surface_distance(a.mesh, b.mesh);
  EXPECT_NEAR(r.hausdorff, h, 1e-14);
  EXPECT_NEAR(r.rms, h, 1e-14);
  EXPECT_NEAR(r.a_to_b.max, h, 1e-14);
  EXPECT_NEAR(r.b_to_a.mean, h, 1e-14);
  // Default samples: the vertices plus 4 per triangle.
  EXPECT_EQ(r.a_to_b.samples, a.mesh.num_vertices() + 4 * a.mesh.num_triangles());
  const auto j = nlohmann::json::parse(to_json(r));
  EXPECT_NEAR(j["hausdorff"].get<double>(), h, 1e-14);
  EXPECT_EQ(j["a_to_b"]["samples"].get<std::uint64_t>(), r.a_to_b.samples);
  // A smaller patch on top: one side sees h, the other sees the uncovered part too.
  const test::UvMesh c = test::plane_grid(3, 3, {0, 0, h}, {1, 0, 0}, {0, 1.5, 0});
  const DistanceReport r2 = surface_distance(c.mesh, a.mesh);
  EXPECT_NEAR(r2.a_to_b.max, h, 1e-14);
  EXPECT_NEAR(r2.b_to_a.max, std::hypot(1.0, h), 1e-14);
  EXPECT_NEAR(r2.hausdorff, std::hypot(1.0, h), 1e-14);
}

TEST(Distance, RefinedGridLowersTheHausdorffDistance) {
  const test::UvMesh m = test::hemisphere(1.0, 48, 160);
  double previous = std::numeric_limits<double>::infinity();
  std::vector<double> h;
  for (const std::uint32_t n : {8u, 16u, 32u, 64u}) {
    ResampleOptions opt;
    opt.rows = opt.cols = n;
    opt.domain = GridDomain::UnitDisk;
    const ResampledGrid g = resample(m.mesh, m.uv, opt);
    const DistanceReport r = surface_distance(grid_mesh(g), m.mesh);
    EXPECT_LT(r.hausdorff, previous) << n;
    EXPECT_LT(r.rms, r.hausdorff);
    previous = r.hausdorff;
    h.push_back(r.hausdorff);
  }
  // Near the boundary the hemisphere is vertical: a gap of d in uv is about sqrt(2 d) in
  // 3-D, so the distance falls like the square root of the grid spacing.
  EXPECT_LT(h.back(), 0.45 * h.front());
}

TEST(Distance, SameResultForAnyThreadCount) {
  const test::UvMesh m = test::hemisphere(1.0, 40, 100);
  ResampleOptions opt;
  opt.rows = opt.cols = 45;
  opt.domain = GridDomain::UnitDisk;
  const TriMesh gm = grid_mesh(resample(m.mesh, m.uv, opt));
  DistanceReport r1, r2;
  tbb::task_arena(1).execute([&] { r1 = surface_distance(gm, m.mesh); });
  tbb::task_arena(2).execute([&] { r2 = surface_distance(gm, m.mesh); });
  EXPECT_EQ(std::memcmp(&r1.hausdorff, &r2.hausdorff, sizeof(double)), 0);
  EXPECT_EQ(std::memcmp(&r1.rms, &r2.rms, sizeof(double)), 0);
  EXPECT_EQ(r1.a_to_b.worst, r2.a_to_b.worst);
  EXPECT_EQ(r1.b_to_a.mean, r2.b_to_a.mean);
}

TEST(Distance, RejectsBadInput) {
  const test::UvMesh m = test::plane_grid(3, 3);
  EXPECT_THROW(surface_distance(m.mesh, TriMesh{}), InvalidInput);
  TriMesh bad = m.mesh;
  bad.triangles.push_back({0, 1, 50});
  EXPECT_THROW(TriangleTree{bad}, InvalidInput);
  EXPECT_THROW(TriangleTree(m.mesh, 0), InvalidInput);
  bad = m.mesh;
  bad.positions[0][0] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(surface_distance(bad, m.mesh), InvalidInput);
  DistanceOptions opt;
  opt.triangle_samples = 65;
  EXPECT_THROW(surface_distance(m.mesh, m.mesh, opt), InvalidInput);
  const TriangleTree tree(m.mesh);
  const std::vector<Vec3> pts{{0, 0, std::numeric_limits<double>::infinity()}};
  EXPECT_THROW(distances_to_surface(tree, pts), InvalidInput);
  // An empty tree answers infinity.
  const TriangleTree empty(TriMesh{});
  EXPECT_TRUE(std::isinf(empty.closest({0, 0, 0}).distance));
}

}  // namespace
}  // namespace isoparam
