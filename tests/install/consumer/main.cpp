// A consumer that knows isoparam only through find_package(isoparam): it writes the paper's
// Example 1 in every input format (NRRD and VDB through the library, NIfTI-1 and raw by
// hand), reads each back (read_field() for the first three, read_raw() for raw), checks the
// values, flattens the disk and resamples it. Linking read_field() pulls in every private
// dependency of the library (nifticlib, OpenVDB, zlib), so a package that does not export
// them fails here, static or shared. With the pictures (isoparam/config.hpp) it also draws
// the parameter domain, which links Cairo through the package.
#include <isoparam/config.hpp>
#include <isoparam/error.hpp>
#include <isoparam/flatten.hpp>
#include <isoparam/resample.hpp>
#include <isoparam/synthetic.hpp>
#include <isoparam/volume_io.hpp>
#if ISOPARAM_WITH_VIZ
#include <isoparam/render.hpp>
#endif

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace {

int fail(const std::string& what) {
  std::fprintf(stderr, "consumer: %s\n", what.c_str());
  return 1;
}

template <class T>
void put(std::vector<char>& b, std::size_t at, T v) {
  std::memcpy(b.data() + at, &v, sizeof v);
}

// A single-file NIfTI-1 (.nii) of float32 voxels: the 348-byte header, 4 bytes of
// (absent) extension flags, the data.
void write_nifti_float(const isoparam::Volume& v, const std::string& path) {
  const auto& l = v.lattice();
  std::vector<char> b(352, 0);
  put<std::int32_t>(b, 0, 348);
  const std::int16_t dim[8] = {3, static_cast<std::int16_t>(l.dims[0]),
                               static_cast<std::int16_t>(l.dims[1]),
                               static_cast<std::int16_t>(l.dims[2]), 1, 1, 1, 1};
  std::memcpy(b.data() + 40, dim, sizeof dim);
  put<std::int16_t>(b, 70, 16);  // DT_FLOAT32
  put<std::int16_t>(b, 72, 32);  // bitpix
  const float pixdim[8] = {1.0f, static_cast<float>(l.spacing[0]),
                           static_cast<float>(l.spacing[1]),
                           static_cast<float>(l.spacing[2]), 0, 0, 0, 0};
  std::memcpy(b.data() + 76, pixdim, sizeof pixdim);
  put<float>(b, 108, 352.0f);  // vox_offset
  put<char>(b, 123, 10);       // xyzt_units: mm, s
  std::memcpy(b.data() + 344, "n+1\0", 4);
  std::ofstream f(path, std::ios::binary);
  f.write(b.data(), static_cast<std::streamsize>(b.size()));
  const auto& data = std::get<std::vector<float>>(v.storage());
  f.write(reinterpret_cast<const char*>(data.data()),
          static_cast<std::streamsize>(data.size() * sizeof(float)));
}

void write_raw_float(const isoparam::Volume& v, const std::string& path) {
  const auto& data = std::get<std::vector<float>>(v.storage());
  std::ofstream f(path, std::ios::binary);
  f.write(reinterpret_cast<const char*>(data.data()),
          static_cast<std::streamsize>(data.size() * sizeof(float)));
}

// The values of `f` at every lattice point, as floats.
std::vector<float> values(const isoparam::ScalarField& f) {
  std::vector<float> out(static_cast<std::size_t>(f.lattice().points()));
  f.sample(f.lattice().box(), out);
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  using namespace isoparam;
  const fs::path dir = argc > 1 ? fs::path(argv[1]) : fs::current_path() / "consumer_files";
  fs::create_directories(dir);

  const auto procedural = synthetic::example1(24);
  const Volume volume = materialize(*procedural);
  const std::vector<float> expected = values(volume);

  // Every input format, written and read back.
  write_nrrd(volume, (dir / "example1.nrrd").string());
  write_vdb(volume, (dir / "example1.vdb").string(), 1e30);  // every voxel active
  write_nifti_float(volume, (dir / "example1.nii").string());
  write_raw_float(volume, (dir / "example1.raw").string());
  for (const char* name : {"example1.nrrd", "example1.vdb", "example1.nii"}) {
    const auto field = read_field((dir / name).string());
    // The VDB lattice is the active bounding box grown by one voxel: compare the interior.
    const auto& l = field->lattice();
    const Index3 off = std::string(name).ends_with(".vdb") ? Index3{1, 1, 1} : Index3{0, 0, 0};
    if (l.dims[0] != volume.lattice().dims[0] + 2 * off[0])
      return fail(std::string(name) + ": wrong dims");
    std::vector<float> got(expected.size());
    Box inner{off, {off[0] + volume.lattice().dims[0], off[1] + volume.lattice().dims[1],
                    off[2] + volume.lattice().dims[2]}};
    field->sample(inner, got);
    if (got != expected) return fail(std::string(name) + ": values differ from those written");
    std::printf("consumer: read %s (%s)\n", name, field->describe().c_str());
  }
  RawSpec spec;
  spec.dims = volume.lattice().dims;
  spec.type = VoxelType::Float32;
  const Volume raw = read_raw((dir / "example1.raw").string(), spec);
  if (values(raw) != expected) return fail("example1.raw: values differ from those written");
  std::printf("consumer: read example1.raw\n");

  // A bad file is a typed error, not a crash.
  {
    std::ofstream((dir / "bad.nrrd").string()) << "NRRD0004\nsizes: 1 2\n\n";
    try {
      read_field((dir / "bad.nrrd").string());
      return fail("a corrupt NRRD was accepted");
    } catch (const InvalidInput&) {
    }
  }

  // Flatten the disk read from the NRRD, then resample it.
  const auto field = read_field((dir / "example1.nrrd").string());
  FlattenOptions options;
  options.iso = synthetic::example1_iso;
  const FlattenResult r = flatten(*field, options);
  if (!r.solve.converged) return fail("flatten did not converge: " + isoparam::to_string(r.solve.status));
  if (r.quality.flipped != 0) return fail("flatten flipped triangles");
  ResampleOptions ro;
  ro.rows = ro.cols = 32;
  ro.domain = GridDomain::UnitDisk;
  const ResampledGrid g = resample(r.surface.mesh, r.uv, ro);
  if (g.inside_count == 0) return fail("resampling found no grid point inside the disk");
  std::printf("consumer: flattened %zu vertices (%s, %lld iterations), resampled %llu of %u points\n",
              r.surface.mesh.num_vertices(), r.solve.solver.c_str(),
              static_cast<long long>(r.solve.iterations),
              static_cast<unsigned long long>(g.inside_count), ro.rows * ro.cols);
#if ISOPARAM_WITH_VIZ
  const std::string picture = (dir / "example1_domain.png").string();
  write_domain_picture(r.surface.mesh, r.uv, domain_lines(r.surface.mesh, r.surface.tags),
                       picture);
  if (!fs::exists(picture) || fs::file_size(picture) < 1000)
    return fail("the domain picture was not written");
  std::printf("consumer: drew %s\n", picture.c_str());
#else
  std::printf("consumer: no pictures in this package (ISOPARAM_BUILD_VIZ=OFF)\n");
#endif
  return 0;
}
