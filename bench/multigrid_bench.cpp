// Scaling of the multigrid solver of (6) beside its peers, on the paper's Example 1 field at
// finer lattices (procedural, never materialized: the Lipschitz bound skips empty bricks),
// the mold relief, and disks from the real volumes in ../shared/data (skipped when absent).
// Each benchmark times setup + solve to relative residual 1e-10 from a zero start, one
// iteration; surface extraction and assembly are outside the timed region. Peers in the
// same run and on the same system: Eigen's SparseLU (the library's direct solver), Eigen's
// BiCGSTAB with IncompleteLUT (CGAL's default), and the paper's plain line sweep (small
// systems only: it needs ~unknowns^0.96 sweeps). At the end it prints the table for the
// README: time, iterations, bytes per unknown, the peers' time over the multigrid's, and
// the 1-thread over 2-thread ratio. Each run is repeated (--reps, default 2) and the table
// keeps the fastest repetition, the peers' as well as the multigrid's.
//   ./build/bench/multigrid_bench                       # everything (1e4 .. 1e7, ~25 min, 10 GB)
//   ./build/bench/multigrid_bench --max_unknowns=2e6    # without the 1e7 case
//   ./build/bench/multigrid_bench --benchmark_filter=example1_76/
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/SparseCore>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "isoparam/surface_ops.hpp"
#include "isoparam/volume_io.hpp"
#include "isoparam/disks.hpp"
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

struct CaseSpec {
  std::string name;
  double approx_unknowns;  // for --max_unknowns, before building
  std::function<IsoSurface()> make;
};

// One case is kept at a time (benchmarks are registered grouped by case): the 1e7 one
// needs ~10 GB.
const Case& get_case(const CaseSpec& spec) {
  static std::string current;
  static std::unique_ptr<Case> c;
  if (current != spec.name || !c) {
    c.reset();
    c = std::make_unique<Case>();
    c->surface = spec.make();
    c->net = build_network(c->surface);
    const Topology t = analyze_topology(c->surface.mesh);
    if (!t.is_disk()) throw std::runtime_error(spec.name + " is not a disk: " + t.summary());
    const BoundaryMap b = map_boundary(c->surface.mesh, t.boundary_loops.at(0), 0.5, BoundaryShape::Disk);
    c->sys = assemble_system(c->surface, c->net, b, 0.5);
    current = spec.name;
  }
  return *c;
}

IsoSurface extract(const ScalarField& f, double iso) {
  McOptions mo;
  mo.brick = 64;
  return extract_isosurface(f, iso, mo);
}

IsoSurface largest_disk(const Volume& v, double iso, const Box& box) {
  const Volume crop = v.crop(box);
  const IsoSurface all = extract(crop, iso);
  const Topology t = analyze_topology(all.mesh);
  return select_component(all, t, 0);
}

struct Row {
  double unknowns = 0, seconds = 0, iterations = 0, residual = 0, bytes = 0, levels = 0;
  bool converged = false;
};
std::map<std::string, std::map<std::string, Row>>& results() {
  static std::map<std::string, std::map<std::string, Row>> r;  // case -> solver -> row
  return r;
}

void record(benchmark::State& st, const CaseSpec& spec, const std::string& solver, const ConvexSystem& sys,
            const SolveReport& r, double bytes = 0, double levels = 0) {
  const auto n = static_cast<double>(sys.unknowns());
  st.counters["unknowns"] = n;
  st.counters["iterations"] = static_cast<double>(r.iterations);
  st.counters["rel_residual"] = r.relative_residual;
  st.counters["converged"] = r.converged ? 1 : 0;
  st.counters["setup_s"] = r.setup_seconds;
  st.counters["solve_s"] = r.solve_seconds;
  st.counters["us_per_unknown"] = 1e6 * (r.setup_seconds + r.solve_seconds) / n;
  st.counters["unknowns_per_s"] = benchmark::Counter(n, benchmark::Counter::kIsIterationInvariantRate);
  if (bytes > 0) st.counters["bytes_per_unknown"] = bytes;
  if (levels > 0) st.counters["levels"] = levels;
  // Repetitions: the table keeps the fastest (on a shared VM the slow outliers are the
  // machine's, not the solver's: page faults of memory the guest touches first, neighbours).
  const Row row{n, r.setup_seconds + r.solve_seconds, static_cast<double>(r.iterations),
                r.relative_residual, bytes, levels, r.converged};
  auto& rows = results()[spec.name];
  const auto it = rows.find(solver);
  if (it == rows.end() || row.seconds < it->second.seconds) rows[solver] = row;
}

