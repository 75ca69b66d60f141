// Scaling of the multigrid solver of (6) beside its peers, on the paper's Example 1 field at
// finer lattices (procedural, never materialized: the Lipschitz bound skips empty bricks),
// the mold relief, and disks from the real volumes in ../shared/data (skipped when absent).
// Each benchmark times setup + solve to relative residual 1e-10 from a zero start, one
// iteration; surface extraction and assembly are outside the timed region. Peers in the
// same run and on the same system: Eigen's SparseLU (the library's direct solver), Eigen's
// BiCGSTAB with IncompleteLUT (CGAL's default), the paper's plain line sweep (small
// systems only: it needs ~unknowns^0.96 sweeps), and hypre's BoomerAMG preconditioning
// BiCGSTAB and GMRES (optional: built when libhypre-dev and MPI are found; one rank in this
// process, two ranks by mpirun of this program; up to 2e6 unknowns). At the end it prints the table for the
// README: time, iterations, bytes per unknown, the peers' time over the multigrid's, and
// the 1-thread over 2-thread ratio. Each run is repeated (--reps, default 2) and the table
// keeps the fastest repetition, the peers' as well as the multigrid's.
//   ./build/bench/multigrid_bench                       # everything (1e4 .. 1e7, ~25 min, 10 GB)
//   ./build/bench/multigrid_bench --max_unknowns=2e6    # without the 1e7 case
//   ./build/bench/multigrid_bench --benchmark_filter=example1_76/
#include <benchmark/benchmark.h>
#include <sys/resource.h>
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
#include <mutex>
#include <string>

#include "isoparam/surface_ops.hpp"
#include "isoparam/volume_io.hpp"
#include "isoparam/disks.hpp"
#include "isoparam/network.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/system.hpp"
#include "isoparam/topology.hpp"

#ifdef ISOPARAM_BENCH_HYPRE
#include <HYPRE.h>
#include <HYPRE_krylov.h>
#include <HYPRE_parcsr_ls.h>
#include <mpi.h>
#endif

namespace {
using Clock = std::chrono::steady_clock;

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

// User + system CPU seconds of this process, all its threads.
double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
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
  double cpu_setup = 0, cpu_solve = 0;
  for (auto _ : st) {
    std::vector<Vec2> x(c.sys.unknowns(), Vec2{0, 0});
    const double c0 = process_cpu_seconds();
    MultigridSolver mg(c.sys, c.net, o);
    const double c1 = process_cpu_seconds();
    r = mg.solve(x, SolveControl{});
    cpu_setup = c1 - c0;
    cpu_solve = process_cpu_seconds() - c1;
    bytes = mg.bytes_per_unknown();
    levels = static_cast<double>(mg.levels());
    phases = mg.setup_phases();
    benchmark::DoNotOptimize(x.data());
  }
  record(st, spec, label, c.sys, r, bytes, levels);
  // CPU seconds of the whole process (all threads) in the setup and the solve: on a loaded
  // machine the fairer comparison of two builds or settings than the wall times.
  st.counters["cpu_setup_s"] = cpu_setup;
  st.counters["cpu_solve_s"] = cpu_solve;
  // The setup's phases (MultigridSolver::setup_phases), in seconds: setup_<phase>.
  for (const auto& [name, seconds] : phases) st.counters["setup_" + name] = seconds;
}

// The default multigrid's setup alone (MultigridSolver's constructor, no solve): its phases'
// seconds, setup_<phase>, and setup_s, for timing the setup with many repetitions.
void run_setup(benchmark::State& st, const CaseSpec& spec, int threads) {
  const Case* cp = case_or_skip(st, spec);
  if (!cp) return;
  const Case& c = *cp;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
  std::vector<std::pair<std::string, double>> phases;
  double setup = 0.0;
  for (auto _ : st) {
    MultigridSolver mg(c.sys, c.net, MultigridOptions{});
    phases = mg.setup_phases();
    setup = mg.setup_seconds();
    benchmark::DoNotOptimize(&mg);
  }
  st.counters["unknowns"] = static_cast<double>(c.sys.unknowns());
  st.counters["setup_s"] = setup;
  for (const auto& [name, seconds] : phases) st.counters["setup_" + name] = seconds;
}

