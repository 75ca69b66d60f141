// Marching cubes on analytic shapes and random neighbourhoods: topology, the 4*-network
// property, orientation, edge clamping, ties, determinism and bad input.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <random>

#include "isoparam/error.hpp"
#include "isoparam/marching_cubes.hpp"
#include "mc_test_util.hpp"

namespace isoparam {
namespace {

using testing::check_mesh;
using testing::network_valence_violations;

ProceduralField sphere_field(std::int64_t n, double r, Vec3 c,
                             std::optional<double> lipschitz = std::nullopt) {
  Lattice l;
  l.dims = {n, n, n};
  return ProceduralField(
      l,
      [=](double i, double j, double k) {
        return r - std::sqrt((i - c[0]) * (i - c[0]) + (j - c[1]) * (j - c[1]) + (k - c[2]) * (k - c[2]));
      },
      "sphere", std::nullopt, lipschitz);
}

double torus_value(double i, double j, double k, Vec3 c, double R, double r) {
  const double x = i - c[0], y = j - c[1], z = k - c[2];
  const double q = std::sqrt(x * x + y * y) - R;
  return r - std::sqrt(q * q + z * z);
}

ProceduralField torus_field(std::int64_t n, double R, double r) {
  Lattice l;
  l.dims = {n, n, n};
  const double c = (static_cast<double>(n) - 1) / 2 + 0.1234;
  return ProceduralField(l, [=](double i, double j, double k) { return torus_value(i, j, k, {c, c, c}, R, r); },
                         "torus");
}

// Two tori side by side, fused: genus 2.
ProceduralField double_torus_field(std::int64_t n) {
  Lattice l;
  l.dims = {2 * n, n, n};
  const double c = (static_cast<double>(n) - 1) / 2 + 0.0731;
  const double R = 0.25 * static_cast<double>(n), r = 0.1 * static_cast<double>(n);
  // Centres 0.52 n apart: the tubes (R + r = 0.35 n) overlap, the holes stay open.
  const Vec3 c1{0.74 * static_cast<double>(n) + 0.0137, c, c}, c2{1.26 * static_cast<double>(n) + 0.0137, c, c};
  return ProceduralField(l,
                         [=](double i, double j, double k) {
                           return std::max(torus_value(i, j, k, c1, R, r), torus_value(i, j, k, c2, R, r));
                         },
                         "double torus");
}

void expect_closed_manifold(const IsoSurface& s, std::int64_t chi) {
  const auto c = check_mesh(s);
  EXPECT_GT(c.F, 0);
  EXPECT_EQ(c.boundary_edges, 0);
  EXPECT_EQ(c.nonmanifold_edges, 0);
  EXPECT_EQ(c.misoriented_edges, 0);
  EXPECT_EQ(c.face_triangles, 0);
  EXPECT_EQ(c.euler(), chi);
  std::int64_t checked = 0;
  EXPECT_EQ(network_valence_violations(s, &checked), 0);
  EXPECT_GT(checked, 0);
}

TEST(MarchingCubes, SphereIsClosedWithEulerTwo) {
  for (std::int64_t n : {12, 24, 40, 64}) {
    for (double frac : {0.2, 0.31, 0.4}) {
      SCOPED_TRACE("n " + std::to_string(n) + " r " + std::to_string(frac));
      const double c = (static_cast<double>(n) - 1) / 2 + 0.017;
      auto f = sphere_field(n, frac * static_cast<double>(n), {c, c, c});
      McOptions o;
      o.brick = 8;
      expect_closed_manifold(extract_isosurface(f, 0.0, o), 2);
    }
  }
}

TEST(MarchingCubes, TorusHasEulerZeroAndDoubleTorusMinusTwo) {
  for (std::int64_t n : {24, 40, 64}) {
    SCOPED_TRACE(n);
    auto t = torus_field(n, 0.28 * static_cast<double>(n), 0.1 * static_cast<double>(n));
    expect_closed_manifold(extract_isosurface(t, 0.0), 0);
    // A second isovalue: a fatter torus.
    expect_closed_manifold(extract_isosurface(t, -0.04 * static_cast<double>(n)), 0);
    auto d = double_torus_field(n);
    expect_closed_manifold(extract_isosurface(d, 0.0), -2);
  }
}

TEST(MarchingCubes, NormalsPointTowardDecreasingF) {
  const double c = 15.37;
  auto f = sphere_field(32, 10.0, {c, c, c});
  const auto s = extract_isosurface(f, 0.0);
  for (const auto& t : s.mesh.triangles) {
    const auto &a = s.mesh.positions[t[0]], &b = s.mesh.positions[t[1]], &d = s.mesh.positions[t[2]];
    const Vec3 u{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v{d[0] - a[0], d[1] - a[1], d[2] - a[2]};
    const Vec3 n{u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
    double out = 0;
    for (int k = 0; k < 3; ++k) out += n[k] * ((a[k] + b[k] + d[k]) / 3 - c);
    ASSERT_GT(out, 0.0);  // F = r - |p - c| decreases outward
  }
}

TEST(MarchingCubes, VerticesLieStrictlyInsideTheirEdges) {
  Lattice l;
  l.dims = {20, 17, 23};
  l.spacing = {0.5, 2.0, 1.25};
  l.origin = {-3.0, 10.0, 0.5};
  ProceduralField f(l, [](double i, double j, double k) { return std::sin(0.7 * i) + std::cos(0.5 * j) * std::sin(0.3 * k); },
                    "waves");
  McOptions o;
  o.edge_clamp = 0.01;
  const auto s = extract_isosurface(f, 0.1, o);
  ASSERT_GT(s.mesh.num_vertices(), 100u);
  for (std::size_t v = 0; v < s.mesh.num_vertices(); ++v) {
    const VertexTag& t = s.tags[v];
    if (!t.on_edge()) continue;
    const Index3 idx{t.i(), t.j(), t.k()};
    for (int a = 0; a < 3; ++a) {
      const double g = (s.mesh.positions[v][a] - l.origin[a]) / l.spacing[a];
      if (a == t.axis()) {
        const double tt = g - static_cast<double>(idx[a]);
        ASSERT_GE(tt, 0.01 - 1e-9);
        ASSERT_LE(tt, 0.99 + 1e-9);
        // And it separates: one end > tau, the other <= tau.
        Index3 q = idx;
        ++q[a];
        const double f0 = static_cast<double>(static_cast<float>(f(double(idx[0]), double(idx[1]), double(idx[2]))));
        const double f1 = static_cast<double>(static_cast<float>(f(double(q[0]), double(q[1]), double(q[2]))));
        ASSERT_NE(f0 > 0.1, f1 > 0.1);
      } else {
        ASSERT_NEAR(g, static_cast<double>(idx[a]), 1e-9);
      }
    }
  }
}

TEST(MarchingCubes, TiesCountAsOutside) {
  // Integer data with many voxels exactly at tau: F == tau is outside, so a vertex only
  // sits on edges with one end strictly above tau, never on a lattice point.
  Lattice l;
  l.dims = {9, 9, 9};
  std::vector<std::int16_t> v(static_cast<std::size_t>(l.points()));
  std::mt19937 rng(7);
  for (auto& x : v) x = static_cast<std::int16_t>(rng() % 3);  // 0, 1, 2 with tau = 1
  Volume vol(l, v, "ties");
  McOptions o;
  o.brick = 4;
  const auto s = extract_isosurface(vol, 1.0, o);
  std::uint64_t expected = 0;
  for (std::int64_t k = 0; k < 9; ++k)
    for (std::int64_t j = 0; j < 9; ++j)
      for (std::int64_t i = 0; i < 9; ++i)
        for (int a = 0; a < 3; ++a) {
          Index3 q{i, j, k};
          ++q[a];
          if (q[a] >= 9) continue;
          expected += (vol.value(i, j, k) > 1.0) != (vol.value(q[0], q[1], q[2]) > 1.0);
        }
  EXPECT_EQ(s.stats.edge_vertices, expected);
  const auto c = check_mesh(s);
  EXPECT_EQ(c.nonmanifold_edges, 0);
  EXPECT_EQ(c.misoriented_edges, 0);
  EXPECT_EQ(c.face_triangles, 0);
  EXPECT_EQ(network_valence_violations(s), 0);
  for (std::size_t q = 0; q < s.mesh.num_vertices(); ++q) {
    if (!s.tags[q].on_edge()) continue;
    const double tt = s.mesh.positions[q][s.tags[q].axis()] - (s.tags[q].axis() == 0 ? s.tags[q].i() : s.tags[q].axis() == 1 ? s.tags[q].j() : s.tags[q].k());
    ASSERT_GE(tt, 1e-3 - 1e-12);
    ASSERT_LE(tt, 1 - 1e-3 + 1e-12);
  }
}

// Random small lattices: every interior face must be drawn the same by both of its cells
// (otherwise the mesh would have boundary or non-manifold edges inside), orientation must
// agree, and the 4*-network must have valence 4 at interior vertices.
TEST(MarchingCubes, RandomNeighbourhoodsAreFaceConsistent) {
  std::mt19937 rng(12345);
  std::uint64_t cell_vertices = 0;
  for (int trial = 0; trial < 4000; ++trial) {
    const std::int64_t n = (trial % 3 == 0) ? 5 : 3;
    Lattice l;
    l.dims = {n, n, n};
    std::vector<float> v(static_cast<std::size_t>(l.points()));
    const bool integer = trial % 2 == 0;
    for (auto& x : v)
      x = integer ? static_cast<float>(rng() % 5) : std::uniform_real_distribution<float>(-1.f, 1.f)(rng);
    Volume vol(l, v, "random");
    McOptions o;
    o.brick = 2;
    const double tau = integer ? 2.0 : 0.0;
    const auto s = extract_isosurface(vol, tau, o);
    cell_vertices += s.stats.cell_vertices;
    const auto c = check_mesh(s);
    ASSERT_EQ(c.nonmanifold_edges, 0) << trial;
    ASSERT_EQ(c.misoriented_edges, 0) << trial;
    ASSERT_EQ(c.face_triangles, 0) << trial;
    ASSERT_EQ(network_valence_violations(s), 0) << trial;
    // Boundary edges only on the lattice's outer faces.
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> cnt;
    for (const auto& t : s.mesh.triangles)
      for (int e = 0; e < 3; ++e) ++cnt[std::minmax(t[e], t[(e + 1) % 3])];
    for (auto& [e, k] : cnt) {
      if (k != 1) continue;
      std::array<std::int64_t, 2> plane;
      ASSERT_TRUE(testing::share_plane(s.tags[e.first], s.tags[e.second], &plane)) << trial;
      ASSERT_TRUE(plane[1] == 0 || plane[1] == n - 1) << "interior boundary edge, trial " << trial;
    }
  }
  EXPECT_GT(cell_vertices, 0u) << "random trials should exercise the cell-vertex cases";
}

TEST(MarchingCubes, BitIdenticalForAnyThreadCountAndBrickLayout) {
  Lattice l;
  l.dims = {61, 47, 53};
  ProceduralField f(l,
                    [](double i, double j, double k) {
                      const double x = 0.3 * i, y = 0.3 * j, z = 0.3 * k;
                      return std::sin(x) * std::cos(y) + std::sin(y) * std::cos(z) + std::sin(z) * std::cos(x);
                    },
                    "gyroid");
  McOptions o;
  o.brick = 8;
  auto run = [&](int threads) {
    tbb::task_arena arena(threads);
    IsoSurface s;
    arena.execute([&] { s = extract_isosurface(f, 0.2, o); });
    return s;
  };
  const auto a = run(1), b = run(2), c = run(tbb::this_task_arena::max_concurrency());
  ASSERT_GT(a.mesh.num_triangles(), 10000u);
  for (const auto* s : {&b, &c}) {
    ASSERT_EQ(a.mesh.positions, s->mesh.positions);
    ASSERT_EQ(a.mesh.triangles, s->mesh.triangles);
    ASSERT_EQ(a.tags, s->tags);
  }
  // A different brick size gives the same surface (same vertex set, possibly renumbered).
  McOptions o2 = o;
  o2.brick = 13;
  const auto d = extract_isosurface(f, 0.2, o2);
  EXPECT_EQ(d.mesh.num_vertices(), a.mesh.num_vertices());
  EXPECT_EQ(d.mesh.num_triangles(), a.mesh.num_triangles());
  EXPECT_EQ(check_mesh(d).euler(), check_mesh(a).euler());
}

TEST(MarchingCubes, RegionExtractsASubBoxInWorldCoordinates) {
  const double c = 20.3;
  auto f = sphere_field(41, 15.0, {c, c, c});
  McOptions o;
  o.region = Box{{0, 0, 0}, {41, 41, 21}};  // lower half: a bowl with one boundary loop
  const auto s = extract_isosurface(f, 0.0, o);
  const auto ch = check_mesh(s);
  EXPECT_EQ(ch.euler(), 1);
  EXPECT_GT(ch.boundary_edges, 0);
  for (const auto& p : s.mesh.positions) ASSERT_LE(p[2], 20.0 + 1e-12);
}

TEST(MarchingCubes, RejectsBadInput) {
  Lattice l;
  l.dims = {8, 8, 8};
  ProceduralField nan_field(l, [](double i, double, double) { return i == 3 ? std::nan("") : 1.0; }, "nan field");
  EXPECT_THROW(extract_isosurface(nan_field, 0.5), InvalidInput);
  try {
    extract_isosurface(nan_field, 0.5);
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("NaN"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("(3, "), std::string::npos);
  }
  auto ok = sphere_field(8, 3, {3.5, 3.5, 3.5});
  EXPECT_THROW(extract_isosurface(ok, std::numeric_limits<double>::infinity()), InvalidInput);
  McOptions bad;
  bad.edge_clamp = 1e-6;
  EXPECT_THROW(extract_isosurface(ok, 0.0, bad), InvalidInput);
  Lattice flat;
  flat.dims = {8, 8, 1};
  ProceduralField thin(flat, [](double, double, double) { return 0.0; }, "thin");
  EXPECT_THROW(extract_isosurface(thin, 0.0), InvalidInput);
  McOptions cancel;
  cancel.progress = [](std::int64_t, std::int64_t) { return false; };
  EXPECT_THROW(extract_isosurface(ok, 0.0, cancel), Cancelled);
  // An isovalue outside the range gives an empty surface, not an error, at this stage.
  EXPECT_EQ(extract_isosurface(ok, 100.0).mesh.num_triangles(), 0u);
}

TEST(MarchingCubes, RefusesALatticeItsTagsCannotHold) {
  // A VertexTag holds indices 0..kMaxTagIndex (20 bits): a lattice of kMaxTagIndex + 2 points
  // along an axis is refused before anything is read, naming the limit and the way out.
  for (int axis : {0, 2}) {
    Lattice l;
    l.dims = {4, 4, 4};
    l.dims[axis] = kMaxTagIndex + 2;
    ProceduralField f(l, [](double, double j, double) { return j - 1.5; }, "long field", std::nullopt, 1.0);
    try {
      extract_isosurface(f, 0.0);
      ADD_FAILURE() << "axis " << axis << ": not refused";
    } catch (const InvalidInput& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find("reaches lattice index 1048576 along axis " + std::to_string(axis)), std::string::npos) << m;
      EXPECT_NE(m.find("vertex tags hold indices 0..1048575"), std::string::npos) << m;
      EXPECT_NE(m.find("McOptions::region"), std::string::npos) << m;
    }
    // The region up to the last index a tag holds is extracted, its tags up to kMaxTagIndex.
    McOptions o;
    o.region = l.box();
    o.region.lo[axis] = kMaxTagIndex - 3;
    o.region.hi[axis] = kMaxTagIndex + 1;
    const auto s = extract_isosurface(f, 0.0, o);
    ASSERT_GT(s.mesh.num_vertices(), 0u);
    std::int32_t top = 0;
    for (std::size_t v = 0; v < s.tags.size(); ++v) {
      const VertexTag& t = s.tags[v];
      ASSERT_EQ(t.kind(), VertexKind::YEdge);
      const std::int32_t idx[3] = {t.i(), t.j(), t.k()};
      top = std::max(top, idx[axis]);
      EXPECT_EQ(s.mesh.positions[v][axis], static_cast<double>(idx[axis]));
      EXPECT_EQ(t.j(), 1);
    }
    EXPECT_EQ(top, kMaxTagIndex);
  }
}

}  // namespace
}  // namespace isoparam

namespace isoparam {
namespace {

TEST(MarchingCubes, LipschitzBoundSkipsEmptyBricksWithoutChangingTheSurface) {
  const double c = 40.3;
  auto plain = sphere_field(96, 20.0, {c, c, c});
  const auto bounded = sphere_field(96, 20.0, {c, c, c}, 1.0);  // r - |p - c| is 1-Lipschitz
  McOptions o;
  o.brick = 8;
  const auto a = extract_isosurface(plain, 0.0, o);
  const auto b = extract_isosurface(bounded, 0.0, o);
  EXPECT_EQ(a.mesh.positions, b.mesh.positions);
  EXPECT_EQ(a.mesh.triangles, b.mesh.triangles);
  EXPECT_EQ(a.stats.bricks_skipped, 0u);
  EXPECT_GT(b.stats.bricks_skipped, b.stats.bricks / 2);
}

}  // namespace
}  // namespace isoparam
