// The whole flatten() (extract -> topology -> select -> parameterize -> quality) on
// procedural disks (never materialized) at about 1e5, 1e6 and 1e7 vertices, at 1 and 2
// threads, with every stage's seconds as counters, vertices/s, and peak memory per vertex;
// then the mesh writers on the 1e6 relief's result.
//
// Fields:
//  - relief_N: a height field x = h(y, z) over a slab 16 voxels thick, h a sum of sines
//    of fixed wavelengths in voxels (48, 64, 100) and amplitude 3 voxels, so the local
//    geometry is the same at every size (the lattice grows in y and z only). One disk: it
//    leaves the slab through its four side faces. Cheap to evaluate (a multiply-add per
//    point from tables of sines), so the extraction measures marching cubes, not the field.
//  - example1_n: the paper's Example 1 on an n^3 lattice (its Lipschitz bound skips the
//    empty bricks).
// Timing: one flatten() per repetition in this process (the allocator's pages from the
// previous repetitions are reused, so later repetitions touch less fresh memory; the
// table keeps the fastest of --reps). Peak memory: peak/<case> runs flatten() in a fresh
// child process of this program (2 threads) and reports its ru_maxrss after the call minus
// before it (the field and the program's own pages), over the disk's vertices.
//   ./build/bench/flatten_bench                                # 1e5 and 1e6 (~2-3 min)
//   ./build/bench/flatten_bench --benchmark_filter=1e7         # opt-in: the 1e7 cases
//   ./build/bench/flatten_bench --benchmark_filter='relief_1e6/' # one case
//   ./build/bench/flatten_bench --benchmark_filter='^alphas/'    # three alphas, prepared or not
//   ./build/bench/flatten_bench --benchmark_filter='^cgal/'      # CGAL's fixed-border peer
// CGAL (libcgal-dev, optional): cgal/<case>/<solver> parameterizes flatten()'s disk with
// CGAL's mean-value coordinates, its border on the unit circle by arc length (CGAL 5.5's
// Surface_mesh_parameterization; solver: its default BiCGSTAB + IncompleteLUT, or SparseLU),
// and isoparam's parameterize() the same disk at alpha = 1 (chord length: the same border)
// on 1 and 2 threads, in the same process. Different interior weights (mean value against
// the 4*-network's), the same task: a convex-combination map of the disk onto the circle.
// The 1e6 cases (a minute or more for CGAL) only when the filter names them.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <tbb/task_arena.h>
#include <unistd.h>

#include <charconv>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "isoparam/flatten.hpp"
#include "isoparam/quality.hpp"
#include "isoparam/mesh_io.hpp"
#include "isoparam/network.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/system.hpp"
#include "mesh/number_text.hpp"
#ifdef ISOPARAM_BENCH_CGAL
#include "cgal_peer.hpp"
#endif

namespace {

using namespace isoparam;

// relief_N: the slab 16 x n x n with F = h(j, k) - i, h(j, k) = 8 + 3 (sin(2 pi j/48)
// cos(2 pi k/64) + 0.5 sin(2 pi (j + k)/100)); |grad h| < 0.9, so the surface is a graph
// over (j, k) within 4.5 voxels of the slab's middle plane, and every brick crosses it.
// Evaluated per box from three tables of sines (O(n) memory), never stored per point.
class Relief final : public ScalarField {
 public:
  explicit Relief(std::int64_t n) {
    lat_.dims = {16, n, n};
    constexpr double w1 = 2 * std::numbers::pi / 48, w2 = 2 * std::numbers::pi / 64,
                     w3 = 2 * std::numbers::pi / 100;
    s1_.resize(static_cast<std::size_t>(n));
    c2_.resize(static_cast<std::size_t>(n));
    s3_.resize(static_cast<std::size_t>(2 * n));
    for (std::int64_t j = 0; j < n; ++j) {
      s1_[static_cast<std::size_t>(j)] = std::sin(w1 * static_cast<double>(j));
      c2_[static_cast<std::size_t>(j)] = std::cos(w2 * static_cast<double>(j));
    }
    for (std::int64_t m = 0; m < 2 * n; ++m) s3_[static_cast<std::size_t>(m)] = 0.5 * std::sin(w3 * static_cast<double>(m));
  }
  const Lattice& lattice() const override { return lat_; }
  void sample(const Box& box, std::span<float> out) const override {
    std::size_t o = 0;
    for (std::int64_t k = box.lo[2]; k < box.hi[2]; ++k)
      for (std::int64_t j = box.lo[1]; j < box.hi[1]; ++j) {
        const auto uj = static_cast<std::size_t>(j), uk = static_cast<std::size_t>(k);
        const double h = 8.0 + 3.0 * (s1_[uj] * c2_[uk] + s3_[uj + uk]);
        for (std::int64_t i = box.lo[0]; i < box.hi[0]; ++i) out[o++] = static_cast<float>(h - static_cast<double>(i));
      }
  }
  std::optional<ValueRange> range() const override { return ValueRange{3.5 - 15.0, 12.5}; }
  std::string describe() const override {
    return "relief 16x" + std::to_string(lat_.dims[1]) + "x" + std::to_string(lat_.dims[2]);
  }