// The case, or nullptr after SkipWithError (a case that cannot be built is reported, not
// fatal: the other cases and the table still run).
const Case* case_or_skip(benchmark::State& st, const CaseSpec& spec) {
  try {
    return &get_case(spec);
  } catch (const std::exception& e) {
    st.SkipWithError(e.what());
    for (auto _ : st) {
    }
    return nullptr;
  }
}

void run_multigrid(benchmark::State& st, const CaseSpec& spec, int threads, MultigridOptions o,
                   const std::string& label) {
  const Case* cp = case_or_skip(st, spec);
  if (!cp) return;
  const Case& c = *cp;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
  SolveReport r;
  double bytes = 0, levels = 0;
  std::vector<std::pair<std::string, double>> phases;
  for (auto _ : st) {
    std::vector<Vec2> x(c.sys.unknowns(), Vec2{0, 0});
    MultigridSolver mg(c.sys, c.net, o);
    r = mg.solve(x, SolveControl{});
    bytes = mg.bytes_per_unknown();
    levels = static_cast<double>(mg.levels());
    phases = mg.setup_phases();
    benchmark::DoNotOptimize(x.data());
  }
  record(st, spec, label, c.sys, r, bytes, levels);
  // The setup's phases (MultigridSolver::setup_phases), in seconds: setup_<phase>.
  for (const auto& [name, seconds] : phases) st.counters["setup_" + name] = seconds;
}

void run_lu(benchmark::State& st, const CaseSpec& spec) {
  const Case* cp = case_or_skip(st, spec);
  if (!cp) return;
  const Case& c = *cp;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
  SolveReport r;
  for (auto _ : st) {
    std::vector<Vec2> x(c.sys.unknowns(), Vec2{0, 0});
    DirectSolver d(c.sys);
    r = d.solve(x, SolveControl{});
    benchmark::DoNotOptimize(x.data());
  }
  record(st, spec, "sparselu", c.sys, r);
}

void run_sweep(benchmark::State& st, const CaseSpec& spec) {
  const Case* cp = case_or_skip(st, spec);
  if (!cp) return;
  const Case& c = *cp;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, 1);
  SolveReport r;
  SolveControl ctl;
  ctl.residual_every = 50;
  ctl.max_seconds = 120;
  for (auto _ : st) {
    std::vector<Vec2> x(c.sys.unknowns(), Vec2{0, 0});
    LineSweepSolver s(c.sys, c.net);
    r = s.solve(x, ctl);
    benchmark::DoNotOptimize(x.data());
  }
  record(st, spec, "sweep", c.sys, r);
}

void run_ilut(benchmark::State& st, const CaseSpec& spec) {
  const Case* cp = case_or_skip(st, spec);
  if (!cp) return;
  const Case& c = *cp;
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
  record(st, spec, "bicgstab+ilut", c.sys, r);
}

