// Marching cubes throughput: isoparam::extract_isosurface beside VTK's vtkFlyingEdges3D and
// OpenVDB's volumeToMesh on the same volumes, in the same binary, with the same threads.
//
// Volumes (built once per case, outside the timed loops; dense, in their native type):
//   csg512:    float32 512^3, an ellipsoid with a spherical bump and a spherical dent, a
//              signed-distance-like field (positive inside, about one unit per voxel), iso 0;
//   mask512:   float32 512^3, a 0/1 mask of a blobby object (metaballs), iso 0.5;
//   gyroid512: float32 512^3, the gyroid at 8 voxels per period (the triangle-heavy case), iso 0;
//   ct_int16:  int16 512x512x256, a CT-like body (air -1000, soft tissue 40 with integer
//              texture, bone shells whose values step through 300), iso 300: full of ties;
//   ch2better: ../shared/data, uint8 301x370x316 MRI, iso 30;
//   brainmask: ../shared/data, uint8 {0,1} 181x217x181, iso 0.5.
// isoparam reads each volume in place in its native type; VTK gets the same buffer (a
// vtkImageData over it, no copy); OpenVDB a float grid of -F meshed at -iso (its inside is
// F < iso), so all three separate the same voxels except at ties (below).
//
// Conventions: isoparam takes F > iso as inside and F == iso as outside, decides ambiguous
// faces by the asymptotic decider and adds a cell vertex with a fan in the rare cells that
// need one; VTK's Flying Edges uses the standard 15-case table (no decider; a voxel equal
// to the isovalue counts as inside: F >= iso) and OpenVDB makes quads and adapts. So the
// triangle counts agree exactly only where no face is ambiguous and no voxel equals iso;
// the counter "tri_vs_vtk" (isoparam's triangles over VTK's, from the last VTK run of the
// same case) says how far they are apart where they do not.
//
// VTK runs with normals, gradients, scalars and attribute interpolation off (isoparam
// computes none of them); its output is float points and a vtkCellArray. Every extractor
// allocates its output inside the timed region and frees it outside. Whether that memory is
// fresh differs (2026-12-24, strace and GLIBC_TUNABLES runs, docs/mc.md): isoparam's arrays of
// 2 MiB and more are mappings of their own, fresh every call (the kernel zeroes each page at
// first touch); VTK's and OpenVDB's come from glibc's malloc, which after a block is freed
// serves blocks under its dynamic mmap threshold (at most 32 MiB) from the heap it kept, so
// on every volume but the gyroid VTK's output after the first iteration is resident memory
// (with glibc.malloc.mmap_threshold=2097152, every such block fresh, VTK's brain mask took
// 37-39 ms of CPU instead of 17-18). Like for like:
//   isoparam_reuse: isoparam extracting into the previous call's surface
//     (extract_isosurface_into, capacity reused, made once outside the timing): both reuse
//     memory, on the volumes whose VTK output is under 32 MiB;
//   isoparam: a fresh surface per call: both fresh on the gyroid (VTK's 6.3 GB are mappings).
//
// Counters: voxels/s (lattice points / time), triangles/s (OpenVDB: triangles + 2 quads),
// bytes/vertex (output bytes over vertices: isoparam positions 24 + tags 16 per vertex and 12
// per triangle; VTK 12 per point plus its cell array; OpenVDB 12 per point, 16 per quad, 12
// per triangle), output_bytes, peak_bytes (the most heap the call had allocated at once
// beyond what was allocated before it, output included: malloc and mmap are counted in this
// binary; isoparam's mesh arrays of 2 MiB and more are mappings of their own),
// vs_vtk (this run's time over VTK's in the same case and thread count; the isoparam and
// OpenVDB rows follow the VTK row of their case).
//
// isoparam_streamed: the same volume written once (setup) as a raw NRRD in the temporary
// folder and read through a StreamedVolume whose cache is an eighth of the voxels (at least
// 4 MiB); the file is in the page cache, so the row measures what streaming costs in CPU
// (pread, the chunk copies), not the disk. vs_memory is its time over the in-memory
// isoparam row of the same case and threads; peak_bytes counts the chunks and the output.
//
// Run: GLIBC_TUNABLES=glibc.malloc.hugetlb=1 build/bench/mc_bench --benchmark_min_time=0.5
#include <benchmark/benchmark.h>
#include <malloc.h>
#include <sys/mman.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <openvdb/openvdb.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "isoparam/brick_summary.hpp"
#include "isoparam/streamed_volume.hpp"
#include "isoparam/synthetic.hpp"
#include "isoparam/volume.hpp"
#include "isoparam/volume_io.hpp"

