// The multigrid solver of (6) against the direct solve, on every synthetic disk and alpha
// (including the ill-conditioned alpha = 2 with the default edge clamp, where the paper's
// sweep needs ~1e6 sweeps), with both smoothers and all three cycles, and on a disk cut
// from a real volume.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <cmath>
#include <filesystem>
#include <tuple>

#include "isoparam/error.hpp"
#include "isoparam/network.hpp"
#include "isoparam/quality.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/system.hpp"
#include "isoparam/topology.hpp"
#include "test_surfaces.hpp"
#include "tolerances.hpp"

namespace isoparam {
namespace {

// Each smoother with its measured best cycle: the default (line sweeps, W, no finest-level
// pre-smoothing) or Gauss-Seidel with V-cycles.
MultigridOptions options_for(MultigridOptions::Smoother smoother) {
  return smoother == MultigridOptions::Smoother::LineSweep ? MultigridOptions{}
                                                           : MultigridOptions::gauss_seidel_v();
}

struct Built {
  IsoSurface surface;
  FourStarNetwork net;
  ConvexSystem sys;
};

Built build(IsoSurface s, double alpha) {
  Built b;
  b.surface = std::move(s);
  b.net = build_network(b.surface);
  const Topology topo = analyze_topology(b.surface.mesh);
  EXPECT_TRUE(topo.is_disk()) << topo.summary();
  const BoundaryMap bmap = map_boundary(b.surface.mesh, topo.boundary_loops.at(0), alpha, BoundaryShape::Disk);
  b.sys = assemble_system(b.surface, b.net, bmap, alpha);
  return b;
}

double max_diff(const std::vector<Vec2>& a, const std::vector<Vec2>& b) {
  double m = 0;
  for (std::size_t i = 0; i < a.size(); ++i)
    m = std::max({m, std::abs(a[i][0] - b[i][0]), std::abs(a[i][1] - b[i][1])});
  return m;
}

SolveControl tight() {
  SolveControl c;
  c.tolerance = testing::tol::kIterativeResidual;
  c.max_iterations = 500;
  return c;
}

TEST(Multigrid, EqualsDirectOnEverySyntheticDiskAndAlpha) {
  for (const auto& name : testing::synthetic_disk_names())
    for (double alpha : {-0.25, 0.0, 0.5, 0.75, 1.0, 2.0}) {
      SCOPED_TRACE(name + " alpha " + std::to_string(alpha));
      const Built b = build(testing::synthetic_disk(name), alpha);
      std::vector<Vec2> xd(b.sys.unknowns(), Vec2{0, 0});
      DirectSolver d(b.sys);
      ASSERT_TRUE(d.solve(xd, tight()).converged);
      for (const auto smoother : {MultigridOptions::Smoother::LineSweep, MultigridOptions::Smoother::GaussSeidel}) {
        MultigridOptions o = options_for(smoother);
        MultigridSolver mg(b.sys, b.net, o);
        std::vector<Vec2> xm(b.sys.unknowns(), Vec2{0, 0});
        const SolveReport r = mg.solve(xm, tight());
        EXPECT_TRUE(r.converged) << r.status << " after " << r.iterations;
        EXPECT_EQ(r.solver, "multigrid");
        EXPECT_LE(r.relative_residual, testing::tol::kIterativeResidual);
        EXPECT_LE(max_diff(xm, xd), testing::tol::kUvAgreement);
        EXPECT_GT(mg.bytes_per_unknown(), 0.0);
        // Above the coarse size (1500 unknowns) there is a hierarchy.
        if (b.sys.unknowns() > 1500) {
          EXPECT_GE(mg.levels(), 2u);
        }
      }
    }
}

TEST(Multigrid, EveryCycleTheNestedStartAndNoBalanceReachTheTolerance) {
  const Built b = build(testing::example1_surface(48), 1.0);
  std::vector<Vec2> xd(b.sys.unknowns(), Vec2{0, 0});
  DirectSolver d(b.sys);
  ASSERT_TRUE(d.solve(xd, tight()).converged);
  for (const auto cycle : {MultigridOptions::Cycle::V, MultigridOptions::Cycle::W, MultigridOptions::Cycle::K})
    for (const auto krylov : {MultigridOptions::Krylov::Gcr, MultigridOptions::Krylov::Bicgstab})
    for (bool nested : {false, true})
    for (bool balance : {true, false}) {
      SCOPED_TRACE(std::to_string(static_cast<int>(cycle)) +
                   (krylov == MultigridOptions::Krylov::Gcr ? " gcr" : " bicgstab") +
                   (nested ? " nested" : "") + (balance ? "" : " unbalanced"));
      MultigridOptions o;
      o.cycle = cycle;
      o.krylov = krylov;
      o.nested = nested;
      o.balance = balance;
      MultigridSolver mg(b.sys, b.net, o);
      std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
      const SolveReport r = mg.solve(x, tight());
      EXPECT_TRUE(r.converged) << r.status;
      EXPECT_LE(max_diff(x, xd), testing::tol::kUvAgreement);
      // The nested start begins below the zero start's residual of 1.
      if (nested) {
        EXPECT_LT(r.residual_history.front(), 1.0);
      }
    }
}

// The finest level's own smoothing counts: post-smoothing only (the cycle then starts from
// the coarse correction of b itself) and pre-smoothing only still reach the direct
// solution, with either smoother and cycle; the same bits on one and two threads; nonsense
// counts are refused.
TEST(Multigrid, FinestLevelSweepCountsReachTheTolerance) {
  const Built b = build(testing::example1_surface(48), 0.5);
  std::vector<Vec2> xd(b.sys.unknowns(), Vec2{0, 0});
  ASSERT_TRUE(DirectSolver(b.sys).solve(xd, tight()).converged);
  for (const auto smoother : {MultigridOptions::Smoother::LineSweep, MultigridOptions::Smoother::GaussSeidel})
    for (const auto cycle : {MultigridOptions::Cycle::V, MultigridOptions::Cycle::W})
      for (const auto& [pre, post] : {std::pair{0, 1}, std::pair{1, 0}, std::pair{2, 1}}) {
        SCOPED_TRACE(std::to_string(static_cast<int>(smoother)) + " cycle " +
                     std::to_string(static_cast<int>(cycle)) + " pre " + std::to_string(pre) +
                     " post " + std::to_string(post));
        MultigridOptions o = options_for(smoother);
        o.cycle = cycle;
        o.fine_pre_sweeps = pre;
        o.fine_post_sweeps = post;
        auto run = [&](int threads) {
          std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
          SolveReport r;
          tbb::task_arena(threads).execute([&] { r = MultigridSolver(b.sys, b.net, o).solve(x, tight()); });
          EXPECT_TRUE(r.converged) << r.status;
          return x;
        };
        const std::vector<Vec2> x1 = run(1);
        EXPECT_LE(max_diff(x1, xd), testing::tol::kUvAgreement);
        EXPECT_EQ(x1, run(2));
      }
  MultigridOptions none;
  none.fine_pre_sweeps = none.fine_post_sweeps = 0;
  EXPECT_THROW(MultigridSolver(b.sys, b.net, none), InvalidInput);
  MultigridOptions bad;
  bad.fine_post_sweeps = -2;
  EXPECT_THROW(MultigridSolver(b.sys, b.net, bad), InvalidInput);
  bad.fine_post_sweeps = 17;
  EXPECT_THROW(MultigridSolver(b.sys, b.net, bad), InvalidInput);
  // The coarse levels' pre-smoothing count: -1 (the cycle's rule) or 0..16.
  for (const int c : {-2, 17}) {
    MultigridOptions coarse;
    coarse.coarse_pre_sweeps = c;
    EXPECT_THROW(MultigridSolver(b.sys, b.net, coarse), InvalidInput) << c;
  }
}

TEST(Multigrid, WarmStartFromTheSolutionTakesNoIteration) {
  const Built b = build(testing::example1_surface(32), 0.5);
  std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
  DirectSolver d(b.sys);
  ASSERT_TRUE(d.solve(x, tight()).converged);
  MultigridSolver mg(b.sys, b.net);
  const SolveReport r = mg.solve(x, tight());
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0);
}

// The setup's phases (MultigridSolver::setup_phases) account for all of it, none negative:
// they tile it (each phase ends where the next begins, on one clock), so the sum is the
// setup's seconds to rounding whatever the machine's load; before, time spent between two
// clock reads (freeing the hierarchy's temporaries, or a preemption there) went uncounted
// and the sum missed the total by 4 ms once on a loaded machine.
TEST(Multigrid, SetupPhasesAddUpToTheSetup) {
  const Built b = build(testing::example1_surface(64), 0.5);
  for (const auto smoother : {MultigridOptions::Smoother::LineSweep, MultigridOptions::Smoother::GaussSeidel}) {
    MultigridSolver mg(b.sys, b.net, options_for(smoother));
    double sum = 0.0, line_sweep = -1.0;
    bool workspace = false;
    for (const auto& [name, seconds] : mg.setup_phases()) {
      EXPECT_GE(seconds, 0.0) << name;
      sum += seconds;
      if (name == "line_sweep") line_sweep = seconds;
      workspace |= name == "workspace";
    }
    EXPECT_TRUE(workspace);
    EXPECT_NEAR(sum, mg.setup_seconds(), 1e-9);
    if (smoother == MultigridOptions::Smoother::LineSweep) {
      EXPECT_GT(line_sweep, 0.0);
    } else {
      EXPECT_EQ(line_sweep, 0.0);
    }
  }
}

// The setup calls the caller's hook inside its phases, not only between them: once per
// block of 4096 rows in each row pass of the hierarchy (aggregation 4 passes, prolongator 2,
// each product 1) and every 2^14 rows of the line sweeps' factoring, so a cancellation stops
// it within a block's work. Before, the hook ran only between phases (about 7 calls per
// level, 50 here), and a cancelled setup at 1.1e6 unknowns ran on for the whole Galerkin
// product (0.4 s).
TEST(Multigrid, SetupCallsTheHookWithinItsPhasesAndStopsWhereItThrows) {
  const Built b = build(testing::example1_surface(256), 0.5);
  const auto n = static_cast<std::int64_t>(b.sys.unknowns());
  ASSERT_GT(n, 100000);
  for (const auto smoother : {MultigridOptions::Smoother::LineSweep, MultigridOptions::Smoother::GaussSeidel}) {
    MultigridOptions o = options_for(smoother);
    std::atomic<std::int64_t> calls{0};
    o.on_work = [&] { calls.fetch_add(1, std::memory_order_relaxed); };
    { MultigridSolver mg(b.sys, b.net, o); }
    const std::int64_t blocks = (n + 4095) / 4096;
    EXPECT_GE(calls.load(), 7 * blocks) << n << " unknowns";
    // Thrown from the k-th call, anywhere in the setup (inside TBB's loops too), the
    // hook's exception leaves the constructor as it is: Cancelled, not a wrapped error.
    // (The count depends a little on how TBB splits the loops: k stays below 90% of it.)
    const std::int64_t total = calls.load();
    for (std::int64_t k = 1; k <= total * 9 / 10; k += std::max<std::int64_t>(1, total / 16)) {
      std::atomic<std::int64_t> seen{0};
      o.on_work = [&] {
        if (seen.fetch_add(1, std::memory_order_relaxed) + 1 == k) throw Cancelled("multigrid");
      };
      EXPECT_THROW(MultigridSolver(b.sys, b.net, o), Cancelled) << "call " << k << " of " << total;
    }
  }
}

TEST(Multigrid, LineSweepSetupCallsTheHookPerPhaseAndStopsWhereItThrows) {
  const Built b = build(testing::example1_surface(256), 0.5);
  std::atomic<int> calls{0};
  { LineSweepSolver s(b.sys, b.net, {}, [&] { calls.fetch_add(1); }); }
  // Each of the six phases calls it before its first line and every 2^14 rows after.
  const auto rows = static_cast<int>(2 * b.sys.unknowns());
  EXPECT_GE(calls.load(), 6 + rows / (1 << 14) - 6);
  EXPECT_GE(calls.load(), 6);
  for (int k : {1, 4, calls.load()}) {
    std::atomic<int> seen{0};
    EXPECT_THROW(LineSweepSolver(b.sys, b.net, {},
                                 [&] {
                                   if (seen.fetch_add(1) + 1 == k) throw Cancelled("line sweep");
                                 }),
                 Cancelled)
        << k;
  }
}

TEST(Multigrid, RepeatedSolvesReuseTheWorkspaceAndAgree) {
  const Built b = build(testing::example1_surface(40), 0.5);
  for (const auto smoother : {MultigridOptions::Smoother::LineSweep, MultigridOptions::Smoother::GaussSeidel}) {
    MultigridOptions o = options_for(smoother);
    MultigridSolver mg(b.sys, b.net, o);
    std::vector<Vec2> x1(b.sys.unknowns(), Vec2{0, 0}), x2 = x1;
    const SolveReport r1 = mg.solve(x1, tight());
    const SolveReport r2 = mg.solve(x2, tight());  // nothing of the first solve carries over
    EXPECT_TRUE(r1.converged);
    EXPECT_EQ(x1, x2);
    EXPECT_EQ(r1.residual_history, r2.residual_history);
  }
}

TEST(Multigrid, LineSweepSmootherNeedsTheNetwork) {
  const Built b = build(testing::example1_surface(24), 0.5);
  MultigridOptions ls;
  ls.smoother = MultigridOptions::Smoother::LineSweep;
  EXPECT_THROW(MultigridSolver(b.sys, ls), InvalidInput);
  EXPECT_THROW(MultigridSolver(b.sys, MultigridOptions{}), InvalidInput);  // line sweeps
  EXPECT_NO_THROW(MultigridSolver(b.sys, MultigridOptions::gauss_seidel_v()));
  EXPECT_NO_THROW(MultigridSolver{b.sys});  // its default: Gauss-Seidel with V-cycles
  MultigridOptions o;
  o.sweeps = 0;
  EXPECT_THROW(MultigridSolver(b.sys, b.net, o), InvalidInput);
}

TEST(Multigrid, BitIdenticalForAnyThreadCount) {
  const Built b = build(testing::example1_surface(48), 0.5);
  for (const auto smoother : {MultigridOptions::Smoother::LineSweep, MultigridOptions::Smoother::GaussSeidel})
  for (const auto krylov : {MultigridOptions::Krylov::Gcr, MultigridOptions::Krylov::Bicgstab}) {
    MultigridOptions o = options_for(smoother);
    o.krylov = krylov;
    auto run = [&](int threads) {
      std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
      SolveReport r;
      tbb::task_arena arena(threads);
      arena.execute([&] {
        MultigridSolver mg(b.sys, b.net, o);
        r = mg.solve(x, tight());
      });
      return std::pair{x, r.residual_history};
    };
    const auto a = run(1), c = run(2), d = run(tbb::this_task_arena::max_concurrency());
    EXPECT_EQ(a.first, c.first);
    EXPECT_EQ(a.first, d.first);
    EXPECT_EQ(a.second, c.second);
  }
}

// The W-cycle's coarse levels without pre-smoothing (the default inside BiCGSTAB: the
// second cycle on a level starts from the first one's result with its residual) and with
// one step reach the same solution; GCR keeps the pre-smoothing by default and still
// converges on an ill-conditioned system (alpha 2), where without it it stalls.
TEST(Multigrid, CoarseVisitsWithoutPreSmoothingReachTheSameSolution) {
  for (double alpha : {0.5, 2.0}) {
    SCOPED_TRACE(alpha);
    const Built b = build(testing::example1_surface(64), alpha);
    std::vector<Vec2> xd(b.sys.unknowns(), Vec2{0, 0});
    DirectSolver d(b.sys);
    ASSERT_TRUE(d.solve(xd, tight()).converged);
    auto solve = [&](MultigridOptions o) {
      MultigridSolver mg(b.sys, b.net, o);
      std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
      SolveControl c = tight();
      c.max_iterations = 400;
      const SolveReport r = mg.solve(x, c);
      EXPECT_TRUE(r.converged) << r.status << " after " << r.iterations;
      EXPECT_LE(max_diff(x, xd), testing::tol::kUvAgreement);
      return r.iterations;
    };
    MultigridOptions none;  // the default: BiCGSTAB, W, no coarse pre-smoothing
    MultigridOptions one;
    one.coarse_pre_sweeps = 1;
    MultigridOptions gcr;
    gcr.krylov = MultigridOptions::Krylov::Gcr;
    const std::int64_t its_none = solve(none), its_one = solve(one);
    solve(gcr);
    // One step fewer per coarse visit costs at most a few iterations (measured to 1e-13:
    // 10 / 10 at alpha 0.5, 15 / 16 at alpha 2 on this disk).
    EXPECT_LE(its_none, its_one + 3);
  }
}

TEST(Multigrid, IterationsStayFlatWithTheSurfaceSize) {
  for (const auto smoother : {MultigridOptions::Smoother::LineSweep, MultigridOptions::Smoother::GaussSeidel})
  for (double alpha : {0.5, 1.0}) {
    MultigridOptions o = options_for(smoother);
    std::vector<std::int64_t> its;
    std::vector<std::size_t> sizes;
    for (std::int64_t n : {64, 128, 256}) {
      const Built b = build(testing::example1_surface(n), alpha);
      std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
      MultigridSolver mg(b.sys, b.net, o);
      SolveControl c;
      c.tolerance = 1e-10;
      const SolveReport r = mg.solve(x, c);
      ASSERT_TRUE(r.converged) << r.status;
      its.push_back(r.iterations);
      sizes.push_back(b.sys.unknowns());
    }
    EXPECT_GT(sizes.back(), 10 * sizes.front());
    // 7.5e3 -> 1.3e5 unknowns, where the plain sweep needs 16x more sweeps. (From n = 32,
    // 1.8e3 unknowns, the hierarchy has two levels, nearly a direct solve.) Measured
    // (n = 64, 128, 256): the default 8 9 9 (alpha 0.5) and 11 10 11 (alpha 1), the same
    // with the coarse levels' pre-smoothing and without the half-way stop; Gauss-Seidel
    // with V-cycles 12 12 14 and 14 14 17.
    const std::int64_t slack = smoother == MultigridOptions::Smoother::LineSweep ? 2 : 5;
    EXPECT_LE(its.back(), its.front() + slack) << alpha << ": " << its.front() << " -> " << its[1] << " -> " << its.back();
  }
}

// The line sweeps' factors in single precision (the default) change the preconditioner, not
// the system: the same iteration count as with double rows within one, the same solution
// within the iterative tolerance, and the smoother's rows take 24 bytes instead of 40. A
// single-precision sweep refuses to iterate to (6)'s own solution.
TEST(Multigrid, SinglePrecisionSweepsKeepTheIterationsAndTheSolution) {
  for (double alpha : {0.5, 1.0}) {
    SCOPED_TRACE(alpha);
    const Built b = build(testing::example1_surface(128), alpha);
    auto run = [&](bool single) {
      MultigridOptions o;
      o.single_precision_sweeps = single;
      MultigridSolver mg(b.sys, b.net, o);
      std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
      SolveControl c;
      c.tolerance = 1e-10;
      const SolveReport r = mg.solve(x, c);
      EXPECT_TRUE(r.converged) << r.status;
      EXPECT_LE(r.relative_residual, 1e-10);
      return std::tuple{x, r.iterations, mg.bytes_per_unknown()};
    };
    const auto [xs, its, bytes_s] = run(true);
    const auto [xd, itd, bytes_d] = run(false);
    EXPECT_LE(std::abs(its - itd), 1) << its << " against " << itd;
    EXPECT_LE(max_diff(xs, xd), testing::tol::kUvAgreement);
    // Two rows per unknown, 16 bytes less each (a few rows of an unknown on no line aside),
    // and 4 less per row of a closed curve's piece (its Sherman-Morrison value).
    EXPECT_GE(bytes_d - bytes_s, 31.0);
    EXPECT_LE(bytes_d - bytes_s, 32.0 + 2 * 4.0 + 1.0);
  }
  const Built b = build(testing::example1_surface(48), 0.5);
  LineSweepSolver single(b.sys, b.net, {}, {}, true);
  std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
  EXPECT_THROW(single.solve(x, SolveControl{}), InvalidInput);
  EXPECT_THROW(single.sweep(x), InvalidInput);
  std::vector<Vec2> rhs(b.sys.unknowns(), Vec2{1.0, 0.5});
  EXPECT_NO_THROW(single.smooth(rhs, x, false));
}

// After the line sweeps are built (MultigridOptions::after_fine_smoother, which
// solve_system() passes SolveControl::after_setup) the solver reads neither the network nor
// the system's neighbours, weights, vertex maps and symmetric_scale: with all of them
// released by the hook, once and before the hierarchy, the solution is the same bits.
TEST(Multigrid, TheHookAfterTheSweepsMayReleaseWhatOnlyTheyRead) {
  Built b = build(testing::example1_surface(96), 0.5);
  std::vector<Vec2> kept(b.sys.unknowns(), Vec2{0, 0});
  {
    MultigridSolver mg(b.sys, b.net);
    ASSERT_TRUE(mg.solve(kept, tight()).converged);
  }
  int calls = 0;
  MultigridOptions o;
  o.after_fine_smoother = [&] {
    ++calls;
    b.net = FourStarNetwork{};
    std::vector<std::array<std::uint32_t, 4>>().swap(b.sys.neighbours);
    std::vector<std::array<double, 4>>().swap(b.sys.weights);
    std::vector<std::uint32_t>().swap(b.sys.vertex_unknown);
    std::vector<std::uint32_t>().swap(b.sys.vertex_boundary);
    std::vector<double>().swap(b.sys.symmetric_scale);
  };
  MultigridSolver mg(b.sys, b.net, o);
  EXPECT_EQ(calls, 1);
  EXPECT_GE(mg.levels(), 2u);
  std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
  ASSERT_TRUE(mg.solve(x, tight()).converged);
  EXPECT_TRUE(x == kept);
  // Through solve_system, as parameterize() uses it.
  Built c = build(testing::example1_surface(96), 0.5);
  SolveControl control = tight();
  int seen = 0;
  control.after_setup = [&] {
    ++seen;
    c.net = FourStarNetwork{};
    std::vector<std::uint32_t>().swap(c.sys.vertex_unknown);
  };
  std::vector<Vec2> y(c.sys.unknowns(), Vec2{0, 0});
  EXPECT_TRUE(solve_system(c.sys, c.net, SolverKind::Multigrid, y, control).converged);
  EXPECT_EQ(seen, 1);
  EXPECT_TRUE(y == kept);
}

TEST(Multigrid, AutoPicksMultigridForLargeSystemsAndStillConverges) {
  SolveControl c;
  ConvexSystem big;
  big.unknown_vertex.resize(200'000);
  EXPECT_EQ(choose_solver(big, c), SolverKind::Multigrid);
  ConvexSystem small;
  small.unknown_vertex.resize(1000);
  EXPECT_EQ(choose_solver(small, c), SolverKind::Direct);
  const Built b = build(testing::example1_surface(112), 0.5);
  std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
  const SolveReport r = solve_system(b.sys, b.net, SolverKind::Multigrid, x, c);
  EXPECT_TRUE(r.converged);
  EXPECT_LE(r.relative_residual, c.tolerance);
  EXPECT_EQ(parse_solver("multigrid"), SolverKind::Multigrid);
  EXPECT_EQ(to_string(SolverKind::Multigrid), "multigrid");
}

TEST(Multigrid, AutoFallsBackToTheLuWhenMultigridStops) {
  // Example 1 at n = 120 has more unknowns than Auto's multigrid threshold (2e4), so Auto
  // runs the multigrid; capped at two iterations it stops short, and the LU finishes.
  const Built b = build(testing::example1_surface(120), 0.5);
  ASSERT_GT(b.sys.unknowns(), 20'000u);
  SolveControl c = tight();
  ASSERT_EQ(choose_solver(b.sys, c), SolverKind::Multigrid);
  c.max_iterations = 2;
  std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
  const SolveReport forced = solve_system(b.sys, b.net, SolverKind::Multigrid, x, c);
  EXPECT_EQ(forced.solver, "multigrid");
  EXPECT_FALSE(forced.converged);
  EXPECT_EQ(forced.iterations, 2);
  std::fill(x.begin(), x.end(), Vec2{0, 0});
  const SolveReport r = solve_system(b.sys, b.net, SolverKind::Auto, x, c);
  EXPECT_EQ(r.solver, "direct");
  EXPECT_TRUE(r.converged) << r.status;
  EXPECT_EQ(r.status, SolveStatus::Converged);
  EXPECT_EQ(r.status_detail, "after multigrid: " + to_string(forced.status)) << r.status_detail;
  EXPECT_LE(r.relative_residual, testing::tol::kIterativeResidual);
  // The LU's own solution, from the multigrid's start or from zero.
  std::vector<Vec2> xd(b.sys.unknowns(), Vec2{0, 0});
  ASSERT_TRUE(DirectSolver(b.sys).solve(xd, tight()).converged);
  EXPECT_LE(max_diff(x, xd), testing::tol::kUvAgreement);
}

TEST(Multigrid, AutoRunsNoLuAfterTheTimeCap) {
  // Above 2e4 unknowns Auto runs the multigrid; stopped by max_seconds it must not start
  // the LU (which cannot be interrupted): the multigrid's report comes back as it is.
  const Built b = build(testing::example1_surface(112), 0.5);
  ASSERT_EQ(choose_solver(b.sys, SolveControl{}), SolverKind::Multigrid);
  std::vector<Vec2> x(b.sys.unknowns(), Vec2{0, 0});
  SolveControl c;
  c.max_seconds = 1e-9;
  const SolveReport r = solve_system(b.sys, b.net, SolverKind::Auto, x, c);
  EXPECT_EQ(r.solver, "multigrid");
  EXPECT_EQ(r.status, SolveStatus::MaxSeconds);
  EXPECT_FALSE(r.converged);
  EXPECT_NE(r.status_detail.find("direct fallback was not run"), std::string::npos)
      << r.status_detail;
  // With iterations as the cap and time to spare, the LU finishes and says after what.
  std::fill(x.begin(), x.end(), Vec2{0, 0});
  c = SolveControl{};
  c.max_iterations = 1;
  const SolveReport f = solve_system(b.sys, b.net, SolverKind::Auto, x, c);
  EXPECT_EQ(f.solver, "direct");
  EXPECT_EQ(f.status, SolveStatus::Converged);
  EXPECT_EQ(f.status_detail, "after multigrid: max_iterations");
  EXPECT_EQ(to_string(SolveStatus::MaxSeconds), "max_seconds");
}

// Flips of the composed uv (cell vertices included) with the multigrid solution and with
// the LU's: the multigrid one has none where the LU's has none.
std::size_t flips(const Built& b, const std::vector<Vec2>& x) {
  const std::vector<Vec2> uv = compose_uv(b.sys, x);
  return classify_orientation(b.surface.mesh, uv).flipped.size();
}

TEST(Multigrid, NoFlipsWhereTheDirectSolutionHasNone) {
  for (double alpha : {0.0, 0.5, 1.0}) {
    SCOPED_TRACE(alpha);
    const Built b = build(testing::example1_surface(64), alpha);
    std::vector<Vec2> xd(b.sys.unknowns(), Vec2{0, 0}), xm = xd;
    DirectSolver d(b.sys);
    ASSERT_TRUE(d.solve(xd, tight()).converged);
    MultigridSolver mg(b.sys, b.net);
    ASSERT_TRUE(mg.solve(xm, tight()).converged);
    ASSERT_EQ(flips(b, xd), 0u);
    EXPECT_EQ(flips(b, xm), 0u);
  }
}

TEST(Multigrid, RealVolumeDisk) {
  const std::string path = std::string(ISOPARAM_SHARED_DATA) + "/mricron_ch2_brainmask_181x217x181.nrrd";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << "no " << path;
  const Volume v = read_nrrd(path);
  const IsoSurface all = testing::extract(v, 0.5, Box{{0, 0, 140}, {181, 217, 181}});
  const Topology topo = analyze_topology(all.mesh);
  ASSERT_FALSE(topo.components.empty());
  const IsoSurface disk = select_component(all, topo, 0);
  const Topology t2 = analyze_topology(disk.mesh);
  // The top of the brain mask (z >= 140) is one disk: a regression in the extraction or the
  // component selection shows here, not as a skip.
  ASSERT_TRUE(t2.is_disk()) << t2.summary();
  const Built b = build(disk, 1.0);
  std::vector<Vec2> xd(b.sys.unknowns(), Vec2{0, 0}), xm = xd;
  DirectSolver d(b.sys);
  ASSERT_TRUE(d.solve(xd, tight()).converged);
  MultigridSolver mg(b.sys, b.net);
  const SolveReport r = mg.solve(xm, tight());
  EXPECT_TRUE(r.converged) << r.status;
  EXPECT_LE(max_diff(xm, xd), testing::tol::kUvAgreement);
  ASSERT_EQ(flips(b, xd), 0u);
  EXPECT_EQ(flips(b, xm), 0u);
}

}  // namespace
}  // namespace isoparam
