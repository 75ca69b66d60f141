// Fuzz target: the raw spec parser and the raw reader. Input: a first line
// "<spec>[ <header bytes>]" (e.g. "4x3x2:uint16:be 5"), then the file's bytes.
#include <charconv>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz/fuzz_target.hpp"
#include "isoparam/error.hpp"
#include "isoparam/volume_io.hpp"

namespace isoparam::fuzz {

bool run_one(const std::uint8_t* data, std::size_t size) {
  static const ScratchFile file(".raw");
  const std::string_view in(reinterpret_cast<const char*>(data), size);
  const std::size_t nl = in.find('\n');
  const std::string_view line = in.substr(0, nl);
  const std::string_view body =
      nl == std::string_view::npos ? std::string_view() : in.substr(nl + 1);
  const std::size_t sp = line.find(' ');
  try {
    RawSpec spec = parse_raw_spec(std::string(line.substr(0, sp)));
    if (sp != std::string_view::npos) {
      const std::string_view h = line.substr(sp + 1);
      std::uint64_t skip = 0;
      std::from_chars(h.data(), h.data() + h.size(), skip);
      spec.header_bytes = skip;
    }
    file.write(reinterpret_cast<const std::uint8_t*>(body.data()), body.size());
    const Volume v = read_raw(file.path(), spec);
    require(v.lattice().dims == spec.dims, "dims as specified");
    require(v.type() == spec.type, "type as specified");
    return true;
  } catch (const InvalidInput&) {
    return false;
  } catch (const IoError&) {
    return false;
  }
}

std::vector<std::string> seeds() {
  std::string d16(48, '\0');
  for (std::size_t q = 0; q < d16.size(); ++q) d16[q] = static_cast<char>(q * 11);
  return {"4x3x2:uint16\n" + d16, "4x3x2:int16:be 5\nHEADR" + d16,
          "4x3x2:uint8:le\n" + d16.substr(0, 24), "2x3x2:float32\n" + d16, "3x2x2:f32:be\n" + d16};
}

std::vector<std::string> dictionary() {
  return {"uint8", "int16", "uint16", "float32",         "f32",   "be", "le",
          "0",     "-1",    "1x1x1",  "99999999999x2x2", "0x0x0", ":",  "x"};
}

}  // namespace isoparam::fuzz

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  isoparam::fuzz::run_one(data, size);
  return 0;
}