#ifdef ISOPARAM_BENCH_VTK
#include <vtkCellArray.h>
#include <vtkFlyingEdges3D.h>
#include <vtkFloatArray.h>
#include <vtkImageData.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPolyData.h>
#include <vtkShortArray.h>
#include <vtkUnsignedCharArray.h>
#include <vtkVersion.h>
#endif

// Heap accounting for peak_bytes: this binary's malloc family counts the bytes it holds.
namespace heap {
std::atomic<std::int64_t> current{0}, peak{0};
inline void add(std::int64_t n) {
  const std::int64_t c = current.fetch_add(n, std::memory_order_relaxed) + n;
  std::int64_t p = peak.load(std::memory_order_relaxed);
  while (c > p && !peak.compare_exchange_weak(p, c, std::memory_order_relaxed)) {
  }
}
std::int64_t reset_peak() {
  const std::int64_t c = current.load();
  peak.store(c);
  return c;
}
}  // namespace heap

extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  void* p = __libc_malloc(n);
  if (p) heap::add(static_cast<std::int64_t>(malloc_usable_size(p)));
  return p;
}
void* calloc(std::size_t n, std::size_t s) {
  void* p = __libc_calloc(n, s);
  if (p) heap::add(static_cast<std::int64_t>(malloc_usable_size(p)));
  return p;
}
void* realloc(void* p, std::size_t n) {
  const auto old = p ? static_cast<std::int64_t>(malloc_usable_size(p)) : 0;
  void* q = __libc_realloc(p, n);
  if (q) heap::add(static_cast<std::int64_t>(malloc_usable_size(q)) - old);
  else if (n == 0) heap::add(-old);
  return q;
}
void* memalign(std::size_t a, std::size_t n) {
  void* p = __libc_memalign(a, n);
  if (p) heap::add(static_cast<std::int64_t>(malloc_usable_size(p)));
  return p;
}
void* aligned_alloc(std::size_t a, std::size_t n) { return memalign(a, n); }
int posix_memalign(void** out, std::size_t a, std::size_t n) {
  void* p = memalign(a, n);
  if (!p) return ENOMEM;
  *out = p;
  return 0;
}
void free(void* p) {
  if (!p) return;
  heap::add(-static_cast<std::int64_t>(malloc_usable_size(p)));
  __libc_free(p);
}
// Mappings made outside malloc (glibc's malloc maps through its internal __mmap, not these):
// isoparam's MeshArray blocks of 2 MiB and more, mapped whole and trimmed to 2 MiB alignment.
void* mmap(void* addr, std::size_t n, int prot, int flags, int fd, off_t off) {
  void* p = reinterpret_cast<void*>(::syscall(SYS_mmap, addr, n, prot, flags, fd, off));
  if (p != MAP_FAILED) heap::add(static_cast<std::int64_t>(n));
  return p;
}
int munmap(void* addr, std::size_t n) {
  const auto r = static_cast<int>(::syscall(SYS_munmap, addr, n));
  if (r == 0) heap::add(-static_cast<std::int64_t>(n));
  return r;
}
}

namespace {

using isoparam::Index3;
using isoparam::Lattice;
using isoparam::Volume;

struct Case {
  std::string name;
  double iso = 0.0;
  std::function<Volume()> make;
  const char* file = nullptr;  // a volume of ../shared/data, or null
};

std::string shared_data_file(const char* name) {
  return std::string(ISOPARAM_SHARED_DATA) + "/" + name;
}

// Fills a dense volume of type T from f(i, j, k), slab by slab in parallel (setup only).
template <class T, class F>
Volume make_volume(Index3 dims, F f, const std::string& name) {
  Lattice lat;
  lat.dims = dims;
  std::vector<T> v(static_cast<std::size_t>(lat.points()));
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, dims[2], 1),
                    [&](const tbb::blocked_range<std::int64_t>& r) {
                      for (std::int64_t k = r.begin(); k < r.end(); ++k)
                        for (std::int64_t j = 0; j < dims[1]; ++j)
                          for (std::int64_t i = 0; i < dims[0]; ++i)
                            v[static_cast<std::size_t>(lat.linear(i, j, k))] = f(i, j, k);
                    });
  return Volume(lat, std::move(v), name);
}

