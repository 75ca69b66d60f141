#pragma once
// A structural check of a .vdb file, run before OpenVDB parses it.
//
// OpenVDB 10's reader trusts the sizes stored in a file: a corrupt string length or chunk
// size makes it allocate gigabytes, and a corrupt compressed-chunk header makes it write
// past a node's buffer. So the file is first walked here exactly as io::File::open and
// io::File::readGrid will walk it (header, file metadata, grid descriptors, then the chosen
// grid's compression flags, metadata, transform, topology and leaf buffers), checking
// every count, length and offset against the bytes that are really there and every
// compressed chunk's declared sizes against what the reader will decompress into, and
// decoding every compressed chunk once (OpenVDB leaks the nodes it was reading when a
// chunk fails to decode, and a decoder may trust a corrupt stream). Only a file that
// passes is handed to OpenVDB. Blosc is decoded through OpenVDB's own functions (passed in
// as a Decoder, so this header needs no OpenVDB include); zip with zlib.
//
// Supported: file format versions 222..224 (OpenVDB 3 and later) with grid offsets (files
// written by io::File), float grids (Tree_float_5_4_3, also saved as half floats), linear
// transforms. Anything else is rejected with a message (other grid types are named).
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <bit>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <set>
#include <span>
#include <string>
#include <string_view>
#include <tuple>
#include <vector>

#include "isoparam/error.hpp"
#include "io_util.hpp"

namespace isoparam::detail::vdb {

/// Decodes one blosc chunk of `n` bytes (its header already checked) into `out`, which has
/// room for the decoded bytes; returns false if it does not decode to out.size() bytes.
using BloscDecoder =
    std::function<bool(const unsigned char* chunk, std::size_t n, std::span<unsigned char> out)>;

inline constexpr std::int64_t kMagic = 0x56444220;
inline constexpr std::uint32_t kMinVersion = 222;  // node mask compression (OpenVDB 3.0)
inline constexpr std::uint32_t kMaxVersion = 224;  // what OpenVDB 10 writes
inline constexpr std::uint32_t kCompressZip = 0x1, kCompressActiveMask = 0x2, kCompressBlosc = 0x4;
inline constexpr char kFloatTree[] = "Tree_float_5_4_3";
inline constexpr char kHalfSuffix[] = "_HalfFloat";
inline constexpr char kUniqueSep = '\x1e';  // GridDescriptor's separator of duplicate names

/// A read-only mapping of a whole file (nothing mapped for an empty file).
class MappedBytes {
 public:
  explicit MappedBytes(const std::string& path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) throw IoError(path + ": cannot open for reading (" + errno_text(errno) + ")");
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      throw IoError(path + ": not a regular file");
    }
    size_ = static_cast<std::size_t>(st.st_size);
    if (size_ > 0) {
      void* p = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
      if (p == MAP_FAILED) {
        const int e = errno;
        ::close(fd);
        throw IoError(path + ": cannot map the file (" + errno_text(e) + ")");
      }
      data_ = static_cast<const unsigned char*>(p);
    }
    ::close(fd);
  }
  MappedBytes(const MappedBytes&) = delete;
  MappedBytes& operator=(const MappedBytes&) = delete;
  ~MappedBytes() {
    if (data_) ::munmap(const_cast<unsigned char*>(data_), size_);
  }
  const unsigned char* data() const { return data_; }
  std::size_t size() const { return size_; }

 private:
  const unsigned char* data_ = nullptr;
  std::size_t size_ = 0;
};

/// Little-endian reads with bounds checks; every failure names the file and the offset.
class Cursor {
 public:
  Cursor(const unsigned char* data, std::size_t size, const std::string& name,
         const BloscDecoder& blosc)
      : data_(data), size_(size), name_(name), blosc_(blosc) {}

  const BloscDecoder& blosc() const { return blosc_; }
  std::vector<unsigned char>& scratch() { return scratch_; }

