#include "number_text.hpp"

#include <charconv>
#include <cmath>
#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#endif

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

}  // namespace

// 8 <= k < n - 1: the point after k + 1 of the n digits (a rare layout: |x| >= 10^8 with a
// fraction).
[[gnu::noinline]] char* put_long_fixed(char* s, char d0, std::uint64_t w1, std::uint64_t w2, int n, int k) noexcept {
  char digits[24];
  digits[0] = d0;
  store_word(digits + 1, w1);
  store_word(digits + 9, w2);
  std::memcpy(s, digits, static_cast<std::size_t>(k + 1));
  s[k + 1] = '.';
  std::memcpy(s + k + 2, digits + k + 1, static_cast<std::size_t>(n - k - 1));
  return s + n + 1;
}

// Neither ddd.ddd nor 0.000ddd: a whole number, or scientific notation.
char* put_exact_or_scientific(char* p, char* s, double x, char d0, std::uint64_t w1,
                              std::uint64_t w2, int n, int k) noexcept {
  const int ak = k < 0 ? -k : k;
  const int sci_len = n + (n > 1) + (ak >= 100 ? 5 : 4);
  if (k >= n - 1 && k + 1 <= sci_len) {
    // A whole number of k + 1 <= 22 digits. libstdc++ prints its exact value ("as if by
    // printf"): below 2^53 that is x itself (no other integer is in its rounding
    // interval), the shortest digits then zeros; beyond, its own exact formatting (rare).
    if (!(std::fabs(x) < 0x1p50)) return std::to_chars(p, p + kPutDoubleBytes, x).ptr;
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
  return put_digits(p, s, x, static_cast<char>('0' + top), w.hi, w.lo, n, k);
}

namespace {

void digits8_scalar(const double*, DoubleDigits8* g, std::size_t groups) noexcept {
  for (std::size_t b = 0; b < groups; ++b)
    for (std::uint64_t& m : g[b].meta) m = 0;  // every lane by put_double_general
}

#if defined(__x86_64__) && defined(__GNUC__)
// GCC 12's AVX-512 intrinsics read an uninitialized __m512i for their undefined lanes.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wuninitialized"
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#define ISOPARAM_AVX512 __attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,avx512cd")))

// Dragonbox's table of 128-bit powers of ten (k from min_k), as two arrays for gathers.
struct PowerTable {
  static constexpr int kMin = fmt::detail::dragonbox::float_info<double>::min_k;
  static constexpr int kMax = fmt::detail::dragonbox::float_info<double>::max_k;
  alignas(64) std::uint64_t hi[kMax - kMin + 1], lo[kMax - kMin + 1];
};
const PowerTable& power_table() {
  static const PowerTable t = [] {
    PowerTable r{};
    for (int k = PowerTable::kMin; k <= PowerTable::kMax; ++k) {
      const auto c = fmt::detail::dragonbox::cache_accessor<double>::get_cached_power(k);
      r.hi[k - PowerTable::kMin] = c.high();
      r.lo[k - PowerTable::kMin] = c.low();
    }
    return r;
  }();
  return t;
}

// The high 64 bits of a * b in each lane (four 32 x 32 products).
ISOPARAM_AVX512 inline __m512i mulhi64(__m512i a, __m512i b) {
  const __m512i lo32 = _mm512_set1_epi64(0xffffffff);
  const __m512i ah = _mm512_srli_epi64(a, 32), bh = _mm512_srli_epi64(b, 32);
  const __m512i p00 = _mm512_mul_epu32(a, b), p01 = _mm512_mul_epu32(a, bh);
  const __m512i p10 = _mm512_mul_epu32(ah, b), p11 = _mm512_mul_epu32(ah, bh);
  const __m512i mid = _mm512_add_epi64(_mm512_add_epi64(_mm512_srli_epi64(p00, 32),
                                                        _mm512_and_si512(p01, lo32)),
                                       _mm512_and_si512(p10, lo32));
  return _mm512_add_epi64(
      _mm512_add_epi64(p11, _mm512_srli_epi64(p01, 32)),
      _mm512_add_epi64(_mm512_srli_epi64(p10, 32), _mm512_srli_epi64(mid, 32)));
}

// 10^t for 0 <= t <= 17 in each lane: from two registers (a gather was 4x slower here).
ISOPARAM_AVX512 inline __m512i pow10(__m512i t) {
  const __m512i lo = _mm512_loadu_si512(kPow10), hi = _mm512_loadu_si512(kPow10 + 8);
  const __m512i p = _mm512_permutex2var_epi64(lo, t, hi);  // t mod 16
  const __mmask8 big = _mm512_cmpge_epu64_mask(t, _mm512_set1_epi64(16));
  return _mm512_mask_mullo_epi64(p, big, p, _mm512_set1_epi64(10000000000000000ll));
}

// x / 10^8 and x % 10^8 for x < 2^57: the quotient from doubles (off by at most one),
// then corrected by the remainder.
ISOPARAM_AVX512 inline void divmod_1e8(__m512i x, __m512i& q, __m512i& r) {
  const __m512i e8 = _mm512_set1_epi64(100000000);
  q = _mm512_cvttpd_epu64(_mm512_mul_pd(_mm512_cvtepu64_pd(x), _mm512_set1_pd(1e-8)));
  r = _mm512_sub_epi64(x, _mm512_mullo_epi64(q, e8));
  const __mmask8 under = _mm512_cmplt_epi64_mask(r, _mm512_setzero_si512());
  q = _mm512_mask_sub_epi64(q, under, q, _mm512_set1_epi64(1));
  r = _mm512_mask_add_epi64(r, under, r, e8);
  const __mmask8 over = _mm512_cmpge_epi64_mask(r, e8);
  q = _mm512_mask_add_epi64(q, over, q, _mm512_set1_epi64(1));
  r = _mm512_mask_sub_epi64(r, over, r, e8);
}

// ascii8 of each lane (< 10^8): ascii16's steps in 8 lanes.
ISOPARAM_AVX512 inline __m512i ascii8x8(__m512i v) {
  const __m512i q4 = _mm512_srli_epi64(_mm512_mul_epu32(v, _mm512_set1_epi64(0xd1b71759)), 45);
  const __m512i r4 = _mm512_sub_epi32(v, _mm512_mul_epu32(q4, _mm512_set1_epi64(10000)));
  const __m512i x = _mm512_or_si512(q4, _mm512_slli_epi64(r4, 32));
  const __m512i q2 = _mm512_srli_epi16(_mm512_mulhi_epu16(x, _mm512_set1_epi32(10486)), 4);
  const __m512i r2 = _mm512_sub_epi16(x, _mm512_mullo_epi16(q2, _mm512_set1_epi32(100)));
  const __m512i y = _mm512_or_si512(q2, _mm512_slli_epi32(r2, 16));
  const __m512i q1 = _mm512_mulhi_epu16(y, _mm512_set1_epi16(6554));
  const __m512i r1 = _mm512_sub_epi16(y, _mm512_mullo_epi16(q1, _mm512_set1_epi16(10)));
  return _mm512_add_epi8(_mm512_or_si512(q1, _mm512_slli_epi16(r1, 8)), _mm512_set1_epi8('0'));
}

// 5^-1 and 25^-1 mod 2^64 (remove_trailing_zeros' mod_inv_5, mod_inv_25).
constexpr std::int64_t kInv5 = static_cast<std::int64_t>(0xcccccccccccccccdull);
constexpr std::int64_t kInv25 = static_cast<std::int64_t>(0xcccccccccccccccdull * 0xcccccccccccccccdull);

// Dragonbox (fmt 9's to_decimal, round to nearest even) in 8 lanes, its common path: the
// same steps and constants; a lane that would leave it is marked (meta 0). N groups step by
// step side by side: one group's steps are a chain of dependent multiplies (~250 cycles),
// longer than the out-of-order window reaches across (`format/doubles8`, before the small
// integers were packed out: 60 ms one group at a time, 44 ms three; put_double 63 ms).
#define ISOPARAM_EACH(...) for (int i = 0; i < N; ++i) { __VA_ARGS__; }
template <int N>
ISOPARAM_AVX512 [[gnu::always_inline]] inline void digits8_avx512(const PowerTable& table,
                                                                   const double* xs,
                                                                   DoubleDigits8* g) noexcept {
  const __m512i one = _mm512_set1_epi64(1), zero = _mm512_setzero_si512();
  __m512i significand[N], bexp[N], minus_k[N], ch[N], cl[N], beta[N], u[N];
  __mmask8 off[N];
  ISOPARAM_EACH(const __m512i br = _mm512_loadu_si512(xs + 8 * i);
                const __m512i mant = _mm512_and_si512(br, _mm512_set1_epi64((std::int64_t{1} << 52) - 1));
                bexp[i] = _mm512_and_si512(_mm512_srli_epi64(br, 52), _mm512_set1_epi64(0x7ff));
                // Not for the lanes: zero and subnormal, inf and nan, the shorter interval case.
                off[i] = static_cast<__mmask8>(_mm512_cmpeq_epi64_mask(bexp[i], zero) |
                                               _mm512_cmpeq_epi64_mask(bexp[i], _mm512_set1_epi64(0x7ff)) |
                                               _mm512_cmpeq_epi64_mask(mant, zero));
                significand[i] = _mm512_or_si512(mant, _mm512_set1_epi64(std::int64_t{1} << 52)))
  // minus_k = floor_log10_pow2(e) - kappa; beta = e + floor_log2_pow10(-minus_k).
  ISOPARAM_EACH(const __m512i e = _mm512_sub_epi64(bexp[i], _mm512_set1_epi64(1075));
                minus_k[i] = _mm512_sub_epi64(
                    _mm512_srai_epi64(_mm512_mul_epi32(e, _mm512_set1_epi64(315653)), 20), _mm512_set1_epi64(2));
                const __m512i neg_k = _mm512_sub_epi64(zero, minus_k[i]);
                const __m512i index = _mm512_sub_epi64(neg_k, _mm512_set1_epi64(PowerTable::kMin));
                ch[i] = _mm512_i64gather_epi64(index, table.hi, 8);
                cl[i] = _mm512_i64gather_epi64(index, table.lo, 8);
                beta[i] = _mm512_add_epi64(
                    e, _mm512_srai_epi64(_mm512_mul_epi32(neg_k, _mm512_set1_epi64(1741647)), 19));
                u[i] = _mm512_sllv_epi64(_mm512_or_si512(_mm512_slli_epi64(significand[i], 1), one), beta[i]))
  // deltai = cache.high >> (63 - beta); z = the upper 64 of the upper 128 bits of
  // ((2 fc + 1) << beta) * cache; is_integer: the lower 64 of those 128 are zero.
  __m512i deltai[N], z[N];
  __mmask8 is_integer[N];
  ISOPARAM_EACH(deltai[i] = _mm512_srlv_epi64(ch[i], _mm512_sub_epi64(_mm512_set1_epi64(63), beta[i]));
                const __m512i hh = mulhi64(u[i], ch[i]);
                const __m512i mh = mulhi64(u[i], cl[i]);
                const __m512i low = _mm512_add_epi64(_mm512_mullo_epi64(u[i], ch[i]), mh);
                z[i] = _mm512_mask_add_epi64(hh, _mm512_cmplt_epu64_mask(low, mh), hh, one);
                is_integer[i] = _mm512_cmpeq_epi64_mask(low, zero))
  // The larger divisor: z / 1000 (umul128_upper64(z, 2361183241434822607) >> 7), r < 1000.
  __m512i sig[N], r[N];
  ISOPARAM_EACH(sig[i] = _mm512_srli_epi64(mulhi64(z[i], _mm512_set1_epi64(2361183241434822607ll)), 7);
                r[i] = _mm512_sub_epi64(z[i], _mm512_mullo_epi64(sig[i], _mm512_set1_epi64(1000))))
  __m512i exponent[N];
  ISOPARAM_EACH(
      const __mmask8 odd = _mm512_test_epi64_mask(significand[i], one);  // endpoints excluded
      const __mmask8 below = _mm512_cmplt_epu64_mask(r[i], deltai[i]);
      const __mmask8 above = _mm512_cmpgt_epu64_mask(r[i], deltai[i]);
      // Left to put_double_general: r == deltai (the fractional parts compared), and r == 0
      // with an integer z and an excluded right endpoint.
      __mmask8 o = static_cast<__mmask8>(off[i] | ~(below | above));
      o = static_cast<__mmask8>(o | (below & _mm512_cmpeq_epi64_mask(r[i], zero) & is_integer[i] & odd));
      // The larger divisor's digits end in zeros where the shortest has fewer than ~16
      // (9.5, 0.001, a float's value): removed as remove_trailing_zeros does (its 64-bit
      // loop: two at a time, then one), the lanes that have them only.
      const __mmask8 tz = static_cast<__mmask8>(
          below & _mm512_cmple_epu64_mask(_mm512_ror_epi64(_mm512_mullo_epi64(sig[i], _mm512_set1_epi64(kInv5)), 1),
                                          _mm512_set1_epi64(static_cast<std::int64_t>(~std::uint64_t{0} / 10))));
      __m512i removed = zero;
      if (tz != 0) [[unlikely]] {
        for (__mmask8 more = tz;;) {
          const __m512i q = _mm512_ror_epi64(_mm512_mullo_epi64(sig[i], _mm512_set1_epi64(kInv25)), 2);
          more = static_cast<__mmask8>(more & _mm512_cmple_epu64_mask(q, _mm512_set1_epi64(static_cast<std::int64_t>(~std::uint64_t{0} / 100))));
          if (more == 0) break;
          sig[i] = _mm512_mask_mov_epi64(sig[i], more, q);
          removed = _mm512_mask_add_epi64(removed, more, removed, _mm512_set1_epi64(2));
        }
        const __m512i q = _mm512_ror_epi64(_mm512_mullo_epi64(sig[i], _mm512_set1_epi64(kInv5)), 1);
        const __mmask8 last = static_cast<__mmask8>(tz & _mm512_cmple_epu64_mask(q, _mm512_set1_epi64(static_cast<std::int64_t>(~std::uint64_t{0} / 10))));
        sig[i] = _mm512_mask_mov_epi64(sig[i], last, q);
        removed = _mm512_mask_add_epi64(removed, last, removed, one);
      }
      // The smaller divisor: dist = r - deltai / 2 + 50, divided by 100 (left to
      // put_double_general when divisible: the parity check).
      const __m512i dist = _mm512_add_epi64(_mm512_sub_epi64(r[i], _mm512_srli_epi64(deltai[i], 1)),
                                            _mm512_set1_epi64(50));
      const __m512i t = _mm512_mul_epu32(dist, _mm512_set1_epi64(656));
      o = static_cast<__mmask8>(
          o | (above & _mm512_cmplt_epu64_mask(_mm512_and_si512(t, _mm512_set1_epi64(0xffff)), _mm512_set1_epi64(656))));
      const __m512i sig_small =
          _mm512_add_epi64(_mm512_mullo_epi64(sig[i], _mm512_set1_epi64(10)), _mm512_srli_epi64(t, 16));
      sig[i] = _mm512_mask_blend_epi64(above, sig[i], sig_small);
      sig[i] = _mm512_mask_mov_epi64(sig[i], o, one);  // in range for the steps below
      const __m512i e3 = _mm512_add_epi64(_mm512_add_epi64(minus_k[i], _mm512_set1_epi64(3)), removed);
      exponent[i] = _mm512_mask_sub_epi64(e3, above, e3, one);
      off[i] = o)
  // n digits (count_digits), then as 17: d0, w1 = d1..d8, w2 = d9..d16.
  ISOPARAM_EACH(
      const __m512i bits = _mm512_sub_epi64(_mm512_set1_epi64(64), _mm512_lzcnt_epi64(sig[i]));
      const __m512i t10 = _mm512_srli_epi64(_mm512_mullo_epi64(bits, _mm512_set1_epi64(1233)), 12);
      const __m512i n = _mm512_mask_add_epi64(t10, _mm512_cmpge_epu64_mask(sig[i], pow10(t10)), t10, one);
      const __m512i all = _mm512_mullo_epi64(sig[i], pow10(_mm512_sub_epi64(_mm512_set1_epi64(17), n)));
      __m512i head, lo8, top, mid8;
      divmod_1e8(all, head, lo8);
      divmod_1e8(head, top, mid8);
      _mm512_storeu_si512(g[i].w1, ascii8x8(mid8));
      _mm512_storeu_si512(g[i].w2, ascii8x8(lo8));
      // k = exponent + n - 1.
      const __m512i k = _mm512_add_epi64(exponent[i], _mm512_sub_epi64(n, one));
      const __m512i meta = _mm512_or_si512(
          _mm512_or_si512(_mm512_add_epi64(top, _mm512_set1_epi64('0')), _mm512_slli_epi64(n, 8)),
          _mm512_slli_epi64(_mm512_add_epi64(k, _mm512_set1_epi64(1024)), 16));
      _mm512_storeu_si512(g[i].meta, _mm512_mask_mov_epi64(meta, off[i], zero)))
}
#undef ISOPARAM_EACH

ISOPARAM_AVX512 void groups_avx512(const double* x, DoubleDigits8* g, std::size_t groups) noexcept {
  const PowerTable& table = power_table();
  std::size_t b = 0;
  for (; b + 3 <= groups; b += 3) digits8_avx512<3>(table, x + 8 * b, g + b);
  for (; b < groups; ++b) digits8_avx512<1>(table, x + 8 * b, g + b);
}
// DoubleRun::fill: the doubles that are not small integers packed (put_small_integer's
// test: |x| < 10^5 and whole), then their digits.
ISOPARAM_AVX512 std::size_t pack_avx512(const double* x, std::size_t count, double* packed,
                                        std::uint64_t& small_bits) noexcept {
  std::size_t m = 0, i = 0;
  small_bits = 0;
  const __m512d limit = _mm512_set1_pd(1e5);
  for (; i < count; i += 8) {
    const __mmask8 in = i + 8 <= count ? __mmask8{0xff} : static_cast<__mmask8>((1u << (count - i)) - 1);
    const __m512d v = _mm512_maskz_loadu_pd(in, x + i);
    const __mmask8 small = static_cast<__mmask8>(
        _mm512_cmp_pd_mask(_mm512_abs_pd(v), limit, _CMP_LT_OQ) &
        _mm512_cmp_pd_mask(_mm512_roundscale_pd(v, _MM_FROUND_TO_ZERO | _MM_FROUND_NO_EXC), v, _CMP_EQ_OQ));
    const __mmask8 keep = static_cast<__mmask8>(in & ~small);
    small_bits |= std::uint64_t{static_cast<__mmask8>(in & small)} << i;
    // Compressed in a register, stored whole (a compressing store is slow on AMD's cores).
    _mm512_storeu_pd(packed + m, _mm512_maskz_compress_pd(keep, v));
    m += static_cast<std::size_t>(__builtin_popcount(keep));
  }
  _mm512_storeu_pd(packed + m, _mm512_setzero_pd());  // the last group's unused lanes
  return m;
}
#pragma GCC diagnostic pop

using Digits8Fn = void (*)(const double*, DoubleDigits8*, std::size_t) noexcept;
Digits8Fn choose_digits8() {
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
      __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
      __builtin_cpu_supports("avx512cd")) {
    power_table();
    return groups_avx512;
  }
  return digits8_scalar;
}
#else
using Digits8Fn = void (*)(const double*, DoubleDigits8*, std::size_t) noexcept;
Digits8Fn choose_digits8() { return digits8_scalar; }
#endif

// The CPU's, chosen at first use (a function-local static: a namespace-scope one would be
// null for a writer called from another unit's static initializer before this one's ran).
Digits8Fn cpu_digits8() noexcept {
  static const Digits8Fn f = choose_digits8();
  return f;
}
// use_portable_text_paths: the calling thread's override, no state shared between threads
// (a process-wide switch would be a data race with any writer running beside a test).
thread_local bool portable = false;
Digits8Fn digits8() noexcept { return portable ? digits8_scalar : cpu_digits8(); }

}  // namespace

void DoubleDigits8::of(const double* x, DoubleDigits8* g, std::size_t groups) noexcept {
  digits8()(x, g, groups);
}
bool DoubleDigits8::vectorized() noexcept { return digits8() != digits8_scalar; }

void use_portable_text_paths(bool p) noexcept { portable = p; }
bool portable_text_paths() noexcept { return portable; }

void DoubleRun::fill(const double* x, std::size_t count) noexcept {
  next_ = 0;
#if defined(__x86_64__) && defined(__GNUC__)
  if (const Digits8Fn f = digits8(); f != digits8_scalar) {
    const std::size_t m = pack_avx512(x, count, packed_, small_);
    f(packed_, group_, (m + 7) / 8);
    return;
  }
#endif
  small_ = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const double v = x[i];
    const bool small = v > -1e5 && v < 1e5 && static_cast<double>(static_cast<std::int32_t>(v)) == v;
    small_ |= std::uint64_t{small} << i;
  }
  digits8_scalar(nullptr, group_, (count + 7) / 8);
}

}  // namespace isoparam::detail