 private:
  Lattice lat_;
  std::vector<double> s1_, c2_, s3_;
};

std::unique_ptr<ScalarField> relief(std::int64_t n) { return std::make_unique<Relief>(n); }

struct CaseSpec {
  std::string name;
  std::function<std::unique_ptr<ScalarField>()> make;
  double iso = 0.0;
};

std::vector<CaseSpec> all_cases() {
  // relief n: about 1.3 n^2 vertices; example1 n: about 1.95 n^2.
  return {{"relief_1e5", [] { return relief(278); }},
          {"relief_1e6", [] { return relief(878); }},
          {"relief_1e7", [] { return relief(2775); }},
          {"example1_1e5", [] { return synthetic::example1(228); }, synthetic::example1_iso},
          {"example1_1e6", [] { return synthetic::example1(720); }, synthetic::example1_iso},
          {"example1_1e7", [] { return synthetic::example1(2280); }, synthetic::example1_iso}};
}

FlattenOptions options_for(const CaseSpec& spec) {
  FlattenOptions o;
  o.iso = spec.iso;
  return o;
}

// CPU seconds of the calling thread: with one thread an arena runs everything on it, so
// this is a stage's own work whatever else the machine runs (with two, only a part).
double thread_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_THREAD, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

long max_rss_kib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss;
}

struct Row {
  double vertices = 0, seconds = 0;
  FlattenTimings t;
  SolveReport solve;
};
std::map<std::string, Row>& rows() {  // "case/threads" -> fastest repetition
  static std::map<std::string, Row> r;
  return r;
}
std::map<std::string, double>& peaks() {  // case -> peak bytes per vertex
  static std::map<std::string, double> p;
  return p;
}

void put_counters(benchmark::State& st, const FlattenResult& r, double seconds) {
  const double nv = static_cast<double>(r.surface.mesh.num_vertices());
  const FlattenTimings& t = r.timings;
  st.counters["vertices"] = nv;
  st.counters["unknowns"] = static_cast<double>(r.unknowns);
  st.counters["extract_s"] = t.extract;
  st.counters["topology_s"] = t.topology;
  st.counters["select_s"] = t.select;
  st.counters["parameterize_s"] = t.parameterize;
  st.counters["solve_setup_s"] = r.solve.setup_seconds;
  st.counters["solve_s"] = r.solve.solve_seconds;
  st.counters["param_other_s"] = t.parameterize - r.solve.setup_seconds - r.solve.solve_seconds;
  st.counters["quality_s"] = t.quality;
  st.counters["total_s"] = t.total;
  st.counters["outside_solve_s"] = t.total - r.solve.setup_seconds - r.solve.solve_seconds;
  st.counters["iterations"] = static_cast<double>(r.solve.iterations);
  st.counters["flipped"] = static_cast<double>(r.quality.flipped);
  st.counters["vertices_per_s"] = nv / seconds;
}

