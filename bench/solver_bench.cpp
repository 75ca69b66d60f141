// Solvers of system (6): the paper's line sweep (1 and 2 threads) beside Eigen's sparse LU
// and CG on the normal equations (LSCG), to relative residual 1e-10, on disks of about
// 1e4, 1e5 and 1e6 unknowns.
//
// Problems (built once, outside every timed loop; the first benchmark of a size pays for
// it): the paper's Example 1 extracted at n^3 with n = 44, 76, 239, 755 (size 0..3: 3.3e3,
// 1.1e4, 1.1e5, 1.1e6 unknowns), alpha = 0.5 (centripetal), disk boundary; all unknowns
// start at the centre of the disk. Size 0 is there to calibrate the projections.
//
// What is timed:
//   Direct/<size>        factorization + solve (DirectSolver constructor and solve());
//                        the factorization is the solve here, so it is inside the loop.
//   Sweep/<size>/<thr>   solve() from the centre; the line factorizations (setup) are
//                        outside, reported as setup_s. Threads: a tbb::task_arena of <thr>.
//   Cgnr/<size>          solve() from the centre; Eigen's setup outside (setup_s).
//   SweepOnly, Residual  one sweep / one residual evaluation, for throughput (rows/s).
//   SmoothOnly           one sweep in the multigrid smoother's form (A x = D b, in place).
//   SweepSetup           the sweep's construction (rows, pieces, factorizations).
//
// Projections. A full solve is measured at sizes 0 and 1. At sizes 2 and 3 the sweep would
// need ~1e5 and ~1e6 sweeps (minutes to hours) and CGNR likewise, so the run is bounded
// (measured_iterations; it gives the time per iteration and the residual reached) and the
// count to 1e-10 is projected, marked projected = 1, two ways:
//   iterations (sweep): log(1e-10 / r0) / log(rho), r0 the start residual and rho the
//     asymptotic contraction per sweep, measured by power iteration: sweeps of the
//     homogeneous system (boundary at 0, so the iterate is the error) from a smooth,
//     positive start (the network distance to the boundary), rho = the norm ratio per
//     sweep over the last quarter of a bounded run. The same projection is made at sizes 0
//     and 1, where the count is also measured: projection_check = projected / measured
//     says how far to trust it. (The contraction of the first sweeps of the real solve is
//     much faster than the asymptotic one and would underestimate the count 10-500x.)
//   projected_power_law (sweep and CGNR): the measured counts at sizes 0 and 1 fitted by
//     count ~ unknowns^p (p is reported) and extrapolated.
// seconds = projected iterations x measured seconds per iteration at that size.
//
// Counters: unknowns, iterations (measured or projected), relative_residual (reached),
// projected (0/1), seconds (measured or projected solve time), setup_s, unknowns_per_s
// (unknowns / seconds), contraction (asymptotic, per sweep).
// Direct and CGNR are single-threaded (Eigen without OpenMP).
//
// Run: build-dir/bench/solver_bench --benchmark_out=solver.json --benchmark_out_format=json
// (about 4 minutes on 2 cores, most of it the 1e6 LU; peak memory 3.4 GB).
#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include "isoparam/detail/large_alloc.hpp"
#include "isoparam/marching_cubes.hpp"
#include "isoparam/network.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/system.hpp"
#include "isoparam/topology.hpp"

