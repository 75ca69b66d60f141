// Resampling and distance throughput on a surface of about one million triangles: the upper
// hemisphere (radius 1) meshed in 400 rings of 1256 vertices, with the known map uv = (x, y)
// onto the unit disk (a polar, strongly non-uniform uv triangulation). The first argument of
// every benchmark is the thread count (a tbb::task_arena of that size).
//
//  - BM_Resample: resample() on an n x n grid over [-1, 1]^2 (index build and queries; the
//    output arrays are allocated per call, so the figure includes their first touch).
//    Counter: grid points per second.
//  - BM_TreeBuild: TriangleTree over the surface (triangles per second).
//  - BM_DistanceQueries: nearest-triangle queries for 10^6 points near the surface (offset
//    along the normal by up to 2% of the radius, fixed seed); the tree is built outside the
//    timed loop. Counter: queries per second.
//  - BM_SurfaceDistance: the symmetric Hausdorff / RMS distance of a 500 x 500 grid mesh to
//    the surface (two trees, samples at vertices and 4 per triangle).
#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include "isoparam/distance.hpp"
#include "isoparam/resample.hpp"

namespace {

using namespace isoparam;

struct Surface {
  TriMesh mesh;
  std::vector<Vec2> uv;
};

Surface make_hemisphere(std::uint32_t rings, std::uint32_t segments) {
  Surface s;
  s.mesh.positions.reserve(1 + static_cast<std::size_t>(rings) * segments);
  s.mesh.positions.push_back({0.0, 0.0, 1.0});
  s.uv.push_back({0.0, 0.0});
  for (std::uint32_t k = 1; k <= rings; ++k) {
    const double phi = 0.5 * std::numbers::pi * k / rings;
    const double r = k == rings ? 1.0 : std::sin(phi), z = k == rings ? 0.0 : std::cos(phi);
    for (std::uint32_t j = 0; j < segments; ++j) {
      const double t = 2.0 * std::numbers::pi * j / segments;
      s.mesh.positions.push_back({r * std::cos(t), r * std::sin(t), z});
      s.uv.push_back({r * std::cos(t), r * std::sin(t)});
    }
  }
  const auto id = [&](std::uint32_t k, std::uint32_t j) {
    return 1 + (k - 1) * segments + j % segments;
  };
  for (std::uint32_t j = 0; j < segments; ++j)
    s.mesh.triangles.push_back({0, id(1, j), id(1, j + 1)});
  for (std::uint32_t k = 1; k < rings; ++k)
    for (std::uint32_t j = 0; j < segments; ++j) {
      s.mesh.triangles.push_back({id(k, j), id(k + 1, j), id(k + 1, j + 1)});
      s.mesh.triangles.push_back({id(k, j), id(k + 1, j + 1), id(k, j + 1)});
    }
  return s;
}

const Surface& surface() {
  static const Surface s = make_hemisphere(400, 1256);  // 1,003,544 triangles
  return s;
}

const std::vector<Vec3>& query_points() {
  static const std::vector<Vec3> pts = [] {
    std::mt19937_64 rng(12345);
    std::uniform_real_distribution<double> U(0.0, 1.0);
    std::vector<Vec3> p(1'000'000);
    for (Vec3& q : p) {
      // Uniform on the upper hemisphere, pushed off the surface by up to +-2%.
      const double z = U(rng), t = 2.0 * std::numbers::pi * U(rng), r = std::sqrt(1.0 - z * z);
      const double s = 1.0 + 0.04 * (U(rng) - 0.5);
      q = {s * r * std::cos(t), s * r * std::sin(t), s * z};
    }
    return p;
  }();
  return pts;
}

void BM_Resample(benchmark::State& state) {
  const Surface& s = surface();
  const int threads = static_cast<int>(state.range(0));
  ResampleOptions opt;
  opt.rows = opt.cols = static_cast<std::uint32_t>(state.range(1));
  opt.domain = GridDomain::UnitDisk;
  tbb::task_arena arena(threads);
  double index_s = 0.0, query_s = 0.0;
  for (auto _ : state) {
    ResampledGrid g;
    arena.execute([&] { g = resample(s.mesh, s.uv, opt); });
    benchmark::DoNotOptimize(g.inside_count);
    index_s += g.stats.index_seconds;
    query_s += g.stats.query_seconds;
  }
  const double points = static_cast<double>(opt.rows) * opt.cols;
  state.counters["points/s"] =
      benchmark::Counter(points, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["index_s"] = index_s / static_cast<double>(state.iterations());
  state.counters["query_s"] = query_s / static_cast<double>(state.iterations());
  state.counters["triangles"] = static_cast<double>(s.mesh.num_triangles());
}
BENCHMARK(BM_Resample)->ArgsProduct({{1, 2}, {1000}})->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_TreeBuild(benchmark::State& state) {
  const Surface& s = surface();
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    arena.execute([&] {
      const TriangleTree tree(s.mesh);
      benchmark::DoNotOptimize(tree.nodes());
    });
  }
  state.counters["triangles/s"] = benchmark::Counter(static_cast<double>(s.mesh.num_triangles()),
                                                     benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_TreeBuild)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_DistanceQueries(benchmark::State& state) {
  const Surface& s = surface();
  const std::vector<Vec3>& pts = query_points();
  const TriangleTree tree(s.mesh);
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  double worst = 0.0;
  for (auto _ : state) {
    std::vector<double> d;
    arena.execute([&] { d = distances_to_surface(tree, pts); });
    for (double x : d) worst = std::max(worst, x);
    benchmark::DoNotOptimize(worst);
  }
  state.counters["queries/s"] = benchmark::Counter(static_cast<double>(pts.size()),
                                                   benchmark::Counter::kIsIterationInvariantRate);
  state.counters["max_distance"] = worst;
}
BENCHMARK(BM_DistanceQueries)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_SurfaceDistance(benchmark::State& state) {
  const Surface& s = surface();
  ResampleOptions opt;
  opt.rows = opt.cols = 500;
  opt.domain = GridDomain::UnitDisk;
  const TriMesh grid = grid_mesh(resample(s.mesh, s.uv, opt));
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  std::uint64_t samples = 0;
  double hausdorff = 0.0, rms = 0.0;
  for (auto _ : state) {
    arena.execute([&] {
      const DistanceReport r = surface_distance(grid, s.mesh);
      samples = r.a_to_b.samples + r.b_to_a.samples;
      hausdorff = r.hausdorff;
      rms = r.rms;
    });
    benchmark::DoNotOptimize(samples);
    benchmark::ClobberMemory();
  }
  state.counters["queries/s"] = benchmark::Counter(static_cast<double>(samples),
                                                   benchmark::Counter::kIsIterationInvariantRate);
  state.counters["hausdorff"] = hausdorff;
  state.counters["rms"] = rms;
}
BENCHMARK(BM_SurfaceDistance)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