double len3(double x, double y, double z) { return std::sqrt(x * x + y * y + z * z); }

Volume csg(std::int64_t n) {
  const double c = 0.5 * static_cast<double>(n - 1), s = static_cast<double>(n);
  const double a = 0.38 * s, b = 0.30 * s, e = 0.24 * s;
  return make_volume<float>(
      {n, n, n},
      [=](std::int64_t i, std::int64_t j, std::int64_t k) {
        const double x = double(i) - c, y = double(j) - c, z = double(k) - c;
        // Ellipsoid, distance-like: (1 - |p / r|) times the smallest radius.
        const double ell = (1.0 - len3(x / a, y / b, z / e)) * e;
        const double bump = 0.12 * s - len3(x - 0.2 * s, y, z - 0.22 * s);
        const double dent = 0.10 * s - len3(x + 0.25 * s, y + 0.1 * s, z + 0.2 * s);
        return static_cast<float>(std::min(std::max(ell, bump), -dent));
      },
      "csg ellipsoid, bump and dent");
}

Volume mask(std::int64_t n) {
  const double s = static_cast<double>(n);
  const double balls[][4] = {{0.35, 0.40, 0.45, 0.16}, {0.62, 0.45, 0.50, 0.14},
                             {0.50, 0.66, 0.40, 0.12}, {0.45, 0.42, 0.70, 0.11},
                             {0.70, 0.70, 0.62, 0.09}, {0.30, 0.65, 0.60, 0.08}};
  return make_volume<float>(
      {n, n, n},
      [=](std::int64_t i, std::int64_t j, std::int64_t k) {
        double f = 0.0;
        for (const auto& q : balls) {
          const double d = len3(double(i) / s - q[0], double(j) / s - q[1], double(k) / s - q[2]);
          f += q[3] * q[3] / (d * d + 1e-9);
        }
        return f > 1.0 ? 1.0f : 0.0f;
      },
      "0/1 mask of metaballs");
}

Volume gyroid(std::int64_t n) {
  const auto field = isoparam::synthetic::gyroid(n, static_cast<double>(n - 1) / 8.0);
  return make_volume<float>(
      {n, n, n},
      [&](std::int64_t i, std::int64_t j, std::int64_t k) {
        return static_cast<float>((*field)(double(i), double(j), double(k)));
      },
      field->describe());
}

// CT-like: air -1000 outside an elliptic body, soft tissue 40 with a small integer texture,
// two bone shells whose values rise in integer steps through 300 (many voxels equal 300).
Volume ct(Index3 d) {
  const double cx = 0.5 * double(d[0]), cy = 0.5 * double(d[1]);
  return make_volume<std::int16_t>(
      d,
      [=](std::int64_t i, std::int64_t j, std::int64_t k) {
        const double x = (double(i) - cx) / (0.42 * double(d[0]));
        const double y = (double(j) - cy) / (0.34 * double(d[1]));
        const double r = std::sqrt(x * x + y * y);
        if (r > 1.0) return std::int16_t{-1000};
        const auto h = static_cast<std::uint32_t>((i * 73856093) ^ (j * 19349663) ^ (k * 83492791));
        double v = 40.0 + static_cast<double>(h % 7) - 3.0;
        const double z = double(k) / double(d[2]);
        const double ring = std::abs(r - 0.75 - 0.03 * std::sin(12.0 * z));
        const double spine = std::sqrt((x * x) + (y + 0.55) * (y + 0.55)) - 0.12;
        const double bone = std::min(ring - 0.05, spine);
        if (bone < 0.05) v = std::max(v, 700.0 - 8000.0 * std::max(bone, 0.0));
        return static_cast<std::int16_t>(std::lround(v / 20.0) * 20);  // steps of 20 HU
      },
      "CT-like int16");
}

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
  const Lattice& lat = vol.lattice();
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
  p.grid = grid;
  return grid;
}

