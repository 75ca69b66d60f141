// Fuzz target: NIfTI-1. The bytes go to a scratch .nii file, or .nii.gz when they start
// with the gzip magic (nifticlib picks the decoder by extension).
#include <nifti1_io.h>

#include <cstring>
#include <string>
#include <vector>

#include "fuzz/fuzz_target.hpp"
#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam::fuzz {

bool run_one(const std::uint8_t* data, std::size_t size) {
  static const ScratchFile plain(".nii");
  static const ScratchFile gz(".nii.gz");
  const bool is_gz = size >= 2 && data[0] == 0x1f && data[1] == 0x8b;
  const ScratchFile& file = is_gz ? gz : plain;
  file.write(data, size);
  try {
    const Volume v = read_nifti(file.path());
    const Lattice& l = v.lattice();
    if (l.points() <= (1 << 20)) {
      std::vector<float> out(static_cast<std::size_t>(l.points()));
      v.sample(l.box(), out);
    }
    return true;
  } catch (const InvalidInput&) {
    return false;
  } catch (const IoError&) {
    return false;
  }
}

namespace {

struct Free {
  void operator()(nifti_image* p) const { nifti_image_free(p); }
};

std::string write_seed(const std::string& suffix, int datatype, const std::vector<int>& dims,
                       bool sform) {
  int d[8] = {static_cast<int>(dims.size()), 1, 1, 1, 1, 1, 1, 1};
  for (std::size_t q = 0; q < dims.size(); ++q) d[q + 1] = dims[q];
  std::unique_ptr<nifti_image, Free> nim(nifti_make_new_nim(d, datatype, 1));
  auto* bytes = static_cast<unsigned char*>(nim->data);
  for (std::size_t q = 0; q < nim->nvox * static_cast<std::size_t>(nim->nbyper); ++q)
    bytes[q] = static_cast<unsigned char>(q * 13 + 5);
  if (datatype == DT_FLOAT32) {
    auto* f = static_cast<float*>(nim->data);
    for (std::size_t q = 0; q < nim->nvox; ++q) f[q] = static_cast<float>(q) * 0.25f - 3.0f;
  }
  nim->dx = nim->pixdim[1] = 0.5f;
  nim->dy = nim->pixdim[2] = 2.0f;
  nim->dz = nim->pixdim[3] = 1.5f;
  if (sform) {
    nim->sform_code = 1;
    nim->sto_xyz.m[0][0] = 0.5f;
    nim->sto_xyz.m[1][1] = 2.0f;
    nim->sto_xyz.m[2][2] = 1.5f;
    nim->sto_xyz.m[0][3] = 4.0f;
    nim->sto_xyz.m[3][3] = 1.0f;
  }
  const ScratchFile tmp(".seed" + suffix);
  nifti_set_filenames(nim.get(), tmp.path().c_str(), 0, 1);
  nifti_image_write(nim.get());
  return read_file(tmp.path());
}

}  // namespace

std::vector<std::string> seeds() {
  return {write_seed(".nii", DT_UINT8, {4, 3, 2}, false),
          write_seed(".nii", DT_INT16, {3, 3, 2, 1}, true),
          write_seed(".nii", DT_FLOAT32, {2, 3, 4}, false),
          write_seed(".nii", DT_INT8, {4, 2, 2}, false),
          write_seed(".nii.gz", DT_UINT16, {3, 2, 2}, true)};
}

std::vector<std::string> dictionary() { return {}; }  // a binary header

}  // namespace isoparam::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  isoparam::fuzz::run_one(data, size);
  return 0;
}
