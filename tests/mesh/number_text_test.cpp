// The text writers' number formatting (lib/mesh/number_text.hpp) against std::to_chars,
// byte for byte, on millions of doubles and integers.
#include "mesh/number_text.hpp"

#include <tbb/task_arena.h>

#include "mesh/format.hpp"
#include "isoparam/mesh.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <string_view>
#include <vector>

namespace isoparam {
namespace {

using detail::kPutDoubleBytes;
using detail::kPutIntBytes;

// Compares put_double(x) with std::to_chars(x), and so the batch form (DoubleDigits8: each
// 24 doubles as three groups and their last 8 alone, the AVX-512 lanes where the CPU has
// them, and as a DoubleRun); also that neither wrote
// past kPutDoubleBytes. Returns false (after a message) at the first difference. The last
// batch is checked by the destructor.
class DoubleCheck {
 public:
  ~DoubleCheck() {
    if (pending_ > 0) {
      for (int j = pending_; j < 24; ++j) batch_[j] = 0.5;
      check_batch();
    }
  }
  bool operator()(double x) {
    ++count_;
    std::memset(got_, 0x7f, sizeof got_);
    if (!same(x, detail::put_double(got_, x), "put_double")) return false;
    batch_[pending_++] = x;
    return pending_ < 24 || check_batch();
  }
  std::size_t count() const { return count_; }
  std::size_t lanes() const { return lanes_; }  // by the 8-lane path (not left to the scalar)

 private:
  bool check_batch() {
    pending_ = 0;
    // Three groups at once (the writers' v lines), one group (the tail of a batch).
    detail::DoubleDigits8 g[3];
    detail::DoubleDigits8::of(batch_, g, 3);
    detail::DoubleDigits8::of(batch_ + 16, &single_, 1);
    for (int j = 0; j < 24; ++j) {
      lanes_ += g[j / 8].meta[j % 8] != 0;
      std::memset(got_, 0x7f, sizeof got_);
      if (!same(batch_[j], detail::put_double(got_, batch_[j], g[j / 8], j % 8), "put_double (8 lanes)"))
        return false;
    }
    for (int j = 0; j < 8; ++j) {
      std::memset(got_, 0x7f, sizeof got_);
      if (!same(batch_[16 + j], detail::put_double(got_, batch_[16 + j], single_, j),
                "put_double (8 lanes, one group)"))
        return false;
    }
    // As a run (the small integers packed out), whole and its first 13.
    for (const std::size_t count : {std::size_t{24}, std::size_t{13}}) {
      run_.fill(batch_, count);
      for (std::size_t j = 0; j < count; ++j) {
        std::memset(got_, 0x7f, sizeof got_);
        if (!same(batch_[j], run_.put(got_, batch_[j]), "DoubleRun::put")) return false;
      }
    }
    return true;
  }
  bool same(double x, const char* got_end, const char* what) {
    char want[64];
    const char* want_end = std::to_chars(want, want + sizeof want, x).ptr;
    const std::string_view w(want, static_cast<std::size_t>(want_end - want));
    const std::string_view g(got_, static_cast<std::size_t>(got_end - got_));
    if (w != g) {
      ADD_FAILURE() << what << "(" << std::bit_cast<std::uint64_t>(x) << " bits) wrote '" << g
                    << "', std::to_chars '" << w << "'";
      return false;
    }
    for (std::size_t i = kPutDoubleBytes; i < sizeof got_; ++i)
      if (got_[i] != 0x7f) {
        ADD_FAILURE() << what << "('" << w << "') wrote byte " << i << " past its "
                      << kPutDoubleBytes;
        return false;
      }
    return true;
  }