  [[noreturn]] void fail(const std::string& what) const {
    throw InvalidInput(name_ + ": corrupt or unsupported VDB file at byte " + std::to_string(pos_) +
                       ": " + what);
  }
  std::size_t pos() const { return pos_; }
  std::size_t size() const { return size_; }
  std::size_t left() const { return size_ - pos_; }
  void seek(std::int64_t p, const char* what) {
    if (p < 0 || static_cast<std::uint64_t>(p) > size_)
      fail(std::string(what) + " " + std::to_string(p) + " lies outside the file (" +
           std::to_string(size_) + " bytes)");
    pos_ = static_cast<std::size_t>(p);
  }
  void need(std::uint64_t n, const char* what) const {
    if (n > left())
      fail(std::string(what) + " needs " + std::to_string(n) + " bytes, only " +
           std::to_string(left()) + " remain (truncated?)");
  }
  void skip(std::uint64_t n, const char* what) {
    need(n, what);
    pos_ += static_cast<std::size_t>(n);
  }
  const unsigned char* bytes(std::uint64_t n, const char* what) {
    need(n, what);
    const unsigned char* p = data_ + pos_;
    pos_ += static_cast<std::size_t>(n);
    return p;
  }
  template <class T>
  T get(const char* what) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, bytes(sizeof(T), what), sizeof(T));
    if constexpr (std::endian::native == std::endian::big)
      for (std::size_t q = 0; q < sizeof(T) / 2; ++q) std::swap(b[q], b[sizeof(T) - 1 - q]);
    T v;
    std::memcpy(&v, b, sizeof(T));
    return v;
  }
  std::string str(const char* what) {
    const auto n = get<std::uint32_t>(what);
    const unsigned char* p = bytes(n, what);
    return std::string(reinterpret_cast<const char*>(p), n);
  }

 private:
  const unsigned char* data_;
  std::size_t size_;
  const std::string& name_;
  const BloscDecoder& blosc_;
  std::vector<unsigned char> scratch_;
  std::size_t pos_ = 0;
};

inline std::uint32_t le32(const unsigned char* p) {
  return std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 |
         std::uint32_t{p[3]} << 24;
}

/// A blosc chunk of `n` bytes must declare exactly n compressed and `expected` raw bytes
/// (the decompressor trusts its header; OpenVDB allocates by these numbers).
/// `padded`: OpenVDB's metadata compressor pads inputs under 128 bytes to 128.
inline void check_blosc_header(Cursor& c, const unsigned char* p, std::uint64_t n,
                               std::uint64_t expected, const char* what, bool padded = false) {
  constexpr std::uint64_t kHeader = 16;  // BLOSC_MAX_OVERHEAD
  if (n < kHeader)
    c.fail(std::string(what) + ": blosc chunk of " + std::to_string(n) +
           " bytes is shorter than its header");
  const std::uint32_t nbytes = le32(p + 4), blocksize = le32(p + 8), cbytes = le32(p + 12);
  if (p[0] == 0 || p[0] > 4 || p[3] == 0)
    c.fail(std::string(what) + ": unknown blosc chunk format");
  if (cbytes != n)
    c.fail(std::string(what) + ": blosc chunk says " + std::to_string(cbytes) +
           " compressed bytes, the file stores " + std::to_string(n));
  if (nbytes != expected && !(padded && nbytes == 128 && expected <= 128))
    c.fail(std::string(what) + ": blosc chunk holds " + std::to_string(nbytes) + " bytes, " +
           std::to_string(expected) + " expected");
  if (nbytes > 0 && (blocksize == 0 || blocksize > nbytes))
    c.fail(std::string(what) + ": blosc block size " + std::to_string(blocksize) + " is invalid");
  if ((p[2] & 0x2) && std::uint64_t{cbytes} != std::uint64_t{nbytes} + kHeader)
    c.fail(std::string(what) + ": stored blosc chunk of the wrong size");
  if (nbytes == 0) return;  // nothing to decode (blosc reports 0 bytes, as expected)
  auto& out = c.scratch();
  out.resize(static_cast<std::size_t>(nbytes) + kHeader);
  if (!c.blosc()(p, static_cast<std::size_t>(n), std::span(out.data(), nbytes)))
    c.fail(std::string(what) + ": blosc chunk does not decode");
}

