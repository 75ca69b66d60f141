#pragma once
// Outputs that lose nothing: every file the library (and the CLI) writes goes to a unique
// temporary in the same folder ("<name>.partial-XXXXXX") and is renamed over the output
// when complete. A failed or cancelled write removes its temporary; a killed process can
// leave one behind, but never a truncated file under the output's name, and an older file
// there stays intact until the new one replaces it in one rename. No fsync: this protects
// against failures of the process, not of the machine.
//
// Thread-safety: distinct AtomicFile objects may be used from different threads at once,
// also for the same output path (the temporaries are distinct; the last rename wins).
#include <cstdio>
#include <string>
#include <string_view>

namespace isoparam {

class AtomicFile {
 public:
  /// Creates the temporary beside `path` (throws IoError naming path when the folder is
  /// missing or not writable). Its permissions are those a plain create would give.
  explicit AtomicFile(std::string path);
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;
  /// Unless committed: closes and removes the temporary.
  ~AtomicFile();

  const std::string& path() const { return path_; }
  /// The temporary's name, for writers that open files by name (libpng, libtiff,
  /// OpenVDB): they write it, close it, then call commit().
  const std::string& temp_path() const { return temp_; }
  /// The temporary open for writing (binary); null after close_file() or commit().
  std::FILE* file() const { return file_; }
  /// Writes all bytes; throws IoError naming the output on failure.
  void write(std::string_view bytes);
  /// Closes the stream (for writers that reopen temp_path() themselves); throws IoError.
  void close_file();
  /// Closes the stream if open, and renames the temporary over path(). Throws IoError
  /// (and removes the temporary) when either fails.
  void commit();

 private:
  std::string path_, temp_;
  std::FILE* file_ = nullptr;
  bool committed_ = false;
};

/// Writes `bytes` to `path` through an AtomicFile; `what` names the output in messages
/// ("report JSON").
void write_file_atomically(const std::string& path, std::string_view bytes,
                           const std::string& what = "output");

}  // namespace isoparam