  char got_[kPutDoubleBytes + 16];
  double batch_[24] = {};
  detail::DoubleDigits8 single_{};
  detail::DoubleRun run_;
  int pending_ = 0;
  std::size_t count_ = 0, lanes_ = 0;
};

class UintCheck {
 public:
  bool operator()(std::int64_t x) {
    char want[32];
    const char* want_end = std::to_chars(want, want + sizeof want, x).ptr;
    std::memset(got_, 0x7f, sizeof got_);
    const char* got_end =
        x >= 0 && x <= std::numeric_limits<std::uint32_t>::max()
            ? detail::put_uint(got_, static_cast<std::uint32_t>(x))
            : detail::put_int(got_, static_cast<std::int32_t>(x));
    const std::string_view w(want, static_cast<std::size_t>(want_end - want));
    const std::string_view g(got_, static_cast<std::size_t>(got_end - got_));
    if (w != g) {
      ADD_FAILURE() << "put_uint/put_int(" << x << ") wrote '" << g << "'";
      return false;
    }
    for (std::size_t i = kPutIntBytes; i < sizeof got_; ++i)
      if (got_[i] != 0x7f) {
        ADD_FAILURE() << "put_uint(" << x << ") wrote byte " << i << " past its " << kPutIntBytes;
        return false;
      }
    return true;
  }