void run_flatten(benchmark::State& st, const CaseSpec& spec, int threads) {
  const auto field = spec.make();
  const FlattenOptions opt = options_for(spec);
  tbb::task_arena arena(threads);
  for (auto _ : st) {
    const auto t0 = std::chrono::steady_clock::now();
    FlattenResult r;
    try {
      arena.execute([&] { r = flatten(*field, opt); });
    } catch (const std::exception& e) {
      st.SkipWithError(e.what());
      break;
    }
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    st.SetIterationTime(s);
    put_counters(st, r, s);
    Row row{static_cast<double>(r.surface.mesh.num_vertices()), s, r.timings, r.solve};
    const std::string key = spec.name + "/" + std::to_string(threads);
    auto it = rows().find(key);
    if (it == rows().end() || s < it->second.seconds) rows()[key] = row;
  }
}

// The child's side of peak/<case>: one flatten() on 2 threads, then one line on stdout.
int peak_child(const std::string& name, int threads) {
  for (const CaseSpec& spec : all_cases()) {
    if (spec.name != name) continue;
    const auto field = spec.make();
    const long before = max_rss_kib();
    tbb::task_arena arena(threads);
    FlattenResult r;
    arena.execute([&] { r = flatten(*field, options_for(spec)); });
    const long after = max_rss_kib();
    std::printf("%ld %ld %zu %.6f\n", before, after, r.surface.mesh.num_vertices(), r.timings.total);
    return 0;
  }
  std::fprintf(stderr, "flatten_bench: no case %s\n", name.c_str());
  return 2;
}

std::string self_exe;

void run_peak(benchmark::State& st, const CaseSpec& spec, int threads) {
  for (auto _ : st) {
    const std::string cmd = self_exe + " --peak_child=" + spec.name + " --threads=" + std::to_string(threads);
    std::FILE* p = popen(cmd.c_str(), "r");
    long before = 0, after = 0;
    std::size_t nv = 0;
    double total = 0;
    const int got = p ? std::fscanf(p, "%ld %ld %zu %lf", &before, &after, &nv, &total) : 0;
    const int status = p ? pclose(p) : -1;
    if (got != 4 || status != 0 || nv == 0) {
      st.SkipWithError(("child failed: " + cmd).c_str());
      break;
    }
    st.SetIterationTime(total);
    const double bpv = 1024.0 * static_cast<double>(after - before) / static_cast<double>(nv);
    st.counters["vertices"] = static_cast<double>(nv);
    st.counters["peak_bytes_per_vertex"] = bpv;
    st.counters["process_peak_MiB"] = static_cast<double>(after) / 1024.0;
    st.counters["total_s"] = total;
    peaks()[spec.name] = bpv;
  }
}

// flatten()'s chain one public stage at a time (what parameterize() does inside), calling
// lap(name) after each stage. validate: also the full Theorem 2 check, validate_network,
// after check_network (for comparison; not part of the chain). solved: the uv of a solve
// made before, which quality then reads, and the solve is not run (outside/); null: the
// solve runs here (stages/).
template <class Lap>
void stage_chain(const ScalarField& field, const FlattenOptions& opt, Lap&& lap, bool validate,
                 const std::vector<Vec2>* solved) {
  const IsoSurface s = extract_isosurface(field, opt.iso, opt.mc);
  lap("extract");
  const Topology topo = analyze_topology(s.mesh);
  lap("topology");
  const FourStarNetwork net = build_network(s);
  lap("network");
  const NetworkReport check = check_network(net, s, topo.boundary_loops.at(0));
  lap("check_network");
  if (validate) {
    benchmark::DoNotOptimize(validate_network(net, s).network_edges);
    lap("validate_network");
  }
  const BoundaryMap b = map_boundary(s.mesh, topo.boundary_loops.at(0), opt.param.alpha, opt.param.boundary);
  lap("boundary");
  const ConvexSystem sys = assemble_system(s, net, b, opt.param.alpha);
  lap("assemble");
  std::vector<Vec2> x(sys.unknowns(), Vec2{0, 0});
  std::int64_t iterations = 0;
  if (!solved) {
    iterations = solve_system(sys, net, opt.param.solver, x, solve_control(opt.param)).iterations;
    lap("solve");
  }
  const std::vector<Vec2> uv = compose_uv(sys, x);
  lap("compose_uv");
  const QualityReport q = quality(s.mesh, solved ? *solved : uv, opt.quality);
  lap("quality");
  benchmark::DoNotOptimize(q.flipped + check.network_edges + iterations);
}

