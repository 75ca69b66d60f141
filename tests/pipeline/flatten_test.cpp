// The one-call API: the paper's Example 1 end to end (report keys, zero flipped triangles
// for the paper's six alphas, exact JSON numbers, same bits for any thread count), the crop
// (a closed sphere cut to a disk, world coordinates kept), component selection, and the
// errors a user gets for surfaces that are not disks or are empty.
#include "isoparam/flatten.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "isoparam/error.hpp"
#include "isoparam/surface_ops.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam {
namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

FlattenOptions example1_options() {
  FlattenOptions o;
  o.iso = synthetic::example1_iso;
  return o;
}

// Two domes rising from the bottom face z = 0 (two disks), the larger first once sorted.
ProceduralField two_domes() {
  Lattice l;
  l.dims = {40, 24, 16};
  l.spacing = {1.0, 1.0, 1.5};
  return ProceduralField(
      l,
      [](double i, double j, double k) {
        auto ball = [&](double cx, double cy, double cz, double r) {
          return r - std::sqrt((i - cx) * (i - cx) + (j - cy) * (j - cy) + (k - cz) * (k - cz));
        };
        return std::max(ball(10.2, 12.1, -3.0, 9.0), ball(30.3, 11.9, -3.0, 7.0));
      },
      "two domes");
}

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return {};
}

TEST(Flatten, Example1ReportHasTheKeysAndNoFlips) {
  const auto field = synthetic::example1(32);
  const FlattenResult r = flatten(*field, example1_options());
  ASSERT_EQ(r.uv.size(), r.surface.mesh.num_vertices());
  EXPECT_EQ(r.surface.tags.size(), r.surface.mesh.num_vertices());
  EXPECT_GT(r.surface.mesh.num_triangles(), 1000u);
  EXPECT_EQ(r.topology.components.size(), 1u);
  EXPECT_EQ(r.quality.flipped, 0u);
  EXPECT_EQ(r.quality.degenerate, 0u);
  EXPECT_EQ(r.quality.triangles, r.surface.mesh.num_triangles());
  EXPECT_TRUE(r.solve.converged) << r.solve.status;
  EXPECT_LE(r.solve.relative_residual, 1e-10);
  EXPECT_GT(r.unknowns, 0u);
  EXPECT_FALSE(r.boundary.empty());
  // The disk boundary: every boundary vertex on the unit circle.
  for (std::uint32_t v : r.boundary) EXPECT_NEAR(std::hypot(r.uv[v][0], r.uv[v][1]), 1.0, 1e-12);
  for (double t : {r.timings.extract, r.timings.topology, r.timings.select, r.timings.parameterize,
                   r.timings.quality})
    EXPECT_GE(t, 0.0);
  EXPECT_GE(r.timings.total, r.timings.parameterize);

  const auto j = nlohmann::json::parse(r.report_json());
  for (const char* k :
       {"input", "options", "extraction", "topology", "mesh", "solve", "quality", "timings"})
    ASSERT_TRUE(j.contains(k)) << k;
  for (const char* k : {"description", "dims", "spacing", "origin", "iso", "crop"})
    EXPECT_TRUE(j["input"].contains(k)) << k;
  for (const char* k : {"alpha", "boundary", "solver", "tolerance", "component"})
    EXPECT_TRUE(j["options"].contains(k)) << k;
  for (const char* k : {"vertices", "triangles"}) EXPECT_TRUE(j["mesh"].contains(k)) << k;
  for (const char* k : {"components", "boundary_loops", "euler"})
    EXPECT_TRUE(j["topology"].contains(k)) << k;
  for (const char* k : {"solver", "iterations", "relative_residual", "seconds", "converged"})
    EXPECT_TRUE(j["solve"].contains(k)) << k;
  for (const char* k : {"extract", "topology", "select", "parameterize", "quality", "total"})
    EXPECT_TRUE(j["timings"].contains(k)) << k;
  EXPECT_EQ(j["quality"]["flipped"].get<std::uint64_t>(), 0u);
  EXPECT_EQ(j["mesh"]["vertices"].get<std::uint64_t>(), r.surface.mesh.num_vertices());
  EXPECT_EQ(j["mesh"]["triangles"].get<std::uint64_t>(), r.surface.mesh.num_triangles());
  EXPECT_EQ(j["topology"]["components"].get<std::uint64_t>(), 1u);
  EXPECT_EQ(j["topology"]["boundary_loops"].get<std::uint64_t>(), 1u);
  EXPECT_EQ(j["topology"]["euler"].get<std::int64_t>(), 1);
  EXPECT_EQ(j["input"]["dims"], nlohmann::json::array({32, 32, 32}));
  EXPECT_EQ(j["input"]["description"].get<std::string>(), field->describe());
  EXPECT_TRUE(j["input"]["crop"].is_null());
  EXPECT_EQ(j["options"]["boundary"].get<std::string>(), "disk");
  EXPECT_EQ(j["options"]["solver"].get<std::string>(), "auto");
  EXPECT_EQ(j["solve"]["converged"].get<bool>(), r.solve.converged);
  EXPECT_EQ(j["solve"]["status"].get<std::string>(), "converged");
  EXPECT_EQ(j["solve"]["status_detail"].get<std::string>(), r.solve.status_detail);
  // Numbers read back to the same doubles.
  EXPECT_TRUE(same_bits(j["options"]["alpha"].get<double>(), 0.5));
  EXPECT_TRUE(same_bits(j["solve"]["relative_residual"].get<double>(), r.solve.relative_residual));
  EXPECT_TRUE(same_bits(j["quality"]["stretch"]["l2"].get<double>(), r.quality.stretch_l2));
  EXPECT_TRUE(same_bits(j["quality"]["area_3d"].get<double>(), r.quality.area_3d));
  EXPECT_TRUE(same_bits(j["timings"]["parameterize"].get<double>(), r.timings.parameterize));
}