/// A zlib chunk (io::unzipFromStream) must inflate to exactly `expected` bytes.
inline void check_zip(Cursor& c, const unsigned char* p, std::uint64_t n, std::uint64_t expected,
                      const char* what) {
  auto& out = c.scratch();
  out.resize(static_cast<std::size_t>(expected) + 1);
  uLongf got = static_cast<uLongf>(expected);
  const int r = uncompress(out.data(), &got, p, static_cast<uLong>(n));
  if (r != Z_OK || got != expected)
    c.fail(std::string(what) + ": zip chunk does not inflate to " + std::to_string(expected) +
           " bytes");
}

/// io::readData: one chunk of `expected` raw bytes, stored per the compression flags.
inline void check_data(Cursor& c, std::uint64_t expected, std::uint32_t compression,
                       const char* what) {
  if (compression & (kCompressBlosc | kCompressZip)) {
    const auto n = c.get<std::int64_t>(what);
    if (n <= 0) {  // stored uncompressed
      if (n == std::numeric_limits<std::int64_t>::min() ||
          static_cast<std::uint64_t>(-n) != expected)
        c.fail(std::string(what) + ": uncompressed chunk of " + std::to_string(-n) + " bytes, " +
               std::to_string(expected) + " expected");
      c.skip(expected, what);
      return;
    }
    const auto un = static_cast<std::uint64_t>(n);
    const unsigned char* p = c.bytes(un, what);
    if (compression & kCompressBlosc) {
      check_blosc_header(c, p, un, expected, what);
    } else {
      check_zip(c, p, un, expected, what);
    }
    return;
  }
  c.skip(expected, what);
}

/// io::readCompressedValues for `count` values of a node whose value mask has `active`
/// bits on. Values are 4-byte floats, 2-byte halves in the data chunk when `half`.
inline void check_values(Cursor& c, std::uint32_t count, std::uint32_t active, bool half,
                         std::uint32_t compression, const char* what) {
  const auto meta = c.get<std::int8_t>(what);                // what inactive values are stored
  if (meta == 2 || meta == 4 || meta == 5) c.skip(4, what);  // one inactive value
  if (meta == 5) c.skip(4, what);                            // a second one
  if (meta == 3 || meta == 4 || meta == 5) c.skip(count / 8, what);  // selection mask
  std::uint32_t n = count;
  if ((compression & kCompressActiveMask) && meta != 6) n = active;
  if (half && n < 1) return;  // the half reader reads nothing at all then
  check_data(c, std::uint64_t{n} * (half ? 2 : 4), compression, what);
}

inline std::uint32_t popcount(const unsigned char* mask, std::size_t bytes) {
  std::uint32_t n = 0;
  for (std::size_t q = 0; q < bytes; ++q) n += static_cast<std::uint32_t>(std::popcount(mask[q]));
  return n;
}

/// Fixed sizes of the metadata types OpenVDB registers (TypedMetadata reads sizeof(T)).
inline int fixed_meta_size(std::string_view t) {
  static const std::pair<const char*, int> kTypes[] = {
      {"bool", 1},   {"float", 4},  {"double", 8}, {"int32", 4},  {"int64", 8},  {"vec2i", 8},
      {"vec2s", 8},  {"vec2d", 16}, {"vec3i", 12}, {"vec3s", 12}, {"vec3d", 24}, {"vec4i", 16},
      {"vec4s", 16}, {"vec4d", 32}, {"mat4s", 64}, {"mat4d", 128}};
  for (const auto& [n, s] : kTypes)
    if (t == n) return s;
  return -1;
}