// stages/<case>: flatten()'s chain called one public stage at a time (what parameterize()
// does inside, each timed on its own), for the profile of where the time outside the
// solve goes: counters <stage>_s, and at one thread cpu_<stage>_s (the thread's CPU
// seconds, steadier than wall time on a shared machine). validate_network_s: the full Theorem 2 check that
// parameterize() ran before check_network, for comparison (not part of the chain).
void run_stages(benchmark::State& st, const CaseSpec& spec, int threads) {
  const auto field = spec.make();
  const FlattenOptions opt = options_for(spec);
  tbb::task_arena arena(threads);
  std::vector<std::pair<std::string, double>> times, cpu;
  for (auto _ : st) {
    times.clear();
    cpu.clear();
    auto t0 = std::chrono::steady_clock::now();
    double c0 = thread_cpu_seconds();
    auto lap = [&](const char* name) {
      const auto t1 = std::chrono::steady_clock::now();
      const double c1 = thread_cpu_seconds();
      times.emplace_back(name, std::chrono::duration<double>(t1 - t0).count());
      cpu.emplace_back(name, c1 - c0);
      t0 = t1;
      c0 = c1;
    };
    arena.execute([&] { stage_chain(*field, opt, lap, /*validate=*/true, nullptr); });
    double total = 0;
    for (const auto& [name, sec] : times)
      if (name != "validate_network") total += sec;
    st.SetIterationTime(total);
  }
  for (const auto& [name, sec] : times) st.counters[name + "_s"] = sec;
  if (threads == 1)
    for (const auto& [name, sec] : cpu) st.counters["cpu_" + name + "_s"] = sec;
}

// outside/<case>: the stages of flatten() other than the solve, each run five times in
// rounds (extract, topology, network, its check, boundary map, assembly, uv, quality on the
// solved uv), the best round's seconds per stage as <stage>_s and their sum outside_s, and
// at one thread the calling thread's best CPU seconds (cpu_<stage>_s). The best of five is
// what a loaded machine lets through of each stage's own time; the solve, run once for the
// uv that quality reads, is not counted.
void run_outside(benchmark::State& st, const CaseSpec& spec, int threads) {
  const auto field = spec.make();
  const FlattenOptions opt = options_for(spec);
  tbb::task_arena arena(threads);
  std::map<std::string, double> best, best_cpu;
  std::vector<std::string> names;
  for (auto _ : st) {
    std::vector<Vec2> uv;
    arena.execute([&] {
      const IsoSurface s0 = extract_isosurface(*field, opt.iso, opt.mc);
      const Topology topo = analyze_topology(s0.mesh);
      const FourStarNetwork net = build_network(s0);
      const BoundaryMap b = map_boundary(s0.mesh, topo.boundary_loops.at(0), opt.param.alpha, opt.param.boundary);
      const ConvexSystem sys = assemble_system(s0, net, b, opt.param.alpha);
      std::vector<Vec2> x(sys.unknowns(), Vec2{0, 0});
      solve_system(sys, net, opt.param.solver, x, solve_control(opt.param));
      uv = compose_uv(sys, x);
    });
    double total = 0;
    for (int round = 0; round < 5; ++round) {
      auto t0 = std::chrono::steady_clock::now();
      double c0 = thread_cpu_seconds();
      auto lap = [&](const char* name) {
        const auto t1 = std::chrono::steady_clock::now();
        const double c1 = thread_cpu_seconds();
        const double w = std::chrono::duration<double>(t1 - t0).count(), c = c1 - c0;
        if (!best.count(name)) {
          names.emplace_back(name);
          best[name] = w;
          best_cpu[name] = c;
        }
        best[name] = std::min(best[name], w);
        best_cpu[name] = std::min(best_cpu[name], c);
        t0 = std::chrono::steady_clock::now();
        c0 = thread_cpu_seconds();
      };
      arena.execute([&] { stage_chain(*field, opt, lap, /*validate=*/false, &uv); });
    }
    for (const auto& n : names) total += best[n];
    st.SetIterationTime(total);
    st.counters["outside_s"] = total;
  }
  for (const auto& n : names) {
    st.counters[n + "_s"] = best[n];
    if (threads == 1) st.counters["cpu_" + n + "_s"] = best_cpu[n];
  }
}