// The VTK time and triangle count of each (case, threads), for vs_vtk and tri_vs_vtk.
std::map<std::pair<std::string, std::int64_t>, std::pair<double, double>>& vtk_results() {
  static std::map<std::pair<std::string, std::int64_t>, std::pair<double, double>> m;
  return m;
}

struct Timing {
  double seconds = 0.0;
  std::int64_t iterations = 0;
  std::int64_t peak = 0;
};

void set_counters(benchmark::State& state, const Case& c, const Timing& t, double voxels,
                  double vertices, double triangles, double quads, double bytes) {
  using benchmark::Counter;
  state.counters["voxels/s"] = Counter(voxels, Counter::kIsIterationInvariantRate);
  state.counters["triangles/s"] = Counter(triangles + 2.0 * quads, Counter::kIsIterationInvariantRate);
  state.counters["vertices"] = vertices;
  state.counters["triangles"] = triangles + 2.0 * quads;
  state.counters["bytes/vertex"] = vertices > 0 ? bytes / vertices : 0.0;
  state.counters["output_bytes"] = bytes;
  state.counters["peak_bytes"] = static_cast<double>(t.peak);
  state.counters["threads"] = static_cast<double>(state.range(0));
  const auto it = vtk_results().find({c.name, state.range(0)});
  if (it != vtk_results().end() && t.iterations > 0) {
    state.counters["vs_vtk"] = (t.seconds / double(t.iterations)) / it->second.first;
    state.counters["tri_vs_vtk"] = (triangles + 2.0 * quads) / it->second.second;
  }
}

bool skip_if_absent(benchmark::State& state, const Case& c) {
  if (c.file && !std::filesystem::exists(shared_data_file(c.file))) {
    state.SkipWithError(("absent: " + shared_data_file(c.file) +
                         " (set ISOPARAM_SHARED_DATA at configure time)").c_str());
    return true;
  }
  return false;
}

// Runs `call` in the timed loop with `reset` (freeing the last output) untimed; records the
// wall time and the peak heap of the calls.
template <class Reset, class Call>
Timing run_loop(benchmark::State& state, Reset reset, Call call) {
  Timing t;
  for (auto _ : state) {
    state.PauseTiming();
    reset();
    const std::int64_t base = heap::reset_peak();
    const auto t0 = std::chrono::steady_clock::now();
    state.ResumeTiming();
    call();
    state.PauseTiming();
    t.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    ++t.iterations;
    t.peak = std::max(t.peak, heap::peak.load() - base);
    state.ResumeTiming();
  }
  return t;
}

// The in-memory isoparam time of each (case, threads), for the streamed row's vs_memory.
std::map<std::pair<std::string, std::int64_t>, double>& memory_results() {
  static std::map<std::pair<std::string, std::int64_t>, double> m;
  return m;
}

// set_counters for one of isoparam's surfaces: its output bytes are the positions and tags
// per vertex and the triangles.
void set_surface_counters(benchmark::State& state, const Case& c, const Timing& t, double voxels,
                          const isoparam::IsoSurface& surf) {
  const double nv = static_cast<double>(surf.mesh.num_vertices());
  const double nt = static_cast<double>(surf.mesh.num_triangles());
  set_counters(state, c, t, voxels, nv, nt, 0.0,
               nv * (sizeof(isoparam::Vec3) + sizeof(isoparam::VertexTag)) +
                   nt * sizeof(isoparam::Triangle));
}

void bm_isoparam(benchmark::State& state, const Case& c) {
  if (skip_if_absent(state, c)) return;
  const Volume& vol = volume_for(c);
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  isoparam::IsoSurface surf;
  const Timing t = run_loop(
      state, [&] { surf = isoparam::IsoSurface{}; },
      [&] {
        arena.execute([&] { surf = isoparam::extract_isosurface(vol, c.iso); });
        benchmark::DoNotOptimize(surf.mesh.positions.data());
        benchmark::ClobberMemory();
      });
  set_surface_counters(state, c, t, static_cast<double>(vol.lattice().points()), surf);
  state.counters["ambiguous_faces"] = static_cast<double>(surf.stats.ambiguous_faces);
  state.counters["cell_vertices"] = static_cast<double>(surf.stats.cell_vertices);
  if (t.iterations > 0) memory_results()[{c.name, state.range(0)}] = t.seconds / double(t.iterations);
}