namespace {

using namespace isoparam;

constexpr double kTolerance = 1e-10;
constexpr double kAlpha = 0.5;
constexpr std::array<std::int64_t, 4> kLattice{44, 76, 239, 755};
// Bounded runs where a full solve would take minutes to hours (0: solve fully), and the
// power-iteration sweeps for the asymptotic contraction.
constexpr std::array<std::int64_t, 4> kSweepCap{0, 0, 300, 40};
constexpr std::array<std::int64_t, 4> kPowerSweeps{400, 400, 400, 120};
constexpr std::array<std::int64_t, 4> kCgnrCap{0, 0, 2000, 200};

struct Problem {
  IsoSurface surface;
  FourStarNetwork network;
  ConvexSystem system;
};

const Problem& problem(std::size_t size) {
  static std::mutex mutex;
  static std::map<std::size_t, std::unique_ptr<Problem>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  auto& p = cache[size];
  if (!p) {
    p = std::make_unique<Problem>();
    auto field = synthetic::example1(kLattice[size]);
    p->surface = extract_isosurface(*field, synthetic::example1_iso);
    p->network = build_network(p->surface);
    const Topology topo = analyze_topology(p->surface.mesh);
    const BoundaryMap bmap =
        map_boundary(p->surface.mesh, topo.boundary_loops.at(0), kAlpha, BoundaryShape::Disk);
    p->system = assemble_system(p->surface, p->network, bmap, kAlpha);
  }
  return *p;
}

std::vector<Vec2> centre(const ConvexSystem& s) { return std::vector<Vec2>(s.unknowns(), Vec2{0, 0}); }

SolveControl control(std::int64_t cap) {
  SolveControl c;
  c.tolerance = kTolerance;
  c.max_iterations = cap > 0 ? cap : 10'000'000;
  c.max_seconds = 3600;
  return c;
}

void common_counters(benchmark::State& st, const ConvexSystem& s, const SolveReport& r) {
  st.counters["unknowns"] = static_cast<double>(s.unknowns());
  st.counters["relative_residual"] = r.relative_residual;
  st.counters["setup_s"] = r.setup_seconds;
  st.counters["converged"] = r.converged ? 1 : 0;
}

/// Asymptotic contraction per sweep, by power iteration on the homogeneous system.
double asymptotic_contraction(const Problem& p, tbb::task_arena& arena, std::int64_t sweeps) {
  ConvexSystem h = p.system;
  for (Vec2& b : h.boundary_uv) b = {0.0, 0.0};
  std::unique_ptr<LineSweepSolver> solver;
  arena.execute([&] { solver = std::make_unique<LineSweepSolver>(h, p.network); });
  // Start: network distance (hops) to the boundary.
  const std::size_t n = h.unknowns();
  std::vector<double> dist(h.num_vertices, -1.0);
  std::vector<std::uint32_t> queue;
  for (std::uint32_t v : h.boundary) {
    dist[v] = 0.0;
    queue.push_back(v);
  }
  for (std::size_t q = 0; q < queue.size(); ++q)
    for (std::uint32_t w : p.network.neighbour[queue[q]])
      if (w != kNoVertex && dist[w] < 0) {
        dist[w] = dist[queue[q]] + 1.0;
        queue.push_back(w);
      }
  std::vector<Vec2> x(n);
  for (std::size_t r = 0; r < n; ++r) x[r] = {dist[h.unknown_vertex[r]], dist[h.unknown_vertex[r]]};
  auto norm = [&] {
    double s = 0;
    for (const Vec2& v : x) s += v[0] * v[0] + v[1] * v[1];
    return std::sqrt(s);
  };
  const std::int64_t from = sweeps - sweeps / 4;
  double n_from = 0.0;
  for (std::int64_t k = 1; k <= sweeps; ++k) {
    arena.execute([&] { solver->sweep(x); });
    if (k == from) n_from = norm();
  }
  return std::pow(norm() / n_from, 1.0 / static_cast<double>(sweeps - from));
}

// Measured counts at sizes 0 and 1 (filled by their runs, which come first).
struct Measured {
  double unknowns[2] = {0, 0};
  double count[2] = {0, 0};
  bool ok() const { return count[0] > 0 && count[1] > 0; }
  double exponent() const {
    return std::log(count[1] / count[0]) / std::log(unknowns[1] / unknowns[0]);
  }
  double extrapolate(double n) const { return count[1] * std::pow(n / unknowns[1], exponent()); }
};
Measured g_sweep, g_cgnr;

void BM_Sweep(benchmark::State& st) {
  const auto size = static_cast<std::size_t>(st.range(0));
  const int threads = static_cast<int>(st.range(1));
  const Problem& p = problem(size);
  tbb::task_arena arena(threads);
  std::unique_ptr<LineSweepSolver> solver;
  arena.execute([&] { solver = std::make_unique<LineSweepSolver>(p.system, p.network); });
  const std::int64_t cap = kSweepCap[size];
  SolveReport r;
  for (auto _ : st) {
    std::vector<Vec2> x = centre(p.system);
    arena.execute([&] { r = solver->solve(x, control(cap)); });
    benchmark::DoNotOptimize(x.data());
  }
  common_counters(st, p.system, r);
  const double n = static_cast<double>(p.system.unknowns());
  const double per_sweep =
      r.solve_seconds / static_cast<double>(std::max<std::int64_t>(r.iterations, 1));
  const double rho = asymptotic_contraction(p, arena, kPowerSweeps[size]);
  double r0 = 0.0;
  arena.execute([&] { r0 = relative_residual(p.system, centre(p.system)); });
  const double projected = std::log(kTolerance / r0) / std::log(rho);
  st.counters["contraction"] = benchmark::Counter(rho, benchmark::Counter::kDefaults,
                                                  benchmark::Counter::kIs1000);
  st.counters["sweep_s"] = per_sweep;
  if (cap == 0) {
    st.counters["iterations"] = static_cast<double>(r.iterations);
    st.counters["seconds"] = r.solve_seconds;
    st.counters["projected"] = 0;
    st.counters["projection_check"] = projected / static_cast<double>(r.iterations);
    if (threads == 1 && size < 2) {
      g_sweep.unknowns[size] = n;
      g_sweep.count[size] = static_cast<double>(r.iterations);
    }
  } else {
    st.counters["iterations"] = projected;
    st.counters["seconds"] = projected * per_sweep;
    st.counters["projected"] = 1;
    st.counters["measured_iterations"] = static_cast<double>(r.iterations);
    if (g_sweep.ok()) {
      st.counters["projected_power_law"] = g_sweep.extrapolate(n);
      st.counters["power_law_exponent"] = g_sweep.exponent();
    }
  }
  st.counters["unknowns_per_s"] = n / st.counters["seconds"].value;
}

void BM_Cgnr(benchmark::State& st) {
  const auto size = static_cast<std::size_t>(st.range(0));
  const Problem& p = problem(size);
  CgnrSolver solver(p.system);
  const std::int64_t cap = kCgnrCap[size];
  SolveReport r;
  for (auto _ : st) {
    std::vector<Vec2> x = centre(p.system);
    r = solver.solve(x, control(cap));
    benchmark::DoNotOptimize(x.data());
  }
  common_counters(st, p.system, r);
  const double n = static_cast<double>(p.system.unknowns());
  const double per_iteration =
      r.solve_seconds / static_cast<double>(std::max<std::int64_t>(r.iterations, 1));
  st.counters["iteration_s"] = per_iteration;
  if (cap == 0) {
    st.counters["iterations"] = static_cast<double>(r.iterations);
    st.counters["seconds"] = r.solve_seconds;
    st.counters["projected"] = 0;
    if (size < 2) {
      g_cgnr.unknowns[size] = n;
      g_cgnr.count[size] = static_cast<double>(r.iterations);
    }
  } else {
    // CG does not contract geometrically; only the power-law projection is made.
    const double projected = g_cgnr.ok() ? g_cgnr.extrapolate(n) : 0.0;
    st.counters["iterations"] = projected;
    st.counters["projected_power_law"] = projected;
    if (g_cgnr.ok()) st.counters["power_law_exponent"] = g_cgnr.exponent();
    st.counters["seconds"] = projected * per_iteration;
    st.counters["projected"] = 1;
    st.counters["measured_iterations"] = static_cast<double>(r.iterations);
  }
  st.counters["unknowns_per_s"] = n / st.counters["seconds"].value;
}

void BM_Direct(benchmark::State& st) {
  const Problem& p = problem(static_cast<std::size_t>(st.range(0)));
  SolveReport r;
  double seconds = 0.0;
  for (auto _ : st) {
    std::vector<Vec2> x = centre(p.system);
    const auto t0 = std::chrono::steady_clock::now();
    DirectSolver d(p.system);
    r = d.solve(x, control(0));
    seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    benchmark::DoNotOptimize(x.data());
  }
  common_counters(st, p.system, r);
  st.counters["iterations"] = static_cast<double>(r.iterations);
  st.counters["projected"] = 0;
  st.counters["seconds"] = seconds;
  st.counters["unknowns_per_s"] = static_cast<double>(p.system.unknowns()) / seconds;
}

void BM_SweepOnly(benchmark::State& st) {
  const Problem& p = problem(static_cast<std::size_t>(st.range(0)));
  tbb::task_arena arena(static_cast<int>(st.range(1)));
  std::unique_ptr<LineSweepSolver> solver;
  arena.execute([&] { solver = std::make_unique<LineSweepSolver>(p.system, p.network); });
  std::vector<Vec2> x = centre(p.system);
  for (auto _ : st) arena.execute([&] { solver->sweep(x); });
  benchmark::DoNotOptimize(x.data());
  st.counters["pieces"] = static_cast<double>(solver->pieces());
  st.counters["periodic"] = static_cast<double>(solver->periodic_pieces());
  st.counters["rows_per_s"] = benchmark::Counter(static_cast<double>(solver->rows()),
                                                 benchmark::Counter::kIsIterationInvariantRate);
}

// The multigrid's use of the sweep: one smoothing sweep on A x = D b in place (D: a
// right-side scale, as the multigrid passes its row scaling), b and D not constant.
void BM_SmoothOnly(benchmark::State& st) {
  const Problem& p = problem(static_cast<std::size_t>(st.range(0)));
  tbb::task_arena arena(static_cast<int>(st.range(1)));
  const std::size_t n = p.system.unknowns();
  // Huge-page vectors, as the multigrid's (scattered reads over 4 KB pages miss the TLB).
  detail::LargeVector<double> d(n);
  detail::LargeVector<Vec2> b(n), x(n, Vec2{0, 0});
  for (std::size_t i = 0; i < n; ++i) {
    d[i] = 1.0 + 0.5 * std::sin(0.1 * static_cast<double>(i));
    b[i] = {std::cos(0.01 * static_cast<double>(i)), std::sin(0.02 * static_cast<double>(i))};
  }
  std::unique_ptr<LineSweepSolver> solver;
  arena.execute([&] { solver = std::make_unique<LineSweepSolver>(p.system, p.network, d); });
  bool reverse = false;
  for (auto _ : st) {
    arena.execute([&] { solver->smooth(b, x, reverse); });
    reverse = !reverse;
  }
  benchmark::DoNotOptimize(x.data());
  st.counters["rows_per_s"] = benchmark::Counter(static_cast<double>(solver->rows()),
                                                 benchmark::Counter::kIsIterationInvariantRate);
}

// The sweep's setup: its rows, pieces and factorizations (the multigrid's line_sweep phase).
void BM_SweepSetup(benchmark::State& st) {
  const Problem& p = problem(static_cast<std::size_t>(st.range(0)));
  tbb::task_arena arena(static_cast<int>(st.range(1)));
  for (auto _ : st) {
    arena.execute([&] {
      LineSweepSolver solver(p.system, p.network);
      benchmark::DoNotOptimize(solver.rows());
    });
  }
  st.counters["unknowns_per_s"] = benchmark::Counter(
      static_cast<double>(p.system.unknowns()), benchmark::Counter::kIsIterationInvariantRate);
}

void BM_Residual(benchmark::State& st) {
  const Problem& p = problem(static_cast<std::size_t>(st.range(0)));
  tbb::task_arena arena(static_cast<int>(st.range(1)));
  std::vector<Vec2> x = centre(p.system);
  double r = 0;
  for (auto _ : st) arena.execute([&] { r = relative_residual(p.system, x); });
  benchmark::DoNotOptimize(r);
  st.counters["rows_per_s"] = benchmark::Counter(static_cast<double>(p.system.unknowns()),
                                                 benchmark::Counter::kIsIterationInvariantRate);
}

// Sizes in increasing order (the first argument varies fastest): sizes 0 and 1 are measured
// before the projections of sizes 2 and 3 need them. Process CPU time, so that the CPU
// column of a 2-thread run counts both threads.
BENCHMARK(BM_Sweep)->ArgsProduct({{0, 1, 2, 3}, {1, 2}})->ArgNames({"size", "threads"})
    ->Iterations(1)->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Direct)->DenseRange(0, 3)->ArgName("size")->Iterations(1)->UseRealTime()
    ->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Cgnr)->DenseRange(0, 3)->ArgName("size")->Iterations(1)->UseRealTime()
    ->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SweepOnly)->ArgsProduct({{1, 2, 3}, {1, 2}})->ArgNames({"size", "threads"})
    ->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SmoothOnly)->ArgsProduct({{1, 2, 3}, {1, 2}})->ArgNames({"size", "threads"})
    ->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_SweepSetup)->ArgsProduct({{1, 2, 3}, {1, 2}})->ArgNames({"size", "threads"})
    ->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Residual)->ArgsProduct({{1, 2, 3}, {1, 2}})->ArgNames({"size", "threads"})
    ->UseRealTime()->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