void print_table() {
  std::printf("\n| case | smoother | unknowns | levels | 1 thread (s) | iterations | bytes/unknown | us/unknown |"
              " 2 threads (s) | speed-up | SparseLU (s) | LU / MG | BiCGSTAB+ILUT (s) | ILUT / MG | sweep (s) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [name, rows] : results()) {
    auto get = [&](const std::string& k) -> const Row* {
      auto it = rows.find(k);
      return it == rows.end() ? nullptr : &it->second;
    };
    for (const auto& [label, key] :
         {std::pair<const char*, const char*>{"default (line sweep, W)", "multigrid"},
          {"Gauss-Seidel, V", "multigrid_gauss_seidel"}}) {
      const Row* m1 = get(std::string(key) + "/1");
      if (!m1) continue;
      const Row* m2 = get(std::string(key) + "/2");
      auto peer = [&](const char* k, bool ratio) {
        const Row* p = get(k);
        if (!p) return std::string(ratio ? "| - | - " : "| - ");
        char b[128];
        if (ratio)
          std::snprintf(b, sizeof b, "| %.3g%s | %.1fx ", p->seconds, p->converged ? "" : " (not converged)",
                        p->seconds / m1->seconds);
        else
          std::snprintf(b, sizeof b, "| %.3g%s ", p->seconds, p->converged ? "" : " (stopped)");
        return std::string(b);
      };
      char two[64] = "| - | - ";
      if (m2) std::snprintf(two, sizeof two, "| %.3g | %.2fx ", m2->seconds, m1->seconds / m2->seconds);
      std::printf("| %s | %s | %.3g | %.0f | %.3g%s | %.0f | %.0f | %.2f %s%s%s%s|\n", name.c_str(), label, m1->unknowns,
                  m1->levels, m1->seconds, m1->converged ? "" : " (not converged)", m1->iterations, m1->bytes,
                  1e6 * m1->seconds / m1->unknowns, two, peer("sparselu", true).c_str(),
                  peer("bicgstab+ilut", true).c_str(), peer("sweep", false).c_str());
    }
  }
  std::printf("\nall runs:\n");
  for (const auto& [name, rows] : results())
    for (const auto& [solver, r] : rows)
      std::printf("  %-22s %-26s %10.4g s %6.0f iterations residual %.2e%s\n", name.c_str(), solver.c_str(), r.seconds,
                  r.iterations, r.residual, r.converged ? "" : " NOT CONVERGED");
}

}  // namespace

