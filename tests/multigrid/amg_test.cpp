// Smoothed-aggregation AMG + BiCGSTAB on systems with the structure of (6).
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <Eigen/SparseLU>

#include "grid_system.hpp"
#include "multigrid/amg.hpp"

namespace isoparam::detail {
namespace {

std::vector<double> direct(const testing::GridSystem& s) {
  Eigen::SparseMatrix<double> a = detail::to_eigen(s.a);
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(a);
  const auto n = a.rows();
  Eigen::MatrixX2d b(n, 2);
  for (Eigen::Index i = 0; i < n; ++i) b.row(i) << s.b[static_cast<std::size_t>(2 * i)], s.b[static_cast<std::size_t>(2 * i + 1)];
  Eigen::MatrixX2d x = lu.solve(b);
  std::vector<double> out(static_cast<std::size_t>(2 * n));
  for (Eigen::Index i = 0; i < n; ++i) {
    out[static_cast<std::size_t>(2 * i)] = x(i, 0);
    out[static_cast<std::size_t>(2 * i + 1)] = x(i, 1);
  }
  return out;
}

TEST(Amg, MatchesTheDirectSolveForSeveralAlphas) {
  for (double alpha : {-0.25, 0.0, 0.5, 1.0, 2.0}) {
    SCOPED_TRACE(alpha);
    const auto s = testing::grid_system(60, alpha, 3);
    AmgOptions o;
    o.coarse_size = 200;
    Amg amg(s.a, o, nullptr);
    EXPECT_GE(amg.levels().size(), 2u);
    std::vector<double> x(s.b.size(), 0.0);
    const auto rep = bicgstab_pairs(s.a, s.b.data(), x.data(), 1e-12, 200, 60, &amg);
    EXPECT_TRUE(rep.converged) << rep.status;
    EXPECT_LE(rep.relative_residual, 1e-12);
    const auto ref = direct(s);
    double err = 0;
    for (std::size_t i = 0; i < x.size(); ++i) err = std::max(err, std::abs(x[i] - ref[i]));
    EXPECT_LT(err, 1e-9);
  }
}

TEST(Amg, IterationsStayFlatAsTheProblemGrows) {
  std::vector<std::int64_t> its;
  for (int m : {34, 102, 318}) {
    const auto s = testing::grid_system(m, 0.5);
    AmgOptions o;
    o.coarse_size = 300;
    Amg amg(s.a, o, nullptr);
    std::vector<double> x(s.b.size(), 0.0);
    const auto rep = bicgstab_pairs(s.a, s.b.data(), x.data(), 1e-10, 500, 60, &amg);
    ASSERT_TRUE(rep.converged);
    its.push_back(rep.iterations);
    EXPECT_LT(amg.operator_complexity(), 2.0);
  }
  // 1e3 -> 1e5 unknowns: a plain sweep would need ~100x more sweeps; here a few more.
  EXPECT_LE(its.back(), its.front() + 6) << its.front() << " -> " << its.back();
}

TEST(Amg, BitIdenticalForAnyThreadCount) {
  const auto s = testing::grid_system(150, 0.5);
  auto run = [&](int threads) {
    tbb::task_arena arena(threads);
    std::vector<double> x(s.b.size(), 0.0);
    KrylovReport rep;
    arena.execute([&] {
      AmgOptions o;
      o.smoother_block = 512;
      Amg amg(s.a, o, nullptr);
      rep = bicgstab_pairs(s.a, s.b.data(), x.data(), 1e-10, 100, 60, &amg);
    });
    return std::pair{x, rep.history};
  };
  const auto a = run(1), b = run(2), c = run(tbb::this_task_arena::max_concurrency());
  EXPECT_EQ(a.first, b.first);
  EXPECT_EQ(a.first, c.first);
  EXPECT_EQ(a.second, b.second);
}

TEST(Amg, StationaryVCyclesConvergeToo) {
  const auto s = testing::grid_system(80, 1.0);
  Amg amg(s.a, {}, nullptr);
  std::vector<double> x(s.b.size(), 0.0);
  const auto rep = vcycles_pairs(s.a, s.b.data(), x.data(), 1e-9, 300, 60, amg);
  EXPECT_TRUE(rep.converged);
  for (std::size_t k = 1; k < rep.history.size(); ++k) EXPECT_LT(rep.history[k], rep.history[k - 1]);
}

TEST(Amg, GcrReusesItsWorkspaceAndAgreesWithoutIt) {
  const auto s = testing::grid_system(90, 0.5);
  AmgOptions o;
  o.cycle = 2;  // K-cycle: GCR is its outer method
  Amg amg(s.a, o, nullptr);
  std::vector<double> fresh(s.b.size(), 0.0);
  const auto ref = gcr_pairs(s.a, s.b.data(), fresh.data(), 1e-10, 200, 60, amg, kGcrKeep);
  ASSERT_TRUE(ref.converged) << ref.status;
  GcrWorkspace ws;
  std::vector<const double*> first;
  for (int solve = 0; solve < 2; ++solve) {
    std::vector<double> x(s.b.size(), 0.0);
    const auto rep = gcr_pairs(s.a, s.b.data(), x.data(), 1e-10, 200, 60, amg, kGcrKeep, {}, nullptr, &ws);
    EXPECT_EQ(x, fresh);  // leftovers of the last solve change nothing
    EXPECT_EQ(rep.history, ref.history);
    std::vector<const double*> now{ws.r.data()};
    for (const auto& p : ws.c) now.push_back(p.data());
    for (const auto& p : ws.v) now.push_back(p.data());
    if (solve == 0) first = now;
    else EXPECT_EQ(now, first);  // the second solve allocated nothing
  }
  ASSERT_EQ(ws.c.size(), static_cast<std::size_t>(kGcrKeep));
}

TEST(Amg, NonConvergenceIsAStatus) {
  const auto s = testing::grid_system(80, 0.5);
  std::vector<double> x(s.b.size(), 0.0);
  const auto rep = bicgstab_pairs(s.a, s.b.data(), x.data(), 1e-14, 3, 60, nullptr);
  EXPECT_FALSE(rep.converged);
  EXPECT_EQ(rep.status, "max_iterations");
  EXPECT_EQ(rep.iterations, 3);
}

}  // namespace
}  // namespace isoparam::detail