// The case's volume as a raw NRRD in the temporary folder (written once per case, removed
// at exit).
const std::string& streamed_file_for(const Case& c) {
  static std::string name, path;
  if (name != c.name) {
    if (!path.empty()) std::filesystem::remove(path);
    path = (std::filesystem::temp_directory_path() / ("isoparam_mc_bench_" + c.name + ".nrrd")).string();
    isoparam::NrrdWriteOptions w;
    w.gzip = false;
    isoparam::write_nrrd(volume_for(c), path, w);
    name = c.name;
    static const struct Remove {
      ~Remove() {
        if (!path.empty()) std::filesystem::remove(path);
      }
    } remove_at_exit;
  }
  return path;
}

void bm_isoparam_streamed(benchmark::State& state, const Case& c) {
  if (skip_if_absent(state, c)) return;
  const std::string& file = streamed_file_for(c);
  const std::uint64_t data = static_cast<std::uint64_t>(volume_for(c).lattice().points()) *
                             isoparam::voxel_size(volume_for(c).type());
  isoparam::StreamOptions so;
  so.cache_bytes = std::max<std::uint64_t>(data / 8, std::uint64_t{4} << 20);
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  std::unique_ptr<isoparam::StreamedVolume> field;
  isoparam::IsoSurface surf;
  // A fresh field per call: its cache starts empty, as a run's would.
  const Timing t = run_loop(
      state,
      [&] {
        surf = isoparam::IsoSurface{};
        field = isoparam::StreamedVolume::open(file, so);
      },
      [&] {
        arena.execute([&] { surf = isoparam::extract_isosurface(*field, c.iso); });
        benchmark::DoNotOptimize(surf.mesh.positions.data());
        benchmark::ClobberMemory();
      });
  set_surface_counters(state, c, t, static_cast<double>(field->lattice().points()), surf);
  const isoparam::StreamStats st = field->stats();
  state.counters["cache_bytes"] = static_cast<double>(so.cache_bytes);
  state.counters["chunk_peak_bytes"] = static_cast<double>(st.peak_bytes);
  state.counters["read_vs_file"] = static_cast<double>(st.bytes_read) / static_cast<double>(data);
  const auto it = memory_results().find({c.name, state.range(0)});
  if (it != memory_results().end() && t.iterations > 0)
    state.counters["vs_memory"] = (t.seconds / double(t.iterations)) / it->second;
}

// Into the same surface every call (extract_isosurface_into): its arrays keep their capacity,
// so the output is written over resident memory; the first call, outside the timing, sizes
// them. peak_bytes counts what a call allocates beyond the kept surface.
void bm_isoparam_reuse(benchmark::State& state, const Case& c) {
  if (skip_if_absent(state, c)) return;
  const Volume& vol = volume_for(c);
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  isoparam::IsoSurface surf;
  arena.execute([&] { isoparam::extract_isosurface_into(vol, c.iso, surf); });
  const Timing t = run_loop(
      state, [] {},
      [&] {
        arena.execute([&] { isoparam::extract_isosurface_into(vol, c.iso, surf); });
        benchmark::DoNotOptimize(surf.mesh.positions.data());
        benchmark::ClobberMemory();
      });
  set_surface_counters(state, c, t, static_cast<double>(vol.lattice().points()), surf);
}

// The same, with a brick summary made once outside the timing (a server's repeated calls).
void bm_isoparam_summary(benchmark::State& state, const Case& c) {
  if (skip_if_absent(state, c)) return;
  const Volume& vol = volume_for(c);
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  isoparam::BrickSummary summary;
  arena.execute([&] { summary = isoparam::BrickSummary::of(vol); });
  isoparam::IsoSurface surf;
  const Timing t = run_loop(
      state, [&] { surf = isoparam::IsoSurface{}; },
      [&] {
        arena.execute([&] { surf = isoparam::extract_isosurface(vol, c.iso, summary); });
        benchmark::DoNotOptimize(surf.mesh.positions.data());
        benchmark::ClobberMemory();
      });
  set_surface_counters(state, c, t, static_cast<double>(vol.lattice().points()), surf);
  state.counters["bricks_skipped"] = static_cast<double>(surf.stats.bricks_skipped);
  state.counters["summary_bytes"] = static_cast<double>(summary.bytes());
}

