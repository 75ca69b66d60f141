#pragma once
// What every fuzz target (fuzz_<format>.cpp) provides. A target is linked either with
// libFuzzer (-fsanitize=fuzzer), which calls LLVMFuzzerTestOneInput, or with
// smoke_main.cpp, a deterministic mutation driver that also uses seeds() and
// dictionary(). Readers may reject an input only with InvalidInput or IoError; any other
// exception escapes run_one() and is a failure (libFuzzer reports it as a crash).
#include <fcntl.h>
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

namespace isoparam::fuzz {

/// Reads one input: true if the reader accepted it, false if it rejected it with
/// InvalidInput or IoError. Checks properties of accepted inputs (and throws
/// std::logic_error when one does not hold).
bool run_one(const std::uint8_t* data, std::size_t size);

/// Valid small inputs of the format, made in-process.
std::vector<std::string> seeds();

/// Tokens the mutator substitutes for header values ("field: value" text headers).
std::vector<std::string> dictionary();

/// A scratch file for readers that take a path, unique to this process, removed at exit.
/// It lives in /dev/shm when there is one (rewriting a file there costs microseconds, on
/// some disks truncating one costs milliseconds) and is rewritten in place.
class ScratchFile {
 public:
  explicit ScratchFile(const std::string& suffix) {
    std::error_code ec;
    const std::filesystem::path shm("/dev/shm");
    const std::filesystem::path dir =
        std::filesystem::is_directory(shm, ec) && ::access("/dev/shm", W_OK) == 0
            ? shm
            : std::filesystem::temp_directory_path();
    path_ = (dir / ("isoparam-fuzz-" + std::to_string(::getpid()) + suffix)).string();
    fd_ = ::open(path_.c_str(), O_RDWR | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd_ < 0) throw std::runtime_error("fuzz harness: cannot create scratch file " + path_);
  }
  ScratchFile(const ScratchFile&) = delete;
  ScratchFile& operator=(const ScratchFile&) = delete;
  ~ScratchFile() {
    ::close(fd_);
    std::remove(path_.c_str());
  }
  const std::string& path() const { return path_; }
  void write(const std::uint8_t* data, std::size_t size) const {
    std::size_t done = 0;
    while (done < size) {
      const ssize_t w = ::pwrite(fd_, data + done, size - done, static_cast<off_t>(done));
      if (w <= 0) throw std::runtime_error("fuzz harness: cannot write scratch file " + path_);
      done += static_cast<std::size_t>(w);
    }
    if (::ftruncate(fd_, static_cast<off_t>(size)) != 0)
      throw std::runtime_error("fuzz harness: cannot truncate scratch file " + path_);
  }

 private:
  std::string path_;
  int fd_ = -1;
};

inline std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

/// Fails (std::logic_error) when a property of an accepted input does not hold.
inline void require(bool ok, const std::string& what) {
  if (!ok) throw std::logic_error("property violated: " + what);
}

}  // namespace isoparam::fuzz
