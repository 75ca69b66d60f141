#include "number_text.hpp"

#include <charconv>
#include <cmath>

// Dragonbox from libfmt, header-only (only this file includes it). The full table of
// powers of ten (10 kB) instead of the compressed one: 9.9 instead of 14.5 ns a double here.
#define FMT_USE_FULL_CACHE_DRAGONBOX 1
#include <fmt/format.h>

namespace isoparam::detail {

namespace {

constexpr std::uint64_t kPow10[18] = {1ull,
                                      10ull,
                                      100ull,
                                      1000ull,
                                      10000ull,
                                      100000ull,
                                      1000000ull,
                                      10000000ull,
                                      100000000ull,
                                      1000000000ull,
                                      10000000000ull,
                                      100000000000ull,
                                      1000000000000ull,
                                      10000000000000ull,
                                      100000000000000ull,
                                      1000000000000000ull,
                                      10000000000000000ull,
                                      100000000000000000ull};

// Decimal digits of 0 < x < 10^17.
int count_digits(std::uint64_t x) {
  const int t = (static_cast<int>(std::bit_width(x)) * 1233) >> 12;  // floor(bits * log10(2)), or one less
  return t + (x >= kPow10[t]);
}

// 8 <= k < n - 1: the point after k + 1 of the n digits (a rare layout: |x| >= 10^8 with a
// fraction).
[[gnu::noinline]] char* put_long_fixed(char* s, const char* digits, int n, int k) {
  std::memcpy(s, digits, static_cast<std::size_t>(k + 1));
  s[k + 1] = '.';
  std::memcpy(s + k + 2, digits + k + 1, static_cast<std::size_t>(n - k - 1));
  return s + n + 1;
}

}  // namespace

// flatten: Dragonbox inlined here, 4 % off `format/doubles/put` (76-79 -> 72-76 ms).
[[gnu::flatten]] char* put_double_general(char* p, double x) noexcept {
  if (!std::isfinite(x)) return std::to_chars(p, p + kPutDoubleBytes, x).ptr;
  std::uint64_t bits = std::bit_cast<std::uint64_t>(x);
  char* s = p;
  *s = '-';
  s += bits >> 63;
  bits &= ~(std::uint64_t{1} << 63);
  if (bits == 0) {
    *s = '0';
    return s + 1;
  }
  const auto dec = fmt::detail::dragonbox::to_decimal(std::bit_cast<double>(bits));
  // The shortest digits: n of them, dec.significand * 10^dec.exponent = d.ddd * 10^k.
  const int n = count_digits(dec.significand);
  const int k = dec.exponent + n - 1;
  // As 17 digits (the n, then zeros): d0, then w1 = d1..d8 and w2 = d9..d16 in words.
  const std::uint64_t sig = dec.significand * kPow10[17 - n];
  const std::uint64_t head = sig / 100000000u;  // d0..d8, < 10^9
  const auto top = static_cast<std::uint32_t>(head / 100000000u);
  const Words w = ascii16(static_cast<std::uint32_t>(head - top * std::uint64_t{100000000u}),
                          static_cast<std::uint32_t>(sig - head * 100000000u));
  const char d0 = static_cast<char>('0' + top);
  const std::uint64_t w1 = w.hi, w2 = w.lo;
  // std::to_chars's choice: fixed if it is not longer than scientific (d[.ddd]e+XX, n +
  // (n > 1) + 4 characters for |k| < 100). The two layouts of a mesh's coordinates first,
  // without the lengths: ddd.ddd (fixed is n + 1) and 0.000ddd (n + 1 - k: fixed while
  // k >= -3 - (n > 1)).
  if (k >= 0 && k < n - 1) {  // ddd.ddd
    if (k < 8) [[likely]] {
      s[0] = d0;
      store_word(s + 1, w1);
      store_word(s + k + 2, w1 >> (8 * k));  // d(k+1).. one byte on
      store_word(s + 10, w2);
      s[k + 1] = '.';
      return s + n + 1;
    }
    char digits[24];
    digits[0] = d0;
    store_word(digits + 1, w1);
    store_word(digits + 9, w2);
    return put_long_fixed(s, digits, n, k);
  }
  if (k < 0 && k >= -3 - (n > 1)) {  // 0.000ddd
    store_word(s, 0x3030303030302e30ull);  // "0.000000"
    char* d = s + 1 - k;
    d[0] = d0;
    store_word(d + 1, w1);
    store_word(d + 9, w2);
    return s + n + 1 - k;
  }
  const int ak = k < 0 ? -k : k;
  const int sci_len = n + (n > 1) + (ak >= 100 ? 5 : 4);
  if (k >= n - 1 && k + 1 <= sci_len) {
    // A whole number of k + 1 <= 22 digits. libstdc++ prints its exact value ("as if by
    // printf"): the shortest digits then zeros where they fit in the mantissa (its test,
    // copied), else its own exact formatting (|x| >= 2^50 or so, rare here).
    if (static_cast<int>(std::bit_width(dec.significand)) - 1 + (dec.exponent * 10 + 2) / 3 >= 50)
      return std::to_chars(p, p + kPutDoubleBytes, x).ptr;
    s[0] = d0;
    store_word(s + 1, w1);
    store_word(s + 9, w2);
    store_word(s + 17, 0x3030303030303030ull);
    return s + k + 1;
  }
  s[0] = d0;
  char* e = s + 1;
  if (n > 1) {
    e[0] = '.';
    store_word(e + 1, w1);
    store_word(e + 9, w2);
    e += n;
  }
  e[0] = 'e';
  e[1] = k < 0 ? '-' : '+';
  if (ak >= 100) {
    e[2] = static_cast<char>('0' + ak / 100);
    e[3] = static_cast<char>('0' + ak / 10 % 10);
    e[4] = static_cast<char>('0' + ak % 10);
    return e + 5;
  }
  e[2] = static_cast<char>('0' + ak / 10);
  e[3] = static_cast<char>('0' + ak % 10);
  return e + 4;
}

}  // namespace isoparam::detail
