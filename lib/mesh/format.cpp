#include "format.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <filesystem>
#include <system_error>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include "isoparam/error.hpp"

namespace isoparam::detail {

namespace {

std::string errno_text(int e) {
  return e != 0 ? std::error_code(e, std::generic_category()).message() : "unknown error";
}

// The smallest i < n with bad(i), or n: blocks in parallel, each stopping at its first.
// (A block's scan does not look at the others': a valid mesh, the common case, has none.)
template <class F>
std::size_t first_where(std::size_t n, const F& bad) {
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, n, std::size_t{1} << 16), n,
      [&](const tbb::blocked_range<std::size_t>& r, std::size_t first) {
        if (first < r.begin()) return first;  // one before this block is bad already
        for (std::size_t i = r.begin(); i < r.end(); ++i)
          if (bad(i)) return std::min(i, first);
        return first;
      },
      [](std::size_t a, std::size_t b) { return std::min(a, b); });
}

}  // namespace

MeshOutputFile::MeshOutputFile(std::string path, std::size_t capacity, const ProgressHook& hook,
                               std::uint64_t expected_bytes)
    : path_(std::move(path)),
      capacity_(std::max<std::size_t>(capacity, 4096)),
      progress_(hook),
      expected_(expected_bytes) {
  buf_.reset(new char[capacity_]);  // before the file exists: nothing to clean up if it throws
  out_.emplace(path_);              // a temporary beside path_; path_ is untouched until finish()
  file_ = out_->file();
  // Our buffer is the only one: no copy through stdio's.
  std::setvbuf(file_, nullptr, _IONBF, 0);
}

MeshOutputFile::~MeshOutputFile() = default;  // out_ removes an unfinished temporary

void MeshOutputFile::fail(const std::string& what) {
  const int e = errno;
  file_ = nullptr;
  out_.reset();
  throw IoError("cannot write '" + path_ + "': " + what + ": " + errno_text(e) +
                " (the partial file was removed)");
}

void MeshOutputFile::flush() {
  if (used_ == 0 || !file_) return;
  errno = 0;
  if (std::fwrite(buf_.get(), 1, used_, file_) != used_) fail("write failed");
  written_ += used_;
  used_ = 0;
  report();
}

void MeshOutputFile::write_direct(const char* p, std::size_t n) {
  if (!file_) return;  // failed already (the pipeline is being cancelled)
  errno = 0;
  if (std::fwrite(p, 1, n, file_) != n) fail("write failed");
  written_ += n;
  report();
}

void MeshOutputFile::report() {
  progress_.report(
      "write", expected_ ? static_cast<double>(written_) / static_cast<double>(expected_) : 0.0);
}

void MeshOutputFile::write(std::string_view s) {
  while (!s.empty()) {
    const std::size_t n = std::min(s.size(), capacity_);
    char* p = reserve(n);
    std::memcpy(p, s.data(), n);
    advance(p + n);
    s.remove_prefix(n);
  }
}

void MeshOutputFile::finish() {
  flush();
  progress_.done("write");  // before the rename: a cancel here still leaves no output
  file_ = nullptr;
  out_->commit();  // throws IoError; out_ then removes the temporary
}

IndexText::IndexText(std::size_t n, std::uint32_t base, std::uint32_t limit) : base_(base) {
  limit = std::min(limit, kLimit);
  size_ = limit > base ? static_cast<std::uint32_t>(std::min<std::size_t>(n, limit - base)) : 0;
  if (size_ == 0) return;
  block_ = LargeBlock(std::size_t{9} * size_);
  auto* const words = block_.as<std::uint64_t>();
  auto* const len = reinterpret_cast<std::uint8_t*>(block_.as() + std::size_t{8} * size_);
  tbb::parallel_for(tbb::blocked_range<std::uint32_t>(0, size_, 1u << 15),
                    [&](const tbb::blocked_range<std::uint32_t>& r) {
                      // Two indices from one ascii16.
                      std::uint32_t v = r.begin();
                      for (; v + 1 < r.end(); v += 2) {
                        const std::uint32_t a = v + base_, b = a + 1;
                        const Words w = ascii16(a, b);
                        const DigitWord da = strip_zeros(w.hi, a), db = strip_zeros(w.lo, b);
                        words[v] = da.word;
                        words[v + 1] = db.word;
                        len[v] = static_cast<std::uint8_t>(da.len);
                        len[v + 1] = static_cast<std::uint8_t>(db.len);
                      }
                      if (v < r.end()) {
                        const DigitWord d = digit_word(v + base_);
                        words[v] = d.word;
                        len[v] = static_cast<std::uint8_t>(d.len);
                      }
                    });
  words_ = words;
  len_ = len;
}

