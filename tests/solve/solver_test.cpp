// System (6) and its solvers: sweep and CGNR against the direct solve on every synthetic
// disk and alpha, the least-squares solution of (5) against (6), statuses, determinism.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <Eigen/SparseCore>
#include <cmath>
#include <iostream>
#include <sstream>

#include "isoparam/error.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/system.hpp"
#include "solve/test_surfaces.hpp"
#include "solve/tolerances.hpp"

namespace isoparam {
namespace {

constexpr double kAlphas[] = {-0.25, 0.0, 0.5, 0.75, 1.0, 2.0};

struct Prepared {
  IsoSurface surface;
  FourStarNetwork net;
  BoundaryMap bmap;
  ConvexSystem sys;
};

Prepared prepare(IsoSurface s, double alpha, BoundaryShape shape = BoundaryShape::Disk) {
  Prepared p;
  p.surface = std::move(s);
  p.net = build_network(p.surface);
  const Topology topo = analyze_topology(p.surface.mesh);
  EXPECT_TRUE(topo.is_disk()) << topo.summary();
  p.bmap = map_boundary(p.surface.mesh, topo.boundary_loops.at(0), alpha, shape);
  p.sys = assemble_system(p.surface, p.net, p.bmap, alpha);
  return p;
}

std::vector<Vec2> start(const ConvexSystem& sys) { return std::vector<Vec2>(sys.unknowns(), Vec2{0, 0}); }

SolveControl tight(std::int64_t max_iterations = 2'000'000) {
  SolveControl c;
  c.tolerance = testing::tol::kIterativeResidual;
  c.max_iterations = max_iterations;
  c.max_seconds = 60;
  return c;
}

double max_diff(std::span<const Vec2> a, std::span<const Vec2> b) { return uv_distance(a, b).max; }

TEST(System, RowsAreConvexCombinationsAndResidualIsTheEigenOne) {
  Prepared p = prepare(testing::example1_surface(), 0.5);
  const ConvexSystem& s = p.sys;
  ASSERT_EQ(s.unknowns(), 1796u);
  ASSERT_EQ(s.rhs.size(), s.unknowns());
  Eigen::SparseMatrix<double, Eigen::RowMajor> a(static_cast<Eigen::Index>(s.unknowns()),
                                                 static_cast<Eigen::Index>(s.unknowns()));
  std::vector<Eigen::Triplet<double>> t;
  for (std::size_t r = 0; r < s.unknowns(); ++r) {
    const auto& w = s.weights[r];
    EXPECT_DOUBLE_EQ(w[0] + w[1], 1.0);
    EXPECT_DOUBLE_EQ(w[2] + w[3], 1.0);
    double off = 0.0, diag = 0.0;
    for (std::uint64_t k = s.row_offsets[r]; k < s.row_offsets[r + 1]; ++k) {
      if (k > s.row_offsets[r]) {
        EXPECT_LT(s.columns[k - 1], s.columns[k]);
      }
      if (s.columns[k] == r) {
        diag = s.values[k];
      } else {
        EXPECT_LT(s.values[k], 0.0);
        off -= s.values[k];
      }
      t.emplace_back(static_cast<int>(r), static_cast<int>(s.columns[k]), s.values[k]);
    }
    EXPECT_EQ(diag, 1.0);
    EXPECT_LE(off, 1.0 + 1e-15);  // the rest of the row's weight went to fixed neighbours
    // The rows' neighbours are the network's.
    EXPECT_EQ(s.neighbours[r], p.net.neighbour[s.unknown_vertex[r]]);
  }
  a.setFromTriplets(t.begin(), t.end());
  Eigen::MatrixX2d x(static_cast<Eigen::Index>(s.unknowns()), 2), b(x.rows(), 2);
  std::vector<Vec2> xs(s.unknowns());
  for (std::size_t r = 0; r < s.unknowns(); ++r) {
    const auto R = static_cast<Eigen::Index>(r);
    xs[r] = {std::sin(0.1 * static_cast<double>(r)), std::cos(0.37 * static_cast<double>(r))};
    x(R, 0) = xs[r][0];
    x(R, 1) = xs[r][1];
    b(R, 0) = s.rhs[r][0];
    b(R, 1) = s.rhs[r][1];
  }
  const double ref = (b - a * x).norm() / b.norm();
  EXPECT_NEAR(relative_residual(s, xs), ref, 1e-14 * ref);
}

TEST(System, BoundaryWeightsAreExactlyTheRightHandSide) {
  // With every unknown at its direct solution and the boundary moved by a constant, the
  // solution moves by the same constant (rows are affine-invariant convex combinations).
  Prepared p = prepare(testing::sphere_cap_surface(), 1.0);
  std::vector<Vec2> x = start(p.sys);
  DirectSolver d(p.sys);
  ASSERT_TRUE(d.solve(x, tight()).converged);
  BoundaryMap shifted = p.bmap;
  for (Vec2& uv : shifted.uv) {
    uv[0] += 3.0;
    uv[1] -= 2.0;
  }
  const ConvexSystem s2 = assemble_system(p.surface, p.net, shifted, 1.0);
  std::vector<Vec2> y = start(s2);
  DirectSolver d2(s2);
  ASSERT_TRUE(d2.solve(y, tight()).converged);
  for (std::size_t r = 0; r < x.size(); ++r) {
    EXPECT_NEAR(y[r][0], x[r][0] + 3.0, 1e-12);
    EXPECT_NEAR(y[r][1], x[r][1] - 2.0, 1e-12);
  }
}

TEST(System, DegenerateGeometryIsNamed) {
  // Two network neighbours at the same point.
  IsoSurface s = testing::plane_surface(5, 5);
  const FourStarNetwork net = build_network(s);
  s.mesh.positions[13] = s.mesh.positions[12];
  const Topology topo = analyze_topology(s.mesh);
  const BoundaryMap bmap = map_boundary(s.mesh, topo.boundary_loops[0], 0.5, BoundaryShape::Disk);
  try {
    assemble_system(s, net, bmap, 0.5);
    FAIL() << "accepted";
  } catch (const InvalidInput& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("zero length"), std::string::npos) << m;
    EXPECT_NE(m.find("vertex 12"), std::string::npos) << m;
  }
  // A non-finite position.
  s = testing::plane_surface(5, 5);
  s.mesh.positions[7][2] = std::numeric_limits<double>::infinity();
  EXPECT_THROW(assemble_system(s, net, bmap, 0.5), InvalidInput);
  // Non-finite alpha.
  s = testing::plane_surface(5, 5);
  EXPECT_THROW(assemble_system(s, net, bmap, std::numeric_limits<double>::quiet_NaN()), InvalidInput);
  // alpha so large that weights fall below kMinWeight: numerically singular, named.
  const IsoSurface e1 = testing::example1_surface();
  const FourStarNetwork n1 = build_network(e1);
  const BoundaryMap b1 =
      map_boundary(e1.mesh, analyze_topology(e1.mesh).boundary_loops[0], 0.0, BoundaryShape::Disk);
  try {
    assemble_system(e1, n1, b1, 50.0);
    FAIL() << "accepted";
  } catch (const InvalidInput& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("numerically singular"), std::string::npos) << m;
    EXPECT_NE(m.find("Use |alpha| <="), std::string::npos) << m;
  }
  EXPECT_GE(assemble_system(e1, n1, b1, 2.0).min_weight, kMinWeight);
}

