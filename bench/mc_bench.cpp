// Marching cubes throughput: isoparam::extract_isosurface beside OpenVDB's volumeToMesh
// on the same volumes, in the same binary, with the same thread counts.
//
// Volumes (built once, outside the timed loops):
//   gyroid<N>: the synthetic gyroid at N^3 with N / 32 periods per side (32 samples per
//              period), materialized as a dense float Volume, iso 0;
//   ch2better: ../shared/data/mricron_ch2better_301x370x316.nrrd (uint8, 35 M voxels),
//              iso 30, read natively (isoparam) and as a float grid (OpenVDB).
// OpenVDB's mesher takes F < iso as inside, isoparam F > iso; the OpenVDB grid holds -F
// and is meshed at -iso, so both separate the same voxels (F == iso is outside in both).
// copyFromDense keeps every value; voxels equal to the background (0, i.e. F = 0) become
// inactive tiles, which is how a dense volume is stored in OpenVDB.
//
// Output memory: both extractors allocate their output inside the timed region on every
// call (isoparam returns a new IsoSurface; volumeToMesh fills new vectors), so both figures
// include the first touch of fresh pages. Freeing the previous result is not timed.
//
// Counters: voxels/s (lattice points / time), triangles/s (OpenVDB: triangles + 2 quads),
// vertices, triangles, quads, bytes/vertex (output bytes over vertices: isoparam
// positions 24 + tags 16 per vertex + 12 per triangle; OpenVDB points 12 per vertex + 16
// per quad + 12 per triangle).
//
// Time is wall-clock time (UseRealTime); CPU is the whole process's CPU time in the timed
// region (MeasureProcessCPUTime), all worker threads included.
//
// Run: build-dir/bench/mc_bench --benchmark_out=mc.json --benchmark_out_format=json
#include <benchmark/benchmark.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "isoparam/marching_cubes.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/volume.hpp"
#include "isoparam/volume_io.hpp"

namespace {

using isoparam::Volume;

struct Case {
  std::string name;
  double iso = 0.0;
  std::function<Volume()> make;
};

std::string shared_data_file(const char* name) {
  return std::string(ISOPARAM_SHARED_DATA) + "/" + name;
}

// Samples a field into a dense float Volume, slab by slab in parallel (setup only).
Volume materialize_parallel(const isoparam::ScalarField& field) {
  const isoparam::Lattice& lat = field.lattice();
  std::vector<float> v(static_cast<std::size_t>(lat.points()));
  const std::int64_t slab = lat.dims[0] * lat.dims[1];
  tbb::parallel_for(
      tbb::blocked_range<std::int64_t>(0, lat.dims[2], 4),
      [&](const tbb::blocked_range<std::int64_t>& r) {
        isoparam::Box box{{0, 0, r.begin()}, {lat.dims[0], lat.dims[1], r.end()}};
        field.sample(box, std::span<float>(v).subspan(static_cast<std::size_t>(r.begin() * slab),
                                                      static_cast<std::size_t>(box.count())));
      });
  return Volume(lat, std::move(v), field.describe());
}

// The volume (and its OpenVDB grid) of the case being run; benchmarks run in registration
// order, so one case is held at a time (512^3 float is 512 MiB, its grid as much again).
struct Prepared {
  std::string name;
  std::unique_ptr<Volume> volume;
  openvdb::FloatGrid::Ptr grid;
};

Prepared& prepared() {
  static Prepared p;
  return p;
}

const Volume& volume_for(const Case& c) {
  Prepared& p = prepared();
  if (p.name != c.name || !p.volume) {
    p = Prepared{};  // free the previous case first
    p.volume = std::make_unique<Volume>(c.make());
    p.name = c.name;
  }
  return *p.volume;
}

openvdb::FloatGrid::Ptr grid_for(const Case& c) {
  const Volume& vol = volume_for(c);
  Prepared& p = prepared();
  if (p.grid) return p.grid;
  const isoparam::Lattice& lat = vol.lattice();
  std::vector<float> neg(static_cast<std::size_t>(lat.points()));
  vol.visit([&](auto data) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, data.size(), 1 << 16),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t q = r.begin(); q < r.end(); ++q)
                          neg[q] = -static_cast<float>(data[q]);
                      });
  });
  const openvdb::CoordBBox bbox(
      openvdb::Coord(0, 0, 0),
      openvdb::Coord(static_cast<int>(lat.dims[0] - 1), static_cast<int>(lat.dims[1] - 1),
                     static_cast<int>(lat.dims[2] - 1)));
  openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(bbox, neg.data());
  auto grid = openvdb::FloatGrid::create(0.0f);
  openvdb::tools::copyFromDense(dense, *grid, 0.0f);
  auto xform = openvdb::math::Transform::createLinearTransform(lat.spacing[0]);
  xform->postTranslate(openvdb::Vec3d(lat.origin[0], lat.origin[1], lat.origin[2]));
  grid->setTransform(xform);
  p.grid = grid;
  return grid;
}