/// MetaMap::readMeta. Returns the grid's "is_saved_as_half_float" flag (false if absent).
inline bool check_meta_map(Cursor& c) {
  bool half = false;
  const auto count = c.get<std::uint32_t>("metadata count");
  if (std::uint64_t{count} * 12 > c.left())
    c.fail("metadata count " + std::to_string(count) + " exceeds the file");
  for (std::uint32_t q = 0; q < count; ++q) {
    const std::string name = c.str("metadata name");
    const std::string type = c.str("metadata type");
    const auto bytes = c.get<std::uint32_t>("metadata size");
    c.need(bytes, "metadata value");
    const std::size_t end = c.pos() + bytes;
    const int fixed = fixed_meta_size(type);
    if (name == "is_saved_as_half_float" && type != "bool")
      c.fail("metadata 'is_saved_as_half_float' has type " + type + ", not bool");
    if (fixed >= 0) {
      if (bytes != static_cast<std::uint32_t>(fixed))
        c.fail("metadata '" + name + "' of type " + type + " has " + std::to_string(bytes) +
               " bytes, " + std::to_string(fixed) + " expected");
      if (type == "bool") {
        const auto b = c.get<std::uint8_t>("bool metadata");
        if (b > 1) c.fail("bool metadata '" + name + "' holds " + std::to_string(b));
        if (name == "is_saved_as_half_float") half = b != 0;
      }
    } else if (type == "__delayedload" && bytes > 0) {
      // DelayedLoadMetadata::readValue: a mask byte and a compressed size per leaf.
      const auto n = c.get<std::uint32_t>("delayed-load count");
      if (n > c.size() / 64)
        c.fail("delayed-load count " + std::to_string(n) + " exceeds the leaves the file can hold");
      const auto mask_bytes = c.get<std::uint32_t>("delayed-load mask size");
      if (mask_bytes > 0) {
        const unsigned char* p = c.bytes(mask_bytes, "delayed-load mask");
        check_blosc_header(c, p, mask_bytes, n, "delayed-load mask", true);
      } else {
        c.skip(n, "delayed-load mask");
      }
      const auto size_bytes = c.get<std::uint32_t>("delayed-load sizes size");
      if (size_bytes != 0xFFFFFFFFu) {
        if (size_bytes > 0) {
          const unsigned char* p = c.bytes(size_bytes, "delayed-load sizes");
          check_blosc_header(c, p, size_bytes, std::uint64_t{n} * 8, "delayed-load sizes", true);
        } else {
          c.skip(std::uint64_t{n} * 8, "delayed-load sizes");
        }
      }
      if (c.pos() > end)
        c.fail("delayed-load metadata is longer than its declared " + std::to_string(bytes) +
               " bytes");
    }
    c.seek(static_cast<std::int64_t>(end), "metadata end");
  }
  return half;
}

/// Transform::read: a map type and its fixed-size members (linear maps only).
inline void check_transform(Cursor& c) {
  const std::string type = c.str("transform type");
  static const std::pair<const char*, int> kMaps[] = {{"AffineMap", 128},
                                                      {"UnitaryMap", 128},
                                                      {"ScaleMap", 120},
                                                      {"UniformScaleMap", 120},
                                                      {"TranslationMap", 24},
                                                      {"ScaleTranslateMap", 144},
                                                      {"UniformScaleTranslateMap", 144}};
  for (const auto& [n, s] : kMaps)
    if (type == n) {
      c.skip(static_cast<std::uint64_t>(s), "transform");
      return;
    }
  c.fail("transform '" + type +
         "' is not supported (only linear, axis-aligned transforms can be read)");
}

/// The leaves of one level-1 node: their value-mask popcounts, in reading order.
using Node1Leaves = std::vector<std::uint16_t>;

struct Topology {
  // Root children sorted as RootNode's std::map<Coord> sorts them (x, then y, then z).
  std::map<std::tuple<std::int32_t, std::int32_t, std::int32_t>, std::vector<Node1Leaves>> roots;
};