 private:
  char got_[kPutIntBytes + 16];
};

// Runs f(i) for i in [0, n) until it returns false.
template <class F>
void each(std::size_t n, F&& f) {
  for (std::size_t i = 0; i < n; ++i)
    if (!f(i)) return;
}

TEST(NumberText, DoublesOfEveryBitPatternAsToChars) {
  // Uniform 64-bit patterns: every exponent alike (normals, subnormals, inf and nan).
  DoubleCheck check;
  std::mt19937_64 rng(1);
  each(4'000'000, [&](std::size_t) { return check(std::bit_cast<double>(rng())); });
  // Short significands at every exponent: 1..4 random digits' worth of bits.
  each(1'000'000, [&](std::size_t i) {
    const std::uint64_t exp = rng() % 2047;
    const std::uint64_t mant = (rng() & ((std::uint64_t{1} << (i % 52 + 1)) - 1))
                               << (52 - (i % 52 + 1));
    return check(std::bit_cast<double>((exp << 52) | mant | (rng() & (std::uint64_t{1} << 63))));
  });
  // Subnormals.
  each(1'000'000, [&](std::size_t) {
    return check(std::bit_cast<double>(rng() & ((std::uint64_t{1} << 52) - 1)));
  });
  EXPECT_EQ(check.count(), 6'000'000u);
}

TEST(NumberText, DoublesOfMeshesAsToChars) {
  DoubleCheck check;
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // Lattice coordinates: an index 0..4096 plus a fraction along its edge, any sign.
  each(3'000'000, [&](std::size_t i) {
    const double t = i % 3 == 0 ? unit(rng) : i % 3 == 1 ? 1.0 - unit(rng) * 1e-3 : unit(rng) * 1e-3;
    const double x = static_cast<double>(rng() % 4097) + t;
    return check(i % 7 == 0 ? -x : x);
  });
  // World coordinates: an origin plus a spacing times an index (CT and MRI headers).
  each(1'000'000, [&](std::size_t i) {
    const double spacing = i % 2 ? 0.78125 : 0.4 + unit(rng);
    return check(-120.5 + spacing * (static_cast<double>(rng() % 512) + unit(rng)));
  });
  // uv in [-1, 1], some near 0 (the small numbers of a disk's centre).
  each(3'000'000, [&](std::size_t i) {
    const double u = 2.0 * unit(rng) - 1.0;
    return check(i % 10 == 0 ? u * 1e-6 : u);
  });
  // Most lanes of these by the 8-lane path where the CPU has it.
  if (detail::DoubleDigits8::vectorized()) {
    EXPECT_GT(check.lanes(), check.count() * 9 / 10);
  }
  // Integers: every one below 10^5 in magnitude, then larger ones up to 2^53.
  for (int x = -100000; x <= 100000; ++x)
    if (!check(x)) break;
  each(1'000'000, [&](std::size_t i) {
    const std::uint64_t m = rng() >> (11 + i % 53);  // < 2^53: exact
    return check(static_cast<double>(m) * (i % 2 ? 1.0 : -1.0));
  });
}

TEST(NumberText, DoublesAtTheNotationBoundariesAsToChars) {
  DoubleCheck check;
  std::mt19937_64 rng(3);
  // Powers of ten and their neighbours, the whole range.
  for (int e = -325; e <= 308; ++e) {
    const double p = std::strtod(("1e" + std::to_string(e)).c_str(), nullptr);
    double x = p;
    for (int s = 0; s < 40 && x > 0; ++s) x = std::nextafter(x, 0.0);
    for (int s = 0; s < 80; ++s) {
      if (!check(x) || !check(-x)) return;
      x = std::nextafter(x, std::numeric_limits<double>::infinity());
    }
  }
  // d * 10^e for short d: where fixed and scientific are close in length (1e-5..1e-4,
  // 1e15..1e22 and every other exponent a double reaches with few digits).
  for (int e = -30; e <= 30; ++e)
    for (int d = 1; d < 10000; ++d) {
      const double x = std::strtod((std::to_string(d) + "e" + std::to_string(e)).c_str(), nullptr);
      if (!check(x)) return;
    }
  // Uniform in [1e-5, 1e-4] and [1e15, 1e22] (by their logarithms).
  std::uniform_real_distribution<double> lo(-5.0, -4.0), hi(15.0, 22.0);
  each(1'000'000, [&](std::size_t i) { return check(std::pow(10.0, i % 2 ? lo(rng) : hi(rng))); });
  for (const double x :
       {0.0, -0.0, 1.0, -1.0, 0.1, 1e-4, 1e-5, 1.5e-4, 1.25e-5, 123456789012345678.0, 1e22, 1e21,
        9.999999999999999e22, 123456789.125, 12345678.5, 1234567.0, 1e16, 1e15, 1e17,
        std::numeric_limits<double>::denorm_min(), std::numeric_limits<double>::min(),
        std::numeric_limits<double>::max(), -std::numeric_limits<double>::max(),
        std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
        std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::quiet_NaN()})
    if (!check(x)) break;
}

TEST(NumberText, IntegersAsToChars) {
  UintCheck check;
  for (std::int64_t x = 0; x <= 2'000'000; ++x)
    if (!check(x)) return;
  std::mt19937_64 rng(4);
  each(2'000'000, [&](std::size_t i) {
    return check(static_cast<std::int64_t>(static_cast<std::uint32_t>(rng()) >> (i % 32)));
  });
  // Each power of ten and its neighbours, both signs; the ends of both types.
  for (std::int64_t p = 1; p <= 1'000'000'000; p *= 10)
    for (std::int64_t d = -2; d <= 2; ++d)
      if (!check(p + d) || !check(-(p + d))) return;
  for (const std::int64_t x : {std::int64_t{0xffffffff}, std::int64_t{0xfffffffe},
                               std::int64_t{std::numeric_limits<std::int32_t>::min()},
                               std::int64_t{std::numeric_limits<std::int32_t>::max()}, std::int64_t{-1}})
    if (!check(x)) return;
}

// The face lines' table of index text (format.hpp): every entry as std::to_chars writes
// base + v, from the table and, from `limit` on, from put_uint; the same at 1 and 2 threads
// (it is filled in parallel) and nothing written past kPutIntBytes.
TEST(NumberText, IndexTextAsToChars) {
  struct Case {
    std::size_t n;
    std::uint32_t base, limit;
  };
  for (const Case c : {Case{300'000, 0, detail::IndexText::kLimit}, Case{300'000, 1, detail::IndexText::kLimit},
                       Case{300'000, 1, 1000}, Case{20'000, 99'990'000, detail::IndexText::kLimit},
                       Case{5, 7, 3}, Case{0, 1, detail::IndexText::kLimit}})
    for (const int threads : {1, 2}) {
      tbb::task_arena arena(threads);
      arena.execute([&] {
        const detail::IndexText table(c.n, c.base, c.limit);
        const detail::IndexText::View text = table.view();
        char got[kPutIntBytes + 16];
        for (std::size_t v = 0; v < c.n; ++v) {
          char want[32];
          const char* want_end =
              std::to_chars(want, want + sizeof want, std::uint64_t{c.base} + v).ptr;
          std::memset(got, 0x7f, sizeof got);
          const char* got_end = text.put(got, static_cast<std::uint32_t>(v));
          const std::string_view w(want, static_cast<std::size_t>(want_end - want));
          const std::string_view g(got, static_cast<std::size_t>(got_end - got));
          ASSERT_EQ(g, w) << "index " << v << " of base " << c.base << ", limit " << c.limit
                          << ", " << threads << " threads";
          for (std::size_t i = kPutIntBytes; i < sizeof got; ++i)
            ASSERT_EQ(got[i], 0x7f) << "wrote byte " << i << " for index " << v;
        }
      });
    }
}

// Face lines (IndexText::put_faces: one shuffle a line where the CPU has AVX-512 VBMI)
// against lines built with std::to_chars, both forms, every length of index from 1 to 10
// digits (those from the table's limit on take put_uint), in one call and one line a call.
void check_face_lines() {
  struct Case {
    std::size_t n;
    std::uint32_t base, limit;
  };
  std::mt19937_64 rng(5);
  for (const Case c : {Case{2'000'000, 1, detail::IndexText::kLimit}, Case{2'000'000, 0, 1000},
                       Case{1000, 99'999'500, detail::IndexText::kLimit}}) {
    const detail::IndexText table(c.n, c.base, c.limit);
    // Indices of every digit count (below n mostly; some beyond: v + base past 10^8, 2^32 - 2).
    std::vector<Triangle> tris(200'000);
    for (Triangle& t : tris)
      for (std::uint32_t& v : t) {
        const std::uint64_t r = rng();
        const int digits = static_cast<int>(r % 10) + 1;
        std::uint64_t x = (r >> 8) % static_cast<std::uint64_t>(std::pow(10.0, digits));
        if (r % 97 == 0) x = 0xfffffffdu - c.base;
        v = static_cast<std::uint32_t>(std::min<std::uint64_t>(x, 0xfffffffdu - c.base));
      }
    for (const bool twice : {false, true}) {
      std::string want;
      for (const Triangle& t : tris) {
        want += twice ? 'f' : '3';
        for (const std::uint32_t v : t) {
          char b[32];
          const std::string_view d(b, static_cast<std::size_t>(
                                          std::to_chars(b, b + sizeof b, std::uint64_t{v} + c.base).ptr - b));
          want += ' ';
          want += d;
          if (twice) (want += '/') += d;
        }
        want += '\n';
      }
      std::vector<char> got(tris.size() * (8 + 6 * kPutIntBytes) + 64);
      const char* end = table.put_faces(got.data(), tris.data(), tris.size(), twice ? 'f' : '3', twice);
      ASSERT_EQ(std::string_view(got.data(), static_cast<std::size_t>(end - got.data())), want)
          << "base " << c.base << ", limit " << c.limit << (twice ? ", a/a" : ", a");
      // One line a call: each within its room.
      std::string lines;
      for (const Triangle& t : tris) {
        char line[8 + 6 * kPutIntBytes];
        lines.append(line, table.put_faces(line, &t, 1, twice ? 'f' : '3', twice));
      }
      ASSERT_EQ(lines, want);
    }
  }
}
TEST(NumberText, FaceLinesAsToChars) { check_face_lines(); }

// The portable paths (a CPU without AVX-512): DoubleDigits8 leaves every lane to the scalar
// code, DoubleRun and the face lines take theirs.
TEST(NumberText, PortablePathsAsToChars) {
  detail::use_portable_text_paths(true);
  EXPECT_FALSE(detail::DoubleDigits8::vectorized());
  {
    DoubleCheck check;
    std::mt19937_64 rng(6);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    each(1'000'000, [&](std::size_t i) {
      return check(i % 2 ? std::bit_cast<double>(rng()) : static_cast<double>(rng() % 4097) + unit(rng));
    });
    EXPECT_EQ(check.lanes(), 0u);
  }
  check_face_lines();
  detail::use_portable_text_paths(false);
}

}  // namespace
}  // namespace isoparam