namespace {

// One face line as View::put writes its indices.
template <bool kTwice>
char* face_line(char* s, const IndexText::View& text, const Triangle& tri, char key) noexcept {
  *s++ = key;
  for (int c = 0; c < 3; ++c) {
    *s = ' ';
    s = text.put(s + 1, tri[c]);
    if constexpr (kTwice) {
      *s = '/';
      s = text.put(s + 1, tri[c]);
    }
  }
  *s++ = '\n';
  return s;
}

template <bool kTwice>
char* faces_scalar(char* s, const IndexText::View& text, const Triangle* t, std::size_t n,
                   char key) noexcept {
  for (std::size_t f = 0; f < n; ++f) s = face_line<kTwice>(s, text, t[f], key);
  return s;
}

#if defined(__x86_64__) && defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define ISOPARAM_VBMI __attribute__((target("avx512f,avx512bw,avx512vbmi")))

// For every three lengths (1-8 digits each): the line's bytes as indices into a 64-byte
// source holding the three words at 0, 8, 16 and the key, ' ', '/', '\n' at 24-27.
struct FaceShuffles {
  alignas(64) std::uint8_t index[2][512][64];
  std::uint8_t length[2][512];
  FaceShuffles() {
    for (int twice = 0; twice < 2; ++twice)
      for (int code = 0; code < 512; ++code) {
        std::uint8_t* x = index[twice][code];
        int o = 0;
        x[o++] = 24;
        for (int c = 0; c < 3; ++c) {
          const int len = (code >> (3 * (2 - c)) & 7) + 1;
          for (int r = 0; r < 1 + twice; ++r) {
            x[o++] = r == 0 ? 25 : 26;
            for (int d = 0; d < len; ++d) x[o++] = static_cast<std::uint8_t>(8 * c + d);
          }
        }
        x[o++] = 27;
        length[twice][code] = static_cast<std::uint8_t>(o);
        while (o < 64) x[o++] = 27;
      }
  }
};

template <bool kTwice>
ISOPARAM_VBMI char* faces_vbmi(char* s, const IndexText::View& text, const Triangle* t, std::size_t n,
                               char key) noexcept {
  static const FaceShuffles table;
  const auto& index = table.index[kTwice];
  const std::uint8_t* length = table.length[kTwice];
  const std::uint64_t tail = static_cast<std::uint8_t>(key) | std::uint64_t{' '} << 8 |
                             std::uint64_t{'/'} << 16 | std::uint64_t{'\n'} << 24;
  for (std::size_t f = 0; f < n; ++f) {
    const Triangle tri = t[f];
    if (std::max({tri[0], tri[1], tri[2]}) >= text.size) [[unlikely]] {
      s = face_line<kTwice>(s, text, tri, key);
      continue;
    }
    const unsigned code = (text.len[tri[0]] - 1u) << 6 | (text.len[tri[1]] - 1u) << 3 | (text.len[tri[2]] - 1u);
    const __m512i src = _mm512_set_epi64(0, 0, 0, 0, static_cast<std::int64_t>(tail),
                                         static_cast<std::int64_t>(text.words[tri[2]]),
                                         static_cast<std::int64_t>(text.words[tri[1]]),
                                         static_cast<std::int64_t>(text.words[tri[0]]));
    _mm512_storeu_si512(s, _mm512_permutexvar_epi8(_mm512_load_si512(index[code]), src));
    s += length[code];
  }
  return s;
}
#pragma GCC diagnostic pop

// Chosen at first use (a function-local static, safe from static initialization order).
bool has_vbmi() {
  static const bool vbmi = [] {
    __builtin_cpu_init();
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
           __builtin_cpu_supports("avx512vbmi");
  }();
  return vbmi;
}
#endif

}  // namespace