TEST(Flatten, Example1HasNoFlipsForThePapersAlphas) {
  const auto field = synthetic::example1(32);
  for (double alpha : {-0.25, 0.0, 0.5, 0.75, 1.0, 2.0}) {
    for (BoundaryShape shape : {BoundaryShape::Disk, BoundaryShape::Square}) {
      FlattenOptions o = example1_options();
      o.param.alpha = alpha;
      o.param.boundary = shape;
      const FlattenResult r = flatten(*field, o);
      EXPECT_EQ(r.quality.flipped, 0u) << "alpha " << alpha;
      EXPECT_EQ(r.quality.degenerate, 0u) << "alpha " << alpha;
      EXPECT_TRUE(r.solve.converged) << "alpha " << alpha;
      EXPECT_GE(r.quality.stretch_l2, 1.0 - 1e-12);
    }
  }
}

TEST(Flatten, SameBitsForAnyThreadCount) {
  const auto field = synthetic::example1(40);
  auto run = [&](int threads) {
    tbb::task_arena arena(threads);
    FlattenResult r;
    arena.execute([&] { r = flatten(*field, example1_options()); });
    return r;
  };
  const FlattenResult a = run(1), b = run(2), c = run(tbb::task_arena::automatic);
  for (const FlattenResult* x : {&b, &c}) {
    ASSERT_EQ(a.uv.size(), x->uv.size());
    EXPECT_EQ(std::memcmp(a.uv.data(), x->uv.data(), a.uv.size() * sizeof(Vec2)), 0);
    EXPECT_EQ(to_json(a.quality), to_json(x->quality));
    EXPECT_TRUE(same_bits(a.solve.relative_residual, x->solve.relative_residual));
  }
}

TEST(Flatten, ClosedSphereIsATopologyErrorThatSaysWhatToDo) {
  const auto field = synthetic::sphere(24, 8.0);
  FlattenOptions o;
  o.iso = synthetic::sphere_iso;
  const std::string msg = message_of([&] {
    try {
      flatten(*field, o);
    } catch (const TopologyError&) {
      throw;
    } catch (const std::exception& e) {
      ADD_FAILURE() << "not a TopologyError: " << e.what();
    }
  });
  ASSERT_FALSE(msg.empty()) << "no exception";
  EXPECT_NE(msg.find("genus"), std::string::npos) << msg;
  EXPECT_NE(msg.find("boundary"), std::string::npos) << msg;
  EXPECT_NE(msg.find("closed"), std::string::npos) << msg;
  // The library names its API fields; the CLI translates them to its flags.
  EXPECT_NE(msg.find("FlattenOptions::crop"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("--"), std::string::npos) << msg;
}

TEST(Flatten, TorusIsATopologyError) {
  const auto field = synthetic::torus(32, 8.0, 3.5);
  FlattenOptions o;
  o.iso = synthetic::torus_iso;
  try {
    flatten(*field, o);
    FAIL() << "no exception";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("genus 1"), std::string::npos) << e.what();
  }
}

