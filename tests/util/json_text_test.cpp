// JSON text with shortest round-trip doubles: reads back bit for bit, never longer than
// nlohmann's own dump and shorter where that one adds a needless 17th digit.
#include "isoparam/detail/json_text.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>

namespace isoparam {
namespace {

using json = nlohmann::ordered_json;

TEST(JsonText, DoublesAreShortestAndRoundTrip) {
  // nlohmann's dump() writes 4.7245785559663656 for this value; 16 digits suffice.
  const double x = 4.724578555966366;
  const std::string text = detail::dump_json(json{{"x", x}}, -1);
  EXPECT_EQ(text, "{\"x\":4.724578555966366}");
  EXPECT_EQ(json::parse(text)["x"].get<double>(), x);

  std::mt19937_64 rng(12345);
  std::size_t shorter = 0;
  for (int n = 0; n < 20000; ++n) {
    double v = std::bit_cast<double>(rng());
    if (!std::isfinite(v)) continue;
    const std::string ours = detail::dump_json(json(v), -1);
    const std::string theirs = json(v).dump();
    const double back = json::parse(ours).get<double>();
    ASSERT_EQ(std::bit_cast<std::uint64_t>(back), std::bit_cast<std::uint64_t>(v)) << ours;
    // std::to_chars gives the fewest characters (fixed or exponent form, whichever is
    // shorter, with the fewest digits that read back).
    ASSERT_LE(ours.size(), theirs.size()) << ours << " vs " << theirs;
    shorter += ours.size() < theirs.size() ? 1 : 0;
  }
  EXPECT_GT(shorter, 0u);  // there are such values in a sample of this size
}

TEST(JsonText, LayoutNonFiniteAndNesting) {
  json j;
  j["name"] = "a \"quoted\" name";
  j["n"] = 3;
  j["neg"] = -7;
  j["nan"] = std::numeric_limits<double>::quiet_NaN();
  j["inf"] = std::numeric_limits<double>::infinity();
  j["dims"] = json::array({1, 2, 3});
  j["empty"] = json::array();
  j["obj"] = json::object();
  j["nested"] = {{"list", json::array({json{{"a", 0.5}}, json{{"b", true}}})}};
  const std::string pretty = detail::dump_json(j);
  EXPECT_NE(pretty.find("\"dims\": [1, 2, 3]"), std::string::npos) << pretty;
  EXPECT_NE(pretty.find("\"nan\": null"), std::string::npos) << pretty;
  EXPECT_NE(pretty.find("\"inf\": null"), std::string::npos) << pretty;
  const json back = json::parse(pretty);
  EXPECT_EQ(back["name"], j["name"]);
  EXPECT_EQ(back["n"], 3);
  EXPECT_EQ(back["neg"], -7);
  EXPECT_TRUE(back["nan"].is_null());
  EXPECT_EQ(back["dims"], j["dims"]);
  EXPECT_EQ(back["nested"], j["nested"]);
  EXPECT_EQ(back["empty"], json::array());
  EXPECT_EQ(back["obj"], json::object());
  // Keys keep their order; compact form has no spaces outside strings.
  const std::string compact = detail::dump_json(j, -1);
  EXPECT_EQ(compact.rfind("{\"name\":\"a \\\"quoted\\\" name\",\"n\":3,", 0), 0u) << compact;
  EXPECT_EQ(json::parse(compact), back);
}

}  // namespace
}  // namespace isoparam
