// PreparedSurface: the disk check and the 4*-network once, then parameterize() for any
// options gives parameterize()'s uv bit for bit, from any number of threads at once.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include "isoparam/error.hpp"
#include "isoparam/network.hpp"
#include "isoparam/parameterize.hpp"
#include "isoparam/topology.hpp"
#include "solve/test_surfaces.hpp"

namespace isoparam {
namespace {

void expect_same(const Parameterization& a, const Parameterization& b, const std::string& what) {
  ASSERT_EQ(a.uv.size(), b.uv.size()) << what;
  EXPECT_EQ(0, std::memcmp(a.uv.data(), b.uv.data(), a.uv.size() * sizeof(Vec2))) << what;
  EXPECT_EQ(a.boundary, b.boundary) << what;
  EXPECT_EQ(a.unknowns, b.unknowns) << what;
  EXPECT_EQ(a.solve.solver, b.solve.solver) << what;
  EXPECT_EQ(a.solve.iterations, b.solve.iterations) << what;
  EXPECT_EQ(a.solve.status, b.solve.status) << what;
}

// Every option that reaches the boundary map, system (6) or the solver, against the one-shot
// call on the same surface: a prepared network that differed (or was freed by a first call)
// would change the bits or fail.
TEST(PreparedSurface, EveryOptionGivesTheOneShotBits) {
  const IsoSurface s = testing::example1_surface(40);
  const PreparedSurface prep(s);
  std::vector<ParamOptions> cases;
  for (const double alpha : {0.0, 0.5, 1.3})
    for (const BoundaryShape b : {BoundaryShape::Disk, BoundaryShape::Square})
      for (const SolverKind k : {SolverKind::Multigrid, SolverKind::Direct}) {
        ParamOptions o;
        o.alpha = alpha;
        o.boundary = b;
        o.solver = k;
        cases.push_back(o);
      }
  ParamOptions capped;
  capped.solver = SolverKind::Sweep;
  capped.max_iterations = 5;  // not converged: the same partial answer
  cases.push_back(capped);
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const std::string what = "case " + std::to_string(c) + ", alpha " +
                             std::to_string(cases[c].alpha) + ", solver " +
                             to_string(cases[c].solver);
    expect_same(prep.parameterize(cases[c]), parameterize(s, cases[c]), what);
  }
  // Repeated calls: the network is still there (the one-shot call frees its own).
  expect_same(prep.parameterize(cases[0]), parameterize(s, cases[0]), "again");
}

TEST(PreparedSurface, HoldsTheSurfaceItsLoopAndNetwork) {
  const IsoSurface s = testing::mold_surface();
  const Topology topo = analyze_topology(s.mesh);
  const PreparedSurface prep(s, ParamOptions{}, topo);
  EXPECT_EQ(prep.surface().mesh.num_vertices(), s.mesh.num_vertices());
  EXPECT_EQ(prep.boundary_loop(), topo.boundary_loops.front());
  EXPECT_EQ(prep.network().num_vertices, s.mesh.num_vertices());
  EXPECT_GT(prep.network().num_lines(), 0u);
  // At least the positions, triangles and the network's per-vertex neighbours.
  EXPECT_GE(prep.bytes(), 24 * s.mesh.num_vertices() + 12 * s.mesh.num_triangles() +
                              16 * std::uint64_t{s.mesh.num_vertices()});
  // A copy shares the state.
  const PreparedSurface copy = prep;
  EXPECT_EQ(&copy.network(), &prep.network());
}

// Several threads on one prepared surface, each with its own alpha, at the same time: each
// gets what it gets alone (parameterize() is const and shares only read-only state).
TEST(PreparedSurface, ConcurrentCallsGetTheirOwnAnswers) {
  const IsoSurface s = testing::example1_surface(32);
  const PreparedSurface prep(s);
  const double alphas[] = {0.0, 0.5, 1.0, 2.0};
  std::vector<Parameterization> alone;
  for (const double a : alphas) {
    ParamOptions o;
    o.alpha = a;
    alone.push_back(prep.parameterize(o));
  }
  for (int round = 0; round < 3; ++round) {
    std::vector<Parameterization> got(std::size(alphas));
    std::vector<std::thread> threads;
    for (std::size_t t = 0; t < std::size(alphas); ++t)
      threads.emplace_back([&, t] {
        ParamOptions o;
        o.alpha = alphas[t];
        got[t] = prep.parameterize(o);
      });
    for (std::thread& t : threads) t.join();
    for (std::size_t t = 0; t < std::size(alphas); ++t)
      expect_same(got[t], alone[t], "round " + std::to_string(round) + ", alpha " +
                                        std::to_string(alphas[t]));
  }
}

TEST(PreparedSurface, RefusesWhatParameterizeRefuses) {
  auto f = synthetic::sphere(24, 9.0);
  const IsoSurface sphere = testing::extract(*f, 0.0);
  try {
    PreparedSurface p(sphere);
    FAIL() << "sphere accepted";
  } catch (const TopologyError& e) {
    EXPECT_NE(std::string(e.what()).find("boundary loops: 0"), std::string::npos) << e.what();
  }
  IsoSurface wrong_tags = testing::plane_surface(6, 6);
  wrong_tags.tags.resize(10);
  EXPECT_THROW(PreparedSurface{wrong_tags}, InvalidInput);
  IsoSurface broken = testing::plane_surface(6, 6);
  broken.mesh.positions[14] = broken.mesh.positions[15];  // off its lattice planes
  EXPECT_THROW(PreparedSurface{broken}, InvalidInput);
  const IsoSurface s = testing::example1_surface(24);
  EXPECT_THROW(PreparedSurface(s, ParamOptions{}, analyze_topology(sphere.mesh)), InvalidInput);
  // Bad options of a call, and budgets: the constructor's covers the network, the call's
  // what the call allocates.
  const PreparedSurface prep(s);
  ParamOptions bad;
  bad.tolerance = -1;
  EXPECT_THROW(prep.parameterize(bad), InvalidInput);
  ParamOptions tiny;
  tiny.max_bytes = 1000;
  EXPECT_THROW(PreparedSurface(s, tiny), ResourceError);
  EXPECT_THROW(prep.parameterize(tiny), ResourceError);
}

// The constructor reports the stages it does and the calls the rest; a hook that says stop
// stops either with Cancelled.
TEST(PreparedSurface, HooksReportTheirStagesAndCancel) {
  const IsoSurface s = testing::example1_surface(24);
  std::vector<std::string> before, during;
  ParamOptions o;
  o.progress_hook = [&](std::string_view stage, double) {
    if (before.empty() || before.back() != stage) before.emplace_back(stage);
    return true;
  };
  const PreparedSurface prep(s, o);
  o.progress_hook = [&](std::string_view stage, double) {
    if (during.empty() || during.back() != stage) during.emplace_back(stage);
    return true;
  };
  prep.parameterize(o);
  auto has = [](const std::vector<std::string>& v, const std::string& x) {
    return std::find(v.begin(), v.end(), x) != v.end();
  };
  EXPECT_TRUE(has(before, "topology") && has(before, "network"));
  EXPECT_FALSE(has(before, "assemble") || has(before, "solve"));
  EXPECT_FALSE(has(during, "topology") || has(during, "network"));
  EXPECT_TRUE(has(during, "boundary") && has(during, "assemble") && has(during, "solve"));
  o.progress_hook = [](std::string_view stage, double) { return stage != "solve"; };
  EXPECT_THROW(prep.parameterize(o), Cancelled);
  o.progress_hook = [](std::string_view stage, double) { return stage != "network"; };
  EXPECT_THROW(PreparedSurface(s, o), Cancelled);
}

}  // namespace
}  // namespace isoparam
