#pragma once
// Brick access for marching cubes: the brick layout over the region, a brick's values in
// the field's native type (in place for a dense Volume; procedural fields are sampled to
// float), and its points classified into rows of inside bits.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <string>
#include <type_traits>
#include <vector>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "isoparam/error.hpp"
#include "isoparam/brick_summary.hpp"
#include "isoparam/streamed_volume.hpp"
#include "isoparam/volume.hpp"

namespace isoparam::detail {

/// Words of a row of bits: up to 1026 points (brick 1024 plus two layers) and a zero word.
inline constexpr int kMaxRowWords = 18;

inline constexpr std::array<Index3, 8> kCornerOffset{{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0},
                                                      {0, 0, 1}, {1, 0, 1}, {0, 1, 1}, {1, 1, 1}}};

/// Bricks of `brick` cells over a region of lattice points, x fastest. A brick owns the
/// edges of its points (the last brick along an axis also the region's last layer).
struct BrickLayout {
  Box region;
  Index3 nb{0, 0, 0};
  std::int64_t b = 0;

  BrickLayout(const Box& r, std::int64_t brick) : region(r), b(brick) {
    for (int a = 0; a < 3; ++a) nb[a] = (region.size(a) - 1 + b - 1) / b;
  }
  std::size_t count() const { return static_cast<std::size_t>(nb[0] * nb[1] * nb[2]); }
  Index3 index(std::size_t id) const {
    const auto n = static_cast<std::int64_t>(id);
    return {n % nb[0], (n / nb[0]) % nb[1], n / (nb[0] * nb[1])};
  }
  std::size_t id(const Index3& bi) const {
    return static_cast<std::size_t>(bi[0] + nb[0] * (bi[1] + nb[1] * bi[2]));
  }
  /// Cells [lo, hi) (a cell is named by its lowest corner).
  Box cells(const Index3& bi) const {
    Box c;
    for (int a = 0; a < 3; ++a) {
      c.lo[a] = region.lo[a] + bi[a] * b;
      c.hi[a] = std::min(c.lo[a] + b, region.hi[a] - 1);
    }
    return c;
  }
  /// The points whose edges the brick owns.
  Box points(const Index3& bi) const {
    Box p = cells(bi);
    for (int a = 0; a < 3; ++a)
      if (bi[a] == nb[a] - 1) p.hi[a] = region.hi[a];
    return p;
  }
  /// The cells' corners: points [cells.lo, cells.hi + 1).
  Box sample_box(const Index3& bi) const {
    Box p = cells(bi);
    for (int a = 0; a < 3; ++a) p.hi[a] = std::min(p.hi[a] + 1, region.hi[a]);
    return p;
  }
  /// The corners and one more layer (clipped to the region): enough to know every edge of
  /// every corner, so a brick can number the vertices its neighbours own.
  Box class_box(const Index3& bi) const {
    Box p = cells(bi);
    for (int a = 0; a < 3; ++a) p.hi[a] = std::min(p.hi[a] + 2, region.hi[a]);
    return p;
  }
};

/// The region of McOptions over the field's lattice, validated (InvalidInput).
Box resolve_region(const ScalarField& field, const McOptions& opt);

/// A brick's values, in place: value at local (x, y, z) is v[x + sy * y + sz * z].
template <class T>
struct BrickValues {
  const T* v;
  std::int64_t sy, sz;
  T at(std::int64_t x, std::int64_t y, std::int64_t z) const { return v[x + sy * y + sz * z]; }
};

/// Rows of inside bits of a brick's classified points; each row has nw words, the last zero.
struct BitRows {
  const std::uint64_t* bits = nullptr;
  std::int64_t nx = 0, ny = 0, nz = 0, nw = 0;
  const std::uint64_t* row(std::int64_t y, std::int64_t z) const { return bits + (y + ny * z) * nw; }
};

struct BrickScratch {
  std::vector<float> samples;
  std::vector<std::uint64_t> native;  // a streamed volume's brick, in its type (8-aligned)
  std::vector<std::uint64_t> bits;
};