/// InternalNode<..., log2dim>::readTopology, recursively; fills `out` with the leaves of
/// level-1 nodes in reading order.
inline void check_internal(Cursor& c, int level, bool half, std::uint32_t compression,
                           std::vector<Node1Leaves>& out) {
  const int log2dim = level == 2 ? 5 : 4;
  const std::uint32_t count = 1u << (3 * log2dim);
  const std::size_t mask_bytes = count / 8;
  const unsigned char* child_mask = c.bytes(mask_bytes, "child mask");
  const unsigned char* value_mask = c.bytes(mask_bytes, "value mask");
  check_values(c, count, popcount(value_mask, mask_bytes), half, compression, "node values");
  if (level == 1) out.emplace_back();
  for (std::uint32_t q = 0; q < count; ++q) {
    if (!(child_mask[q >> 3] & (1u << (q & 7)))) continue;
    if (level == 2) {
      check_internal(c, 1, half, compression, out);
    } else {
      const unsigned char* leaf_mask = c.bytes(64, "leaf mask");
      out.back().push_back(static_cast<std::uint16_t>(popcount(leaf_mask, 64)));
    }
  }
}

inline Topology check_topology(Cursor& c, bool half, std::uint32_t compression) {
  Topology t;
  const auto buffers = c.get<std::int32_t>("buffer count");
  if (buffers != 1) c.fail("buffer count " + std::to_string(buffers) + " (must be 1)");
  c.skip(4, "background");
  const auto tiles = c.get<std::uint32_t>("root tile count");
  const auto children = c.get<std::uint32_t>("root child count");
  if ((std::uint64_t{tiles} * 17 + std::uint64_t{children} * 12) > c.left())
    c.fail("root counts " + std::to_string(tiles) + " tiles, " + std::to_string(children) +
           " children exceed the file");
  std::set<std::tuple<std::int32_t, std::int32_t, std::int32_t>> seen;
  const auto origin = [&](const char* what) {
    const auto x = c.get<std::int32_t>(what), y = c.get<std::int32_t>(what),
               z = c.get<std::int32_t>(what);
    if ((x & 4095) || (y & 4095) || (z & 4095))
      c.fail(std::string(what) + " (" + std::to_string(x) + ", " + std::to_string(y) + ", " +
             std::to_string(z) + ") is not aligned to the root's 4096-voxel blocks");
    const auto key = std::make_tuple(x, y, z);
    if (!seen.insert(key).second) c.fail(std::string(what) + " given twice");
    return key;
  };
  for (std::uint32_t q = 0; q < tiles; ++q) {
    origin("root tile");
    c.skip(4, "tile value");
    if (c.get<std::uint8_t>("tile state") > 1) c.fail("tile active flag is not 0 or 1");
  }
  for (std::uint32_t q = 0; q < children; ++q) {
    const auto key = origin("root child");
    check_internal(c, 2, half, compression, t.roots[key]);
  }
  return t;
}

/// LeafNode::readBuffers for every leaf, in the order the tree visits them.
inline void check_buffers(Cursor& c, const Topology& t, bool half, std::uint32_t compression) {
  for (const auto& [key, nodes] : t.roots)
    for (const auto& leaves : nodes)
      for (const std::uint16_t active : leaves) {
        c.skip(64, "leaf buffer mask");  // seeked over: the topology's mask is used
        check_values(c, 512, active, half, compression, "leaf values");
      }
}

struct Descriptor {
  std::string unique_name;
  std::string grid_name;  ///< unique name without its duplicate-number suffix
  std::string type;       ///< without the half-float suffix
  bool half = false;
  std::string parent;
  std::int64_t grid_pos = 0;
};

