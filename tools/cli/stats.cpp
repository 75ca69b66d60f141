#include "stats.hpp"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <span>
#include <type_traits>

namespace isoparam::cli {

namespace {

constexpr std::size_t kKeyBins = 65536;
constexpr std::size_t kChunk = std::size_t{1} << 20;  // values per parallel task

// Order-preserving 32-bit keys: a < b iff key(a) < key(b). Integer voxel types fit in 16 bits.
inline std::uint32_t key_of(std::uint8_t v) { return v; }
inline std::uint32_t key_of(std::uint16_t v) { return v; }
inline std::uint32_t key_of(std::int16_t v) {
  return static_cast<std::uint32_t>(static_cast<std::int32_t>(v) + 32768);
}
inline std::uint32_t key_of(float v) {
  const auto u = std::bit_cast<std::uint32_t>(v);
  return (u >> 31) ? ~u : (u | 0x80000000u);
}

template <class T>
double value_of_key(std::uint32_t key) {
  if constexpr (std::is_same_v<T, float>) {
    const std::uint32_t u = (key >> 31) ? (key & 0x7fffffffu) : ~key;
    return static_cast<double>(std::bit_cast<float>(u));
  } else if constexpr (std::is_same_v<T, std::int16_t>) {
    return static_cast<double>(static_cast<std::int32_t>(key) - 32768);
  } else {
    return static_cast<double>(key);
  }
}

// Calls body(std::span<const T>) on chunks of the field's values, concurrently. A dense
// Volume hands out its native storage (T must be its voxel type); any other field is
// sampled slab by slab as float (T must be float).
template <class T, class Body>
void for_each_chunk(const ScalarField& field, Body&& body) {
  if (const auto* vol = dynamic_cast<const Volume*>(&field)) {
    const std::span<const T> data = vol->data<T>();
    const std::size_t n = data.size();
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, (n + kChunk - 1) / kChunk, 1),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t c = r.begin(); c < r.end(); ++c) {
                          const std::size_t lo = c * kChunk;
                          body(data.subspan(lo, std::min(kChunk, n - lo)));
                        }
                      });
    return;
  }
  if constexpr (std::is_same_v<T, float>) {
    const Lattice& lat = field.lattice();
    const std::int64_t slab_points = lat.dims[0] * lat.dims[1];
    const std::int64_t slabs_per_chunk =
        std::max<std::int64_t>(1, static_cast<std::int64_t>(kChunk) / slab_points);
    const std::int64_t chunks = (lat.dims[2] + slabs_per_chunk - 1) / slabs_per_chunk;
    tbb::enumerable_thread_specific<std::vector<float>> scratch;
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, chunks, 1),
                      [&](const tbb::blocked_range<std::int64_t>& r) {
                        auto& buf = scratch.local();
                        for (std::int64_t c = r.begin(); c < r.end(); ++c) {
                          Box box{{0, 0, c * slabs_per_chunk}, lat.dims};
                          box.hi[2] = std::min(lat.dims[2], box.lo[2] + slabs_per_chunk);
                          buf.resize(static_cast<std::size_t>(box.count()));
                          field.sample(box, buf);
                          body(std::span<const float>(buf));
                        }
                      });
  }
}

struct Pass1 {
  std::vector<std::uint64_t> keys = std::vector<std::uint64_t>(kKeyBins, 0);
  std::array<std::uint64_t, ValueStats::kBins> bins{};
  std::uint64_t inside = 0;
};

// Nearest-rank position (1-based) of percentile p among n values.
std::uint64_t rank_of(double p, std::uint64_t n) {
  const double r = std::ceil(p / 100.0 * static_cast<double>(n));
  return std::clamp<std::uint64_t>(static_cast<std::uint64_t>(std::max(r, 1.0)), 1, n);
}

// The bin holding the r-th smallest entry, and how many entries lie in earlier bins.
std::pair<std::size_t, std::uint64_t> find_rank(const std::vector<std::uint64_t>& hist,
                                                std::uint64_t r) {
  std::uint64_t before = 0;
  for (std::size_t b = 0; b < hist.size(); ++b) {
    if (before + hist[b] >= r) return {b, before};
    before += hist[b];
  }
  return {hist.size() - 1, before};
}

