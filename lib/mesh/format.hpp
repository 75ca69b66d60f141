#pragma once
// Internals shared by the mesh readers and writers: a large-buffer output file that
// removes itself unless finished, whole-file input, number formatting and parsing.
#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <bit>
#include <charconv>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "isoparam/atomic_file.hpp"
#include "isoparam/detail/large_alloc.hpp"
#include "isoparam/mesh_io.hpp"
#include "number_text.hpp"

namespace isoparam::detail {

/// Writes through a buffer of `capacity` bytes. Any failure throws IoError naming the path
/// and removes the file; so does destruction before finish() (e.g. during unwinding).
class MeshOutputFile {
 public:
  static constexpr std::size_t kDefaultCapacity = std::size_t{4} << 20;

  /// expected_bytes: about what will be written, for the fraction reported to `hook`.
  explicit MeshOutputFile(std::string path, std::size_t capacity = kDefaultCapacity,
                          const ProgressHook& hook = {}, std::uint64_t expected_bytes = 0);
  ~MeshOutputFile();
  MeshOutputFile(const MeshOutputFile&) = delete;
  MeshOutputFile& operator=(const MeshOutputFile&) = delete;

  /// A pointer to at least n (<= capacity) writable bytes; advance(p) marks them written.
  char* reserve(std::size_t n) {
    if (capacity_ - used_ < n) flush();
    return buf_.get() + used_;
  }
  void advance(char* end) { used_ = static_cast<std::size_t>(end - buf_.get()); }

  void write(std::string_view s);
  void write_double(double x) {
    char* p = reserve(32);
    advance(std::to_chars(p, p + 32, x).ptr);
  }
  void write_uint(std::uint64_t x) {
    char* p = reserve(24);
    advance(std::to_chars(p, p + 24, x).ptr);
  }
  void put(char c) {
    char* p = reserve(1);
    *p = c;
    advance(p + 1);
  }
  template <class T>
  void write_le(T x) {  // little-endian binary
    char* p = reserve(sizeof(T));
    store_le(p, x);
    advance(p + sizeof(T));
  }
  template <class T>
  static void store_le(char* p, T x) {
    char b[sizeof(T)];
    std::memcpy(b, &x, sizeof(T));
    if constexpr (std::endian::native == std::endian::big)
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    std::memcpy(p, b, sizeof(T));
  }

  /// Writes items [0, n) in order, each formatted by `format(i, p)` into at most
  /// `max_item` bytes at p (returning the end). Chunks of items are formatted in parallel
  /// and written in order, so the bytes are those of a serial loop. The copy into the page
  /// cache (~27 ms for 157 MB here) stays in the serial stage: two threads' pwrite of one
  /// file are serialized by its inode lock, and a shared mapping was 10x slower on this VM.
  /// So on two threads the OBJ's f lines (89 of its 157 MB, ~9 ms to format) wait on that
  /// copy: 21 of the write's 54 ms on tmpfs, 18 of 49 on ext4 (docs/benchmarks.md).
  template <class F>
  void write_items(std::size_t n, std::size_t max_item, F&& format) {
    write_ranges(n, max_item, [&](std::size_t i0, std::size_t i1, char* p) {
      for (std::size_t i = i0; i < i1; ++i) p = format(i, p);
      return p;
    });
  }
  /// write_items with `format(i0, i1, p)` formatting items [i0, i1) from p (at most
  /// max_item bytes each; returning the end): for formats that take several items at once.
  template <class F>
  void write_ranges(std::size_t n, std::size_t max_item, F&& format);

  /// Flushes and closes; throws IoError (and removes the file) on failure.
  void finish();
  const std::string& path() const { return path_; }

 private:
  void flush();
  void write_direct(const char* p, std::size_t n);  // bypasses the buffer (flushed first)
  [[noreturn]] void fail(const std::string& what);
  void report();  // to progress_: stage "write"

