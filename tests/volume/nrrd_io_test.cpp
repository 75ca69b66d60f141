// NRRD reader and writer: round trips, hand-written headers, every class of bad input,
// and the real volumes of the shared data folder.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <zlib.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"
#include "temp_files.hpp"
#include "io_test_util.hpp"

namespace isoparam {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

std::string tmp_path(const std::string& name) { return testing::io_tmp_path("nrrd_io", name); }

void write_bytes(const std::string& path, std::string_view bytes) { testing::write_test_bytes(path, bytes); }

std::string read_bytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), {});
}

std::string gzip(std::string_view data) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&z, static_cast<uLong>(data.size())) + 64, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = static_cast<uInt>(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
  out.resize(out.size() - z.avail_out);
  deflateEnd(&z);
  return out;
}

template <class T>
std::string bytes_of(const std::vector<T>& v, bool swap = false) {
  std::string s(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
  if (swap)
    for (std::size_t q = 0; q < v.size(); ++q)
      std::reverse(s.begin() + static_cast<std::ptrdiff_t>(q * sizeof(T)),
                   s.begin() + static_cast<std::ptrdiff_t>((q + 1) * sizeof(T)));
  return s;
}

using testing::invalid_input;

template <class T>
std::vector<T> pattern(std::size_t n) {
  std::vector<T> v(n);
  for (std::size_t q = 0; q < n; ++q) {
    if constexpr (std::is_floating_point_v<T>) {
      v[q] = static_cast<T>(std::sin(0.37 * static_cast<double>(q)) * 1000.0 + 0.125);
    } else {
      const auto r = static_cast<std::int64_t>((q * 2654435761u) >> 7);
      v[q] = static_cast<T>(static_cast<std::int64_t>(std::numeric_limits<T>::min()) +
                            r % (static_cast<std::int64_t>(std::numeric_limits<T>::max()) -
                                 std::numeric_limits<T>::min() + 1));
    }
  }
  // The extremes of the type, to catch sign and byte order errors.
  if (n >= 2) {
    v[0] = std::numeric_limits<T>::lowest();
    v[1] = std::numeric_limits<T>::max();
  }
  return v;
}

Lattice odd_lattice() {
  Lattice l;
  l.dims = {7, 5, 3};
  l.spacing = {0.1, 1.0 / 3.0, 2.5};
  l.origin = {-12.345, 1e-7, 3.0};
  return l;
}

template <class T>
void round_trip(bool gzip_on, bool detached) {
  const Lattice l = odd_lattice();
  Volume v(l, pattern<T>(static_cast<std::size_t>(l.points())), "pattern");
  const std::string path = tmp_path(detached ? "v.nhdr" : "v.nrrd");
  write_nrrd(v, path, {.gzip = gzip_on, .detached = detached});
  if (detached) {
    EXPECT_TRUE(fs::exists(nrrd_detached_data_path(path, gzip_on)));
    EXPECT_THAT(read_bytes(path), HasSubstr("data file: v.raw"));
  }
  EXPECT_TRUE(testing::leftover_temporaries(path).empty());
  const Volume r = read_nrrd(path);
  EXPECT_EQ(r.lattice(), l);  // exactly: spacing and origin survive as shortest decimals
  ASSERT_EQ(r.type(), v.type());
  const auto a = v.data<T>();
  const auto b = r.data<T>();
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(std::equal(a.begin(), a.end(), b.begin()));
  EXPECT_EQ(r.source(), path);
  EXPECT_EQ(r.range()->min, static_cast<double>(std::numeric_limits<T>::lowest()));
}

TEST(NrrdIo, RoundTripEveryTypeEncodingAndLayout) {
  for (bool gz : {false, true})
    for (bool det : {false, true}) {
      SCOPED_TRACE(std::string(gz ? "gzip" : "raw") + (det ? " detached" : " attached"));
      round_trip<std::uint8_t>(gz, det);
      round_trip<std::int16_t>(gz, det);
      round_trip<std::uint16_t>(gz, det);
      round_trip<float>(gz, det);
    }
}

TEST(NrrdIo, MemoryReaderMatchesFileReader) {
  const Lattice l = odd_lattice();
  Volume v(l, pattern<std::uint16_t>(static_cast<std::size_t>(l.points())));
  for (bool gz : {false, true}) {
    const std::string path = tmp_path(gz ? "m.gz.nrrd" : "m.nrrd");
    write_nrrd(v, path, {.gzip = gz});
    const std::string bytes = read_bytes(path);
    const Volume r = read_nrrd_memory(bytes.data(), bytes.size(), "mem");
    EXPECT_EQ(r.lattice(), l);
    EXPECT_TRUE(std::ranges::equal(r.data<std::uint16_t>(), v.data<std::uint16_t>()));
  }
}

TEST(NrrdIo, DetachedDataPathNaming) {
  EXPECT_EQ(nrrd_detached_data_path("/a/b/x.nhdr", false), "/a/b/x.raw");
  EXPECT_EQ(nrrd_detached_data_path("/a/b/x.nhdr", true), "/a/b/x.raw.gz");
  EXPECT_EQ(nrrd_detached_data_path("y.hdr", true), "y.hdr.raw.gz");
}

std::string header(const std::string& type, const std::string& encoding,
                   const std::string& extra = "", const std::string& sizes = "3 2 2") {
  return "NRRD0004\n# a comment\ntype: " + type + "\ndimension: 3\nsizes: " + sizes +
         "\nencoding: " + encoding + "\n" + extra;
}

TEST(NrrdIo, BigEndianHandWrittenRawAndGzip) {
  const auto s16 = pattern<std::int16_t>(12);
  const auto u16 = pattern<std::uint16_t>(12);
  const auto f32 = pattern<float>(12);
  for (bool gz : {false, true}) {
    const std::string enc = gz ? "gzip" : "raw";
    const auto data = [&](const std::string& b) { return gz ? gzip(b) : b; };
    {
      const std::string p = tmp_path("s16_" + enc + ".nrrd");
      write_bytes(p, header("short", enc, "endian: big\n") + "\n" + data(bytes_of(s16, true)));
      const Volume r = read_nrrd(p);
      ASSERT_EQ(r.type(), VoxelType::Int16);
      EXPECT_TRUE(std::ranges::equal(r.data<std::int16_t>(), s16));
    }
    {
      const std::string p = tmp_path("u16_" + enc + ".nrrd");
      write_bytes(
          p, header("unsigned short", enc, "endian: big\n") + "\n" + data(bytes_of(u16, true)));
      const Volume r = read_nrrd(p);
      ASSERT_EQ(r.type(), VoxelType::UInt16);
      EXPECT_TRUE(std::ranges::equal(r.data<std::uint16_t>(), u16));
    }
    {
      const std::string p = tmp_path("f32_" + enc + ".nrrd");
      write_bytes(p, header("float", enc, "endian: big\n") + "\n" + data(bytes_of(f32, true)));
      const Volume r = read_nrrd(p);
      ASSERT_EQ(r.type(), VoxelType::Float32);
      EXPECT_TRUE(std::ranges::equal(r.data<float>(), f32));
    }
    {  // little endian spelled out, for contrast
      const std::string p = tmp_path("f32le_" + enc + ".nrrd");
      write_bytes(p, header("float", enc, "endian: little\n") + "\n" + data(bytes_of(f32)));
      EXPECT_TRUE(std::ranges::equal(read_nrrd(p).data<float>(), f32));
    }
  }
}

TEST(NrrdIo, Int8IsWidenedToInt16Losslessly) {
  std::vector<std::int8_t> v(256);
  for (int q = 0; q < 256; ++q) v[static_cast<std::size_t>(q)] = static_cast<std::int8_t>(q - 128);
  for (const char* t : {"int8", "signed char", "int8_t"})
    for (bool gz : {false, true}) {
      const std::string b = bytes_of(v);
      const std::string text =
          header(t, gz ? "gz" : "raw", "", "16 4 4") + "\n" + (gz ? gzip(b) : b);
      const Volume r = read_nrrd_memory(text.data(), text.size());
      ASSERT_EQ(r.type(), VoxelType::Int16) << t;
      const auto d = r.data<std::int16_t>();
      for (int q = 0; q < 256; ++q) ASSERT_EQ(d[static_cast<std::size_t>(q)], q - 128) << t;
    }
}

TEST(NrrdIo, TypeAliases) {
  const std::vector<std::pair<std::string, VoxelType>> cases = {
      {"uchar", VoxelType::UInt8},
      {"unsigned char", VoxelType::UInt8},
      {"uint8", VoxelType::UInt8},
      {"uint8_t", VoxelType::UInt8},
      {"short", VoxelType::Int16},
      {"signed short", VoxelType::Int16},
      {"short int", VoxelType::Int16},
      {"int16", VoxelType::Int16},
      {"ushort", VoxelType::UInt16},
      {"unsigned short", VoxelType::UInt16},
      {"unsigned short int", VoxelType::UInt16},
      {"uint16", VoxelType::UInt16},
      {"float", VoxelType::Float32}};
  for (const auto& [name, type] : cases) {
    const std::size_t size = voxel_size(type);
    const std::string text = header(name, "raw", size > 1 ? "endian: little\n" : "") + "\n" +
                             std::string(12 * size, '\0');
    EXPECT_EQ(read_nrrd_memory(text.data(), text.size()).type(), type) << name;
  }
}

TEST(NrrdIo, SpacingOriginAndDirections) {
  const std::string data(12, '\x07');
  {
    const std::string t =
        header("uint8", "raw", "spacings: 0.5 2 3e-1\nspace origin: (1, -2.5, 3)\n") + "\n" + data;
    const Volume r = read_nrrd_memory(t.data(), t.size());
    EXPECT_EQ(r.lattice().spacing, (Vec3{0.5, 2.0, 0.3}));
    EXPECT_EQ(r.lattice().origin, (Vec3{1.0, -2.5, 3.0}));
  }
  {  // axis-aligned directions; a negative one gives its length
    const std::string t = header("uint8", "raw",
                                 "space: left-posterior-superior\nspace directions: (-0.5,0,0) "
                                 "(0, 2,0) (0,0,0.25)\nspace origin: (10,20,30)\n") +
                          "\n" + data;
    const Volume r = read_nrrd_memory(t.data(), t.size());
    EXPECT_EQ(r.lattice().spacing, (Vec3{0.5, 2.0, 0.25}));
    EXPECT_EQ(r.lattice().origin, (Vec3{10.0, 20.0, 30.0}));
  }
  {  // defaults
    const std::string t = header("uint8", "raw") + "\n" + data;
    const Volume r = read_nrrd_memory(t.data(), t.size());
    EXPECT_EQ(r.lattice().spacing, (Vec3{1, 1, 1}));
    EXPECT_EQ(r.lattice().origin, (Vec3{0, 0, 0}));
  }
}

TEST(NrrdIo, CommentsKeyValuesAndCrLfAreIgnored) {
  const std::string t =
      "NRRD0005\r\n# comment: with colon\r\ntype: uint8\r\nmy key:=my: value\r\ndimension: "
      "3\r\nkinds: domain domain domain\r\ncontent: x\r\nsizes: 3 2 2\r\nencoding: raw\r\n\r\n" +
      std::string(12, '\x05');
  const Volume r = read_nrrd_memory(t.data(), t.size());
  EXPECT_EQ(r.lattice().dims, (Index3{3, 2, 2}));
  EXPECT_EQ(r.value(2, 1, 1), 5.0);
}

TEST(NrrdIo, DetachedHeaderResolvesRelativeDataFileAndSkips) {
  const auto v = pattern<std::uint16_t>(12);
  const std::string dir = fs::path(tmp_path("x")).parent_path().string();
  fs::create_directories(dir + "/sub");
  // line skip: two text lines before the data; byte skip: 3 more bytes.
  write_bytes(dir + "/sub/d.raw", "line one\nline two\nabc" + bytes_of(v));
  const std::string h =
      header("uint16", "raw", "endian: little\ndata file: sub/d.raw\nline skip: 2\nbyte skip: 3\n");
  write_bytes(dir + "/h.nhdr", h);  // no blank line: a detached header may end at EOF
  EXPECT_TRUE(std::ranges::equal(read_nrrd(dir + "/h.nhdr").data<std::uint16_t>(), v));

  // byte skip -1: the data are the file's last bytes.
  write_bytes(dir + "/sub/e.raw", std::string(100, 'j') + bytes_of(v));
  write_bytes(
      dir + "/h2.nhdr",
      header("uint16", "raw", "endian: little\ndatafile: sub/e.raw\nbyte skip: -1\n") + "\n");
  EXPECT_TRUE(std::ranges::equal(read_nrrd(dir + "/h2.nhdr").data<std::uint16_t>(), v));

  // gzip: byte skip counts decompressed bytes.
  write_bytes(dir + "/sub/f.raw.gz", gzip("0123" + bytes_of(v)));
  write_bytes(dir + "/h3.nhdr",
              header("uint16", "gzip", "endian: little\ndata file: sub/f.raw.gz\nbyte skip: 4\n"));
  EXPECT_TRUE(std::ranges::equal(read_nrrd(dir + "/h3.nhdr").data<std::uint16_t>(), v));
}

TEST(NrrdIo, ConcatenatedGzipMembersAndTrailingBytes) {
  const auto v = pattern<std::uint8_t>(12);
  const std::string b = bytes_of(v);
  const std::string t = header("uint8", "gzip") + "\n" + gzip(b.substr(0, 5)) + gzip(b.substr(5)) +
                        std::string("\0\0\0\0", 4);
  EXPECT_TRUE(std::ranges::equal(read_nrrd_memory(t.data(), t.size()).data<std::uint8_t>(), v));
}

// ---- bad input: InvalidInput naming the file and what is wrong ----

std::string bad_file(const std::string& name, const std::string& bytes) {
  const std::string p = tmp_path(name);
  write_bytes(p, bytes);
  return p;
}

void expect_bad(const std::string& name, const std::string& bytes,
                const std::vector<std::string>& phrases) {
  SCOPED_TRACE(name);
  const std::string p = bad_file(name, bytes);
  const std::string msg = invalid_input([&] { read_nrrd(p); });
  EXPECT_THAT(msg, HasSubstr(p));
  for (const auto& ph : phrases) EXPECT_THAT(msg, HasSubstr(ph));
  // The memory reader says the same about the same bytes (under its own name).
  if (bytes.find("data file") == std::string::npos) {
    const std::string m =
        invalid_input([&] { read_nrrd_memory(bytes.data(), bytes.size(), "buf"); });
    EXPECT_THAT(m, HasSubstr("buf"));
    for (const auto& ph : phrases) EXPECT_THAT(m, HasSubstr(ph));
  }
}

TEST(NrrdIo, TruncatedAndMismatchedData) {
  const std::string d12(12, '\1');
  expect_bad("short_raw.nrrd", header("uint8", "raw") + "\n" + d12.substr(0, 7),
             {"truncated", "12 bytes expected", "7 found"});
  expect_bad("short16.nrrd", header("uint16", "raw", "endian: little\n") + "\n" + d12,
             {"truncated", "24 bytes expected", "12 found"});
  expect_bad("long_raw.nrrd", header("uint8", "raw") + "\n" + d12 + "x",
             {"13 bytes of raw data", "12 expected", "do not match"});
  const std::string gz = gzip(d12);
  expect_bad("cut_gzip.nrrd", header("uint8", "gzip") + "\n" + gz.substr(0, gz.size() - 6),
             {"truncated"});
  expect_bad("short_gzip.nrrd", header("uint8", "gzip") + "\n" + gzip(d12.substr(0, 9)),
             {"truncated", "12 bytes expected after decompression", "9 found"});
  expect_bad("long_gzip.nrrd", header("uint8", "gzip") + "\n" + gzip(d12 + "z"),
             {"more than the 12 bytes", "do not match"});
  std::string corrupt = gz;
  corrupt[12] = static_cast<char>(corrupt[12] ^ 0x5a);
  corrupt[13] = static_cast<char>(corrupt[13] ^ 0xa5);
  const std::string p = bad_file("corrupt_gzip.nrrd", header("uint8", "gzip") + "\n" + corrupt);
  EXPECT_THAT(invalid_input([&] { read_nrrd(p); }), HasSubstr(p));
  expect_bad("garbage_gzip.nrrd", header("uint8", "gzip") + "\nthis is not gzip data at all",
             {"corrupt gzip data"});
  // A tiny file claiming a huge volume is rejected before allocating it.
  expect_bad("huge_gzip.nrrd",
             header("float", "gzip", "endian: little\n", "4096 4096 4096") + "\n" + gz,
             {"truncated", "cannot hold"});
  expect_bad("huge_raw.nrrd",
             header("float", "raw", "endian: little\n", "4096 4096 4096") + "\n" + d12,
             {"truncated", std::to_string(4ull * 4096 * 4096 * 4096) + " bytes expected"});
  expect_bad("skip_past.nrrd", header("uint8", "raw", "line skip: 3\n") + "\n" + d12,
             {"line skip 3"});
}

TEST(NrrdIo, BadSizesAndDimension) {
  const std::string d(12, '\1');
  expect_bad("zero.nrrd", header("uint8", "raw", "", "3 0 4") + "\n" + d, {"axis 1 has size 0"});
  expect_bad("neg.nrrd", header("uint8", "raw", "", "3 -2 4") + "\n" + d, {"axis 1 has size -2"});
  expect_bad("overflow.nrrd",
             header("uint8", "raw", "", "4000000000 4000000000 4000000000") + "\n" + d, {"exceed"});
  expect_bad("int_overflow.nrrd", header("uint8", "raw", "", "99999999999999999999 1 1") + "\n" + d,
             {"is not an integer"});
  expect_bad("two_sizes.nrrd", header("uint8", "raw", "", "3 4") + "\n" + d, {"3 sizes"});
  expect_bad("dim4.nrrd",
             "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 1 3 2 2\nencoding: raw\n\n" + d,
             {"dimension 4 is not supported"});
  expect_bad("dim2.nrrd", "NRRD0004\ntype: uint8\ndimension: 2\nsizes: 3 4\nencoding: raw\n\n" + d,
             {"dimension 2 is not supported"});
}

TEST(NrrdIo, UnsupportedTypeAndEncodingNameWhatIsSupported) {
  const std::string d(96, '\1');
  for (const char* t : {"int32", "int", "double", "uint32", "int64", "block"})
    expect_bad(std::string("type_") + t + ".nrrd", header(t, "raw", "endian: little\n") + "\n" + d,
               {std::string("type '") + t + "'", "supported types", "uint8", "float"});
  for (const char* e : {"bzip2", "text", "hex"})
    expect_bad(std::string("enc_") + e + ".nrrd", header("uint8", e) + "\n" + d,
               {std::string("encoding '") + e + "'", "supported encodings: raw, gzip"});
  expect_bad("endian.nrrd", header("uint16", "raw", "endian: middle\n") + "\n" + d,
             {"endian 'middle'"});
}

TEST(NrrdIo, NonFiniteVoxelsAreRejected) {
  std::vector<float> v(12, 1.0f);
  v[7] = std::numeric_limits<float>::quiet_NaN();
  expect_bad("nan.nrrd", header("float", "raw", "endian: little\n") + "\n" + bytes_of(v),
             {"voxel (1, 0, 1)", "NaN"});
  v[7] = std::numeric_limits<float>::infinity();
  expect_bad("inf.nrrd", header("float", "gzip", "endian: little\n") + "\n" + gzip(bytes_of(v)),
             {"infinite"});
}

TEST(NrrdIo, MissingRequiredFields) {
  const std::string d(24, '\1');
  expect_bad("no_type.nrrd", "NRRD0004\ndimension: 3\nsizes: 3 2 2\nencoding: raw\n\n" + d,
             {"missing required field 'type'"});
  expect_bad("no_sizes.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nencoding: raw\n\n" + d,
             {"missing required field 'sizes'"});
  expect_bad("no_dim.nrrd", "NRRD0004\ntype: uint8\nsizes: 3 2 2\nencoding: raw\n\n" + d,
             {"missing required field 'dimension'"});
  expect_bad("no_enc.nrrd", "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 2 2\n\n" + d,
             {"missing required field 'encoding'"});
  expect_bad("no_endian.nrrd", header("uint16", "raw") + "\n" + d,
             {"missing required field 'endian'"});
}

TEST(NrrdIo, HeaderGarbage) {
  const std::string d(12, '\1');
  expect_bad("magic.nrrd", "NRRD0009\n" + header("uint8", "raw").substr(9) + "\n" + d,
             {"not a NRRD file"});
  expect_bad("binary.nrrd", std::string("\x89PNG\r\n\x1a\n\0\0", 10), {"not a NRRD file"});
  expect_bad("empty.nrrd", "", {"empty file"});
  expect_bad("line.nrrd", header("uint8", "raw", "this line has no colon\n") + "\n" + d,
             {"is not a 'field: value' line"});
  expect_bad("unknown.nrrd", header("uint8", "raw", "colour: blue\n") + "\n" + d,
             {"unknown field 'colour'"});
  expect_bad("twice.nrrd", header("uint8", "raw", "type: uint8\n") + "\n" + d,
             {"field 'type' given twice"});
  expect_bad("noblank.nrrd", header("uint8", "raw"), {"does not end with a blank line"});
  expect_bad("spacing.nrrd", header("uint8", "raw", "spacings: 1 nan 1\n") + "\n" + d,
             {"spacings", "finite positive"});
  expect_bad("spacing0.nrrd", header("uint8", "raw", "spacings: 1 0 1\n") + "\n" + d,
             {"finite positive"});
  expect_bad("origin.nrrd", header("uint8", "raw", "space origin: (1,2)\n") + "\n" + d,
             {"3 components"});
  expect_bad("rotated.nrrd",
             header("uint8", "raw",
                    "space dimension: 3\nspace directions: (0.7,0.7,0) (-0.7,0.7,0) (0,0,1)\n") +
                 "\n" + d,
             {"not along its own coordinate axis", "axis-aligned"});
  expect_bad(
      "both.nrrd",
      header("uint8", "raw", "spacings: 1 1 1\nspace directions: (1,0,0) (0,1,0) (0,0,1)\n") +
          "\n" + d,
      {"both 'spacings' and 'space directions'"});
  expect_bad("none_dir.nrrd",
             header("uint8", "raw", "space directions: none (0,1,0) (0,0,1)\n") + "\n" + d,
             {"'none'"});
  expect_bad("list.nrrd", header("uint8", "raw", "data file: LIST\n") + "\n" + d,
             {"not supported"});
  // A huge header without a blank line is cut at 1 MiB, not read to the end.
  expect_bad("long_header.nrrd", "NRRD0004\n# " + std::string(3 << 20, 'a') + "\n",
             {"longer than 1 MiB"});
}

TEST(NrrdIo, DetachedErrors) {
  const std::string dir = fs::path(tmp_path("x")).parent_path().string();
  write_bytes(dir + "/nodata.nhdr", header("uint8", "raw", "data file: missing.raw\n") + "\n");
  try {
    read_nrrd(dir + "/nodata.nhdr");
    ADD_FAILURE() << "no exception";
  } catch (const IoError& e) {
    EXPECT_THAT(e.what(), HasSubstr("missing.raw"));
  }
  write_bytes(dir + "/short.raw", std::string(5, '\0'));
  write_bytes(dir + "/short.nhdr", header("uint8", "raw", "data file: short.raw\n"));
  const std::string msg = invalid_input([&] { read_nrrd(dir + "/short.nhdr"); });
  EXPECT_THAT(msg, HasSubstr("short.nhdr"));
  EXPECT_THAT(msg, HasSubstr("short.raw"));
  EXPECT_THAT(msg, HasSubstr("truncated"));
  const std::string h = header("uint8", "raw", "data file: short.raw\n") + "\n";
  EXPECT_THAT(invalid_input([&] { read_nrrd_memory(h.data(), h.size(), "buf"); }),
              HasSubstr("cannot be read from memory"));
}

TEST(NrrdIo, MissingFileIsIoError) {
  EXPECT_THROW(read_nrrd(tmp_path("does_not_exist.nrrd")), IoError);
  EXPECT_THROW(read_nrrd(fs::path(tmp_path("x")).parent_path().string()), IoError);  // a folder
}

TEST(NrrdIo, FailedWriteLeavesNoOutput) {
  Volume v(odd_lattice(), pattern<std::uint8_t>(105));
  // Folder missing: cannot open.
  const std::string p1 = tmp_path("no/such/folder/v.nrrd");
  EXPECT_THROW(write_nrrd(v, p1), IoError);
  EXPECT_FALSE(fs::exists(p1));
  // The target is a folder: the rename fails and the partial file is removed.
  const std::string p2 = tmp_path("is_a_folder.nrrd");
  fs::create_directories(p2 + "/x");
  EXPECT_THROW(write_nrrd(v, p2), IoError);
  EXPECT_TRUE(testing::leftover_temporaries(p2).empty());
  // Detached: the data file is removed too when the header cannot be placed.
  const std::string p3 = tmp_path("hdr_folder.nhdr");
  fs::create_directories(p3 + "/x");
  EXPECT_THROW(write_nrrd(v, p3, {.gzip = false, .detached = true}), IoError);
  EXPECT_FALSE(fs::exists(nrrd_detached_data_path(p3, false)));
  EXPECT_TRUE(testing::leftover_temporaries(nrrd_detached_data_path(p3, false)).empty());
  EXPECT_THROW(write_nrrd(v, tmp_path("lvl.nrrd"), {.gzip = true, .gzip_level = 12}), InvalidInput);
}

// ---- the real volumes ----

struct SharedVolume {
  const char* file;
  Index3 dims;
  VoxelType type;
  Vec3 spacing;
};

TEST(NrrdIo, ReadsEverySharedVolume) {
  const fs::path dir(ISOPARAM_SHARED_DATA);
  if (!fs::exists(dir / "README.md")) GTEST_SKIP() << "shared data folder absent: " << dir;
  const SharedVolume cases[] = {
      {"cgal_skull_64.nrrd", {64, 64, 64}, VoxelType::Float32, {3.94305, 3.94305, 3.65079}},
      {"dxsamples_mri_head_128x128x16.nrrd",
       {128, 128, 16},
       VoxelType::UInt16,
       {1.77315, 1.77315, 2.06667}},
      {"mricron_ch2_181x217x181.nrrd", {181, 217, 181}, VoxelType::UInt8, {1, 1, 1}},
      {"mricron_ch2_brainmask_181x217x181.nrrd", {181, 217, 181}, VoxelType::UInt8, {1, 1, 1}},
      {"mricron_ch2better_301x370x316.nrrd", {301, 370, 316}, VoxelType::UInt8, {0.5, 0.5, 0.5}},
  };
  for (const auto& c : cases) {
    const fs::path p = dir / c.file;
    if (!fs::exists(p)) {
      ADD_FAILURE() << "listed in the README but absent: " << p;
      continue;
    }
    const auto t0 = std::chrono::steady_clock::now();
    const Volume v = read_nrrd(p.string());
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    std::printf("[ read ] %s: %.1f ms (%.1f Mvoxel/s)\n", c.file, ms,
                static_cast<double>(v.lattice().points()) / ms / 1e3);
    EXPECT_EQ(v.lattice().dims, c.dims) << c.file;
    EXPECT_EQ(v.type(), c.type) << c.file;
    for (int a = 0; a < 3; ++a)
      EXPECT_DOUBLE_EQ(v.lattice().spacing[static_cast<std::size_t>(a)],
                       c.spacing[static_cast<std::size_t>(a)])
          << c.file;
    EXPECT_EQ(v.lattice().origin, (Vec3{0, 0, 0})) << c.file;
    ASSERT_TRUE(v.range().has_value());
    EXPECT_LT(v.range()->min, v.range()->max) << c.file;
    if (std::string(c.file).find("brainmask") != std::string::npos) {
      EXPECT_EQ(v.range()->min, 0.0);
      EXPECT_EQ(v.range()->max, 1.0);
    }
  }
}

}  // namespace
}  // namespace isoparam