void set_counters(benchmark::State& state, double voxels, double vertices, double triangles,
                  double quads, double bytes) {
  using benchmark::Counter;
  state.counters["voxels/s"] = Counter(voxels, Counter::kIsIterationInvariantRate);
  state.counters["triangles/s"] =
      Counter(triangles + 2.0 * quads, Counter::kIsIterationInvariantRate);
  state.counters["vertices"] = vertices;
  state.counters["triangles"] = triangles;
  state.counters["quads"] = quads;
  state.counters["bytes/vertex"] = vertices > 0 ? bytes / vertices : 0.0;
  state.counters["threads"] = static_cast<double>(state.range(0));
}

bool skip_if_absent(benchmark::State& state, const Case& c) {
  if (c.name == "ch2better" &&
      !std::filesystem::exists(shared_data_file("mricron_ch2better_301x370x316.nrrd"))) {
    state.SkipWithError(("absent: " + shared_data_file("mricron_ch2better_301x370x316.nrrd") +
                         " (set ISOPARAM_SHARED_DATA at configure time)")
                            .c_str());
    return true;
  }
  return false;
}

void bm_isoparam(benchmark::State& state, const Case& c) {
  if (skip_if_absent(state, c)) return;
  const Volume& vol = volume_for(c);
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  isoparam::IsoSurface surf;
  for (auto _ : state) {
    state.PauseTiming();
    surf = isoparam::IsoSurface{};  // free the previous output outside the timed region
    state.ResumeTiming();
    arena.execute([&] { surf = isoparam::extract_isosurface(vol, c.iso); });
    benchmark::DoNotOptimize(surf.mesh.positions.data());
    benchmark::ClobberMemory();
  }
  const double nv = static_cast<double>(surf.mesh.num_vertices());
  const double nt = static_cast<double>(surf.mesh.num_triangles());
  set_counters(state, static_cast<double>(vol.lattice().points()), nv, nt, 0.0,
               nv * (sizeof(isoparam::Vec3) + sizeof(isoparam::VertexTag)) +
                   nt * sizeof(isoparam::Triangle));
  state.SetLabel("fresh output per call (first touch included)");
}

void bm_openvdb(benchmark::State& state, const Case& c) {
  if (skip_if_absent(state, c)) return;
  const Volume& vol = volume_for(c);
  const openvdb::FloatGrid::Ptr grid = grid_for(c);
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> triangles;
  std::vector<openvdb::Vec4I> quads;
  for (auto _ : state) {
    state.PauseTiming();
    std::vector<openvdb::Vec3s>().swap(points);  // fresh output, freed outside the timing
    std::vector<openvdb::Vec3I>().swap(triangles);
    std::vector<openvdb::Vec4I>().swap(quads);
    state.ResumeTiming();
    arena.execute(
        [&] { openvdb::tools::volumeToMesh(*grid, points, triangles, quads, -c.iso, 0.0); });
    benchmark::DoNotOptimize(points.data());
    benchmark::ClobberMemory();
  }
  const double nv = static_cast<double>(points.size());
  const double nt = static_cast<double>(triangles.size());
  const double nq = static_cast<double>(quads.size());
  set_counters(
      state, static_cast<double>(vol.lattice().points()), nv, nt, nq,
      nv * sizeof(openvdb::Vec3s) + nt * sizeof(openvdb::Vec3I) + nq * sizeof(openvdb::Vec4I));
  state.SetLabel("fresh output per call (first touch included)");
}

}  // namespace

int main(int argc, char** argv) {
  openvdb::initialize();
  std::vector<Case> cases;
  for (const std::int64_t n : {128, 256, 512})
    cases.push_back({"gyroid" + std::to_string(n), isoparam::synthetic::gyroid_iso, [n] {
                       const auto field =
                           isoparam::synthetic::gyroid(n, static_cast<double>(n) / 32.0);
                       return materialize_parallel(*field);
                     }});
  cases.push_back(
      {"ch2better", 30.0,
       [] { return isoparam::read_nrrd(shared_data_file("mricron_ch2better_301x370x316.nrrd")); }});

  // One case at a time (isoparam then OpenVDB), so each volume is built once.
  for (const Case& c : cases) {
    const double min_time = c.name == "gyroid128" ? 0.5 : 0.2;
    for (const char* impl : {"isoparam", "openvdb"}) {
      const bool ours = std::string(impl) == "isoparam";
      auto* b = benchmark::RegisterBenchmark(
          ("mc/" + std::string(impl) + "/" + c.name).c_str(),
          [c, ours](benchmark::State& s) { ours ? bm_isoparam(s, c) : bm_openvdb(s, c); });
      b->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
      b->UseRealTime()->MeasureProcessCPUTime();
      b->MinTime(min_time);
    }
  }
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  benchmark::AddCustomContext("output_memory",
                              "fresh per call for both extractors: figures include first "
                              "touch of new output pages; freeing is not timed");
  benchmark::AddCustomContext("GLIBC_TUNABLES", tunables != nullptr ? tunables : "(unset)");
  benchmark::AddCustomContext("openvdb_version", openvdb::getLibraryVersionString());
  benchmark::AddCustomContext("isovalues", "gyroid 0 (N/32 periods per side), ch2better 30");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