// Several alphas on one surface (the alpha search, a server answering requests on one
// disk): parameterize() once per alpha against a PreparedSurface made once (its disk check
// and 4*-network) and then parameterize(alpha) per alpha. The same uv bits (tested); the
// counters are the wall seconds of each way over the alphas 0, 0.5 and 1, the preparation's
// share, and with one thread the calling thread's CPU seconds (steadier on a loaded
// machine).
void run_alphas(benchmark::State& st, const CaseSpec& spec, int threads) {
  const auto field = spec.make();
  const FlattenOptions opt = options_for(spec);
  tbb::task_arena arena(threads);
  const double alphas[] = {0.0, 0.5, 1.0};
  double one_shot = 0, prepared = 0, prepare = 0, cpu_one_shot = 0, cpu_prepared = 0;
  for (auto _ : st) {
    arena.execute([&] {
      const FlattenResult r = flatten(*field, opt);  // the disk, as flatten() selects it
      using clock = std::chrono::steady_clock;
      auto t0 = clock::now();
      double c0 = thread_cpu_seconds();
      for (const double a : alphas) {
        ParamOptions p = opt.param;
        p.alpha = a;
        benchmark::DoNotOptimize(parameterize(r.surface, p).uv.data());
      }
      one_shot = std::chrono::duration<double>(clock::now() - t0).count();
      cpu_one_shot = thread_cpu_seconds() - c0;
      t0 = clock::now();
      c0 = thread_cpu_seconds();
      const PreparedSurface prep(r.surface, opt.param);
      prepare = std::chrono::duration<double>(clock::now() - t0).count();
      for (const double a : alphas) {
        ParamOptions p = opt.param;
        p.alpha = a;
        benchmark::DoNotOptimize(prep.parameterize(p).uv.data());
      }
      prepared = std::chrono::duration<double>(clock::now() - t0).count();
      cpu_prepared = thread_cpu_seconds() - c0;
      st.counters["vertices"] = static_cast<double>(r.surface.mesh.num_vertices());
      st.counters["prepared_MB"] = static_cast<double>(prep.bytes()) / 1e6;
    });
    st.SetIterationTime(prepared);
  }
  st.counters["one_shot_s"] = one_shot;
  st.counters["prepared_s"] = prepared;
  st.counters["prepare_s"] = prepare;
  st.counters["speedup"] = prepared > 0 ? one_shot / prepared : 0.0;
  if (threads == 1) {
    st.counters["cpu_one_shot_s"] = cpu_one_shot;
    st.counters["cpu_prepared_s"] = cpu_prepared;
    st.counters["cpu_speedup"] = cpu_prepared > 0 ? cpu_one_shot / cpu_prepared : 0.0;
  }
}

// The writers on the 1e6 relief's flattened disk: OBJ with vt, binary and ascii PLY with
// tags and uv, into the system's temporary folder (removed after).
struct WriteCase {
  FlattenResult r;
};
const WriteCase& write_case() {
  static std::unique_ptr<WriteCase> c;
  if (!c) {
    c = std::make_unique<WriteCase>();
    const auto field = relief(878);
    c->r = flatten(*field, FlattenOptions{});
  }
  return *c;
}