/// Checks the file and picks the grid to read: `wanted` by name, else the first float
/// grid. Returns the chosen descriptor's name as io::File::readGrid accepts it.
inline std::string check_file(const unsigned char* data, std::size_t size, const std::string& path,
                              const std::string& wanted, const BloscDecoder& blosc) {
  Cursor c(data, size, path, blosc);
  if (size < 8 || c.get<std::int64_t>("magic") != kMagic)
    throw InvalidInput(path + ": not a VDB file (no OpenVDB magic number at the start)");
  const auto version = c.get<std::uint32_t>("file version");
  if (version < kMinVersion || version > kMaxVersion)
    throw InvalidInput(path + ": VDB file format version " + std::to_string(version) +
                       " is not supported (versions " + std::to_string(kMinVersion) + " to " +
                       std::to_string(kMaxVersion) + ", OpenVDB 3 to 10, can be read)");
  c.skip(8, "library version");
  if (c.get<std::uint8_t>("grid offsets flag") == 0)
    throw InvalidInput(path +
                       ": the VDB data has no grid offsets (it was written as a stream); "
                       "write it with openvdb::io::File");
  c.skip(36, "uuid");
  check_meta_map(c);  // file metadata
  const auto count = c.get<std::int32_t>("grid count");
  if (count < 0 || std::uint64_t(count) * 36 > c.left())
    c.fail("grid count " + std::to_string(count) + " is impossible");
  std::vector<Descriptor> grids;
  for (std::int32_t q = 0; q < count; ++q) {
    Descriptor d;
    d.unique_name = c.str("grid name");
    d.grid_name = d.unique_name.substr(0, d.unique_name.find(kUniqueSep));
    d.type = c.str("grid type");
    const std::string_view suffix(kHalfSuffix);
    if (d.type.size() >= suffix.size() &&
        std::string_view(d.type).substr(d.type.size() - suffix.size()) == suffix) {
      d.half = true;
      d.type.resize(d.type.size() - suffix.size());
    }
    d.parent = c.str("instance parent");
    d.grid_pos = c.get<std::int64_t>("grid position");
    const auto block_pos = c.get<std::int64_t>("block position");
    const auto end_pos = c.get<std::int64_t>("end position");
    if (d.grid_pos < static_cast<std::int64_t>(c.pos()) || block_pos < d.grid_pos ||
        end_pos < block_pos || end_pos > static_cast<std::int64_t>(size))
      c.fail("grid '" + d.grid_name + "' has offsets " + std::to_string(d.grid_pos) + ", " +
             std::to_string(block_pos) + ", " + std::to_string(end_pos) +
             " outside the file or out of order");
    c.seek(end_pos, "next grid descriptor");
    grids.push_back(std::move(d));
  }

  const Descriptor* chosen = nullptr;
  if (wanted.empty()) {
    for (const auto& d : grids)
      if (d.type == kFloatTree) {
        chosen = &d;
        break;
      }
    if (!chosen) {
      std::string types;
      for (const auto& d : grids)
        types += (types.empty() ? "" : ", ") + ("'" + d.grid_name + "' (" + d.type + ")");
      throw InvalidInput(path + ": no float grid in the file (grids: " +
                         (types.empty() ? std::string("none") : types) +
                         "); only FloatGrid is supported");
    }
  } else {
    for (const auto& d : grids)
      if (d.grid_name == wanted || d.unique_name == wanted) {
        chosen = &d;
        break;
      }
    if (!chosen) {
      std::string names;
      for (const auto& d : grids) names += (names.empty() ? "" : ", ") + ("'" + d.grid_name + "'");
      throw InvalidInput(path + ": no grid named '" + wanted +
                         "' (grids: " + (names.empty() ? std::string("none") : names) + ")");
    }
    if (chosen->type != kFloatTree)
      throw InvalidInput(path + ": grid '" + wanted + "' is of type " + chosen->type +
                         "; only FloatGrid (" + kFloatTree + ") is supported");
  }
  for (const auto& d : grids)
    if (&d != chosen && d.grid_name == chosen->grid_name)
      throw InvalidInput(path + ": several grids are named '" + chosen->grid_name +
                         "'; rename them to read one");
  if (!chosen->parent.empty())
    throw InvalidInput(path + ": grid '" + chosen->grid_name +
                       "' is an instance of another grid; instanced grids are not supported");

  c.seek(chosen->grid_pos, "grid position");
  const auto compression = c.get<std::uint32_t>("grid compression");
  const bool half = check_meta_map(c);
  if (half != chosen->half)
    c.fail("the grid type and its 'is_saved_as_half_float' metadata disagree");
  check_transform(c);
  const Topology t = check_topology(c, half, compression);
  check_buffers(c, t, half, compression);
  return chosen->grid_name;
}

}  // namespace isoparam::detail::vdb