/// F > tau, decided in the voxel type with the isovalue converted once: for integers
/// v > tau iff v > floor(tau); for floats v > tau iff v > the largest float <= tau.
/// word(p, n) gives the inside bits of p[0..n) (n <= 64), 16 values per SSE2 compare.
template <class T>
struct Inside {
  static constexpr bool kFloat = std::is_same_v<T, float>;
  explicit Inside(double tau) {
    if constexpr (kFloat) {
      constexpr float kMax = std::numeric_limits<float>::max();
      if (tau >= static_cast<double>(kMax)) {
        thr = kMax;
      } else if (tau < -static_cast<double>(kMax)) {
        thr = -std::numeric_limits<float>::infinity();
      } else {
        thr = static_cast<float>(tau);
        if (static_cast<double>(thr) > tau) thr = std::nextafter(thr, -std::numeric_limits<float>::infinity());
      }
    } else {
      thr = static_cast<std::int32_t>(std::clamp(std::floor(tau), -2147483648.0, 2147483647.0));
      // Every value inside or none: a constant word; else the threshold in T's range.
      if (thr < static_cast<std::int32_t>(std::numeric_limits<T>::min())) all = 1;
      if (thr >= static_cast<std::int32_t>(std::numeric_limits<T>::max())) all = 0;
    }
#if defined(__SSE2__)
    if constexpr (std::is_same_v<T, std::uint8_t>)
      vthr = _mm_set1_epi8(static_cast<char>(static_cast<std::uint8_t>(std::clamp(thr, 0, 255)) ^ 0x80u));
    else if constexpr (std::is_same_v<T, std::int16_t>)
      vthr = _mm_set1_epi16(static_cast<short>(std::clamp(thr, -32768, 32767)));
    else if constexpr (std::is_same_v<T, std::uint16_t>)
      vthr = _mm_set1_epi16(static_cast<short>(static_cast<std::uint16_t>(std::clamp(thr, 0, 65535)) ^ 0x8000u));
    else
      vthr_ps = _mm_set1_ps(thr);
#endif
  }
  bool operator()(T v) const {
    if constexpr (kFloat)
      return v > thr;
    else
      return static_cast<std::int32_t>(v) > thr;
  }
  std::uint64_t word(const T* p, std::int64_t n) const {
    if constexpr (!kFloat)
      if (all >= 0) return all ? (n == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << n) - 1) : 0;
    std::uint64_t m = 0;
    std::int64_t q = 0;
#if defined(__SSE2__)
    for (; q + 16 <= n; q += 16) m |= static_cast<std::uint64_t>(chunk16(p + q)) << q;
#endif
    for (; q < n; ++q) m |= static_cast<std::uint64_t>((*this)(p[q])) << q;
    return m;
  }

  std::conditional_t<kFloat, float, std::int32_t> thr;
  int all = -1;  // integers: 1 every value is inside, 0 none, -1 compare

 private:
#if defined(__SSE2__)
  unsigned chunk16(const T* p) const {
    const auto* v = reinterpret_cast<const __m128i*>(p);
    if constexpr (std::is_same_v<T, std::uint8_t>) {
      const __m128i a = _mm_xor_si128(_mm_loadu_si128(v), _mm_set1_epi8(static_cast<char>(0x80)));
      return static_cast<unsigned>(_mm_movemask_epi8(_mm_cmpgt_epi8(a, vthr)));
    } else if constexpr (std::is_same_v<T, std::int16_t> || std::is_same_v<T, std::uint16_t>) {
      __m128i a = _mm_loadu_si128(v), b = _mm_loadu_si128(v + 1);
      if constexpr (std::is_same_v<T, std::uint16_t>) {
        const __m128i bias = _mm_set1_epi16(static_cast<short>(0x8000));
        a = _mm_xor_si128(a, bias);
        b = _mm_xor_si128(b, bias);
      }
      return static_cast<unsigned>(
          _mm_movemask_epi8(_mm_packs_epi16(_mm_cmpgt_epi16(a, vthr), _mm_cmpgt_epi16(b, vthr))));
    } else {
      const auto* f = reinterpret_cast<const float*>(p);
      unsigned m = 0;
      for (int c = 0; c < 4; ++c)
        m |= static_cast<unsigned>(_mm_movemask_ps(_mm_cmpgt_ps(_mm_loadu_ps(f + 4 * c), vthr_ps))) << (4 * c);
      return m;
    }
  }
  __m128i vthr{};
  __m128 vthr_ps{};
#endif
};

template <class T>
void classify(const BrickValues<T>& v, const Box& box, double tau, BrickScratch& s, BitRows& r) {
  const Inside<T> inside(tau);
  r.nx = box.size(0);
  r.ny = box.size(1);
  r.nz = box.size(2);
  const std::int64_t data_words = (r.nx + 63) / 64;
  r.nw = data_words + 1;
  s.bits.resize(static_cast<std::size_t>(r.nw * r.ny * r.nz));
  std::uint64_t* out = s.bits.data();
  for (std::int64_t z = 0; z < r.nz; ++z)
    for (std::int64_t y = 0; y < r.ny; ++y) {
      const T* row = v.v + v.sy * y + v.sz * z;
      for (std::int64_t w = 0; w < data_words; ++w)
        *out++ = inside.word(row + 64 * w, std::min<std::int64_t>(64, r.nx - 64 * w));
      *out++ = 0;
    }
  r.bits = s.bits.data();
}

