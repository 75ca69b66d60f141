// write_ply_distributed (distributed.hpp): one binary PLY from the ranks' parts, each rank
// writing its records at their offsets with MPI-IO. The header is write_ply's for the whole
// counts, a vertex record and a triangle record have fixed sizes (mesh_io.hpp), and rank r's
// vertices and triangles follow those of ranks 0..r-1, so the offsets are the part's global
// ids times the record sizes. The file is an AtomicFile's temporary, renamed by the root
// only when every rank wrote its part.
#include <algorithm>
#include <climits>
#include <cmath>
#include <filesystem>
#include <limits>
#include <optional>

#include "collective.hpp"
#include "isoparam/atomic_file.hpp"
#include "isoparam/distributed.hpp"
#include "isoparam/error.hpp"
#include "isoparam/mesh_io.hpp"

namespace isoparam {

using detail::collectively;
using detail::comm_rank;

namespace {

std::string mpi_error_text(int code) {
  char text[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(code, text, &len);
  return std::string(text, static_cast<std::size_t>(std::max(len, 0)));
}

}  // namespace

void write_ply_distributed(MPI_Comm comm, const DistributedMesh& part, const std::string& path,
                           const DistributedWriteOptions& opt, int root) {
  const int rank = comm_rank(comm);
  const std::size_t nv = part.positions.size(), nt = part.triangles.size();
  const std::size_t vrec = ply_vertex_record_bytes(opt.tags, opt.uv);
  detail::CollectiveCancel cancel(comm, opt.progress_hook);
  cancel.check("write", 0.0);
  std::optional<AtomicFile> file;  // on the root: the temporary, removed unless committed
  std::vector<char> temp_name;
  collectively(comm, [&] {
    if ((opt.tags && part.tags.size() != nv) || (opt.uv && part.uv.size() != nv))
      throw InvalidInput("write_ply_distributed: rank " + std::to_string(rank) + " has " +
                         std::to_string(nv) + " positions, " + std::to_string(part.tags.size()) +
                         " tags and " + std::to_string(part.uv.size()) +
                         " uv points; give one tag and one uv point per vertex (or leave "
                         "DistributedWriteOptions::tags / uv off)");
    if (part.global_vertices > std::numeric_limits<std::uint32_t>::max())
      throw InvalidInput("write_ply_distributed: " + std::to_string(part.global_vertices) +
                         " vertices are more than PLY's uint vertex indices hold");
    if (part.vertex_offset + nv > part.global_vertices ||
        part.triangle_offset + nt > part.global_triangles)
      throw InvalidInput("write_ply_distributed: rank " + std::to_string(rank) +
                         "'s part lies outside the global counts");
    for (std::size_t v = 0; v < nv; ++v) {
      const Vec3& p = part.positions[v];
      bool ok = std::isfinite(p[0]) && std::isfinite(p[1]) && std::isfinite(p[2]);
      if (opt.uv) ok = ok && std::isfinite(part.uv[v][0]) && std::isfinite(part.uv[v][1]);
      if (!ok)
        throw InvalidInput("write_ply_distributed: vertex " +
                           std::to_string(part.vertex_offset + v) + " of '" + path +
                           "' has a non-finite position or uv; nothing was written");
    }
    for (std::size_t t = 0; t < nt; ++t)
      for (const std::uint32_t c : part.triangles[t])
        if (c >= part.global_vertices)
          throw InvalidInput("write_ply_distributed: triangle " +
                             std::to_string(part.triangle_offset + t) + " refers to vertex " +
                             std::to_string(c) + " of " + std::to_string(part.global_vertices));
    if (rank == root) {
      file.emplace(path);  // IoError naming path when the folder is missing or not writable
      file->close_file();
      const std::string& t = file->temp_path();
      temp_name.assign(t.begin(), t.end());
    }
  });
  detail::broadcast(comm, temp_name, root);
  const std::string temp(temp_name.begin(), temp_name.end());
  const std::string header = ply_header(part.global_vertices, part.global_triangles, opt.tags,
                                        opt.uv);
  const auto hsize = static_cast<MPI_Offset>(header.size());
  // This rank's vertex records and triangle records: two contiguous pieces of the file.
  const MPI_Offset vertices_at = hsize + static_cast<MPI_Offset>(part.vertex_offset * vrec);
  const MPI_Offset triangles_at =
      hsize + static_cast<MPI_Offset>(part.global_vertices * vrec +
                                      part.triangle_offset * kPlyTriangleRecordBytes);

  MPI_File fh = MPI_FILE_NULL;
  const int open_rc = MPI_File_open(comm, temp.c_str(), MPI_MODE_WRONLY, MPI_INFO_NULL, &fh);
  collectively(comm, [&] {
    if (open_rc != MPI_SUCCESS)
      throw IoError("cannot write '" + path + "': rank " + std::to_string(rank) +
                    " cannot open its temporary: " + mpi_error_text(open_rc));
  });
  // Each rank writes its pieces with independent writes (MPI_File_write_at), buffer_bytes
  // at a time. Not MPI_File_write_at_all: Open MPI 4.1.4's collective write returned
  // MPI_SUCCESS here after its aggregators' pwritev had failed (EFBIG under a file-size
  // limit: the test below), and the truncated file would have been renamed; the
  // independent write returns the error of this rank's own pwrite.
  const std::size_t chunk = std::max(opt.buffer_bytes, vrec);
  const std::uint64_t vper = chunk / vrec, tper = chunk / kPlyTriangleRecordBytes;
  std::vector<char> buf(
      std::min<std::size_t>(chunk, std::max(nv * vrec, nt * kPlyTriangleRecordBytes)));
  std::string failure;
  auto write_at = [&](MPI_Offset at, const char* from, std::size_t bytes) {
    MPI_Status st;
    const int rc = MPI_File_write_at(fh, at, from, static_cast<int>(bytes), MPI_BYTE, &st);
    int written = 0;
    if (rc == MPI_SUCCESS) MPI_Get_count(&st, MPI_BYTE, &written);
    if (rc != MPI_SUCCESS)
      failure = mpi_error_text(rc);
    else if (static_cast<std::size_t>(written) != bytes)
      failure = std::to_string(written) + " of " + std::to_string(bytes) + " bytes written";
  };
  if (rank == root) write_at(0, header.data(), header.size());
  for (std::uint64_t v = 0; v < nv && failure.empty(); v += vper) {
    const std::uint64_t end = std::min<std::uint64_t>(nv, v + vper);
    char* e = buf.data();
    for (std::uint64_t i = v; i < end; ++i)
      e = store_ply_vertex(e, part.positions[i], opt.tags ? &part.tags[i] : nullptr,
                           opt.uv ? &part.uv[i] : nullptr);
    write_at(vertices_at + static_cast<MPI_Offset>(v * vrec), buf.data(),
             static_cast<std::size_t>(e - buf.data()));
  }
  for (std::uint64_t t = 0; t < nt && failure.empty(); t += tper) {
    const std::uint64_t end = std::min<std::uint64_t>(nt, t + tper);
    char* e = buf.data();
    for (std::uint64_t i = t; i < end; ++i) e = store_ply_triangle(e, part.triangles[i]);
    write_at(triangles_at + static_cast<MPI_Offset>(t * kPlyTriangleRecordBytes), buf.data(),
             static_cast<std::size_t>(e - buf.data()));
  }
  const int close_rc = MPI_File_close(&fh);
  if (failure.empty() && close_rc != MPI_SUCCESS) failure = mpi_error_text(close_rc);
  collectively(comm, [&] {
    if (!failure.empty())
      throw IoError("cannot write '" + path + "': rank " + std::to_string(rank) + ": " +
                    failure + "; check the free space (the file under that name was left as "
                    "it was)");
  });
  cancel.check("write", 1.0);
  collectively(comm, [&] {
    if (rank != root) return;
    // Every byte is there: the size the counts give (a second check of the writes).
    const std::uint64_t expected = header.size() + part.global_vertices * vrec +
                                   part.global_triangles * kPlyTriangleRecordBytes;
    std::error_code ec;
    const std::uint64_t size = std::filesystem::file_size(temp, ec);
    if (ec || size != expected)
      throw IoError("cannot write '" + path + "': its temporary holds " +
                    (ec ? ec.message() : std::to_string(size) + " bytes") + ", not " +
                    std::to_string(expected) + "; check the free space (the file under that "
                    "name was left as it was)");
    file->commit();
  });
}

}  // namespace isoparam