#ifdef ISOPARAM_BENCH_VTK
void bm_vtk(benchmark::State& state, const Case& c) {
  if (skip_if_absent(state, c)) return;
  const Volume& vol = volume_for(c);
  const Lattice& lat = vol.lattice();
  vtkNew<vtkImageData> image;
  image->SetDimensions(static_cast<int>(lat.dims[0]), static_cast<int>(lat.dims[1]),
                       static_cast<int>(lat.dims[2]));
  image->SetSpacing(lat.spacing[0], lat.spacing[1], lat.spacing[2]);
  image->SetOrigin(lat.origin[0], lat.origin[1], lat.origin[2]);
  const auto n = static_cast<vtkIdType>(lat.points());
  // A view of the volume's buffer (save = 1: VTK does not free it).
  vtkSmartPointer<vtkDataArray> scalars;
  switch (vol.type()) {
    case isoparam::VoxelType::UInt8: {
      auto a = vtkSmartPointer<vtkUnsignedCharArray>::New();
      a->SetArray(const_cast<std::uint8_t*>(vol.data<std::uint8_t>().data()), n, 1);
      scalars = a;
      break;
    }
    case isoparam::VoxelType::Int16: {
      auto a = vtkSmartPointer<vtkShortArray>::New();
      a->SetArray(const_cast<std::int16_t*>(vol.data<std::int16_t>().data()), n, 1);
      scalars = a;
      break;
    }
    case isoparam::VoxelType::Float32: {
      auto a = vtkSmartPointer<vtkFloatArray>::New();
      a->SetArray(const_cast<float*>(vol.data<float>().data()), n, 1);
      scalars = a;
      break;
    }
    default:
      state.SkipWithError("uint16 not wired for VTK here");
      return;
  }
  scalars->SetName("F");
  image->GetPointData()->SetScalars(scalars);
  // vtkSMPTools.h of VTK 9.1 does not compile as C++20; its TBB backend runs in the
  // caller's arena when not initialized, so the arena sets VTK's thread count too.
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  vtkSmartPointer<vtkFlyingEdges3D> fe;
  auto fresh = [&] {
    fe = vtkSmartPointer<vtkFlyingEdges3D>::New();
    fe->SetInputData(image);
    fe->SetValue(0, c.iso);
    fe->ComputeNormalsOff();
    fe->ComputeGradientsOff();
    fe->ComputeScalarsOff();
    fe->InterpolateAttributesOff();
  };
  const Timing t = run_loop(
      state, [&] { fresh(); },
      [&] {
        arena.execute([&] { fe->Update(); });
        benchmark::DoNotOptimize(fe->GetOutput());
        benchmark::ClobberMemory();
      });
  vtkPolyData* out = fe->GetOutput();
  const double nv = static_cast<double>(out->GetNumberOfPoints());
  const double nt = static_cast<double>(out->GetNumberOfPolys());
  const double bytes = static_cast<double>(out->GetPoints()->GetData()->GetActualMemorySize()) * 1024.0 +
                       static_cast<double>(out->GetPolys()->GetActualMemorySize()) * 1024.0;
  if (t.iterations > 0) vtk_results()[{c.name, state.range(0)}] = {t.seconds / double(t.iterations), nt};
  set_counters(state, c, t, static_cast<double>(lat.points()), nv, nt, 0.0, bytes);
  fe = nullptr;
}
#endif

