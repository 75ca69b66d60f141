#pragma once
// Numbers as text for the OBJ and ASCII PLY writers: the bytes std::to_chars writes, in a
// fraction of its time.
//
// Doubles: std::to_chars(char*, char*, double) is the shortest text that reads back to the
// same double, in fixed or scientific notation (the shorter one, fixed on a tie; a whole
// number beyond the mantissa in fixed notation is its exact value). libstdc++ finds the
// digits with Ryu (~530 instructions a double, callgrind); put_double finds the same
// digits with Dragonbox (libfmt's, ~95) and lays them out itself (~60: 16 digits from one
// SSE2 conversion, then whole-word stores). An integer below 10^5 in magnitude (two of a
// vertex's three coordinates on a unit-spacing lattice) takes a path of its own.
// Measured (`flatten_bench --benchmark_filter='^format/'`, one thread's CPU, the 10^6
// relief's 5e6 positions and uv, 3e6 of them fractions, loaded VM): 132-137 ms with
// std::to_chars, 72-77 ms with put_double (1.8x). Not the 3-5x of the instruction counts:
// the layout is a chain of dependent multiplies. Integers: put_uint is no faster than
// libstdc++'s (26-28 against 28-31 ms for the 6e6 face indices); the OBJ writer gains by
// storing one word twice for "a/a" and converting two indices at once (ascii16).
// The writers take runs of doubles (DoubleRun): with AVX-512 (a runtime check, the build
// stays portable) Dragonbox's common path and the 17 digits run in 8 lanes, the small
// integers packed out first. `format/doubles8` (the same 5e6 doubles as runs): 62-64 ->
// 34-35 ms one thread's CPU; the OBJ's user CPU 88 -> 66 ms with it (load 4.5, old and new
// binaries alternated). Results byte for byte those of put_double (tests: the same
// millions of doubles both ways and on the portable paths, and the written files).
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#if defined(__SSE2__) && defined(__x86_64__)
#include <emmintrin.h>
#endif

