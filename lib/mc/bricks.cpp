// Brick layout, region checks and the per-brick value summary (see bricks.hpp).
#include "bricks.hpp"

#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <atomic>

namespace isoparam {
namespace detail {

Box resolve_region(const ScalarField& field, const McOptions& opt) {
  const Lattice& lat = field.lattice();
  const Box region = opt.region.empty() ? lat.box() : opt.region.intersect(lat.box());
  if (!opt.region.empty() && region.empty())
    throw InvalidInput("marching cubes: region " + opt.region.to_string() +
                       " does not overlap the lattice " + lat.box().to_string());
  for (int a = 0; a < 3; ++a) {
    if (region.size(a) < 2)
      throw InvalidInput(field.describe() + ": needs at least 2 lattice points along axis " +
                         std::to_string(a) + " to extract a surface (has " +
                         std::to_string(region.size(a)) + ")");
    if (lat.dims[a] > std::numeric_limits<std::int32_t>::max())
      throw InvalidInput(field.describe() + ": dims exceed 2^31 - 1");
  }
  return region;
}

void check_finite(std::span<const float> s, const Box& box, const Box& part,
                  const ScalarField& field) {
  const std::int64_t sx = box.size(0), sxy = sx * box.size(1);
  for (std::int64_t k = part.lo[2]; k < part.hi[2]; ++k)
    for (std::int64_t j = part.lo[1]; j < part.hi[1]; ++j) {
      const float* row = s.data() + (part.lo[0] - box.lo[0]) + sx * (j - box.lo[1]) +
                         sxy * (k - box.lo[2]);
      for (std::int64_t i = 0; i < part.size(0); ++i) {
        if (std::isfinite(row[i])) continue;
        throw InvalidInput(field.describe() + ": value at lattice point (" +
                           std::to_string(part.lo[0] + i) + ", " + std::to_string(j) + ", " +
                           std::to_string(k) + ") is " + (std::isnan(row[i]) ? "NaN" : "infinite") +
                           "; replace non-finite values before extracting");
      }
    }
}

}  // namespace detail

BrickSummary BrickSummary::of(const ScalarField& field, const McOptions& opt) {
  opt.validate();
  BrickSummary out;
  out.lattice_ = field.lattice();
  out.region_ = detail::resolve_region(field, opt);
  out.brick_ = opt.brick;
  const detail::BrickLayout layout(out.region_, opt.brick);
  out.ranges_.resize(2 * layout.count());
  const auto nb = static_cast<std::int64_t>(layout.count());
  std::atomic<bool> cancelled{false};
  std::atomic<std::int64_t> done{0};
  tbb::enumerable_thread_specific<detail::BrickScratch> scratch;
  tbb::parallel_for(
      tbb::blocked_range<std::size_t>(0, layout.count(), 1),
      [&](const tbb::blocked_range<std::size_t>& br) {
        detail::BrickScratch& s = scratch.local();
        for (std::size_t id = br.begin(); id < br.end(); ++id) {
          if (cancelled.load(std::memory_order_relaxed)) return;
          const Box box = layout.sample_box(layout.index(id));
          detail::with_values(field, box, box, s, [&](const auto& v) {
            auto lo = v.at(0, 0, 0), hi = lo;
            for (std::int64_t z = 0; z < box.size(2); ++z)
              for (std::int64_t y = 0; y < box.size(1); ++y) {
                const auto* row = v.v + v.sy * y + v.sz * z;
                for (std::int64_t x = 0; x < box.size(0); ++x) {
                  lo = std::min(lo, row[x]);
                  hi = std::max(hi, row[x]);
                }
              }
            out.ranges_[2 * id] = static_cast<double>(lo);
            out.ranges_[2 * id + 1] = static_cast<double>(hi);
          });
          const std::int64_t n = done.fetch_add(1) + 1;
          if (opt.progress && !opt.progress(n, nb)) cancelled = true;
        }
      });
  if (cancelled) throw Cancelled("brick summary: cancelled by the progress callback");
  return out;
}

}  // namespace isoparam