template <class T>
ValueStats stats_typed(const ScalarField& field, const std::vector<double>& percents,
                       std::optional<double> iso) {
  constexpr bool kFloat = std::is_same_v<T, float>;
  constexpr unsigned kShift = kFloat ? 16u : 0u;  // integer keys fit in one level
  ValueStats out;
  out.points = static_cast<std::uint64_t>(field.lattice().points());

  // Pass 0: the range, where the field does not know it.
  double lo = 0.0, hi = 0.0;
  if (const auto range = field.range()) {
    lo = range->min;
    hi = range->max;
  } else {
    tbb::enumerable_thread_specific<std::pair<double, double>> mm(std::pair{
        std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()});
    for_each_chunk<T>(field, [&](std::span<const T> data) {
      auto& m = mm.local();
      for (const auto v : data) {
        m.first = std::min(m.first, static_cast<double>(v));
        m.second = std::max(m.second, static_cast<double>(v));
      }
    });
    lo = std::numeric_limits<double>::infinity();
    hi = -lo;
    for (const auto& m : mm) {
      lo = std::min(lo, m.first);
      hi = std::max(hi, m.second);
    }
  }
  out.min = lo;
  out.max = hi;
  const double width = (hi - lo) / ValueStats::kBins;

  // Pass 1: 16 bins, first-level key histogram, inside count. Integer counts: the sums do
  // not depend on how the chunks were spread over threads.
  tbb::enumerable_thread_specific<Pass1> acc1;
  for_each_chunk<T>(field, [&](std::span<const T> data) {
    Pass1& a = acc1.local();
    for (const auto v : data) {
      const double d = static_cast<double>(v);
      ++a.keys[key_of(v) >> kShift];
      int b = width > 0.0 ? static_cast<int>((d - lo) / width) : 0;
      b = std::clamp(b, 0, ValueStats::kBins - 1);
      ++a.bins[static_cast<std::size_t>(b)];
      if (iso && d > *iso) ++a.inside;
    }
  });
  Pass1 total;
  for (const Pass1& a : acc1) {
    for (std::size_t b = 0; b < kKeyBins; ++b) total.keys[b] += a.keys[b];
    for (std::size_t b = 0; b < out.bins.size(); ++b) out.bins[b] += a.bins[b];
    total.inside += a.inside;
  }
  if (iso) out.inside = total.inside;

  // Percentiles: the first level locates each rank's bin; float keys need a second pass
  // over the low 16 bits of the values in those bins.
  const std::size_t np = percents.size();
  std::vector<std::uint64_t> ranks(np);
  std::vector<std::pair<std::size_t, std::uint64_t>> first(np);
  for (std::size_t q = 0; q < np; ++q) {
    ranks[q] = rank_of(percents[q], out.points);
    first[q] = find_rank(total.keys, ranks[q]);
  }
  std::vector<std::uint32_t> keys(np);
  if constexpr (kFloat) {
    using Low = std::vector<std::vector<std::uint64_t>>;
    tbb::enumerable_thread_specific<Low> acc2(Low(np, std::vector<std::uint64_t>(kKeyBins, 0)));
    for_each_chunk<T>(field, [&](std::span<const T> data) {
      Low& a = acc2.local();
      for (const auto v : data) {
        const std::uint32_t k = key_of(v);
        for (std::size_t q = 0; q < np; ++q)
          if ((k >> 16) == first[q].first) ++a[q][k & 0xffffu];
      }
    });
    for (std::size_t q = 0; q < np; ++q) {
      std::vector<std::uint64_t> low(kKeyBins, 0);
      for (const Low& a : acc2)
        for (std::size_t b = 0; b < kKeyBins; ++b) low[b] += a[q][b];
      const auto second = find_rank(low, ranks[q] - first[q].second);
      keys[q] = static_cast<std::uint32_t>((first[q].first << 16) | second.first);
    }
  } else {
    for (std::size_t q = 0; q < np; ++q) keys[q] = static_cast<std::uint32_t>(first[q].first);
  }
  for (std::size_t q = 0; q < np; ++q)
    out.percentiles.push_back({percents[q], value_of_key<T>(keys[q])});
  return out;
}

}  // namespace

ValueStats compute_value_stats(const ScalarField& field, const std::vector<double>& percents,
                               std::optional<double> iso) {
  if (const auto* vol = dynamic_cast<const Volume*>(&field)) {
    switch (vol->type()) {
      case VoxelType::UInt8:
        return stats_typed<std::uint8_t>(field, percents, iso);
      case VoxelType::Int16:
        return stats_typed<std::int16_t>(field, percents, iso);
      case VoxelType::UInt16:
        return stats_typed<std::uint16_t>(field, percents, iso);
      case VoxelType::Float32:
        break;
    }
  }
  return stats_typed<float>(field, percents, iso);
}

}  // namespace isoparam::cli