  std::string path_;
  std::optional<AtomicFile> out_;  // the temporary beside path_, renamed by finish()
  std::FILE* file_ = nullptr;      // out_'s stream while writing
  std::unique_ptr<char[]> buf_;  // not zeroed: pages are touched only as used
  std::size_t capacity_;
  std::size_t used_ = 0;
  Progress progress_;
  std::uint64_t written_ = 0, expected_ = 0;
  LargeBlock pieces_;  // write_items' buffers, kept for the next call
};

template <class F>
void MeshOutputFile::write_ranges(std::size_t n, std::size_t max_item, F&& format) {
  constexpr std::size_t kChunk = 8192;  // items per parallel piece (~0.5 MB of text)
  const std::size_t nchunks = (n + kChunk - 1) / kChunk;
  if (nchunks <= 2 || max_item > capacity_ / kChunk) {
    const std::size_t step = std::max<std::size_t>(1, capacity_ / std::max<std::size_t>(1, max_item));
    for (std::size_t i = 0, i1 = 0; i < n; i = i1) {
      i1 = i + std::min(step, n - i);
      advance(format(i, i1, reserve((i1 - i) * max_item)));
    }
    return;
  }
  flush();
  // At most `tokens` pieces are in flight and they finish in order, so piece c can use
  // buffer c % tokens: piece c + tokens starts only after piece c was written.
  const std::size_t tokens =
      2 * static_cast<std::size_t>(tbb::this_task_arena::max_concurrency()) + 2;
  const std::size_t piece_bytes = kChunk * max_item;
  if (pieces_.bytes() < tokens * piece_bytes) pieces_ = LargeBlock(tokens * piece_bytes);
  char* const bufs = pieces_.as();
  struct Piece {
    std::size_t chunk;
    char* end;
  };
  std::size_t next = 0;
  tbb::parallel_pipeline(
      tokens,
      tbb::make_filter<void, std::size_t>(tbb::filter_mode::serial_in_order,
                                          [&](tbb::flow_control& fc) -> std::size_t {
                                            if (next >= nchunks) {
                                              fc.stop();
                                              return 0;
                                            }
                                            return next++;
                                          }) &
          tbb::make_filter<std::size_t, Piece>(tbb::filter_mode::parallel,
                                               [&](std::size_t c) {
                                                 char* p = bufs + c % tokens * piece_bytes;
                                                 const std::size_t i1 =
                                                     std::min(n, (c + 1) * kChunk);
                                                 return Piece{c, format(c * kChunk, i1, p)};
                                               }) &
          tbb::make_filter<Piece, void>(tbb::filter_mode::serial_in_order, [&](const Piece& pc) {
            const char* b = bufs + pc.chunk % tokens * piece_bytes;
            write_direct(b, static_cast<std::size_t>(pc.end - b));
          }));
}

/// The text of the face lines' vertex references, converted once per vertex instead of at
/// each of its ~6 corners: put(p, v) writes base + v as put_uint does (at most kPutIntBytes
/// bytes from p). Indices from `limit` (<= 10^8) on take put_uint itself. Filled in
/// parallel (two indices per ascii16), 9 bytes a vertex. Copy the view() into a local
/// before a loop of put: stores through char* may alias the members, which the compiler
/// would then reload at each one. Measured on the 10^6 relief's disk, one thread's CPU,
/// best of 8, three alternations (load 3.5-4.5): ASCII PLY 142-156 -> 126-135 ms; the OBJ
/// 131-139 either way (its f lines' instructions 367 -> 213 M by callgrind, table
/// included, but no faster: they were not bound by the conversions).
class IndexText {
 public:
  static constexpr std::uint32_t kLimit = 100000000u;  // 8 digits: one word
  IndexText(std::size_t n, std::uint32_t base, std::uint32_t limit = kLimit);
  struct View {
    const std::uint64_t* words;  // digits in the low bytes (store_word's order)
    const std::uint8_t* len;
    std::uint32_t size, base;
    char* put(char* p, std::uint32_t v) const noexcept {
      if (v < size) [[likely]] {
        store_word(p, words[v]);
        return p + len[v];
      }
      return put_uint(p, v + base);
    }
  };
  View view() const noexcept { return {words_, len_, size_, base_}; }

  /// The face lines of t[0..n): "<key> a b c\n", or with `twice` "<key> a/a b/b c/c\n"
  /// (key one character), each index as View::put writes it; returns the end. Needs
  /// 8 + 6 * kPutIntBytes bytes a line from s. With AVX-512 VBMI (a runtime check) a line
  /// whose indices are all below the table's limit is one byte shuffle of its three words
  /// and one store (perf had put the lines' time on their 13 stores a line; the OBJ's user
  /// CPU, one thread, 66 -> 52-55 ms with it).
  char* put_faces(char* s, const Triangle* t, std::size_t n, char key, bool twice) const noexcept;

 private:
  std::uint32_t base_, size_;
  LargeBlock block_;  // the words, then the lengths
  const std::uint64_t* words_ = nullptr;
  const std::uint8_t* len_ = nullptr;
};

/// A whole file's bytes, memory-mapped (read with stdio where it cannot be mapped);
/// throws IoError naming the path if it cannot be read.
class MeshInputFile {
 public:
  explicit MeshInputFile(const std::string& path);
  ~MeshInputFile();
  MeshInputFile(const MeshInputFile&) = delete;
  MeshInputFile& operator=(const MeshInputFile&) = delete;
  std::string_view bytes() const { return {data_, size_}; }

 private:
  const char* data_ = nullptr;
  std::size_t size_ = 0;
  void* map_ = nullptr;
  std::vector<char> copy_;
};

/// Lower-case extension including the dot ("" if none).
std::string extension_of(const std::string& path);

/// Throws InvalidInput if options do not fit the mesh (sizes, indices, non-finite values).
void validate_for_write(const TriMesh& mesh, const MeshWriteOptions& opt, const std::string& path);

MeshWithUv read_ply(const std::string& path);
MeshWithUv read_obj(const std::string& path);

}  // namespace isoparam::detail