// ---------------------------------------------------------------------------------------

// The comparison cases. Every synthetic disk and every alpha, twice: extracted with the
// largest edge clamp (0.25: no vertex within a quarter edge of a lattice point, weights >=
// 0.09 at alpha = 2) and with the default clamp (1e-3). With the default clamp a vertex can
// sit within ~1e-3 of a lattice point, the few vertices around that point are then tied
// together by weights ~1 - (d_near / d_far)^alpha and to the rest of the surface by weights
// down to 1e-6 at alpha = 2: (6) becomes ill-conditioned (||A^-1||_inf ~ 7e5 on example1)
// and every stationary or Krylov iteration crawls (about 1e6 sweeps on example1, more CGNR
// iterations, which square the condition number). Those cases are left out of this
// comparison (listed in `skip` below) and covered by IllConditionedAlpha2 instead; the direct
// solve handles them.
struct SolverCase {
  std::string surface;
  double clamp;
  double alpha;
  bool sweep, cgnr;
};

void PrintTo(const SolverCase& c, std::ostream* os) {
  *os << c.surface << " clamp " << c.clamp << " alpha " << c.alpha;
}

std::vector<SolverCase> solver_cases() {
  std::vector<SolverCase> v;
  for (const auto& name : testing::synthetic_disk_names())
    for (double a : kAlphas) {
      v.push_back({name, 0.25, a, true, true});
      const bool ill = a == 2.0 && name != "sphere_cap";  // see above
      const bool cgnr_slow = a >= 1.0 && name == "example1";  // ~4e5 CGNR iterations
      if (!ill) v.push_back({name, McOptions{}.edge_clamp, a, true, !cgnr_slow});
    }
  return v;
}