void run_write(benchmark::State& st, const std::string& format, int threads) {
  const WriteCase& c = write_case();
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("flatten_bench_" + std::to_string(getpid()) + (format == "obj" ? ".obj" : ".ply")))
                               .string();
  MeshWriteOptions o;
  o.uv = c.r.uv;
  o.tags = c.r.surface.tags;
  o.binary = format == "ply_binary";
  tbb::task_arena arena(threads);
  // The process's user and system CPU seconds of the write (the copy into the page cache
  // is system time); with two threads they include TBB's workers spinning after.
  const auto process_cpu = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return std::pair{static_cast<double>(u.ru_utime.tv_sec) + 1e-6 * static_cast<double>(u.ru_utime.tv_usec),
                     static_cast<double>(u.ru_stime.tv_sec) + 1e-6 * static_cast<double>(u.ru_stime.tv_usec)};
  };
  double cpu_user = 0, cpu_sys = 0;
  for (auto _ : st) {
    const auto c0 = process_cpu();
    const auto t0 = std::chrono::steady_clock::now();
    arena.execute([&] {
      if (format == "obj")
        write_obj(c.r.surface.mesh, path, o);
      else
        write_ply(c.r.surface.mesh, path, o);
    });
    st.SetIterationTime(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    const auto c1 = process_cpu();
    cpu_user += c1.first - c0.first;
    cpu_sys += c1.second - c0.second;
  }
  st.counters["cpu_user_s"] = benchmark::Counter(cpu_user, benchmark::Counter::kAvgIterations);
  st.counters["cpu_sys_s"] = benchmark::Counter(cpu_sys, benchmark::Counter::kAvgIterations);
  const double bytes = static_cast<double>(std::filesystem::file_size(path));
  std::filesystem::remove(path);
  st.counters["MB"] = bytes / 1e6;
  st.counters["bytes_per_s"] = benchmark::Counter(bytes, benchmark::Counter::kIsIterationInvariantRate);
  st.counters["vertices_per_s"] = benchmark::Counter(static_cast<double>(c.r.surface.mesh.num_vertices()),
                                                     benchmark::Counter::kIsIterationInvariantRate);
}

