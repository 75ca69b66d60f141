// AtomicFile (atomic_file.hpp): mkstemp beside the output, rename on commit.
#include "isoparam/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <system_error>
#include <vector>

#include "isoparam/error.hpp"

namespace isoparam {

namespace {

std::string errno_text(int e) {
  return e != 0 ? std::error_code(e, std::generic_category()).message() : "unknown error";
}

// The process's umask, read once from /proc/self/status (Linux >= 4.7): umask() can only be
// read by setting it, which would race with files other threads create. Fallback 022.
mode_t process_umask() {
  static const mode_t mask = [] {
    mode_t m = 022;
    if (std::FILE* f = std::fopen("/proc/self/status", "r")) {
      char line[256];
      while (std::fgets(line, sizeof line, f))
        if (std::strncmp(line, "Umask:", 6) == 0) {
          m = static_cast<mode_t>(std::strtoul(line + 6, nullptr, 8));
          break;
        }
      std::fclose(f);
    }
    return m;
  }();
  return mask;
}

}  // namespace

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {
  std::vector<char> name(path_.begin(), path_.end());
  const std::string suffix = ".partial-XXXXXX";
  name.insert(name.end(), suffix.begin(), suffix.end());
  name.push_back('\0');
  errno = 0;
  const int fd = ::mkostemp(name.data(), O_CLOEXEC);
  if (fd < 0)
    throw IoError("cannot create '" + path_ + "': " + errno_text(errno) +
                  "; check that its folder exists and is writable");
  temp_.assign(name.data());
  ::fchmod(fd, 0666 & ~process_umask());  // mkstemp makes 0600
  file_ = ::fdopen(fd, "wb");
  if (!file_) {
    const int e = errno;
    ::close(fd);
    std::remove(temp_.c_str());
    throw IoError("cannot create '" + path_ + "': " + errno_text(e));
  }
}

AtomicFile::~AtomicFile() {
  if (file_) std::fclose(file_);
  if (!committed_) std::remove(temp_.c_str());
}

void AtomicFile::write(std::string_view bytes) {
  if (!file_) throw IoError("cannot write '" + path_ + "': the file is closed");
  errno = 0;
  if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size())
    throw IoError("cannot write '" + path_ + "': " + errno_text(errno) +
                  "; check the free space (nothing was written under that name)");
}

void AtomicFile::close_file() {
  if (!file_) return;
  std::FILE* f = file_;
  file_ = nullptr;
  errno = 0;
  if (std::fclose(f) != 0)
    throw IoError("cannot write '" + path_ + "': closing failed: " + errno_text(errno) +
                  "; check the free space (nothing was written under that name)");
}

void AtomicFile::commit() {
  close_file();
  errno = 0;
  if (std::rename(temp_.c_str(), path_.c_str()) != 0)
    throw IoError("cannot write '" + path_ + "': renaming " + temp_ + " into place failed: " +
                  errno_text(errno));
  committed_ = true;
}

void write_file_atomically(const std::string& path, std::string_view bytes,
                           const std::string& what) {
  AtomicFile f(path);
  try {
    f.write(bytes);
    f.commit();
  } catch (const IoError& e) {
    throw IoError(what + ": " + e.what());
  }
}

}  // namespace isoparam