namespace isoparam::detail {

/// put_double writes at most this many bytes from p (its text is at most 24 of them; the
/// rest may be overwritten): a line buffer needs this much room after a number's start.
inline constexpr std::size_t kPutDoubleBytes = 32;
/// put_uint and put_int write at most this many bytes from p (the text is at most 11).
inline constexpr std::size_t kPutIntBytes = 16;

/// The eight decimal digits of n < 10^8 as ASCII, the most significant in the lowest byte
/// (so a little-endian store writes them in reading order).
inline std::uint64_t ascii8(std::uint32_t n) noexcept {
  // Two 4-digit halves in 32-bit lanes, each split into 2-digit halves in 16-bit lanes,
  // then into digits in bytes: x / 100 = (x * 10486) >> 20 for x < 10^4, x / 10 =
  // (x * 103) >> 10 for x < 100.
  std::uint64_t m = std::uint64_t{n / 10000} | (std::uint64_t{n % 10000} << 32);
  std::uint64_t q = ((m * 10486) >> 20) & 0x0000007F0000007Full;
  m = q | ((m - q * 100) << 16);
  q = ((m * 103) >> 10) & 0x000F000F000F000Full;
  m = q | ((m - q * 10) << 8);
  return m + 0x3030303030303030ull;
}

/// ascii8 of hi and of lo (each < 10^8). With SSE2 both at once, ascii8's steps in 32- and
/// 16-bit lanes: a double's digits and layout in 6.6 instead of 12.7 ns (a prototype, 10^6
/// doubles of a mesh); `format/doubles/put` of the 10^6 relief 107 -> 76 ms.
struct Words {
  std::uint64_t hi, lo;
};
inline Words ascii16(std::uint32_t hi, std::uint32_t lo) noexcept {
#if defined(__SSE2__) && defined(__x86_64__)
  const __m128i v = _mm_set_epi64x(lo, hi);
  // x / 10^4 = (x * 0xd1b71759) >> 45 for x < 10^8: the 4-digit halves in 32-bit lanes.
  const __m128i q4 = _mm_srli_epi64(_mm_mul_epu32(v, _mm_set1_epi32(static_cast<int>(0xd1b71759u))), 45);
  const __m128i r4 = _mm_sub_epi32(v, _mm_mul_epu32(q4, _mm_set1_epi32(10000)));
  const __m128i x = _mm_or_si128(q4, _mm_slli_epi64(r4, 32));
  // x / 100 = (x * 10486) >> 20 for x < 10^4: 2-digit halves in 16-bit lanes.
  const __m128i q2 = _mm_srli_epi16(_mm_mulhi_epu16(x, _mm_set1_epi32(10486)), 4);
  const __m128i r2 = _mm_sub_epi16(x, _mm_mullo_epi16(q2, _mm_set1_epi32(100)));
  const __m128i y = _mm_or_si128(q2, _mm_slli_epi32(r2, 16));
  // x / 10 = (x * 6554) >> 16 for x < 100: digits in bytes.
  const __m128i q1 = _mm_mulhi_epu16(y, _mm_set1_epi16(6554));
  const __m128i r1 = _mm_sub_epi16(y, _mm_mullo_epi16(q1, _mm_set1_epi16(10)));
  const __m128i z = _mm_add_epi8(_mm_or_si128(q1, _mm_slli_epi16(r1, 8)), _mm_set1_epi8('0'));
  return {static_cast<std::uint64_t>(_mm_cvtsi128_si64(z)),
          static_cast<std::uint64_t>(_mm_cvtsi128_si64(_mm_unpackhi_epi64(z, z)))};
#else
  return {ascii8(hi), ascii8(lo)};
#endif
}

inline void store_word(char* p, std::uint64_t w) noexcept {
  if constexpr (std::endian::native == std::endian::big) w = __builtin_bswap64(w);
  std::memcpy(p, &w, 8);
}

/// The digits of n < 10^8 without leading zeros: `len` of them in `word`'s low bytes.
struct DigitWord {
  std::uint64_t word;
  int len;
};
/// a = ascii8(n): n's digits without its leading zeros.
inline DigitWord strip_zeros(std::uint64_t a, std::uint32_t n) noexcept {
  // Leading zeros are the low bytes equal to '0'; n = 0 keeps its last digit.
  const int zeros = n == 0 ? 7 : std::countr_zero(a ^ 0x3030303030303030ull) >> 3;
  return {a >> (8 * zeros), 8 - zeros};
}
inline DigitWord digit_word(std::uint32_t n) noexcept { return strip_zeros(ascii8(n), n); }

/// Writes x as std::to_chars does; returns the end.
inline char* put_uint(char* p, std::uint32_t x) noexcept {
  if (x < 100000000u) {
    const DigitWord d = digit_word(x);
    store_word(p, d.word);
    return p + d.len;
  }
  const std::uint32_t hi = x / 100000000u;  // 1..42
  if (hi >= 10) {
    p[0] = static_cast<char>('0' + hi / 10);
    p[1] = static_cast<char>('0' + hi % 10);
    p += 2;
  } else {
    *p++ = static_cast<char>('0' + hi);
  }
  store_word(p, ascii8(x % 100000000u));
  return p + 8;
}

inline char* put_int(char* p, std::int32_t x) noexcept {
  *p = '-';
  p += x < 0;
  return put_uint(p, x < 0 ? 0u - static_cast<std::uint32_t>(x) : static_cast<std::uint32_t>(x));
}

/// The digits of every n < 10^4 (bytes in reading order in a little-endian load, '0'
/// after the last): a lattice coordinate's text in one load, not an ascii8 conversion.
/// With it, the notation's choice without the two lengths for the common layouts, and
/// validate_for_write in parallel: the writers' instructions (callgrind, 10^6 relief) OBJ
/// 1074 -> 1013 M, ASCII PLY 1148 -> 1015 M; one thread's CPU, best of 8, three
/// alternations at load 4.8: OBJ 133-135 -> 125-129 ms, ASCII PLY 132-137 -> 120-122 ms.
inline constexpr struct SmallDigits {
  std::uint32_t word[10000];
  constexpr SmallDigits() : word() {
    for (std::uint32_t n = 0; n < 10000; ++n) {
      char d[4] = {'0', '0', '0', '0'};
      int len = 0;
      std::uint32_t m = n;
      char r[4] = {};
      do {
        r[len++] = static_cast<char>('0' + m % 10);
        m /= 10;
      } while (m != 0);
      for (int i = 0; i < len; ++i) d[i] = r[len - 1 - i];
      word[n] = 0;
      for (int i = 3; i >= 0; --i) word[n] = (word[n] << 8) | static_cast<unsigned char>(d[i]);
    }
  }
} kSmallDigits{};

/// Writes n < 10^4 as put_uint does (4 bytes from p); returns the end.
inline char* put_small_uint(char* p, std::uint32_t n) noexcept {
  std::uint32_t w = kSmallDigits.word[n];
  if constexpr (std::endian::native == std::endian::big) w = __builtin_bswap32(w);
  std::memcpy(p, &w, 4);
  return p + 1 + (n >= 10) + (n >= 100) + (n >= 1000);
}

/// put_double for doubles that are not integers of magnitude below 10^5.
char* put_double_general(char* p, double x) noexcept;

/// put_small_integer's text of x = i.
inline char* put_small_integer_text(char* p, double x, std::int32_t i) noexcept {
  *p = '-';
  p += std::bit_cast<std::uint64_t>(x) >> 63;
  const auto a = static_cast<std::uint32_t>(i < 0 ? -i : i);
  return a < 10000 ? put_small_uint(p, a) : put_uint(p, a);
}

/// put_double's text of an integer x below 10^5 in magnitude (its digits are the shortest
/// text: fixed notation is at most 5 characters, scientific at least 5; -0 keeps its
/// sign), or nullptr (nothing written) for any other x.
inline char* put_small_integer(char* p, double x) noexcept {
  if (x > -1e5 && x < 1e5) {
    const auto i = static_cast<std::int32_t>(x);
    if (static_cast<double>(i) == x) return put_small_integer_text(p, x, i);
  }
  return nullptr;
}

/// Writes x (finite, or not: then as std::to_chars too) as std::to_chars(p, p + 32, x)
/// does; returns the end.
inline char* put_double(char* p, double x) noexcept {
  if (char* e = put_small_integer(p, x)) return e;
  return put_double_general(p, x);
}

/// The shortest digits of |x| = d0.d1..d16 * 10^k (n of them, zeros after) laid out as
/// std::to_chars does from s (p: where x's text starts, s = p or p + 1 after a '-'); w1 =
/// d1..d8 and w2 = d9..d16 as store_word's words. For put_double_general and the batches.
inline char* put_digits(char* p, char* s, double x, char d0, std::uint64_t w1, std::uint64_t w2,
                        int n, int k) noexcept;

/// The shortest digits of 8 doubles at once (DoubleDigits8::of), for put_double(p, x, g,
/// lane). With AVX-512 (a runtime check) Dragonbox's common path runs in 8 lanes:
/// normal doubles whose shortest digits come from its first divisor without trailing zeros,
/// or from its second without a tie; every other lane (zeros, subnormals, powers of two,
/// inf, nan, the rare ties) is marked for put_double_general. Without AVX-512 every lane is.
struct DoubleDigits8 {
  std::uint64_t w1[8], w2[8];
  std::uint64_t meta[8];  // d0 | n << 8 | (k + 1024) << 16; 0: put_double_general
  /// Fills g[b] for x[8 b .. 8 b + 7], b < groups (several at once: they overlap).
  static void of(const double* x, DoubleDigits8* g, std::size_t groups) noexcept;
  /// Whether `of` runs in 8 lanes on this CPU (else every lane is left to the scalar code).
  static bool vectorized() noexcept;
};

inline char* put_lane(char* p, double x, const DoubleDigits8& g, int lane) noexcept;

/// put_double(p, x), x being lane `lane` of the doubles g was filled for.
inline char* put_double(char* p, double x, const DoubleDigits8& g, int lane) noexcept {
  if (char* e = put_small_integer(p, x)) return e;
  return put_lane(p, x, g, lane);
}

/// put_double(p, x, g, lane) for an x that is not a small integer.
inline char* put_lane(char* p, double x, const DoubleDigits8& g, int lane) noexcept {
  const std::uint64_t m = g.meta[lane];
  if (m == 0) return put_double_general(p, x);
  char* s = p;
  *s = '-';
  s += std::bit_cast<std::uint64_t>(x) >> 63;
  return put_digits(p, s, x, static_cast<char>(m & 0xff), g.w1[lane], g.w2[lane],
                    static_cast<int>((m >> 8) & 0xff), static_cast<int>((m >> 16) & 0xffff) - 1024);
}

/// The digits of a run of at most kMax doubles (fill), then their text in order (put): the
/// small integers among them (put_small_integer's) take no lane, the others' digits are
/// found 8 at a time, packed (a mesh's lattice coordinates are 2 in 3 of its positions).
class DoubleRun {
 public:
  static constexpr std::size_t kMax = 64;
  /// x[0..count), count <= kMax; put then takes them in this order.
  void fill(const double* x, std::size_t count) noexcept;
  /// put_double(p, x), x the run's next double.
  char* put(char* p, double x) noexcept {
    // put_small_integer's test made by fill (`format/doubles8` 37-38 -> 34-35 ms).
    const bool small = small_ & 1;
    small_ >>= 1;
    if (small) return put_small_integer_text(p, x, static_cast<std::int32_t>(x));
    const std::size_t i = next_++;
    return put_lane(p, x, group_[i / 8], static_cast<int>(i % 8));
  }