// The writers' number formatting alone, one thread, on the same disk's numbers: its
// positions and uv (5 doubles a vertex) or its triangles' indices + 1 (3 a triangle), each
// followed by a space, into a 1 MB buffer written over and over (as write_items' pieces).
void run_format(benchmark::State& st, const std::string& what, bool ours) {
  const WriteCase& c = write_case();
  const auto& mesh = c.r.surface.mesh;
  std::vector<char> buf(std::size_t{1} << 20);
  char* const limit = buf.data() + buf.size() - 64;
  std::size_t numbers = 0, bytes = 0;
  for (auto _ : st) {
    char* p = buf.data();
    numbers = bytes = 0;
    auto put = [&](auto x) {
      if (p > limit) {
        bytes += static_cast<std::size_t>(p - buf.data());
        p = buf.data();
      }
      if constexpr (std::is_same_v<decltype(x), double>)
        p = ours ? isoparam::detail::put_double(p, x) : std::to_chars(p, p + 32, x).ptr;
      else
        p = ours ? isoparam::detail::put_uint(p, x) : std::to_chars(p, p + 16, x).ptr;
      *p++ = ' ';
      ++numbers;
    };
    if (what == "doubles") {
      for (const auto& v : mesh.positions)
        for (int a = 0; a < 3; ++a) put(v[a]);
      for (const auto& t : c.r.uv)
        for (int a = 0; a < 2; ++a) put(t[a]);
    } else if (what == "doubles8") {  // the same doubles in runs of 64 (DoubleRun), as the writers
      isoparam::detail::DoubleRun run;
      for (const auto& [x, count] : {std::pair{mesh.positions.data()->data(), 3 * mesh.positions.size()},
                                     std::pair{c.r.uv.data()->data(), 2 * c.r.uv.size()}})
        for (std::size_t i = 0; i < count; i += isoparam::detail::DoubleRun::kMax) {
          const std::size_t m = std::min(isoparam::detail::DoubleRun::kMax, count - i);
          run.fill(x + i, m);
          if (p > limit - 32 * m) {
            bytes += static_cast<std::size_t>(p - buf.data());
            p = buf.data();
          }
          for (std::size_t j = 0; j < m; ++j) {
            p = run.put(p, x[i + j]);
            *p++ = ' ';
          }
          numbers += m;
        }
    } else {
      for (const auto& t : mesh.triangles)
        for (int a = 0; a < 3; ++a) put(static_cast<std::uint32_t>(t[a] + 1));
    }
    bytes += static_cast<std::size_t>(p - buf.data());
    benchmark::DoNotOptimize(buf.data());
  }
  st.counters["ns_per_number"] =
      benchmark::Counter(static_cast<double>(numbers) * 1e-9,
                         benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
  st.counters["MB"] = static_cast<double>(bytes) / 1e6;
}

#ifdef ISOPARAM_BENCH_CGAL
void run_cgal(benchmark::State& st, const CaseSpec& spec, bench::CgalSolver solver) {
  const auto field = spec.make();
  const FlattenOptions opt = options_for(spec);
  FlattenResult r;
  {
    tbb::task_arena arena(2);
    arena.execute([&] { r = flatten(*field, opt); });  // the disk flatten() selects
  }
  ParamOptions p = opt.param;
  p.alpha = 1.0;  // chord length, as CGAL's arc-length border
  // CPU: CGAL runs on the calling thread, and so does a one-thread arena.
  double ours[3] = {0, 0, 0}, ours_cpu = 0, cgal_cpu = 0;
  std::uint64_t ours_flipped = 0;
  for (int threads : {1, 2}) {
    tbb::task_arena arena(threads);
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = thread_cpu_seconds();
    Parameterization pr;
    arena.execute([&] { pr = parameterize(r.surface, p); });
    ours[threads] = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (threads == 1) {
      ours_cpu = thread_cpu_seconds() - c0;
      ours_flipped = quality(r.surface.mesh, pr.uv, opt.quality).flipped;
    }
  }
  bench::CgalRun c;
  for (auto _ : st) {
    const double c0 = thread_cpu_seconds();
    c = bench::cgal_mean_value(r.surface.mesh, solver);
    cgal_cpu = thread_cpu_seconds() - c0 - c.convert_seconds;  // the conversion is not counted
    if (!c.ok) {
      st.SkipWithError(("CGAL: " + c.status).c_str());
      return;
    }
    st.SetIterationTime(c.seconds);
  }
  const QualityReport q = quality(r.surface.mesh, c.uv, opt.quality);
  st.counters["vertices"] = static_cast<double>(r.surface.mesh.num_vertices());
  st.counters["cgal_s"] = c.seconds;
  st.counters["cgal_convert_s"] = c.convert_seconds;
  st.counters["cgal_flipped"] = static_cast<double>(q.flipped);
  st.counters["isoparam_1t_s"] = ours[1];
  st.counters["isoparam_2t_s"] = ours[2];
  st.counters["isoparam_flipped"] = static_cast<double>(ours_flipped);
  st.counters["cgal_over_isoparam_1t"] = c.seconds / ours[1];
  st.counters["cgal_over_isoparam_2t"] = c.seconds / ours[2];
  st.counters["cpu_cgal_s"] = cgal_cpu;
  st.counters["cpu_isoparam_1t_s"] = ours_cpu;
  st.counters["cpu_cgal_over_isoparam_1t"] = cgal_cpu / ours_cpu;
}
#endif

void print_table() {
  if (rows().empty()) return;
  std::printf(
      "\n| case | threads | vertices | extract | topology | select | parameterize (solve) | quality | total | "
      "outside the solve | Mvertices/s | peak B/vertex |\n|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const auto& [key, r] : rows()) {
    const std::string name = key.substr(0, key.find('/'));
    const double solve = r.solve.setup_seconds + r.solve.solve_seconds;
    char peak[32] = "-";
    if (auto it = peaks().find(name); it != peaks().end()) std::snprintf(peak, sizeof peak, "%.0f", it->second);
    std::printf("| %s | %s | %.0f | %.3f | %.3f | %.3f | %.3f (%.3f) | %.3f | %.3f | %.3f | %.2f | %s |\n", name.c_str(),
                key.substr(key.find('/') + 1).c_str(), r.vertices, r.t.extract, r.t.topology, r.t.select,
                r.t.parameterize, solve, r.t.quality, r.t.total, r.t.total - solve, r.vertices / r.seconds / 1e6,
                peak);
  }
}

}  // namespace