void bm_openvdb(benchmark::State& state, const Case& c) {
  if (skip_if_absent(state, c)) return;
  const Volume& vol = volume_for(c);
  const openvdb::FloatGrid::Ptr grid = grid_for(c);
  tbb::task_arena arena(static_cast<int>(state.range(0)));
  std::vector<openvdb::Vec3s> points;
  std::vector<openvdb::Vec3I> triangles;
  std::vector<openvdb::Vec4I> quads;
  const Timing t = run_loop(
      state,
      [&] {
        std::vector<openvdb::Vec3s>().swap(points);
        std::vector<openvdb::Vec3I>().swap(triangles);
        std::vector<openvdb::Vec4I>().swap(quads);
      },
      [&] {
        arena.execute([&] { openvdb::tools::volumeToMesh(*grid, points, triangles, quads, -c.iso, 0.0); });
        benchmark::DoNotOptimize(points.data());
        benchmark::ClobberMemory();
      });
  const double nv = static_cast<double>(points.size());
  const double nt = static_cast<double>(triangles.size());
  const double nq = static_cast<double>(quads.size());
  set_counters(state, c, t, static_cast<double>(vol.lattice().points()), nv, nt, nq,
               nv * sizeof(openvdb::Vec3s) + nt * sizeof(openvdb::Vec3I) + nq * sizeof(openvdb::Vec4I));
}

}  // namespace

int main(int argc, char** argv) {
  openvdb::initialize();
  std::vector<Case> cases;
  cases.push_back({"csg512", 0.0, [] { return csg(512); }});
  cases.push_back({"mask512", 0.5, [] { return mask(512); }});
  cases.push_back({"gyroid512", 0.0, [] { return gyroid(512); }});
  cases.push_back({"ct_int16", 300.0, [] { return ct({512, 512, 256}); }});
  cases.push_back({"ch2better", 30.0,
                   [] { return isoparam::read_nrrd(shared_data_file("mricron_ch2better_301x370x316.nrrd")); },
                   "mricron_ch2better_301x370x316.nrrd"});
  cases.push_back({"brainmask", 0.5,
                   [] { return isoparam::read_nrrd(shared_data_file("mricron_ch2_brainmask_181x217x181.nrrd")); },
                   "mricron_ch2_brainmask_181x217x181.nrrd"});

  // One case at a time (VTK first, so the others report their ratio to it).
  for (const Case& c : cases) {
    std::vector<std::pair<std::string, std::function<void(benchmark::State&)>>> impls;
#ifdef ISOPARAM_BENCH_VTK
    impls.push_back({"vtk_flying_edges", [c](benchmark::State& s) { bm_vtk(s, c); }});
#endif
    impls.push_back({"isoparam", [c](benchmark::State& s) { bm_isoparam(s, c); }});
    impls.push_back({"isoparam_reuse", [c](benchmark::State& s) { bm_isoparam_reuse(s, c); }});
    impls.push_back({"isoparam_streamed", [c](benchmark::State& s) { bm_isoparam_streamed(s, c); }});
    impls.push_back({"isoparam_summary", [c](benchmark::State& s) { bm_isoparam_summary(s, c); }});
    impls.push_back({"openvdb", [c](benchmark::State& s) { bm_openvdb(s, c); }});
    for (auto& [impl, fn] : impls) {
      auto* b = benchmark::RegisterBenchmark(("mc/" + impl + "/" + c.name).c_str(), fn);
      b->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);
      b->UseRealTime()->MeasureProcessCPUTime();
    }
  }
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  benchmark::AddCustomContext("output_memory",
                              "allocated per call by every extractor, freeing not timed: "
                              "isoparam's arrays >= 2 MiB fresh mappings (first touch "
                              "included); VTK's and OpenVDB's from malloc, which reuses its "
                              "heap for blocks under its mmap threshold (<= 32 MiB); "
                              "isoparam_reuse extracts into the last call's surface");
  benchmark::AddCustomContext("GLIBC_TUNABLES", tunables != nullptr ? tunables : "(unset)");
  benchmark::AddCustomContext("openvdb_version", openvdb::getLibraryVersionString());
#ifdef ISOPARAM_BENCH_VTK
  benchmark::AddCustomContext("vtk_version", vtkVersion::GetVTKVersion());
  benchmark::AddCustomContext("vtk_threads", "VTK runs in the same tbb::task_arena (TBB backend)");
#else
  benchmark::AddCustomContext("vtk", "not found at configure time (libvtk9-dev): VTK rows absent");
#endif
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