/// The rows of bits [off, off + nx) of `wide` (rows classified over a span of bricks along
/// x) as a brick's BitRows in `buf`: the same words classify() makes for that brick's box
/// (bits past nx clear, a zero word at the end of each row).
inline void cut_rows(const BitRows& wide, std::int64_t off, std::int64_t nx,
                     std::vector<std::uint64_t>& buf, BitRows& r) {
  r.nx = nx;
  r.ny = wide.ny;
  r.nz = wide.nz;
  const std::int64_t data_words = (nx + 63) / 64;
  r.nw = data_words + 1;
  buf.resize(static_cast<std::size_t>(r.nw * r.ny * r.nz));
  std::uint64_t* out = buf.data();
  const std::int64_t w0 = off >> 6;
  const unsigned s = static_cast<unsigned>(off & 63);
  const std::int64_t tail = nx - 64 * (data_words - 1);  // bits in the last word, 1..64
  const std::uint64_t last = tail == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << tail) - 1;
  for (std::int64_t row = 0; row < r.ny * r.nz; ++row) {
    // wide rows end with a zero word, so src[w + 1] stays inside the row.
    const std::uint64_t* src = wide.bits + row * wide.nw + w0;
    for (std::int64_t w = 0; w < data_words; ++w)
      *out++ = s ? (src[w] >> s) | (src[w + 1] << (64 - s)) : src[w];
    out[-1] &= last;
    *out++ = 0;
  }
  r.bits = buf.data();
}

/// Throws InvalidInput naming the first non-finite value of `part` (a sub-box of `box`,
/// whose values `s` holds, x fastest).
void check_finite(std::span<const float> s, const Box& box, const Box& part,
                  const ScalarField& field);

/// Calls f(BrickValues<T>) with the values of `box`: in place in the native type for a
/// dense Volume, copied out of the file's chunks in the native type for a StreamedVolume
/// (the same values, so the same surface), else sampled to float (then `checked`, a
/// sub-box, is checked to be finite). This is the one place marching cubes reads a field.
template <class F>
void with_values(const ScalarField& field, const Box& box, const Box& checked, BrickScratch& s,
                 F&& f) {
  if (const auto* vol = dynamic_cast<const Volume*>(&field)) {
    const Index3 d = vol->lattice().dims;
    const auto offset = static_cast<std::size_t>(vol->lattice().linear(box.lo[0], box.lo[1], box.lo[2]));
    return vol->visit([&](auto data) {
      using T = std::remove_cv_t<typename decltype(data)::element_type>;
      f(BrickValues<T>{data.data() + offset, d[0], d[0] * d[1]});
    });
  }
  if (const auto* sv = dynamic_cast<const StreamedVolume*>(&field)) {
    const auto n = static_cast<std::size_t>(box.count());
    const auto run = [&](auto tag) {
      using T = decltype(tag);
      s.native.resize((n * sizeof(T) + 7) / 8);
      const std::span<T> v(reinterpret_cast<T*>(s.native.data()), n);
      sv->read(box, v);  // float voxels are checked finite as the file is read
      f(BrickValues<T>{v.data(), box.size(0), box.size(0) * box.size(1)});
    };
    switch (sv->type()) {
      case VoxelType::UInt8: return run(std::uint8_t{});
      case VoxelType::Int16: return run(std::int16_t{});
      case VoxelType::UInt16: return run(std::uint16_t{});
      case VoxelType::Float32: return run(float{});
    }
  }
  s.samples.resize(static_cast<std::size_t>(box.count()));
  field.sample(box, s.samples);
  check_finite(s.samples, box, checked, field);
  f(BrickValues<float>{s.samples.data(), box.size(0), box.size(0) * box.size(1)});
}

/// Calls f(values, bit rows) for brick `bi`'s classified points (BrickLayout::class_box).
template <class F>
void with_brick(const ScalarField& field, const BrickLayout& L, const Index3& bi, double tau,
                BrickScratch& s, F&& f) {
  const Box box = L.class_box(bi);
  with_values(field, box, L.sample_box(bi), s, [&](const auto& v) {
    BitRows r;
    classify(v, box, tau, s, r);
    f(v, r);
  });
}

}  // namespace isoparam::detail
