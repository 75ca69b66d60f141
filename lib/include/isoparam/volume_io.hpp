#pragma once
// Readers and writers of volumes. Every reader checks what it reads: a truncated file,
// a header whose sizes do not match the data, zero or overflowing dims, an unknown type
// or encoding, NaN or infinite voxels each throw InvalidInput (bad content) or IoError
// (cannot open/read), with the file name and what is wrong in the message.
#include <cstdint>
#include <memory>
#include <string>

#include "isoparam/volume.hpp"

namespace isoparam {

/// NRRD (NRRD0001..NRRD0005): attached or detached header (data file), raw or gzip
/// encoding, little or big endian; types uint8/int16/uint16/float (int8 is widened to
/// int16, losslessly); "space directions"/"spacings" and "space origin" honoured
/// (axis-aligned directions only; a negative direction is taken as its length).
/// Only dimension 3. Raw data must fill the file exactly after the header (trailing bytes
/// are an error); gzip data must inflate to exactly the declared size, bytes after the
/// gzip stream are ignored. Headers are limited to 1 MiB, and the declared size is checked
/// against the data before voxel memory is allocated.
Volume read_nrrd(const std::string& path);
/// Reads a NRRD from memory (attached header); `name` is used in messages. For fuzzing.
Volume read_nrrd_memory(const void* data, std::size_t size, const std::string& name = "<memory>");

struct NrrdWriteOptions {
  bool gzip = true;
  /// Write the header to `path` (.nhdr) and the data beside it, to
  /// nrrd_detached_data_path(path, gzip); the header names it relative to its folder.
  bool detached = false;
  int gzip_level = 6;  ///< 1 (fastest) .. 9 (smallest)
};
/// Writes a NRRD0004 with "space directions" and "space origin" that reproduce the lattice
/// exactly (shortest round-trip decimal doubles), native endianness. Writes to a temporary
/// "<file>.partial" and renames it, so a failure leaves neither a partial file nor a
/// clobbered old one.
void write_nrrd(const Volume& v, const std::string& path, const NrrdWriteOptions& = {});
/// The data file of a detached header: "x.nhdr" -> "x.raw" / "x.raw.gz"; any other name
/// gets ".raw" / ".raw.gz" appended.
std::string nrrd_detached_data_path(const std::string& header_path, bool gzip);

/// NIfTI-1 .nii / .nii.gz (through nifticlib). Scaling (scl_slope/inter) other than the
/// identity is rejected with a message (it would change the isovalue's meaning).
Volume read_nifti(const std::string& path);

struct RawSpec {
  Index3 dims{0, 0, 0};
  VoxelType type = VoxelType::UInt8;
  bool big_endian = false;
  Vec3 spacing{1, 1, 1};
  Vec3 origin{0, 0, 0};
  std::uint64_t header_bytes = 0;  ///< bytes to skip at the start of the file
};
Volume read_raw(const std::string& path, const RawSpec& spec);
/// Parses "NXxNYxNZ:type[:be]" e.g. "128x128x16:uint16" for the CLI.
RawSpec parse_raw_spec(const std::string& text);

/// OpenVDB FloatGrid (first float grid, or the one named). The grid stays sparse: the
/// field answers sample() through accessors and may_cross() from its active leaves and
/// tiles, so a sparse grid is never densified. Index space of the grid's active bounding
/// box becomes the lattice (voxel size and translation of a uniform linear transform as
/// spacing and origin).
std::unique_ptr<ScalarField> read_vdb(const std::string& path, const std::string& grid = "");
/// Writes a float grid of the volume; voxels whose value equals `background` are inactive.
void write_vdb(const ScalarField& field, const std::string& path, double background,
               const std::string& grid_name = "density");

/// Picks the reader by extension: .nrrd/.nhdr, .nii/.nii.gz, .vdb; .raw needs a RawSpec.
std::unique_ptr<ScalarField> read_field(const std::string& path);

}  // namespace isoparam