TEST(Flatten, CropCutsTheSphereToADiskInWorldCoordinates) {
  const auto field = synthetic::sphere(24, 8.0);  // centre 11.5
  FlattenOptions o;
  o.iso = synthetic::sphere_iso;
  o.crop = Box{{0, 0, 0}, {24, 24, 12}};  // points k <= 11: the lower half
  const FlattenResult r = flatten(*field, o);
  EXPECT_EQ(r.topology.components.size(), 1u);
  EXPECT_EQ(r.topology.boundary_loops.size(), 1u);
  EXPECT_EQ(r.quality.flipped, 0u);
  double zmax = -1e300, zmin = 1e300;
  for (const Vec3& p : r.surface.mesh.positions) {
    zmax = std::max(zmax, p[2]);
    zmin = std::min(zmin, p[2]);
    // On the sphere of radius 8 about (11.5, 11.5, 11.5), up to the linear interpolation.
    EXPECT_NEAR(std::sqrt((p[0] - 11.5) * (p[0] - 11.5) + (p[1] - 11.5) * (p[1] - 11.5) +
                          (p[2] - 11.5) * (p[2] - 11.5)),
                8.0, 0.1);
  }
  EXPECT_LE(zmax, 11.0);
  EXPECT_LT(zmin, 4.0);  // the sphere's bottom, in the full volume's coordinates
  for (const VertexTag& t : r.surface.tags) EXPECT_LE(t.k(), 11);
  const auto j = nlohmann::json::parse(r.report_json());
  EXPECT_EQ(j["input"]["crop"].get<std::string>(), o.crop.to_string());
}

