// Scaling of the multigrid solver of (6) beside its peers, on the paper's Example 1 field at
// finer lattices (procedural, never materialized: the Lipschitz bound skips empty bricks).
// Arguments: lattice n (unknowns grow like n^2: n = 76 ~ 1e4, 240 ~ 1e5, 760 ~ 1e6), threads.
// Each iteration times setup + solve to relative residual 1e-10 from a zero start; system
// assembly is outside the timed loop. Peers in the same binary: Eigen's SparseLU (the
// library's direct solver) and Eigen's BiCGSTAB with IncompleteLUT (CGAL's default).
//   ./build/bench/multigrid_bench --benchmark_filter='/76/|/240/'
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>
#include <map>
#include <memory>

#include "isoparam/network.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/system.hpp"
#include "isoparam/topology.hpp"

namespace {

using namespace isoparam;

struct Case {
  IsoSurface surface;
  FourStarNetwork net;
  ConvexSystem sys;
};

const Case& example1_case(std::int64_t n) {
  static std::map<std::int64_t, std::unique_ptr<Case>> cache;  // benchmark setup only
  auto& c = cache[n];
  if (!c) {
    c = std::make_unique<Case>();
    auto f = synthetic::example1(n);
    McOptions mo;
    mo.brick = 64;
    c->surface = extract_isosurface(*f, synthetic::example1_iso, mo);
    c->net = build_network(c->surface);
    const Topology t = analyze_topology(c->surface.mesh);
    const BoundaryMap b = map_boundary(c->surface.mesh, t.boundary_loops.at(0), 0.5, BoundaryShape::Disk);
    c->sys = assemble_system(c->surface, c->net, b, 0.5);
  }
  return *c;
}

void counters(benchmark::State& st, const ConvexSystem& sys, const SolveReport& r) {
  const auto n = static_cast<double>(sys.unknowns());
  st.counters["unknowns"] = n;
  st.counters["iterations"] = static_cast<double>(r.iterations);
  st.counters["rel_residual"] = r.relative_residual;
  st.counters["converged"] = r.converged ? 1 : 0;
  st.counters["setup_s"] = r.setup_seconds;
  st.counters["solve_s"] = r.solve_seconds;
  st.counters["us_per_unknown"] = 1e6 * (r.setup_seconds + r.solve_seconds) / n;
  st.counters["unknowns_per_s"] = benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Multigrid(benchmark::State& st) {
  const Case& c = example1_case(st.range(0));
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(st.range(1)));
  SolveControl ctl;
  SolveReport r;
  double bytes = 0;
  for (auto _ : st) {
    std::vector<Vec2> x(c.sys.unknowns(), Vec2{0, 0});
    MultigridSolver mg(c.sys);
    r = mg.solve(x, ctl);
    bytes = mg.bytes_per_unknown();
    benchmark::DoNotOptimize(x.data());
  }
  counters(st, c.sys, r);
  st.counters["bytes_per_unknown"] = bytes;
}

void BM_SparseLU(benchmark::State& st) {
  const Case& c = example1_case(st.range(0));
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(st.range(1)));
  SolveControl ctl;
  SolveReport r;
  for (auto _ : st) {
    std::vector<Vec2> x(c.sys.unknowns(), Vec2{0, 0});
    DirectSolver d(c.sys);
    r = d.solve(x, ctl);
    benchmark::DoNotOptimize(x.data());
  }
  counters(st, c.sys, r);
}

void BM_BiCGSTAB_ILUT(benchmark::State& st) {
  const Case& c = example1_case(st.range(0));
  const auto n = static_cast<Eigen::Index>(c.sys.unknowns());
  Eigen::SparseMatrix<double, Eigen::RowMajor> a(n, n);
  std::vector<Eigen::Triplet<double>> t;
  for (Eigen::Index i = 0; i < n; ++i)
    for (auto q = c.sys.row_offsets[static_cast<std::size_t>(i)]; q < c.sys.row_offsets[static_cast<std::size_t>(i) + 1]; ++q)
      t.emplace_back(static_cast<int>(i), static_cast<int>(c.sys.columns[q]), c.sys.values[q]);
  a.setFromTriplets(t.begin(), t.end());
  Eigen::SparseMatrix<double> ac = a;
  SolveReport r;
  r.solver = "bicgstab+ilut";
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    Eigen::BiCGSTAB<Eigen::SparseMatrix<double>, Eigen::IncompleteLUT<double>> solver;
    solver.setTolerance(1e-10);
    solver.setMaxIterations(20000);
    solver.compute(ac);
    const auto t1 = std::chrono::steady_clock::now();
    std::vector<Vec2> x(c.sys.unknowns());
    std::int64_t its = 0;
    for (int col = 0; col < 2; ++col) {
      Eigen::VectorXd b(n);
      for (Eigen::Index i = 0; i < n; ++i) b[i] = c.sys.rhs[static_cast<std::size_t>(i)][static_cast<std::size_t>(col)];
      Eigen::VectorXd xs = solver.solve(b);
      its = std::max<std::int64_t>(its, solver.iterations());
      for (Eigen::Index i = 0; i < n; ++i) x[static_cast<std::size_t>(i)][static_cast<std::size_t>(col)] = xs[i];
    }
    const auto t2 = std::chrono::steady_clock::now();
    r.iterations = its;
    r.setup_seconds = std::chrono::duration<double>(t1 - t0).count();
    r.solve_seconds = std::chrono::duration<double>(t2 - t1).count();
    r.relative_residual = relative_residual(c.sys, x);
    r.converged = r.relative_residual <= 1e-10;
    benchmark::DoNotOptimize(x.data());
  }
  counters(st, c.sys, r);
}

}  // namespace

BENCHMARK(BM_Multigrid)->ArgsProduct({{76, 240, 760}, {1, 2}})->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_SparseLU)->ArgsProduct({{76, 240, 760}, {1}})->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_BiCGSTAB_ILUT)->ArgsProduct({{76, 240, 760}, {1}})->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_MAIN();
