// Picks a volume reader by file extension (case-insensitive).
#include <memory>
#include <string>

#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam {
namespace {

bool ends_with(const std::string& s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  for (std::size_t q = 0; q < suffix.size(); ++q) {
    char c = s[s.size() - suffix.size() + q];
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
    if (c != suffix[q]) return false;
  }
  return true;
}

}  // namespace

std::unique_ptr<ScalarField> read_field(const std::string& path) {
  if (ends_with(path, ".nrrd") || ends_with(path, ".nhdr"))
    return std::make_unique<Volume>(read_nrrd(path));
  if (ends_with(path, ".nii") || ends_with(path, ".nii.gz"))
    return std::make_unique<Volume>(read_nifti(path));
  if (ends_with(path, ".vdb")) return read_vdb(path);
  if (ends_with(path, ".raw"))
    throw InvalidInput(path +
                       ": a raw volume has no header: give its dims and type (a RawSpec, "
                       "e.g. 128x128x16:uint16) and read it with read_raw");
  throw InvalidInput(path +
                     ": unknown volume format; supported extensions: .nrrd, .nhdr (NRRD), "
                     ".nii, .nii.gz (NIfTI-1), .vdb (OpenVDB); raw data need a RawSpec "
                     "(read_raw)");
}

}  // namespace isoparam