std::string case_name(const ::testing::TestParamInfo<SolverCase>& p) {
  auto num = [](double x) {
    std::string a = std::to_string(x);
    a = a.substr(0, a.find_last_not_of('0') + 1);
    if (a.back() == '.') a.pop_back();
    for (char& c : a)
      if (c == '.' || c == '-') c = c == '.' ? 'p' : 'm';
    return a;
  };
  return p.param.surface + "_clamp_" + num(p.param.clamp) + "_alpha_" + num(p.param.alpha);
}

class SolversAgree : public ::testing::TestWithParam<SolverCase> {};

TEST_P(SolversAgree, SweepAndCgnrEqualDirect) {
  const SolverCase& c = GetParam();
  const Prepared p = prepare(testing::synthetic_disk(c.surface, c.clamp), c.alpha);
  std::vector<Vec2> xd = start(p.sys), xs = start(p.sys), xc = start(p.sys);
  DirectSolver direct(p.sys);
  const SolveReport rd = direct.solve(xd, tight());
  EXPECT_TRUE(rd.converged) << rd.status;
  EXPECT_LE(rd.relative_residual, testing::tol::kDirectResidual);
  std::ostringstream info;
  info << "[ info ] " << c.surface << " clamp " << c.clamp << " alpha " << c.alpha << ": "
       << p.sys.unknowns() << " unknowns";
  if (c.sweep) {
    LineSweepSolver sweep(p.sys, p.net);
    EXPECT_EQ(sweep.rows(), 2 * p.sys.unknowns());
    const SolveReport rs = sweep.solve(xs, tight(100'000));
    EXPECT_TRUE(rs.converged) << rs.status << " after " << rs.iterations;
    EXPECT_LE(rs.relative_residual, testing::tol::kIterativeResidual);
    EXPECT_EQ(rs.residual_history.size(), static_cast<std::size_t>(rs.iterations));
    EXPECT_EQ(rs.residual_history.back(), rs.relative_residual);
    EXPECT_LE(max_diff(xs, xd), testing::tol::kUvAgreement) << "sweep vs direct";
    info << ", sweeps " << rs.iterations << " |sweep - direct| " << max_diff(xs, xd);
  }
  if (c.cgnr) {
    CgnrSolver cg(p.sys);
    const SolveReport rc = cg.solve(xc, tight(100'000));
    EXPECT_TRUE(rc.converged) << rc.status << " after " << rc.iterations;
    EXPECT_LE(rc.relative_residual, testing::tol::kIterativeResidual);
    EXPECT_LE(max_diff(xc, xd), testing::tol::kUvAgreement) << "cgnr vs direct";
    info << ", cgnr iterations " << rc.iterations << " |cgnr - direct| " << max_diff(xc, xd);
  }
  std::cout << info.str() << "\n";
}

INSTANTIATE_TEST_SUITE_P(SyntheticDisks, SolversAgree, ::testing::ValuesIn(solver_cases()), case_name);

TEST(Solvers, IllConditionedAlpha2) {
  // example1 at the default clamp, alpha = 2 (see solver_cases): the direct solve is still
  // accurate, the sweep contracts monotonically but by less than 1e-3 per sweep at the end
  // of a 3000-sweep run, and ||A^-1||_inf (= max of A^-1 1, A being an M-matrix) is large.
  const Prepared p = prepare(testing::example1_surface(), 2.0);
  double min_w = 1.0;
  for (const auto& w : p.sys.weights)
    for (double x : w) min_w = std::min(min_w, x);
  EXPECT_LT(min_w, 1e-4);
  EXPECT_GT(min_w, 0.0);
  std::vector<Vec2> xd = start(p.sys);
  EXPECT_LE(DirectSolver(p.sys).solve(xd, tight()).relative_residual, testing::tol::kDirectResidual);
  ConvexSystem ones = p.sys;
  for (Vec2& b : ones.rhs) b = {1.0, 1.0};
  ones.rhs_norm = std::sqrt(2.0 * static_cast<double>(ones.unknowns()));
  std::vector<Vec2> y = start(ones);
  DirectSolver(ones).solve(y, tight());
  double inv_norm = 0.0;
  for (const Vec2& v : y) inv_norm = std::max(inv_norm, v[0]);
  EXPECT_GT(inv_norm, 1e5);
  LineSweepSolver sweep(p.sys, p.net);
  std::vector<Vec2> xs = start(p.sys);
  const SolveReport r = sweep.solve(xs, tight(3000));
  EXPECT_FALSE(r.converged);
  const auto& h = r.residual_history;
  ASSERT_EQ(h.size(), 3000u);
  const double late = std::pow(h[2999] / h[1999], 1.0 / 1000.0);  // contraction per sweep
  EXPECT_LT(late, 1.0);
  EXPECT_GT(late, 0.999);
  std::cout << "[ info ] example1 alpha 2: min weight " << min_w << ", ||A^-1||_inf " << inv_norm
            << ", late contraction per sweep " << late << ", residual after 3000 sweeps "
            << h.back() << "\n";
}

TEST(Solvers, SquareBoundarySweepEqualsDirect) {
  const Prepared p = prepare(testing::example1_surface(), 0.75, BoundaryShape::Square);
  std::vector<Vec2> xd = start(p.sys), xs = start(p.sys);
  DirectSolver(p.sys).solve(xd, tight());
  LineSweepSolver sweep(p.sys, p.net);
  EXPECT_TRUE(sweep.solve(xs, tight()).converged);
  EXPECT_LE(max_diff(xs, xd), testing::tol::kUvAgreement);
  for (const Vec2& x : xd) EXPECT_TRUE(x[0] > 0 && x[0] < 1 && x[1] > 0 && x[1] < 1);
}

TEST(Solvers, SweepHasPeriodicAndOpenPiecesAndSolvesItsLinesExactly) {
  const Prepared p = prepare(testing::example1_surface(), 0.5);
  LineSweepSolver sweep(p.sys, p.net);
  EXPECT_GT(sweep.periodic_pieces(), 0u);  // closed lines in planes z = k > 0
  EXPECT_GT(sweep.pieces(), sweep.periodic_pieces());
  const std::size_t before = sweep.bytes();
  EXPECT_GE(before, sweep.rows() * 40);  // the rows, at least
  // Starting at the solution, a sweep leaves it there (to round-off): each line solve
  // reproduces the rows of (6) exactly.
  std::vector<Vec2> x = start(p.sys);
  DirectSolver(p.sys).solve(x, tight());
  std::vector<Vec2> y = x;
  sweep.sweep(y);
  EXPECT_LE(max_diff(x, y), 1e-13);
  // The plain solver's state array (unknowns, then the fixed boundary) is made by its first
  // sweep: a smoother, which never sweeps on its own, holds none.
  EXPECT_GE(sweep.bytes(), before + 16 * (p.sys.unknowns() + p.sys.boundary.size()));
}

TEST(Solvers, StatusesNotExceptions) {
  const Prepared p = prepare(testing::example1_surface(), 0.5);
  LineSweepSolver sweep(p.sys, p.net);
  std::vector<Vec2> x = start(p.sys);
  SolveControl c = tight(5);
  SolveReport r = sweep.solve(x, c);
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.status, SolveStatus::MaxIterations);
  EXPECT_EQ(r.iterations, 5);
  EXPECT_EQ(r.residual_history.size(), 5u);
  EXPECT_GT(r.relative_residual, 1e-6);
  // Residuals decrease over the first sweeps from the centre start.
  EXPECT_LT(r.residual_history.back(), r.residual_history.front());

  x = start(p.sys);
  c = tight();
  c.max_seconds = 1e-9;
  r = sweep.solve(x, c);
  EXPECT_EQ(r.status, SolveStatus::MaxSeconds);
  EXPECT_EQ(r.iterations, 1);

  x = start(p.sys);
  c = tight();
  int calls = 0;
  c.progress = [&](std::int64_t it, double res) {
    ++calls;
    EXPECT_GT(res, 0.0);
    return it < 3;
  };
  r = sweep.solve(x, c);
  EXPECT_EQ(r.status, SolveStatus::Cancelled);
  EXPECT_EQ(r.iterations, 3);
  EXPECT_EQ(calls, 3);

  x = start(p.sys);
  c = tight(100);
  c.residual_every = 10;
  r = sweep.solve(x, c);
  EXPECT_EQ(r.iterations, 100);
  EXPECT_EQ(r.residual_history.size(), 10u);

  c = tight();
  c.tolerance = 10.0;  // already met at the start
  r = sweep.solve(x, c);
  EXPECT_TRUE(r.converged);
  EXPECT_EQ(r.iterations, 0);

  CgnrSolver cg(p.sys);
  x = start(p.sys);
  r = cg.solve(x, tight(50));
  EXPECT_FALSE(r.converged);
  EXPECT_EQ(r.status, SolveStatus::MaxIterations);
  EXPECT_LE(r.iterations, 50);

  c = tight();
  c.residual_every = 0;
  EXPECT_THROW(sweep.solve(x, c), InvalidInput);
  c = tight();
  c.tolerance = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(DirectSolver(p.sys).solve(x, c), InvalidInput);
  std::vector<Vec2> wrong(3);
  EXPECT_THROW(sweep.solve(wrong, tight()), InvalidInput);
}

TEST(Solvers, SweepIsBitIdenticalForAnyThreadCount) {
  const Prepared p = prepare(testing::mold_surface(), 0.5);
  LineSweepSolver sweep(p.sys, p.net);
  auto run = [&](int threads) {
    std::vector<Vec2> x = start(p.sys);
    SolveReport r;
    auto body = [&] { r = sweep.solve(x, tight(300)); };
    if (threads > 0) {
      tbb::task_arena(threads).execute(body);
    } else {
      body();  // the default arena: all threads
    }
    return std::pair{x, r.residual_history};
  };
  const auto one = run(1), two = run(2), all = run(0);
  ASSERT_EQ(one.first.size(), p.sys.unknowns());
  EXPECT_TRUE(one.first == two.first);
  EXPECT_TRUE(one.first == all.first);
  EXPECT_TRUE(one.second == two.second);
  EXPECT_TRUE(one.second == all.second);
  // The residual is bit-identical too (fixed blocks).
  double r1 = 0, r2 = 0;
  tbb::task_arena(1).execute([&] { r1 = relative_residual(p.sys, one.first); });
  tbb::task_arena(2).execute([&] { r2 = relative_residual(p.sys, one.first); });
  EXPECT_EQ(r1, r2);
}

// The multigrid's use of the sweep: smooth() on A x = D b (A: (6)'s matrix, boundary
// values zero, D: the right-side scale) in place. Its sweeps converge to that system's
// solution (checked on A's own entries, not on the sweep's rows), bit-identically on any
// number of threads, and a bad scale is refused.
TEST(Solvers, SmootherSolvesTheScaledSystemInPlace) {
  const Prepared p = prepare(testing::example1_surface(), 0.5);
  const std::size_t n = p.sys.unknowns();
  std::vector<double> d(n);
  std::vector<Vec2> b(n);
  for (std::size_t i = 0; i < n; ++i) {
    d[i] = 1.0 + 0.75 * std::sin(0.37 * static_cast<double>(i));
    b[i] = {std::cos(0.11 * static_cast<double>(i)), 0.5 - std::sin(0.05 * static_cast<double>(i))};
  }
  const LineSweepSolver smoother(p.sys, p.net, d);
  // ||A x - D b|| / ||D b||, both components.
  auto residual = [&](const std::vector<Vec2>& x) {
    double rr = 0.0, bb = 0.0;
    for (std::size_t r = 0; r < n; ++r)
      for (int c = 0; c < 2; ++c) {
        double v = -d[r] * b[r][c];
        for (std::uint64_t q = p.sys.row_offsets[r]; q < p.sys.row_offsets[r + 1]; ++q)
          v += p.sys.values[q] * x[p.sys.columns[q]][c];
        rr += v * v;
        bb += d[r] * b[r][c] * d[r] * b[r][c];
      }
    return std::sqrt(rr / bb);
  };
  std::vector<Vec2> x = start(p.sys);
  double res = residual(x);
  EXPECT_NEAR(res, 1.0, 1e-12);
  int sweeps = 0;
  for (; sweeps < 200'000 && res > 1e-11; ++sweeps) {
    smoother.smooth(b, x, sweeps % 2 == 1);  // forward and reverse, as the cycle uses them
    if (sweeps % 100 == 99) res = residual(x);
  }
  EXPECT_LE(res, 1e-11) << "after " << sweeps << " sweeps";
  // The same bits on one and two threads.
  auto run = [&](int threads) {
    std::vector<Vec2> y = start(p.sys);
    tbb::task_arena(threads).execute([&] {
      for (int k = 0; k < 25; ++k) smoother.smooth(b, y, k % 2 == 1);
    });
    return y;
  };
  EXPECT_TRUE(run(1) == run(2));
  // A scale given as its divisors (smoother_scale_divides: 1.0 / s formed where it is read)
  // sweeps with the bits of the array of those quotients, both directions.
  {
    std::vector<double> s(n), inv(n);
    for (std::size_t i = 0; i < n; ++i) {
      s[i] = 0.3 + 0.2 * std::cos(0.21 * static_cast<double>(i));
      inv[i] = 1.0 / s[i];
    }
    const LineSweepSolver by_array(p.sys, p.net, inv);
    const LineSweepSolver by_division(p.sys, p.net, s, {}, false, true);
    std::vector<Vec2> y1 = start(p.sys), y2 = start(p.sys);
    for (int k = 0; k < 6; ++k) {
      by_array.smooth(b, y1, k % 2 == 1);
      by_division.smooth(b, y2, k % 2 == 1);
    }
    EXPECT_TRUE(y1 == y2);
    // Not the bits of the scale itself taken as the factors.
    const LineSweepSolver by_factor(p.sys, p.net, s);
    std::vector<Vec2> y3 = start(p.sys);
    for (int k = 0; k < 6; ++k) by_factor.smooth(b, y3, k % 2 == 1);
    EXPECT_FALSE(y1 == y3);
  }
  // Bad scales and sizes.
  std::vector<double> bad = d;
  bad[n / 2] = 0.0;
  EXPECT_THROW(LineSweepSolver(p.sys, p.net, bad), InvalidInput);
  bad[n / 2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(LineSweepSolver(p.sys, p.net, bad), InvalidInput);
  EXPECT_THROW(LineSweepSolver(p.sys, p.net, std::vector<double>(n - 1, 1.0)), InvalidInput);
  std::vector<Vec2> wrong(n - 1);
  EXPECT_THROW(smoother.smooth(b, wrong, false), InvalidInput);
}

TEST(Solvers, LeastSquaresOf5IsNotTheSolutionOf6) {
  // Theorem 3 claims the solution of (6) is the least-squares solution of (5). It is not:
  // the normal equations of (5) couple second neighbours along the lines. The gaps quoted in
  // docs/design.md (on Example 1, the unit disk: 0.12, 0.22, 0.27 at most and 0.07 to 0.16
  // RMS at alpha 0, 0.5, 1; (6)'s residual at the (5) solution about 1e-2; 0.02 on a flat
  // grid, where every weight is 1/2) are the ones asserted here. Both are direct solves, so
  // the figures are those of any run; the ranges leave room for round-off only.
  struct Gap {
    double alpha, max, rms;
  };
  for (const Gap g : {Gap{0.0, 0.1248, 0.0746}, Gap{0.5, 0.2194, 0.1262}, Gap{1.0, 0.2659, 0.1620}}) {
    SCOPED_TRACE(g.alpha);
    const Prepared p = prepare(testing::example1_surface(), g.alpha);
    std::vector<Vec2> x6 = start(p.sys), x5 = start(p.sys);
    DirectSolver(p.sys).solve(x6, tight());
    LeastSquares5Solver lsq(p.sys);
    const SolveReport r = lsq.solve(x5, tight());
    EXPECT_TRUE(r.converged) << r.status;
    EXPECT_LE(r.own_relative_residual, 1e-12);
    const UvDistance d = uv_distance(x5, x6);
    std::cout << "[ info ] example1 alpha " << g.alpha << ": |lsq(5) - (6)| max " << d.max
              << " rms " << d.rms << ", residual of (6) at lsq(5) " << r.relative_residual << "\n";
    EXPECT_NEAR(d.max, g.max, 1e-3);
    EXPECT_NEAR(d.rms, g.rms, 1e-3);
    EXPECT_GT(r.relative_residual, 5e-3);
    EXPECT_LT(r.relative_residual, 5e-2);
  }
  const Prepared flat = prepare(testing::plane_surface(9, 9), 1.0);
  std::vector<Vec2> x6 = start(flat.sys), x5 = start(flat.sys);
  DirectSolver(flat.sys).solve(x6, tight());
  LeastSquares5Solver(flat.sys).solve(x5, tight());
  const UvDistance d = uv_distance(x5, x6);
  std::cout << "[ info ] plane 9x9: |lsq(5) - (6)| max " << d.max << " rms " << d.rms << "\n";
  EXPECT_NEAR(d.max, 0.0195, 1e-3);
}

TEST(Solvers, DispatchAndNames) {
  const Prepared p = prepare(testing::sphere_cap_surface(), 0.5);
  for (SolverKind k : {SolverKind::Auto, SolverKind::Direct, SolverKind::Sweep, SolverKind::Cgnr,
                       SolverKind::LeastSquares5}) {
    std::vector<Vec2> x = start(p.sys);
    const SolveReport r = solve_system(p.sys, p.net, k, x, tight());
    EXPECT_TRUE(r.converged) << to_string(k) << " " << r.status;
    EXPECT_GE(r.setup_seconds, 0.0);
    EXPECT_EQ(parse_solver(to_string(k)), k);
    if (k != SolverKind::Auto) {
      EXPECT_EQ(r.solver, to_string(k));
    }
  }
  EXPECT_EQ(choose_solver(p.sys, tight()), SolverKind::Direct);
  EXPECT_THROW(parse_solver("gauss"), InvalidInput);
}

}  // namespace
}  // namespace isoparam
