// Fuzz target: NRRD from memory (attached headers). An accepted input must also be read
// the same from a file, and survive a write/read round trip unchanged.
#include <cstring>
#include <string>
#include <vector>

#include "fuzz/fuzz_target.hpp"
#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam::fuzz {
namespace {

bool same(const Volume& a, const Volume& b) {
  if (!(a.lattice() == b.lattice()) || a.type() != b.type()) return false;
  return a.visit([&](auto x) {
    using T = typename decltype(x)::value_type;
    const auto y = b.data<std::remove_const_t<T>>();
    return std::memcmp(x.data(), y.data(), x.size_bytes()) == 0;
  });
}

}  // namespace

bool run_one(const std::uint8_t* data, std::size_t size) {
  static const ScratchFile file(".nrrd");
  static const ScratchFile copy(".copy.nrrd");
  Volume v;
  try {
    v = read_nrrd_memory(data, size, "fuzz.nrrd");
  } catch (const InvalidInput&) {
    return false;
  } catch (const IoError&) {
    return false;
  }
  const Lattice& l = v.lattice();
  if (l.points() <= (1 << 20)) {
    std::vector<float> out(static_cast<std::size_t>(l.points()));
    v.sample(l.box(), out);
  }
  file.write(data, size);
  require(same(read_nrrd(file.path()), v), "read_nrrd(file) == read_nrrd_memory(bytes)");
  write_nrrd(v, copy.path(), {.gzip = (size & 1) != 0, .detached = false, .gzip_level = 1});
  require(same(read_nrrd(copy.path()), v), "write_nrrd then read_nrrd reproduces the volume");
  return true;
}

std::vector<std::string> seeds() {
  const auto raw = [](std::size_t n, unsigned char base) {
    std::string s(n, '\0');
    for (std::size_t q = 0; q < n; ++q) s[q] = static_cast<char>(base + q * 7);
    return s;
  };
  std::vector<std::string> out;
  out.push_back("NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 3 2\nencoding: raw\n\n" +
                raw(24, 1));
  out.push_back(
      "NRRD0005\n# comment\ntype: short\ndimension: 3\nsizes: 3 2 2\nendian: big\n"
      "spacings: 0.5 1 2\nkey:=value\nencoding: raw\nbyte skip: 2\n\nxx" +
      raw(24, 3));
  out.push_back(
      "NRRD0004\ntype: signed char\ndimension: 3\nspace dimension: 3\nsizes: 2 2 3\n"
      "space directions: (1,0,0) (0,-2,0) (0,0,0.5)\nspace origin: (1,2,3)\nencoding: raw\n"
      "byte skip: -1\nline skip: 1\n\nskipped line\n" +
      raw(12, 200));
  // gzip and float through the writer.
  Lattice l;
  l.dims = {5, 4, 3};
  l.spacing = {0.25, 1.5, 3};
  l.origin = {-1, 0.5, 7};
  std::vector<float> f(60);
  for (std::size_t q = 0; q < f.size(); ++q) f[q] = static_cast<float>(q) * 0.5f - 7.0f;
  std::vector<std::uint16_t> u(60);
  for (std::size_t q = 0; q < u.size(); ++q) u[q] = static_cast<std::uint16_t>(q * 1013);
  const ScratchFile tmp(".seed.nrrd");
  for (bool gz : {true, false}) {
    write_nrrd(Volume(l, f), tmp.path(), {.gzip = gz});
    out.push_back(read_file(tmp.path()));
    write_nrrd(Volume(l, u), tmp.path(), {.gzip = gz});
    out.push_back(read_file(tmp.path()));
  }
  return out;
}

std::vector<std::string> dictionary() {
  return {"0",
          "1",
          "-1",
          "2",
          "3",
          "4",
          "65535",
          "4294967296",
          "99999999999999999999",
          "-2",
          "nan",
          "inf",
          "-0",
          "1e308",
          "1e-320",
          "",
          " ",
          "raw",
          "gzip",
          "gz",
          "bzip2",
          "text",
          "big",
          "little",
          "float",
          "double",
          "int8",
          "uint16",
          "short",
          "uchar",
          "int32",
          "block",
          "(1,0,0) (0,1,0) (0,0,1)",
          "(0.7,0.7,0) (0,1,0) (0,0,1)",
          "none (0,1,0) (0,0,1)",
          "(1,2,3)",
          "(nan,0,0)",
          "(1,2",
          "LIST",
          "x.raw",
          "1 1 1",
          "2 3 4",
          "0 0 0",
          "-1 2 3",
          "100000 100000 100000",
          "4 3 2",
          "4 3",
          "4 3 2 1",
          "domain domain domain",
          "right-anterior-superior",
          "scanner-xyz"};
}

}  // namespace isoparam::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  isoparam::fuzz::run_one(data, size);
  return 0;
}