int main(int argc, char** argv) {
  double max_unknowns = 2e7;
  int reps = 2;
  // This program's own flags, taken out of argv before Google Benchmark reads it.
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--reps=", 7) == 0) {
      reps = std::atoi(argv[i] + 7);
      if (reps < 1 || reps > 100) {
        std::fprintf(stderr, "--reps must be in 1..100, got %s\n", argv[i] + 7);
        return 2;
      }
    } else if (std::strncmp(argv[i], "--max_unknowns=", 15) == 0) {
      max_unknowns = std::atof(argv[i] + 15);
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  std::vector<CaseSpec> specs;
  // Example 1 at lattice n: about 1.93 n^2 unknowns (76: 1.1e4, 240: 1.1e5, 760: 1.1e6,
  // 2280: 1e7).
  for (std::int64_t n : {76, 240, 760, 2280})
    specs.push_back({"example1_" + std::to_string(n), 1.93 * static_cast<double>(n * n),
                     [n] { return extract(*synthetic::example1(n), synthetic::example1_iso); }});
  // The mold relief scaled by k from its default 30 x 150 x 200 lattice.
  for (std::int64_t k : {1, 4})
    specs.push_back({"mold_x" + std::to_string(k), 6e4 * static_cast<double>(k * k),
                     [k] { return extract(*synthetic::mold(30 * k, 150 * k, 200 * k), synthetic::mold_iso); }});
  const std::string data = ISOPARAM_SHARED_DATA;
  if (std::filesystem::exists(data + "/mricron_ch2_brainmask_181x217x181.nrrd")) {
    specs.push_back({"brainmask_top", 3e4, [data] {
                       const Volume v = read_nrrd(data + "/mricron_ch2_brainmask_181x217x181.nrrd");
                       return largest_disk(v, 0.5, Box{{0, 0, 140}, {181, 217, 181}});
                     }});
  } else {
    std::fprintf(stderr, "multigrid_bench: %s/mricron_ch2_brainmask_181x217x181.nrrd absent: no real-volume cases\n",
                 data.c_str());
  }
  if (std::filesystem::exists(data + "/mricron_ch2better_301x370x316.nrrd"))
    specs.push_back({"ch2better_top_cut", 2e5, [data] {
                       // The top of the head at iso 30: genus 39 with 22 boundary loops,
                       // cut to one disk along a cut graph (disks.hpp).
                       const Volume v = read_nrrd(data + "/mricron_ch2better_301x370x316.nrrd");
                       return cut_to_disk(largest_disk(v, 30.0, Box{{0, 0, 230}, {301, 370, 316}})).disk;
                     }});
  for (const CaseSpec& spec : specs) {
    if (spec.approx_unknowns > max_unknowns) continue;
    auto reg = [&](const std::string& what, auto fn) {
      benchmark::RegisterBenchmark((spec.name + "/" + what).c_str(), fn)
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1)
          ->Repetitions(what == "warmup" ? 1 : reps)
          ->UseRealTime();
    };
    // The default (MultigridOptions{}: the paper's line sweeps, W-cycles, the finest level
    // smoothed once after the coarse correction).
    const MultigridOptions def;
    // An untimed-in-the-table first solve: builds the case and warms the allocator (the
    // first large allocations of a process fault their pages in; later ones reuse them),
    // so the order of the runs below does not favour the later ones.
    reg("warmup", [spec, def](benchmark::State& st) { run_multigrid(st, spec, 2, def, "warmup"); });
    const MultigridOptions gs = MultigridOptions::gauss_seidel_v();
    for (int threads : {1, 2}) {
      const std::string t = "/" + std::to_string(threads);
      reg("multigrid" + t, [spec, threads, def, t](benchmark::State& st) {
        run_multigrid(st, spec, threads, def, "multigrid" + t);
      });
      reg("multigrid_gauss_seidel" + t, [spec, threads, gs, t](benchmark::State& st) {
        run_multigrid(st, spec, threads, gs, "multigrid_gauss_seidel" + t);
      });
    }
    // The line sweeps before and after the coarse correction, with V- and W-cycles.
    MultigridOptions ls_v = def;
    ls_v.cycle = MultigridOptions::Cycle::V;
    ls_v.fine_pre_sweeps = -1;
    reg("multigrid_line_sweep_v/1", [spec, ls_v](benchmark::State& st) {
      run_multigrid(st, spec, 1, ls_v, "multigrid_line_sweep_v/1");
    });
    MultigridOptions ls_w = def;
    ls_w.fine_pre_sweeps = -1;
    reg("multigrid_line_sweep_w_pre/1", [spec, ls_w](benchmark::State& st) {
      run_multigrid(st, spec, 1, ls_w, "multigrid_line_sweep_w_pre/1");
    });
    // Without the column balance (MultigridOptions::balance), one thread.
    MultigridOptions unbalanced = def;
    unbalanced.balance = false;
    reg("multigrid_unbalanced/1", [spec, unbalanced](benchmark::State& st) {
      run_multigrid(st, spec, 1, unbalanced, "multigrid_unbalanced/1");
    });
    MultigridOptions gs_unbalanced = gs;
    gs_unbalanced.balance = false;
    reg("multigrid_gauss_seidel_unbalanced/1", [spec, gs_unbalanced](benchmark::State& st) {
      run_multigrid(st, spec, 1, gs_unbalanced, "multigrid_gauss_seidel_unbalanced/1");
    });
    if (spec.approx_unknowns < 2e6) {
      MultigridOptions w = gs;
      w.cycle = MultigridOptions::Cycle::W;
      reg("multigrid_gauss_seidel_w/1", [spec, w](benchmark::State& st) {
        run_multigrid(st, spec, 1, w, "multigrid_gauss_seidel_w/1");
      });
      MultigridOptions nested = def;
      nested.nested = true;
      reg("multigrid_nested/1", [spec, nested](benchmark::State& st) { run_multigrid(st, spec, 1, nested, "multigrid_nested/1"); });
      reg("sparselu/1", [spec](benchmark::State& st) { run_lu(st, spec); });
      reg("bicgstab_ilut/1", [spec](benchmark::State& st) { run_ilut(st, spec); });
    }
    if (spec.approx_unknowns < 2e4) reg("sweep/1", [spec](benchmark::State& st) { run_sweep(st, spec); });
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  print_table();
  return 0;
}
