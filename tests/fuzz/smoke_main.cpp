// A deterministic stand-in for libFuzzer, so that every build (g++ included) smoke-tests
// the fuzz targets: the target's seeds (valid files made in-process) must be accepted,
// then N mutations of them (bit flips, interesting values, truncations, insertions,
// deletions, splices, header field and line changes) must each be accepted or rejected
// with InvalidInput/IoError. Any other exception fails the run; a crash is caught by a
// signal handler that saves the input before the process dies.
//
//   fuzz_<format>_smoke [--iterations N] [--seed S] [--write-corpus DIR] [FILE...]
// FILE arguments are run once each (to replay a saved input) instead of the mutations.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz/fuzz_target.hpp"

#ifndef ISOPARAM_FUZZ_FORMAT
#define ISOPARAM_FUZZ_FORMAT "unknown"
#endif

namespace {

// The input being run, for the crash handler (written once per iteration; read only in
// the handler, which saves it with async-signal-safe calls).
const std::string* g_current = nullptr;
char g_crash_path[256] = "fuzz-" ISOPARAM_FUZZ_FORMAT "-crash.bin";

extern "C" void on_crash(int sig) {
  if (g_current) {
    const int fd = ::open(g_crash_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (fd >= 0) {
      const char* p = g_current->data();
      std::size_t left = g_current->size();
      while (left > 0) {
        const ssize_t w = ::write(fd, p, left);
        if (w <= 0) break;
        p += w;
        left -= static_cast<std::size_t>(w);
      }
      ::close(fd);
    }
    static const char msg[] = "\nfuzz smoke: crashed; input saved to ";
    [[maybe_unused]] auto r1 = ::write(2, msg, sizeof msg - 1);
    [[maybe_unused]] auto r2 = ::write(2, g_crash_path, std::strlen(g_crash_path));
    [[maybe_unused]] auto r3 = ::write(2, "\n", 1);
  }
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

/// splitmix64: small, fast, the same sequence on every platform.
class Rng {
 public:
  explicit Rng(std::uint64_t s) : s_(s) {}
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(next() % n); }
  bool coin() { return (next() & 1) != 0; }

 private:
  std::uint64_t s_;
};

/// A position, half of the time inside the first 512 bytes (where headers are).
std::size_t pick_pos(Rng& r, std::size_t size) {
  if (size == 0) return 0;
  if (r.coin()) return r.below(std::min<std::size_t>(size, 512));
  return r.below(size);
}

/// The "field: value" lines of a text header: (start, end) of each value.
std::vector<std::pair<std::size_t, std::size_t>> header_values(const std::string& s) {
  std::vector<std::pair<std::size_t, std::size_t>> out;
  const std::size_t limit = std::min<std::size_t>(s.size(), 4096);
  std::size_t pos = 0;
  while (pos < limit) {
    std::size_t nl = s.find('\n', pos);
    if (nl == std::string::npos || nl > limit) break;
    if (nl == pos) break;  // blank line: end of header
    const std::size_t c = s.find(": ", pos);
    if (c != std::string::npos && c < nl) out.emplace_back(c + 2, nl);
    pos = nl + 1;
  }
  return out;
}

struct Mutator {
  const std::vector<std::string>& seeds;
  const std::vector<std::string>& dict;
  Rng rng;

  std::string mutate(std::string s, std::string& what) {
    const int rounds = 1 + static_cast<int>(rng.below(3));
    for (int q = 0; q < rounds; ++q) {
      switch (rng.below(10)) {
        case 0: {  // flip 1-4 bits
          if (s.empty()) break;
          const std::size_t p = pick_pos(rng, s.size());
          const int bits = 1 + static_cast<int>(rng.below(4));
          for (int b = 0; b < bits; ++b) s[p] = static_cast<char>(s[p] ^ (1 << rng.below(8)));
          what += " flip@" + std::to_string(p);
          break;
        }
        case 1: {  // interesting byte
          if (s.empty()) break;
          static const unsigned char kBytes[] = {0, 1, 0x7f, 0x80, 0xff, '\n', ':', ' ', '-', '9'};
          const std::size_t p = pick_pos(rng, s.size());
          s[p] = static_cast<char>(kBytes[rng.below(sizeof kBytes)]);
          what += " byte@" + std::to_string(p);
          break;
        }
        case 2: {  // interesting 2/4/8-byte value (binary header fields)
          static const std::int64_t kVals[] = {0,
                                               1,
                                               -1,
                                               2,
                                               3,
                                               4,
                                               7,
                                               255,
                                               256,
                                               348,
                                               352,
                                               0x7fff,
                                               -32768,
                                               0xffff,
                                               0x10000,
                                               0x7fffffff,
                                               -2147483647 - 1,
                                               0x40000000,
                                               1ll << 40};
          const std::size_t width = std::size_t{2} << rng.below(3);
          if (s.size() < width) break;
          const std::size_t p = pick_pos(rng, s.size() - width + 1);
          const std::int64_t v = kVals[rng.below(sizeof kVals / sizeof kVals[0])];
          std::memcpy(s.data() + p, &v, width);  // little-endian low bytes
          if (rng.coin())
            std::reverse(s.begin() + static_cast<std::ptrdiff_t>(p),
                         s.begin() + static_cast<std::ptrdiff_t>(p + width));
          what += " int" + std::to_string(width * 8) + "@" + std::to_string(p);
          break;
        }
        case 3: {  // truncate
          const std::size_t n = rng.coin() ? rng.below(s.size() + 1)
                                           : s.size() - std::min(s.size(), 1 + rng.below(16));
          s.resize(n);
          what += " cut@" + std::to_string(n);
          break;
        }
        case 4: {  // insert random bytes
          const std::size_t p = pick_pos(rng, s.size() + 1);
          std::string ins(1 + rng.below(16), '\0');
          for (char& c : ins) c = static_cast<char>(rng.next());
          s.insert(std::min(p, s.size()), ins);
          what += " insert@" + std::to_string(p);
          break;
        }
        case 5: {  // delete a range
          if (s.empty()) break;
          const std::size_t p = pick_pos(rng, s.size());
          const std::size_t n = std::min(s.size() - p, 1 + rng.below(32));
          s.erase(p, n);
          what += " erase@" + std::to_string(p);
          break;
        }
        case 6: {  // duplicate a range elsewhere
          if (s.empty()) break;
          const std::size_t p = rng.below(s.size());
          const std::size_t n = std::min(s.size() - p, 1 + rng.below(64));
          const std::string chunk = s.substr(p, n);
          s.insert(rng.below(s.size() + 1), chunk);
          what += " dup@" + std::to_string(p);
          break;
        }
        case 7: {  // splice with another seed
          const std::string& o = seeds[rng.below(seeds.size())];
          const std::size_t a = rng.below(s.size() + 1);
          const std::size_t b = rng.below(o.size() + 1);
          s = s.substr(0, a) + o.substr(b);
          what += " splice@" + std::to_string(a);
          break;
        }
        case 8:
        case 9: {  // text header: replace a field's value, or drop/duplicate a line
          const auto vals = header_values(s);
          if (vals.empty() || dict.empty()) {
            if (!s.empty()) s[pick_pos(rng, s.size())] = static_cast<char>(rng.next());
            what += " rand";
            break;
          }
          const auto [b, e] = vals[rng.below(vals.size())];
          const std::size_t line_start =
              s.rfind('\n', b) == std::string::npos ? 0 : s.rfind('\n', b) + 1;
          switch (rng.below(4)) {
            case 0:
              s.erase(line_start, e + 1 - line_start);
              what += " dropline@" + std::to_string(line_start);
              break;
            case 1:
              s.insert(line_start, s.substr(line_start, e + 1 - line_start));
              what += " dupline@" + std::to_string(line_start);
              break;
            default: {
              const std::string& tok = dict[rng.below(dict.size())];
              s.replace(b, e - b, tok);
              what += " value@" + std::to_string(b) + "='" + tok + "'";
            }
          }
          break;
        }
      }
    }
    return s;
  }
};

bool run(const std::string& input, bool& accepted, std::string& error) {
  g_current = &input;
  try {
    accepted =
        isoparam::fuzz::run_one(reinterpret_cast<const std::uint8_t*>(input.data()), input.size());
  } catch (const std::exception& e) {
    error = e.what();
    g_current = nullptr;
    return false;
  } catch (...) {
    error = "a non-standard exception";
    g_current = nullptr;
    return false;
  }
  g_current = nullptr;
  return true;
}

void save(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

}  // namespace

int main(int argc, char** argv) {
  long iterations = 2000;
  std::uint64_t seed = 0x15094A7Aull;
  std::string corpus;
  std::vector<std::string> files;
  for (int a = 1; a < argc; ++a) {
    const std::string_view arg(argv[a]);
    if (arg == "--iterations" && a + 1 < argc) {
      iterations = std::strtol(argv[++a], nullptr, 10);
    } else if (arg == "--seed" && a + 1 < argc) {
      seed = std::strtoull(argv[++a], nullptr, 10);
    } else if (arg == "--write-corpus" && a + 1 < argc) {
      corpus = argv[++a];
    } else if (arg.starts_with("--")) {
      std::fprintf(stderr, "usage: %s [--iterations N] [--seed S] [--write-corpus DIR] [FILE...]\n",
                   argv[0]);
      return 2;
    } else {
      files.emplace_back(arg);
    }
  }
  for (int sig : {SIGSEGV, SIGABRT, SIGBUS, SIGFPE, SIGILL}) std::signal(sig, on_crash);

  const char* fmt = ISOPARAM_FUZZ_FORMAT;
  if (!files.empty()) {  // replay
    int bad = 0;
    for (const auto& f : files) {
      const std::string in = isoparam::fuzz::read_file(f);
      bool accepted = false;
      std::string error;
      if (!run(in, accepted, error)) {
        std::fprintf(stderr, "%s: FAILED: %s\n", f.c_str(), error.c_str());
        ++bad;
      } else {
        std::printf("%s: %s\n", f.c_str(), accepted ? "accepted" : "rejected");
      }
    }
    return bad ? 1 : 0;
  }

  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<std::string> seeds = isoparam::fuzz::seeds();
  const std::vector<std::string> dict = isoparam::fuzz::dictionary();
  if (seeds.empty()) {
    std::fprintf(stderr, "fuzz.%s: no seeds\n", fmt);
    return 1;
  }
  if (!corpus.empty()) {
    std::filesystem::create_directories(corpus);
    for (std::size_t q = 0; q < seeds.size(); ++q)
      save(corpus + "/seed" + std::to_string(q), seeds[q]);
  }
  for (std::size_t q = 0; q < seeds.size(); ++q) {
    bool accepted = false;
    std::string error;
    if (!run(seeds[q], accepted, error) || !accepted) {
      std::fprintf(stderr, "fuzz.%s: seed %zu is not accepted%s%s\n", fmt, q,
                   error.empty() ? "" : ": ", error.c_str());
      save(std::string("fuzz-") + fmt + "-seed.bin", seeds[q]);
      return 1;
    }
  }

  Mutator m{seeds, dict, Rng(seed)};
  long accepted_count = 0;
  for (long it = 0; it < iterations; ++it) {
    std::string what;
    const std::string input = m.mutate(seeds[m.rng.below(seeds.size())], what);
    bool accepted = false;
    std::string error;
    if (!run(input, accepted, error)) {
      const std::string path = std::string("fuzz-") + fmt + "-failure.bin";
      save(path, input);
      std::fprintf(stderr,
                   "fuzz.%s: iteration %ld (%s): an exception other than InvalidInput/IoError: "
                   "%s\ninput saved to %s (replay: %s %s)\n",
                   fmt, it, what.c_str(), error.c_str(), path.c_str(), argv[0], path.c_str());
      return 1;
    }
    accepted_count += accepted;
  }
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "fuzz.%s: %zu seeds accepted, %ld mutations run (%ld accepted, %ld rejected) in %.2f s\n",
      fmt, seeds.size(), iterations, accepted_count, iterations - accepted_count, s);
  return 0;
}