// How often the default multigrid calls the caller's hook (MultigridOptions::on_work,
// which flatten() turns into its progress report and cancellation check): the longest gap
// between two calls in the setup and in the solve, in ms (the latency of a cancellation),
// and the calls made. The hook takes a clock reading under a mutex.
void run_hook_gaps(benchmark::State& st, const CaseSpec& spec, int threads) {
  const Case* cp = case_or_skip(st, spec);
  if (!cp) return;
  const Case& c = *cp;
  tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
  std::mutex m;
  Clock::time_point last;
  double gap = 0.0;
  std::int64_t calls = 0;
  MultigridOptions o;
  o.on_work = [&] {
    std::lock_guard lock(m);
    const auto now = Clock::now();
    gap = std::max(gap, std::chrono::duration<double, std::milli>(now - last).count());
    last = now;
    ++calls;
  };
  double setup_gap = 0.0, solve_gap = 0.0, setup_calls = 0.0;
  for (auto _ : st) {
    std::vector<Vec2> x(c.sys.unknowns(), Vec2{0, 0});
    last = Clock::now();
    gap = 0.0;
    calls = 0;
    MultigridSolver mg(c.sys, c.net, o);
    setup_gap = gap;
    setup_calls = static_cast<double>(calls);
    gap = 0.0;
    last = Clock::now();
    mg.solve(x, SolveControl{});
    solve_gap = gap;
    benchmark::DoNotOptimize(x.data());
  }
  st.counters["unknowns"] = static_cast<double>(c.sys.unknowns());
  st.counters["setup_max_gap_ms"] = setup_gap;
  st.counters["setup_calls"] = setup_calls;
  st.counters["solve_max_gap_ms"] = solve_gap;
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

#ifdef ISOPARAM_BENCH_HYPRE
// hypre's BoomerAMG (the peer of the field) preconditioning its BiCGSTAB or GMRES(30) on
// the same system (6), unscaled, rows [lo, hi) on this rank: one AMG setup, then u and v
// each to relative residual 1e-10 from zero. BoomerAMG settings (the best found here on
// these systems): HMIS coarsening, extended+i interpolation with at most 4 entries per
// row, strength threshold 0.25, one sweep of symmetric hybrid Gauss-Seidel (relax type 6)
// per level, one V-cycle per application (the settings of the first comparison).
// setup_seconds: BoomerAMG's setup (building the IJ matrix and vectors from the CSR is
// outside, like the multigrid's input system); solve_seconds: both solves.
struct HypreRun {
  double setup = 0, solve = 0, rel_u = 0, rel_v = 0;
  int its_u = 0, its_v = 0;
  std::vector<Vec2> x;  // rows [lo, hi)
};

HypreRun hypre_solve(const ConvexSystem& sys, bool gmres, MPI_Comm comm, HYPRE_BigInt lo, HYPRE_BigInt hi) {
  HYPRE_IJMatrix A;
  HYPRE_IJMatrixCreate(comm, lo, hi - 1, lo, hi - 1, &A);
  HYPRE_IJMatrixSetObjectType(A, HYPRE_PARCSR);
  std::vector<HYPRE_Int> sizes;
  for (HYPRE_BigInt r = lo; r < hi; ++r)
    sizes.push_back(static_cast<HYPRE_Int>(sys.row_offsets[static_cast<std::size_t>(r) + 1] -
                                           sys.row_offsets[static_cast<std::size_t>(r)]));
  HYPRE_IJMatrixSetRowSizes(A, sizes.data());
  HYPRE_IJMatrixInitialize(A);
  {
    std::vector<HYPRE_BigInt> rows, cols;
    std::vector<HYPRE_Real> vals;
    for (HYPRE_BigInt r = lo; r < hi; ++r) rows.push_back(r);
    const std::uint64_t k0 = sys.row_offsets[static_cast<std::size_t>(lo)], k1 = sys.row_offsets[static_cast<std::size_t>(hi)];
    for (std::uint64_t k = k0; k < k1; ++k) {
      cols.push_back(static_cast<HYPRE_BigInt>(sys.columns[k]));
      vals.push_back(sys.values[k]);
    }
    HYPRE_IJMatrixSetValues(A, static_cast<HYPRE_Int>(hi - lo), sizes.data(), rows.data(), cols.data(), vals.data());
  }
  HYPRE_IJMatrixAssemble(A);
  HYPRE_ParCSRMatrix pa;
  HYPRE_IJMatrixGetObject(A, reinterpret_cast<void**>(&pa));
  auto make_vec = [&](int col, bool zero) {
    HYPRE_IJVector v;
    HYPRE_IJVectorCreate(comm, lo, hi - 1, &v);
    HYPRE_IJVectorSetObjectType(v, HYPRE_PARCSR);
    HYPRE_IJVectorInitialize(v);
    std::vector<HYPRE_BigInt> idx;
    std::vector<HYPRE_Real> val;
    for (HYPRE_BigInt r = lo; r < hi; ++r) {
      idx.push_back(r);
      val.push_back(zero ? 0.0 : sys.rhs[static_cast<std::size_t>(r)][static_cast<std::size_t>(col)]);
    }
    HYPRE_IJVectorSetValues(v, static_cast<HYPRE_Int>(hi - lo), idx.data(), val.data());
    HYPRE_IJVectorAssemble(v);
    return v;
  };
  HYPRE_IJVector b[2] = {make_vec(0, false), make_vec(1, false)}, x[2] = {make_vec(0, true), make_vec(1, true)};
  HYPRE_ParVector pb[2], px[2];
  for (int c = 0; c < 2; ++c) {
    HYPRE_IJVectorGetObject(b[c], reinterpret_cast<void**>(&pb[c]));
    HYPRE_IJVectorGetObject(x[c], reinterpret_cast<void**>(&px[c]));
  }
  HYPRE_Solver amg, krylov;
  HYPRE_BoomerAMGCreate(&amg);
  HYPRE_BoomerAMGSetCoarsenType(amg, 10);  // HMIS
  HYPRE_BoomerAMGSetInterpType(amg, 6);    // extended+i
  HYPRE_BoomerAMGSetPMaxElmts(amg, 4);
  HYPRE_BoomerAMGSetStrongThreshold(amg, 0.25);
  HYPRE_BoomerAMGSetRelaxType(amg, 6);  // symmetric hybrid Gauss-Seidel
  HYPRE_BoomerAMGSetNumSweeps(amg, 1);
  HYPRE_BoomerAMGSetMaxIter(amg, 1);
  HYPRE_BoomerAMGSetTol(amg, 0.0);
  HYPRE_BoomerAMGSetPrintLevel(amg, 0);
  if (gmres) {
    HYPRE_ParCSRGMRESCreate(comm, &krylov);
    HYPRE_ParCSRGMRESSetKDim(krylov, 30);
    HYPRE_ParCSRGMRESSetTol(krylov, 1e-10);
    HYPRE_ParCSRGMRESSetMaxIter(krylov, 1000);
    HYPRE_ParCSRGMRESSetPrecond(krylov, HYPRE_BoomerAMGSolve, HYPRE_BoomerAMGSetup, amg);
  } else {
    HYPRE_ParCSRBiCGSTABCreate(comm, &krylov);
    HYPRE_ParCSRBiCGSTABSetTol(krylov, 1e-10);
    HYPRE_ParCSRBiCGSTABSetMaxIter(krylov, 1000);
    HYPRE_ParCSRBiCGSTABSetPrecond(krylov, HYPRE_BoomerAMGSolve, HYPRE_BoomerAMGSetup, amg);
  }
  HypreRun out;
  MPI_Barrier(comm);
  const auto t0 = std::chrono::steady_clock::now();
  if (gmres)
    HYPRE_ParCSRGMRESSetup(krylov, pa, pb[0], px[0]);
  else
    HYPRE_ParCSRBiCGSTABSetup(krylov, pa, pb[0], px[0]);
  MPI_Barrier(comm);
  const auto t1 = std::chrono::steady_clock::now();
  for (int c = 0; c < 2; ++c) {
    HYPRE_Int its = 0;
    HYPRE_Real rel = 0;
    if (gmres) {
      HYPRE_ParCSRGMRESSolve(krylov, pa, pb[c], px[c]);
      HYPRE_ParCSRGMRESGetNumIterations(krylov, &its);
      HYPRE_ParCSRGMRESGetFinalRelativeResidualNorm(krylov, &rel);
    } else {
      HYPRE_ParCSRBiCGSTABSolve(krylov, pa, pb[c], px[c]);
      HYPRE_ParCSRBiCGSTABGetNumIterations(krylov, &its);
      HYPRE_ParCSRBiCGSTABGetFinalRelativeResidualNorm(krylov, &rel);
    }
    (c == 0 ? out.its_u : out.its_v) = static_cast<int>(its);
    (c == 0 ? out.rel_u : out.rel_v) = static_cast<double>(rel);
  }
  MPI_Barrier(comm);
  const auto t2 = std::chrono::steady_clock::now();
  out.setup = std::chrono::duration<double>(t1 - t0).count();
  out.solve = std::chrono::duration<double>(t2 - t1).count();
  out.x.assign(static_cast<std::size_t>(hi - lo), Vec2{0, 0});
  for (int c = 0; c < 2; ++c) {
    std::vector<HYPRE_BigInt> idx;
    for (HYPRE_BigInt r = lo; r < hi; ++r) idx.push_back(r);
    std::vector<HYPRE_Real> val(idx.size());
    HYPRE_IJVectorGetValues(x[c], static_cast<HYPRE_Int>(idx.size()), idx.data(), val.data());
    for (std::size_t i = 0; i < val.size(); ++i) out.x[i][static_cast<std::size_t>(c)] = val[i];
  }
  if (gmres)
    HYPRE_ParCSRGMRESDestroy(krylov);
  else
    HYPRE_ParCSRBiCGSTABDestroy(krylov);
  HYPRE_BoomerAMGDestroy(amg);
  for (int c = 0; c < 2; ++c) {
    HYPRE_IJVectorDestroy(b[c]);
    HYPRE_IJVectorDestroy(x[c]);
  }
  HYPRE_IJMatrixDestroy(A);
  return out;
}

// One rank, in this process: the true relative residual of (6) from the solution.
void run_hypre(benchmark::State& st, const CaseSpec& spec, bool gmres) {
  const Case* cp = case_or_skip(st, spec);
  if (!cp) return;
  const Case& c = *cp;
  SolveReport r;
  r.solver = gmres ? "hypre boomeramg+gmres" : "hypre boomeramg+bicgstab";
  for (auto _ : st) {
    const HypreRun h = hypre_solve(c.sys, gmres, MPI_COMM_WORLD, 0, static_cast<HYPRE_BigInt>(c.sys.unknowns()));
    r.iterations = std::max(h.its_u, h.its_v);
    r.setup_seconds = h.setup;
    r.solve_seconds = h.solve;
    r.relative_residual = relative_residual(c.sys, h.x);
    r.converged = r.relative_residual <= 1.5e-10;
    st.counters["iterations_u"] = h.its_u;
    st.counters["iterations_v"] = h.its_v;
  }
  record(st, spec, std::string(gmres ? "hypre_gmres" : "hypre_bicgstab") + "/1", c.sys, r);
}

// Two ranks: this program again under mpirun, each rank building the case and solving its
// half of the rows (--hypre_child); rank 0 prints the times, the iteration counts and
// hypre's own relative residuals of u and v, combined over ||b_u|| and ||b_v||.
std::string self_exe;
std::vector<CaseSpec>* all_specs = nullptr;

int hypre_child(const std::string& name, bool gmres) {
  int rank = 0, size = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  for (const CaseSpec& spec : *all_specs) {
    if (spec.name != name) continue;
    const Case& c = get_case(spec);
    const auto n = static_cast<HYPRE_BigInt>(c.sys.unknowns());
    const HYPRE_BigInt lo = n * rank / size, hi = n * (rank + 1) / size;
    const HypreRun h = hypre_solve(c.sys, gmres, MPI_COMM_WORLD, lo, hi);
    double bu = 0, bv = 0;
    for (const Vec2& b : c.sys.rhs) {
      bu += b[0] * b[0];
      bv += b[1] * b[1];
    }
    const double rel = std::sqrt((h.rel_u * h.rel_u * bu + h.rel_v * h.rel_v * bv) / (bu + bv));
    if (rank == 0)
      std::printf("%.6f %.6f %d %d %.6e %.0f\n", h.setup, h.solve, h.its_u, h.its_v, rel, static_cast<double>(n));
    return 0;
  }
  return 2;
}

void run_hypre_ranks(benchmark::State& st, const CaseSpec& spec, bool gmres, int ranks) {
  // This process is an MPI singleton: its OMPI_/PMIX_ variables would make mpirun's ranks
  // join it, so the child starts without them.
  const std::string cmd = "for v in $(env | sed -n 's/^\\(OMPI_[A-Za-z0-9_]*\\|PMIX_[A-Za-z0-9_]*\\|OPAL_[A-Za-z0-9_]*\\)=.*/\\1/p'); "
                          "do unset $v; done; "
                          "mpirun --allow-run-as-root --oversubscribe -np " + std::to_string(ranks) + " " +
                          self_exe + " --hypre_child=" + spec.name + (gmres ? ":gmres" : ":bicgstab") +
                          " 2>/dev/null";
  for (auto _ : st) {
    std::FILE* p = popen(cmd.c_str(), "r");
    double setup = 0, solve = 0, rel = 0, n = 0;
    int iu = 0, iv = 0;
    const int got = p ? std::fscanf(p, "%lf %lf %d %d %lf %lf", &setup, &solve, &iu, &iv, &rel, &n) : 0;
    const int status = p ? pclose(p) : -1;
    if (got != 6 || status != 0) {
      st.SkipWithError(("failed: " + cmd).c_str());
      break;
    }
    st.SetIterationTime(setup + solve);
    SolveReport r;
    r.iterations = std::max(iu, iv);
    r.setup_seconds = setup;
    r.solve_seconds = solve;
    r.relative_residual = rel;
    r.converged = rel <= 1.5e-10;
    ConvexSystem dims;  // record() reads the unknown count only
    dims.unknown_vertex.resize(static_cast<std::size_t>(n));
    record(st, spec, std::string(gmres ? "hypre_gmres" : "hypre_bicgstab") + "/" + std::to_string(ranks), dims, r);
  }
}
#endif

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
  // hypre's best of BiCGSTAB and GMRES at 1 and 2 ranks against the default multigrid at
  // 1 and 2 threads (time ratio > 1: the multigrid is faster).
  bool hypre_header = false;
  for (const auto& [name, rows] : results()) {
    auto get = [&](const std::string& k) -> const Row* {
      auto it = rows.find(k);
      return it == rows.end() ? nullptr : &it->second;
    };
    for (const char* w : {"1", "2"}) {
      const Row* mg = get(std::string("multigrid/") + w);
      const Row* hb = get(std::string("hypre_bicgstab/") + w);
      const Row* hg = get(std::string("hypre_gmres/") + w);
      if (!mg || (!hb && !hg)) continue;
      if (!hypre_header) {
        std::printf("\n| case | threads / ranks | multigrid (s) | it | hypre BiCGSTAB (s) | it | hypre GMRES (s) | it | best hypre / multigrid |\n"
                    "|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        hypre_header = true;
      }
      auto cell = [](const Row* r) {
        char b[64] = "- | -";
        if (r) std::snprintf(b, sizeof b, "%.3g%s | %.0f", r->seconds, r->converged ? "" : " (not converged)", r->iterations);
        return std::string(b);
      };
      double best = 1e300;
      for (const Row* r : {hb, hg})
        if (r && r->converged) best = std::min(best, r->seconds);
      std::printf("| %s | %s | %.3g | %.0f | %s | %s | %.2fx |\n", name.c_str(), w, mg->seconds, mg->iterations,
                  cell(hb).c_str(), cell(hg).c_str(), best / mg->seconds);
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
#ifdef ISOPARAM_BENCH_HYPRE
  std::string hypre_child_case;
  for (int i = 1; i < argc; ++i)
    if (std::strncmp(argv[i], "--hypre_child=", 14) == 0) hypre_child_case = argv[i] + 14;
  MPI_Init(&argc, &argv);
  self_exe = std::filesystem::read_symlink("/proc/self/exe").string();
#else
  std::fprintf(stderr, "multigrid_bench: built without hypre (libhypre-dev and MPI): no BoomerAMG peer\n");
#endif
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
#ifdef ISOPARAM_BENCH_HYPRE
  all_specs = &specs;
  if (!hypre_child_case.empty()) {
    const auto colon = hypre_child_case.find(':');
    const int rc = hypre_child(hypre_child_case.substr(0, colon), hypre_child_case.substr(colon + 1) == "gmres");
    MPI_Finalize();
    return rc;
  }
#endif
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
      // GCR keeping one previous direction around the default's W-cycle (one cycle per
      // iteration; with it the coarse levels keep their pre-smoothing).
      MultigridOptions gcr = def;
      gcr.krylov = MultigridOptions::Krylov::Gcr;
      reg("multigrid_gcr" + t, [spec, threads, gcr, t](benchmark::State& st) {
        run_multigrid(st, spec, threads, gcr, "multigrid_gcr" + t);
      });
    }
    for (int threads : {1, 2})
      reg("multigrid_setup/" + std::to_string(threads),
          [spec, threads](benchmark::State& st) { run_setup(st, spec, threads); });
    reg("multigrid_hook_gaps/2", [spec](benchmark::State& st) { run_hook_gaps(st, spec, 2); });
    // The default with one pre-smoothing step on the coarse levels too (the default before
    // 2026-12-24: the W-cycle's coarse visits then smooth twice and form a residual).
    MultigridOptions coarse_pre = def;
    coarse_pre.coarse_pre_sweeps = 1;
    reg("multigrid_coarse_pre/1", [spec, coarse_pre](benchmark::State& st) {
      run_multigrid(st, spec, 1, coarse_pre, "multigrid_coarse_pre/1");
    });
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
#ifdef ISOPARAM_BENCH_HYPRE
      for (const bool gmres : {false, true}) {
        const std::string k = gmres ? "hypre_gmres" : "hypre_bicgstab";
        reg(k + "/1", [spec, gmres](benchmark::State& st) { run_hypre(st, spec, gmres); });
        benchmark::RegisterBenchmark((spec.name + "/" + k + "/2").c_str(),
                                     [spec, gmres](benchmark::State& st) { run_hypre_ranks(st, spec, gmres, 2); })
            ->Unit(benchmark::kMillisecond)
            ->Iterations(1)
            ->Repetitions(reps)
            ->UseManualTime();
      }
#endif
      reg("bicgstab_ilut/1", [spec](benchmark::State& st) { run_ilut(st, spec); });
    }
    if (spec.approx_unknowns < 2e4) reg("sweep/1", [spec](benchmark::State& st) { run_sweep(st, spec); });
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  print_table();
#ifdef ISOPARAM_BENCH_HYPRE
  MPI_Finalize();
#endif
  return 0;
}