 private:
  DoubleDigits8 group_[kMax / 8];
  double packed_[kMax + 8];
  std::uint64_t small_ = 0;  // bit j: the run's double j is a small integer
  std::size_t next_ = 0;
};

/// For the tests: true has DoubleDigits8, DoubleRun and IndexText::put_faces take their
/// portable paths, as on a CPU without AVX-512, on the calling thread only (a thread's own
/// switch: other threads, a writer's workers included, keep the CPU's); false, the CPU's again.
void use_portable_text_paths(bool portable) noexcept;
bool portable_text_paths() noexcept;

/// The rare layouts of put_digits, out of line.
char* put_long_fixed(char* s, char d0, std::uint64_t w1, std::uint64_t w2, int n, int k) noexcept;
char* put_exact_or_scientific(char* p, char* s, double x, char d0, std::uint64_t w1,
                              std::uint64_t w2, int n, int k) noexcept;

inline char* put_digits(char* p, char* s, double x, char d0, std::uint64_t w1, std::uint64_t w2,
                        int n, int k) noexcept {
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
    return put_long_fixed(s, d0, w1, w2, n, k);
  }
  if (k < 0 && k >= -3 - (n > 1)) {  // 0.000ddd
    store_word(s, 0x3030303030302e30ull);  // "0.000000"
    char* d = s + 1 - k;
    d[0] = d0;
    store_word(d + 1, w1);
    store_word(d + 9, w2);
    return s + n + 1 - k;
  }
  return put_exact_or_scientific(p, s, x, d0, w1, w2, n, k);
}

}  // namespace isoparam::detail
