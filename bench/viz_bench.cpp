// The domain picture of a million triangles: the raster (render_domain, bands of rows in
// parallel; the argument is the thread count) and the SVG document, on a jittered grid of
// 2 x 708^2 triangles with a network line on every fourth grid row and column. The mesh
// is built outside the timed loop; every picture is drawn from scratch (edges, flipped
// triangles, Cairo surfaces). Counters: triangles/s.
#include <benchmark/benchmark.h>
#include <tbb/task_arena.h>

#include <filesystem>
#include <random>

#include "isoparam/render.hpp"

namespace isoparam {
namespace {

struct Domain {
  TriMesh mesh;
  std::vector<Vec2> uv;
  DomainLines lines;
};

const Domain& grid_domain() {
  static const Domain d = [] {
    constexpr int n = 708;
    Domain g;
    std::mt19937 rng(1);
    std::uniform_real_distribution<double> jitter(-0.3, 0.3);
    auto id = [](int a, int b) { return static_cast<std::uint32_t>(b * (n + 1) + a); };
    for (int b = 0; b <= n; ++b)
      for (int a = 0; a <= n; ++a) {
        const bool inside = a > 0 && a < n && b > 0 && b < n;
        const double du = inside ? jitter(rng) : 0.0, dv = inside ? jitter(rng) : 0.0;
        g.uv.push_back({(a + du) / n, (b + dv) / n});
        g.mesh.positions.push_back({static_cast<double>(a), static_cast<double>(b), 0.0});
      }
    for (int b = 0; b < n; ++b)
      for (int a = 0; a < n; ++a) {
        g.mesh.triangles.push_back({id(a, b), id(a + 1, b), id(a + 1, b + 1)});
        g.mesh.triangles.push_back({id(a, b), id(a + 1, b + 1), id(a, b + 1)});
      }
    for (int family = 0; family < 2; ++family)
      for (int p = 0; p <= n; p += 4) {
        std::vector<std::uint32_t> line;
        for (int q = 0; q <= n; ++q) line.push_back(family == 0 ? id(q, p) : id(p, q));
        g.lines.polylines.push_back(std::move(line));
        g.lines.family.push_back(static_cast<std::uint8_t>(family));
        g.lines.closed.push_back(false);
        g.lines.plane.push_back(p);
      }
    return g;
  }();
  return d;
}

void BM_RenderDomain(benchmark::State& state) {
  const Domain& d = grid_domain();
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  for (auto _ : state) {
    RgbImage img;
    arena.execute([&] { img = render_domain(d.mesh, d.uv, d.lines); });
    benchmark::DoNotOptimize(img.pixels.data());
  }
  state.counters["triangles/s"] = benchmark::Counter(static_cast<double>(d.mesh.triangles.size()),
                                                     benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_RenderDomain)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_WriteDomainSvg(benchmark::State& state) {
  const Domain& d = grid_domain();
  const std::string path =
      (std::filesystem::temp_directory_path() / "isoparam_viz_bench.svg").string();
  for (auto _ : state) write_domain_svg(d.mesh, d.uv, d.lines, path);
  state.counters["bytes"] = static_cast<double>(std::filesystem::file_size(path));
  std::filesystem::remove(path);
  state.counters["triangles/s"] = benchmark::Counter(static_cast<double>(d.mesh.triangles.size()),
                                                     benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_WriteDomainSvg)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace isoparam

BENCHMARK_MAIN();