int main(int argc, char** argv) {
  int reps = 2;
  std::string child;
  int child_threads = 2;
  int kept = 1;
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--reps=", 7) == 0) {
      reps = std::atoi(argv[i] + 7);
      if (reps < 1 || reps > 100) {
        std::fprintf(stderr, "--reps must be in 1..100, got %s\n", argv[i] + 7);
        return 2;
      }
    } else if (std::strncmp(argv[i], "--peak_child=", 13) == 0) {
      child = argv[i] + 13;
    } else if (std::strncmp(argv[i], "--threads=", 10) == 0) {
      child_threads = std::atoi(argv[i] + 10);
    } else {
      argv[kept++] = argv[i];
    }
  }
  argc = kept;
  if (!child.empty()) return peak_child(child, child_threads);
  self_exe = std::filesystem::read_symlink("/proc/self/exe").string();

  bool filtered = false;
  for (int i = 1; i < argc; ++i)
    if (std::strncmp(argv[i], "--benchmark_filter=", 19) == 0 && std::strstr(argv[i], "1e7")) filtered = true;
  for (const CaseSpec& spec : all_cases()) {
    // The 1e7 cases (~10-20 s and ~4-8 GB each) only when the filter names them.
    if (spec.name.find("1e7") != std::string::npos && !filtered) continue;
    for (int threads : {1, 2})
      benchmark::RegisterBenchmark((spec.name + "/threads:" + std::to_string(threads)).c_str(),
                                   [spec, threads](benchmark::State& st) { run_flatten(st, spec, threads); })
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1)
          ->Repetitions(reps)
          ->UseManualTime();
    for (int threads : {1, 2})
      benchmark::RegisterBenchmark(("stages/" + spec.name + "/threads:" + std::to_string(threads)).c_str(),
                                   [spec, threads](benchmark::State& st) { run_stages(st, spec, threads); })
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1)
          ->UseManualTime();
    for (int threads : {1, 2})
      benchmark::RegisterBenchmark(("outside/" + spec.name + "/threads:" + std::to_string(threads)).c_str(),
                                   [spec, threads](benchmark::State& st) { run_outside(st, spec, threads); })
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1)
          ->UseManualTime();
    if (spec.name.find("1e7") == std::string::npos)
      for (int threads : {1, 2})
        benchmark::RegisterBenchmark(("alphas/" + spec.name + "/threads:" + std::to_string(threads)).c_str(),
                                     [spec, threads](benchmark::State& st) { run_alphas(st, spec, threads); })
            ->Unit(benchmark::kMillisecond)
            ->Iterations(1)
            ->UseManualTime();
    benchmark::RegisterBenchmark(("peak/" + spec.name + "/threads:2").c_str(),
                                 [spec](benchmark::State& st) { run_peak(st, spec, 2); })
        ->Unit(benchmark::kMillisecond)
        ->Iterations(1)
        ->UseManualTime();
  }
#ifdef ISOPARAM_BENCH_CGAL
  bool cgal_1e6 = false;
  for (int i = 1; i < argc; ++i)
    if (std::strncmp(argv[i], "--benchmark_filter=", 19) == 0 && std::strstr(argv[i], "cgal") &&
        std::strstr(argv[i], "1e6"))
      cgal_1e6 = true;
  for (const CaseSpec& spec : all_cases()) {
    if (spec.name.find("1e7") != std::string::npos) continue;
    if (spec.name.find("1e6") != std::string::npos && !cgal_1e6) continue;
    for (const auto& [label, solver] : {std::pair{"bicgstab_ilut", bench::CgalSolver::BicgstabIlut},
                                        std::pair{"sparse_lu", bench::CgalSolver::SparseLu}})
      benchmark::RegisterBenchmark(("cgal/" + spec.name + "/" + label).c_str(),
                                   [spec, solver](benchmark::State& st) { run_cgal(st, spec, solver); })
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1)
          ->UseManualTime();
  }
#else
  std::fprintf(stderr, "flatten_bench: built without CGAL (libcgal-dev): no cgal/ peer\n");
#endif
  for (const char* f : {"obj", "ply_binary", "ply_ascii"})
    for (int threads : {1, 2})
      benchmark::RegisterBenchmark(("write/" + std::string(f) + "/relief_1e6/threads:" + std::to_string(threads)).c_str(),
                                   [f = std::string(f), threads](benchmark::State& st) { run_write(st, f, threads); })
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1)
          ->Repetitions(reps)
          ->UseManualTime();
  for (const char* what : {"doubles", "doubles8", "indices"})
    for (const bool ours : {false, true})
      if (ours || std::strcmp(what, "doubles8") != 0)
      benchmark::RegisterBenchmark(
          ("format/" + std::string(what) + "/" + (ours ? "put" : "to_chars") + "/relief_1e6").c_str(),
          [what = std::string(what), ours](benchmark::State& st) { run_format(st, what, ours); })
          ->Unit(benchmark::kMillisecond)
          ->Iterations(1)
          ->Repetitions(reps);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  print_table();
  return 0;
}