TEST(Flatten, SeveralComponentsNeedAChoice) {
  const ProceduralField field = two_domes();
  FlattenOptions o;
  const std::string msg = message_of([&] { flatten(field, o); });
  EXPECT_NE(msg.find("2 components"), std::string::npos) << msg;
  EXPECT_NE(msg.find("FlattenOptions::component"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("--"), std::string::npos) << msg;  // the library names no CLI flags
  EXPECT_THROW(flatten(field, o), TopologyError);

  for (std::uint32_t c : {0u, 1u}) {
    o.component = c;
    const FlattenResult r = flatten(field, o);
    EXPECT_EQ(r.component, c);
    EXPECT_EQ(r.topology.components.size(), 2u);
    EXPECT_EQ(r.surface.mesh.num_triangles(), r.topology.components[c].triangles);
    EXPECT_EQ(r.quality.flipped, 0u);
    // Component 0 is the larger dome, centred at x = 10.2 (world = index, spacing 1 in x).
    double x = 0.0;
    for (const Vec3& p : r.surface.mesh.positions) x += p[0];
    x /= static_cast<double>(r.surface.mesh.num_vertices());
    EXPECT_NEAR(x, c == 0 ? 10.2 : 30.3, 1.0);
    const auto j = nlohmann::json::parse(r.report_json());
    EXPECT_EQ(j["topology"]["selected"]["index"].get<std::uint32_t>(), c);
    EXPECT_EQ(j["options"]["component"].get<std::uint32_t>(), c);
  }
  o.component = 2;
  EXPECT_THROW(flatten(field, o), InvalidInput);
}

TEST(Flatten, SelectComponentKeepsTheTags) {
  const ProceduralField field = two_domes();
  const IsoSurface s = extract_isosurface(field, 0.0);
  const Topology topo = analyze_topology(s.mesh);
  ASSERT_EQ(topo.components.size(), 2u);
  std::size_t vertices = 0;
  for (std::uint32_t c = 0; c < 2; ++c) {
    const IsoSurface part = select_component(s, topo, c);
    ASSERT_EQ(part.tags.size(), part.mesh.num_vertices());
    EXPECT_EQ(part.mesh.num_triangles(), topo.components[c].triangles);
    EXPECT_EQ(part.lattice, s.lattice);
    vertices += part.mesh.num_vertices();
    // Each kept vertex has the tag and position it had: find it by position.
    std::vector<std::uint32_t> old;
    extract_component(s.mesh, topo, c, &old);
    for (std::size_t v = 0; v < part.mesh.num_vertices(); ++v) {
      EXPECT_EQ(part.tags[v], s.tags[old[v]]);
      EXPECT_EQ(part.mesh.positions[v], s.mesh.positions[old[v]]);
    }
  }
  EXPECT_EQ(vertices, s.mesh.num_vertices());
  EXPECT_THROW(select_component(s, topo, 2), InvalidInput);
  const Topology other = analyze_topology(TriMesh{});
  EXPECT_THROW(select_component(s, other, 0), InvalidInput);
}

TEST(Flatten, DiskCutFromARealVolumeHasNoFlips) {
  // The brain mask thresholded at 0.5 (the paper's brain example is such a mask), cropped
  // to its top 41 slices: the cap of the brain above z = 140 is a disk (component 0).
  const std::string path =
      std::string(ISOPARAM_SHARED_DATA) + "/mricron_ch2_brainmask_181x217x181.nrrd";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "real volume not found: " << path;
  const Volume v = read_nrrd(path);
  FlattenOptions o;
  o.iso = 0.5;
  o.crop = Box{{0, 0, 140}, {181, 217, 181}};
  o.component = 0;
  const FlattenResult r = flatten(v, o);
  EXPECT_GT(r.topology.components.size(), 1u);
  EXPECT_GT(r.surface.mesh.num_triangles(), 20000u);
  EXPECT_TRUE(r.solve.converged) << r.solve.status;
  EXPECT_EQ(r.quality.flipped, 0u);
  // Convex-combination maps crowd deep folds together exponentially: some uv triangles are
  // below round-off (area_log max about 57), and are counted as degenerate, not flipped.
  EXPECT_LT(r.quality.degenerate, r.quality.triangles / 100);
  EXPECT_EQ(r.quality.degenerate_3d, 0u);
  for (const VertexTag& t : r.surface.tags) EXPECT_GE(t.k(), 140);
  // World coordinates of the full volume: z = origin + spacing * k with k >= 140.
  const Lattice& lat = v.lattice();
  for (const Vec3& p : r.surface.mesh.positions)
    EXPECT_GE(p[2], lat.origin[2] + lat.spacing[2] * 140.0 - 1e-9);
}

TEST(Flatten, IsovalueOutsideTheDataRangeSaysTheRange) {
  const auto field = synthetic::example1(24);
  FlattenOptions o;
  o.iso = 50.0;
  const std::string msg = message_of([&] { flatten(*field, o); });
  EXPECT_NE(msg.find("range"), std::string::npos) << msg;
  EXPECT_NE(msg.find("empty"), std::string::npos) << msg;
  EXPECT_NE(msg.find('['), std::string::npos) << msg;
  EXPECT_THROW(flatten(*field, o), InvalidInput);
  // Inside a crop that the surface does not reach, the message gives the crop's range.
  o.iso = synthetic::example1_iso;
  o.crop = Box{{0, 0, 20}, {24, 24, 24}};  // above the dome
  const std::string crop_msg = message_of([&] { flatten(*field, o); });
  EXPECT_NE(crop_msg.find("crop"), std::string::npos) << crop_msg;
  EXPECT_THROW(flatten(*field, o), InvalidInput);
}

TEST(Flatten, InvalidOptionsThrow) {
  const auto field = synthetic::example1(16);
  FlattenOptions o = example1_options();
  o.iso = std::nan("");
  EXPECT_THROW(flatten(*field, o), InvalidInput);
  o = example1_options();
  o.crop = Box{{0, 0, 0}, {10, 10, 0}};  // empty along z only: a typo
  EXPECT_THROW(o.validate(), InvalidInput);
  o = example1_options();
  o.mc.region = Box{{0, 0, 0}, {8, 8, 8}};
  EXPECT_THROW(o.validate(), InvalidInput);
  o = example1_options();
  o.param.alpha = std::numeric_limits<double>::infinity();
  EXPECT_THROW(flatten(*field, o), InvalidInput);
  o = example1_options();
  o.crop = Box{{100, 100, 100}, {200, 200, 200}};
  EXPECT_THROW(flatten(*field, o), InvalidInput);
  o = example1_options();
  o.quality.histogram_bins = 0;
  EXPECT_THROW(flatten(*field, o), InvalidInput);
  EXPECT_NO_THROW(example1_options().validate());
}

}  // namespace
}  // namespace isoparam