char* IndexText::put_faces(char* s, const Triangle* t, std::size_t n, char key, bool twice) const noexcept {
  const View text = view();
#if defined(__x86_64__) && defined(__GNUC__)
  if (has_vbmi() && std::endian::native == std::endian::little && !portable_text_paths())
    return twice ? faces_vbmi<true>(s, text, t, n, key) : faces_vbmi<false>(s, text, t, n, key);
#endif
  return twice ? faces_scalar<true>(s, text, t, n, key) : faces_scalar<false>(s, text, t, n, key);
}

MeshInputFile::MeshInputFile(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw IoError("cannot read '" + path + "': it is a folder, not a file");
  errno = 0;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot open '" + path + "': " + errno_text(errno));
  struct stat st {};
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    // Mapped pages come straight from the page cache: no copy, no zeroed buffer.
    void* m = ::mmap(nullptr, static_cast<std::size_t>(st.st_size), PROT_READ,
                     MAP_PRIVATE | MAP_POPULATE, fd, 0);
    if (m != MAP_FAILED) {
      map_ = m;
      data_ = static_cast<const char*>(m);
      size_ = static_cast<std::size_t>(st.st_size);
      ::close(fd);
      return;
    }
  }
  // Not mappable (empty, a pipe, ...): read it.
  char chunk[1 << 16];
  for (;;) {
    const ssize_t n = ::read(fd, chunk, sizeof chunk);
    if (n == 0) break;
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      throw IoError("cannot read '" + path + "': " + errno_text(e));
    }
    copy_.insert(copy_.end(), chunk, chunk + n);
  }
  ::close(fd);
  data_ = copy_.data();
  size_ = copy_.size();
}

MeshInputFile::~MeshInputFile() {
  if (map_) ::munmap(map_, size_);
}

std::string extension_of(const std::string& path) {
  const std::string ext = std::filesystem::path(path).extension().string();
  std::string out;
  out.reserve(ext.size());
  for (const char c : ext)
    out.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  return out;
}

void validate_for_write(const TriMesh& mesh, const MeshWriteOptions& opt, const std::string& path) {
  const std::size_t nv = mesh.num_vertices();
  if (nv >= std::size_t{0xffffffffu})
    throw InvalidInput(path + ": " + std::to_string(nv) +
                       " vertices; mesh files hold at most 2^32 - 2");
  if (!opt.tags.empty() && opt.tags.size() != nv)
    throw InvalidInput(path + ": " + std::to_string(opt.tags.size()) + " vertex tags for " +
                       std::to_string(nv) + " vertices; pass one tag per vertex or none");
  if (!opt.uv.empty() && opt.uv.size() != nv)
    throw InvalidInput(path + ": " + std::to_string(opt.uv.size()) + " uv pairs for " +
                       std::to_string(nv) + " vertices; pass one per vertex or none");
  // The first offending vertex and triangle, found in parallel (a serial pass was ~2.5 ms
  // of a 10^6-vertex disk's write on one thread, before any writing started).
  const std::size_t bad_position = first_where(nv, [&](std::size_t v) {
    const Vec3& p = mesh.positions[v];
    return !std::isfinite(p[0]) || !std::isfinite(p[1]) || !std::isfinite(p[2]);
  });
  if (bad_position < nv)
    throw InvalidInput(path + ": vertex " + std::to_string(bad_position) +
                       " has a non-finite position; nothing was written");
  const std::size_t bad_uv = first_where(opt.uv.size(), [&](std::size_t v) {
    return !std::isfinite(opt.uv[v][0]) || !std::isfinite(opt.uv[v][1]);
  });
  if (bad_uv < opt.uv.size())
    throw InvalidInput(path + ": vertex " + std::to_string(bad_uv) +
                       " has a non-finite uv; nothing was written");
  const std::size_t nt = mesh.num_triangles();
  const std::size_t bad_triangle = first_where(nt, [&](std::size_t t) {
    const Triangle& tri = mesh.triangles[t];
    return tri[0] >= nv || tri[1] >= nv || tri[2] >= nv;
  });
  if (bad_triangle < nt)
    throw InvalidInput(path + ": triangle " + std::to_string(bad_triangle) +
                       " refers to a vertex >= the vertex count " + std::to_string(nv) +
                       "; nothing was written");
}

}  // namespace isoparam::detail
