// Packing charts, the multi-chart outputs, and the whole chain flatten_disks.
#include "isoparam/charts.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>

#include "disks/disks_test_util.hpp"
#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"

namespace isoparam {
namespace {

std::string tmp(const std::string& name) {
  return std::string(ISOPARAM_TEST_TMP) + "/disks_" + name;
}

void expect_packed_ok(const DisksResult& r) {
  const PackedCharts& p = r.packed;
  ASSERT_EQ(p.placements.size(), r.charts.size());
  ASSERT_EQ(p.uv.size(), p.mesh.num_vertices());
  for (const Vec2& q : p.uv) {
    EXPECT_GE(q[0], 0.0);
    EXPECT_LE(q[0], 1.0);
    EXPECT_GE(q[1], 0.0);
    EXPECT_LE(q[1], 1.0);
  }
  // Boxes do not overlap, and every chart's uv lies in its box.
  for (std::size_t a = 0; a < r.charts.size(); ++a) {
    const ChartPlacement& A = p.placements[a];
    for (std::uint32_t v = p.vertex_offset[a]; v < p.vertex_offset[a + 1]; ++v)
      for (int f = 0; f < 2; ++f) {
        EXPECT_GE(p.uv[v][f], A.offset[f] - 1e-12);
        EXPECT_LE(p.uv[v][f], A.offset[f] + A.size[f] + 1e-12);
      }
    for (std::size_t b = a + 1; b < r.charts.size(); ++b) {
      const ChartPlacement& B = p.placements[b];
      const bool apart =
          A.offset[0] + A.size[0] <= B.offset[0] || B.offset[0] + B.size[0] <= A.offset[0] ||
          A.offset[1] + A.size[1] <= B.offset[1] || B.offset[1] + B.size[1] <= A.offset[1];
      EXPECT_TRUE(apart) << a << " and " << b;
    }
  }
  // Packing is a similarity: flips per chart are unchanged.
  const OrientationReport o = classify_orientation(p.mesh, p.uv);
  std::uint64_t flipped = 0;
  for (const Chart& c : r.charts) flipped += c.quality.flipped;
  EXPECT_EQ(o.flipped.size(), flipped);
}

TEST(FlattenDisks, SphereIsCutInTwoAutomatically) {
  const auto field = synthetic::sphere(24, 8.0);
  const DisksResult r = flatten_disks(*field, synthetic::sphere_iso);
  ASSERT_EQ(r.charts.size(), 2u);
  for (const Chart& c : r.charts) {
    EXPECT_EQ(c.boundary_loops, 1u);
    EXPECT_EQ(c.euler, 1);
    EXPECT_EQ(c.quality.flipped, 0u) << c.name;
    EXPECT_TRUE(c.solve.converged) << c.name;
  }
  bool auto_cut = false;
  for (const DisksStep& s : r.steps) auto_cut |= s.action == "auto_cut";
  EXPECT_TRUE(auto_cut);
  expect_packed_ok(r);
  // The report: charts list with the per-chart figures, and the steps.
  const auto j = nlohmann::json::parse(r.report_json());
  ASSERT_EQ(j["charts"].size(), 2u);
  for (const auto& c : j["charts"]) {
    EXPECT_EQ(c["boundary_loops"], 1);
    EXPECT_EQ(c["euler"], 1);
    EXPECT_EQ(c["quality"]["flipped"], 0);
    EXPECT_TRUE(c.contains("vertices"));
  }
  EXPECT_GE(j["steps"].size(), 4u);
  EXPECT_EQ(j["totals"]["charts"], 2);
  // Outputs: one OBJ (one vt per v); the picture: tests/viz/pictures_test.cpp.
  write_charts_mesh(r.packed, tmp("sphere.obj"));
  const MeshWithUv back = read_mesh(tmp("sphere.obj"));
  EXPECT_EQ(back.mesh.num_vertices(), r.packed.mesh.num_vertices());
  ASSERT_EQ(back.uv.size(), back.mesh.num_vertices());
  for (std::size_t v = 0; v < back.uv.size(); ++v) EXPECT_EQ(back.uv[v], r.packed.uv[v]);
}

TEST(FlattenDisks, ExplicitPlaneAndTorusHandle) {
  DisksOptions o;
  o.cuts = {parse_plane_cut("y=11")};
  const DisksResult a = flatten_disks(*synthetic::sphere(24, 8.0), 0.0, o);
  ASSERT_EQ(a.charts.size(), 2u);
  std::set<std::string> names{a.charts[0].name, a.charts[1].name};
  EXPECT_EQ(names, (std::set<std::string>{"component 0, y < 11", "component 0, y > 11"}));

  const DisksResult t = flatten_disks(*synthetic::torus(32, 9.0, 4.0), 0.0);
  ASSERT_EQ(t.charts.size(), 1u);
  EXPECT_EQ(t.charts[0].quality.flipped, 0u);
  bool cut = false;
  for (const DisksStep& s : t.steps)
    if (s.action == "cut_graph") {
      cut = true;
      for (const auto& [k, v] : s.numbers)
        if (k == "handles_removed") {
          EXPECT_EQ(v, 1.0);
        }
    }
  EXPECT_TRUE(cut);
  expect_packed_ok(t);

  // The torus cut by x = 15 through its hole: two bent tubes (annuli), each opened by a
  // path between its two loops.
  o.cuts = {parse_plane_cut("x=15")};
  const DisksResult u = flatten_disks(*synthetic::torus(32, 9.0, 4.0), 0.0, o);
  ASSERT_EQ(u.charts.size(), 2u);
  for (const Chart& c : u.charts) EXPECT_EQ(c.quality.flipped, 0u) << c.name;
  expect_packed_ok(u);
}

TEST(FlattenDisks, SmoothedMaskWithComponentChoice) {
  // Two components: a sphere mask and a torus mask side by side; smoothing on; all kept.
  Lattice lat;
  lat.dims = {60, 30, 30};
  auto f = [](double i, double j, double k) {
    const double s = 9.0 - std::hypot(i - 14.5, j - 14.5, k - 14.5);
    const double rho = std::hypot(i - 43.5, j - 14.5);
    const double t = 4.0 - std::hypot(rho - 8.5, k - 14.5);
    return std::max(s, t) > 0 ? 1.0 : 0.0;
  };
  const ProceduralField field(lat, f, "sphere and torus mask");
  DisksOptions o;
  o.smooth = true;
  o.components.rule = ComponentRule::All;
  const DisksResult r = flatten_disks(field, 0.5, o);
  ASSERT_EQ(r.components.size(), 2u);
  EXPECT_EQ(r.charts.size(), 3u);  // two hemispheres and the opened torus
  for (const Chart& c : r.charts) EXPECT_EQ(c.quality.flipped, 0u) << c.name;
  EXPECT_LT(r.shroud.energy_final, r.shroud.energy_initial);
  expect_packed_ok(r);
}

TEST(FlattenDisks, CropAndThreadCounts) {
  // The crop x < 12 of a sphere is already a disk: no cut at all.
  DisksOptions o;
  o.crop = Box{{0, 0, 0}, {12, 24, 24}};
  const DisksResult c = flatten_disks(*synthetic::sphere(24, 8.0), 0.0, o);
  ASSERT_EQ(c.charts.size(), 1u);
  for (const DisksStep& s : c.steps) {
    EXPECT_NE(s.action, "cut_graph");
    EXPECT_NE(s.action, "auto_cut");
  }
  EXPECT_EQ(c.charts[0].quality.flipped, 0u);
  // The same charts for one thread and for all.
  o = {};
  o.smooth = true;
  const Volume mask = testing::binary_mask(*synthetic::double_torus(32), 0.0);
  DisksResult one;
  {
    tbb::global_control limit(tbb::global_control::max_allowed_parallelism, 1);
    one = flatten_disks(mask, 0.5, o);
  }
  const DisksResult all = flatten_disks(mask, 0.5, o);
  ASSERT_EQ(one.charts.size(), all.charts.size());
  for (std::size_t k = 0; k < one.charts.size(); ++k) {
    EXPECT_EQ(one.charts[k].surface.mesh.triangles, all.charts[k].surface.mesh.triangles);
    EXPECT_EQ(one.charts[k].surface.mesh.positions, all.charts[k].surface.mesh.positions);
    EXPECT_EQ(one.charts[k].uv, all.charts[k].uv);
  }
  EXPECT_EQ(one.packed.uv, all.packed.uv);
}

TEST(FlattenDisks, ErrorsNameTheComponent) {
  DisksOptions o;
  o.auto_cut_closed = false;
  try {
    (void)flatten_disks(*synthetic::sphere(20, 6.0), 0.0, o);
    FAIL();
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("component 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("genus 0"), std::string::npos) << e.what();
  }
  o = {};
  o.cut_handles = false;
  try {
    (void)flatten_disks(*synthetic::torus(32, 9.0, 4.0), 0.0, o);
    FAIL();
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("component 0"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("1 handle"), std::string::npos) << e.what();
  }
  EXPECT_THROW(flatten_disks(*synthetic::sphere(20, 6.0), 100.0), InvalidInput);  // empty
  o = {};
  o.components = parse_component_choice("4");
  EXPECT_THROW(flatten_disks(*synthetic::sphere(20, 6.0), 0.0, o), InvalidInput);
}

TEST(FlattenDisks, BrainMaskTwoHemispheres) {
  if (!testing::have_shared("mricron_ch2_brainmask_181x217x181.nrrd"))
    GTEST_SKIP() << "brain mask not found in " << ISOPARAM_SHARED_DATA;
  const auto t0 = std::chrono::steady_clock::now();
  const Volume v = read_nrrd(testing::shared_file("mricron_ch2_brainmask_181x217x181.nrrd"));
  const double t_read =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  DisksOptions o;
  o.cuts = {parse_plane_cut("x=90")};
  // The exact solve: these charts have uv triangles below 1e-10 of the mean area, whose
  // orientation an iterative solve to 1e-10 does not always get right (the chain's default
  // solves such a chart again exactly, which costs both solves).
  o.param.solver = SolverKind::Direct;
  const DisksResult r = flatten_disks(v, 0.5, o);
  std::size_t cut_pieces = 0;
  for (const DisksStep& s : r.steps)
    if (s.action == "cut_plane")
      for (const auto& [k, x] : s.numbers)
        if (k == "pieces") {
          cut_pieces = static_cast<std::size_t>(x);
        }
  EXPECT_EQ(cut_pieces, 2u);
  // Two hemispheres; where the exact map of one crowds triangles into zero uv area it is
  // repaired or halved there (DisksOptions::max_chart_splits), so each chart comes from one.
  ASSERT_GE(r.charts.size(), 2u);
  for (const Chart& c : r.charts) {
    EXPECT_EQ(c.boundary_loops, 1u);
    EXPECT_EQ(c.euler, 1);
    EXPECT_TRUE(c.name.rfind("component 0, x < 90", 0) == 0 ||
                c.name.rfind("component 0, x > 90", 0) == 0)
        << c.name;
    EXPECT_EQ(c.quality.flipped, 0u) << c.name;
    EXPECT_EQ(c.quality.degenerate_uv, 0u) << c.name;
    std::cout << "[ brain    ] " << c.name << ": " << c.surface.mesh.num_vertices()
              << " vertices, flipped " << c.quality.flipped << ", solve " << c.solve.status << " ("
              << c.solve.iterations << " iterations)\n";
  }
  expect_packed_ok(r);
  std::cout << "[ brain    ] read " << t_read << " s, chain " << r.timings.total << " s (extract "
            << r.timings.extract << ", topology " << r.timings.topology << ", cut " << r.timings.cut
            << ", parameterize " << r.timings.parameterize << ", quality " << r.timings.quality
            << ")\n";
}

}  // namespace
}  // namespace isoparam
