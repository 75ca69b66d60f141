// Closing the small handles of a grey-value level set (disks.hpp: close_handles,
// grey_surface_euler). The local Euler characteristic, the closing's candidate sets and the
// distance transforms are shared with close_tunnels: detail/voxel_euler.hpp.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <functional>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>
#include <unordered_map>
#include <type_traits>

#include "isoparam/disks.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/vec.hpp"
#include "isoparam/topology.hpp"
#include "isoparam/detail/timing.hpp"
#include "detail/voxel_euler.hpp"

namespace isoparam {

namespace {

using detail::Bits;
using detail::closing_sets;
using detail::Dims;
using detail::edge_term;
using detail::euler_sum;
using detail::face_term;
using detail::grey_loop_table;
using detail::touched_elements;

/// The loops of the grey-value cell with lowest corner (i, j, k); val(i, j, k) = F - iso.
template <class Val>
std::int64_t grey_cell_term(const Dims& d, std::int64_t i, std::int64_t j, std::int64_t k,
                            const Val& val) {
  if (i + 1 >= d.nx || j + 1 >= d.ny || k + 1 >= d.nz) return 0;
  double v[8];
  int cfg = 0;
  for (int c = 0; c < 8; ++c) {
    v[c] = val(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
    if (v[c] > 0.0) cfg |= 1 << c;
  }
  int dec = 0;
  for (int a = 0; a < 3; ++a)
    for (int s = 0; s < 2; ++s) {
      const int u = (a + 1) % 3, w = (a + 2) % 3;
      const int base = s << a;
      const int q[4] = {base, base | (1 << u), base | (1 << u) | (1 << w), base | (1 << w)};
      const bool i0 = v[q[0]] > 0.0, i1 = v[q[1]] > 0.0, i2 = v[q[2]] > 0.0, i3 = v[q[3]] > 0.0;
      if (!(i0 == i2 && i1 == i3 && i0 != i1)) continue;  // not ambiguous
      const double p02 = v[q[0]] * v[q[2]], p13 = v[q[1]] * v[q[3]];
      if (i0 ? (p02 > p13) : (p13 > p02)) dec |= 1 << (2 * a + s);
    }
  return grey_loop_table()[static_cast<std::size_t>(cfg * 64 + dec)];
}

template <class Val>
std::int64_t grey_euler_sum(const Dims& d, const Val& val) {
  auto in = [&](std::int64_t i, std::int64_t j, std::int64_t k) { return val(i, j, k) > 0.0; };
  return euler_sum(d, in, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return grey_cell_term(d, i, j, k, val);
  });
}

/// Change of the grey surface's chi when the voxels of `set` (changed(p) true for exactly
/// those) take the values `proposed`.
template <class Changed>
std::int64_t grey_euler_change(const Dims& d, const std::vector<float>& g, double iso,
                               const std::vector<std::int64_t>& set, const Changed& changed,
                               const std::vector<float>& proposed) {
  std::vector<std::int64_t> cells, faces, edges;
  touched_elements(d, set, cells, faces, edges);
  auto before = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<double>(g[static_cast<std::size_t>(d.at(i, j, k))]) - iso;
  };
  auto after = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    const auto p = static_cast<std::size_t>(d.at(i, j, k));
    return static_cast<double>(changed(p) ? proposed[p] : g[p]) - iso;
  };
  auto in_before = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return before(i, j, k) > 0.0;
  };
  auto in_after = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return after(i, j, k) > 0.0;
  };
  std::int64_t delta = 0;
  for (const std::int64_t c : cells) {
    const std::int64_t i = c % d.nx, j = (c / d.nx) % d.ny, k = c / (d.nx * d.ny);
    delta += grey_cell_term(d, i, j, k, after) - grey_cell_term(d, i, j, k, before);
  }
  for (const std::int64_t f : faces) {
    const std::int64_t c = f / 3, i = c % d.nx, j = (c / d.nx) % d.ny, k = c / (d.nx * d.ny);
    const int ax = static_cast<int>(f % 3);
    delta += face_term(d, ax, i, j, k, in_after) - face_term(d, ax, i, j, k, in_before);
  }
  for (const std::int64_t e : edges) {
    const std::int64_t c = e / 3, i = c % d.nx, j = (c / d.nx) % d.ny, k = c / (d.nx * d.ny);
    const int ax = static_cast<int>(e % 3);
    delta += edge_term(d, ax, i, j, k, in_after) - edge_term(d, ax, i, j, k, in_before);
  }
  return delta;
}

/// Whether the voxels outside `solid` that touch `t` (26-neighbours, not in t) stay
/// connected to each other (6-connected outside the solid and t) within `limit` visited
/// voxels: then adding t to the solid splits nothing off the rest, and a rise of chi is a
/// handle closed. Serial; `stamp` (one per voxel, all below `*tick` on entry) is scratch.
bool stays_connected(const Dims& d, const Bits& solid, const std::vector<std::int64_t>& t,
                     const std::function<bool(std::size_t)>& in_t, std::uint64_t limit,
                     std::vector<std::uint32_t>& stamp, std::uint32_t* tick) {
  const std::uint32_t target = ++*tick, seen = ++*tick;
  std::vector<std::int64_t> touch;
  for (const std::int64_t p : t) {
    const std::int64_t i = p % d.nx, j = (p / d.nx) % d.ny, k = p / (d.nx * d.ny);
    for (std::int64_t dz = -1; dz <= 1; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          const std::int64_t x = i + dx, y = j + dy, z = k + dz;
          if (x < 0 || y < 0 || z < 0 || x >= d.nx || y >= d.ny || z >= d.nz) continue;
          const auto q = static_cast<std::size_t>(d.at(x, y, z));
          if (solid[q] || in_t(q) || stamp[q] == target) continue;
          stamp[q] = target;
          touch.push_back(static_cast<std::int64_t>(q));
        }
  }
  if (touch.size() <= 1) return !touch.empty();  // none: t was a piece of its own
  // Breadth-first from all of them at once, a front per group (union-find over the
  // touching voxels): fronts that meet join; a group whose front dies out is enclosed.
  std::vector<std::uint32_t> parent(touch.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::size_t groups = touch.size();
  std::unordered_map<std::int64_t, std::uint32_t> owner;
  std::vector<std::int64_t> front = touch, next;
  for (std::uint32_t k = 0; k < touch.size(); ++k) {
    stamp[static_cast<std::size_t>(touch[k])] = seen;
    owner[touch[k]] = k;
  }
  const std::int64_t n[3] = {d.nx, d.ny, d.nz};
  const std::int64_t stride[3] = {1, d.nx, d.nx * d.ny};
  std::uint64_t visited = touch.size();
  std::vector<std::uint8_t> alive(touch.size());
  while (groups > 1) {
    if (visited > limit || front.empty()) return false;
    next.clear();
    for (const std::int64_t p : front) {
      const std::uint32_t gp = owner[p];
      const std::int64_t c[3] = {p % d.nx, (p / d.nx) % d.ny, p / (d.nx * d.ny)};
      for (int a = 0; a < 3; ++a)
        for (const std::int64_t s : {-1, 1}) {
          if (c[a] + s < 0 || c[a] + s >= n[a]) continue;
          const std::int64_t q = p + s * stride[a];
          const auto uq = static_cast<std::size_t>(q);
          if (solid[uq] || in_t(uq)) continue;
          if (stamp[uq] == seen) {
            const std::uint32_t x = find(gp), y = find(owner[q]);
            if (x != y) {
              parent[x] = y;
              if (--groups == 1) return true;
            }
            continue;
          }
          stamp[uq] = seen;
          owner[q] = gp;
          next.push_back(q);
          ++visited;
        }
    }
    // A group with nothing left to grow is enclosed: t would seal it off.
    std::fill(alive.begin(), alive.end(), 0);
    std::size_t live = 0;
    for (const std::int64_t q : next) {
      const std::uint32_t r = find(owner[q]);
      if (!alive[r]) {
        alive[r] = 1;
        ++live;
      }
    }
    if (live < groups) return false;
    front.swap(next);
  }
  return true;
}

/// Whether some voxel of t has a face neighbour in `solid` (not in t): t then joins the
/// solid rather than making a piece of its own.
bool touches_solid(const Dims& d, const Bits& solid, const std::vector<std::int64_t>& t,
                   const std::function<bool(std::size_t)>& in_t) {
  const std::int64_t n[3] = {d.nx, d.ny, d.nz};
  const std::int64_t stride[3] = {1, d.nx, d.nx * d.ny};
  for (const std::int64_t p : t) {
    const std::int64_t c[3] = {p % d.nx, (p / d.nx) % d.ny, p / (d.nx * d.ny)};
    for (int a = 0; a < 3; ++a)
      for (const std::int64_t s : {-1, 1}) {
        if (c[a] + s < 0 || c[a] + s >= n[a]) continue;
        const auto q = static_cast<std::size_t>(p + s * stride[a]);
        if (solid[q] && !in_t(q)) return true;
      }
  }
  return false;
}

}  // namespace

std::int64_t grey_surface_euler(const ScalarField& field, double iso) {
  if (!std::isfinite(iso)) throw InvalidInput("grey euler: iso must be finite");
  const Lattice& lat = field.lattice();
  std::vector<float> g(static_cast<std::size_t>(lat.points()));
  field.sample(lat.box(), g);
  const Dims d{lat.dims[0], lat.dims[1], lat.dims[2]};
  return grey_euler_sum(d, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<double>(g[static_cast<std::size_t>(d.at(i, j, k))]) - iso;
  });
}

void HandleClosingOptions::validate() const {
  if (max_radius < 1 || max_radius > 16)
    throw InvalidInput("close handles: max_radius must be in [1, 16] voxels, got " +
                       std::to_string(max_radius));
  if (!(max_changed_fraction >= 0.0 && max_changed_fraction <= 1.0))
    throw InvalidInput("close handles: max_changed_fraction must be in [0, 1], got " +
                       format_double(max_changed_fraction));
  if (!fill && !carve)
    throw InvalidInput("close handles: neither fill nor carve is set, so nothing would change");
  if (max_search_voxels == 0)
    throw InvalidInput(
        "close handles: max_search_voxels must be at least 1 (no handle can be checked "
        "without a search)");
}

namespace {

/// Offsets of the lattice points within the ball of radius r (index units).
std::vector<std::array<std::int64_t, 3>> ball_offsets(std::int32_t r) {
  std::vector<std::array<std::int64_t, 3>> out;
  const std::int64_t rr = static_cast<std::int64_t>(r) * r;
  for (std::int64_t z = -r; z <= r; ++z)
    for (std::int64_t y = -r; y <= r; ++y)
      for (std::int64_t x = -r; x <= r; ++x)
        if (x * x + y * y + z * z <= rr) out.push_back({x, y, z});
  return out;
}

/// The grey closing (fill: min over the ball of the max over the ball) or opening (carve:
/// max of min) of g at the voxels `at`, both balls restricted to the box lo..hi. `inner` is
/// scratch of the lattice's size (the inner max / min, where needed).
std::vector<float> grey_closing_at(const std::vector<float>& g, const Dims& d, const Index3& lo,
                                   const Index3& hi, std::int32_t r, bool fill,
                                   const std::vector<std::int64_t>& at,
                                   std::vector<float>& inner) {
  const auto ball = ball_offsets(r);
  auto inside_box = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    return x >= lo[0] && y >= lo[1] && z >= lo[2] && x < hi[0] && y < hi[1] && z < hi[2];
  };
  // Where the inner value is needed: the ball around each voxel of `at` (serial marks).
  std::vector<std::uint8_t> need(g.size(), 0);
  std::vector<std::int64_t> where;
  for (const std::int64_t p : at) {
    const std::int64_t i = p % d.nx, j = (p / d.nx) % d.ny, k = p / (d.nx * d.ny);
    for (const auto& o : ball) {
      const std::int64_t x = i + o[0], y = j + o[1], z = k + o[2];
      if (!inside_box(x, y, z)) continue;
      const auto q = static_cast<std::size_t>(d.at(x, y, z));
      if (!need[q]) {
        need[q] = 1;
        where.push_back(static_cast<std::int64_t>(q));
      }
    }
  }
  // The max (take_max) or min of src over the ball around lattice point p, within the box.
  auto ball_extreme = [&](const std::vector<float>& src, std::int64_t p, bool take_max) {
    const std::int64_t i = p % d.nx, j = (p / d.nx) % d.ny, k = p / (d.nx * d.ny);
    float v = take_max ? -std::numeric_limits<float>::infinity()
                       : std::numeric_limits<float>::infinity();
    for (const auto& o : ball) {
      const std::int64_t x = i + o[0], y = j + o[1], z = k + o[2];
      if (!inside_box(x, y, z)) continue;
      const float s = src[static_cast<std::size_t>(d.at(x, y, z))];
      v = take_max ? std::max(v, s) : std::min(v, s);
    }
    return v;
  };
  inner.resize(g.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, where.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& rr) {
                      for (std::size_t n = rr.begin(); n < rr.end(); ++n)
                        inner[static_cast<std::size_t>(where[n])] = ball_extreme(g, where[n], fill);
                    });
  std::vector<float> out(at.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, at.size(), 256),
                    [&](const tbb::blocked_range<std::size_t>& rr) {
                      for (std::size_t n = rr.begin(); n < rr.end(); ++n)
                        out[n] = ball_extreme(inner, at[n], !fill);
                    });
  return out;
}

}  // namespace

Volume close_handles(const Volume& field, double iso, const HandleClosingOptions& options,
                     HandleClosingReport* report) {
  options.validate();
  if (!std::isfinite(iso)) throw InvalidInput("close handles: iso must be finite");
  const auto t0 = std::chrono::steady_clock::now();
  const Lattice& lat = field.lattice();
  Box work = lat.box();
  if (!options.region.empty()) {
    for (std::size_t a = 0; a < 3; ++a)
      if (options.region.lo[a] < 0 || options.region.hi[a] > lat.dims[a] ||
          options.region.lo[a] >= options.region.hi[a])
        throw InvalidInput("close handles: the region " + options.region.to_string() +
                           " is not inside the lattice of " + field.describe());
    work = options.region;
  }
  // Everything below runs on the region's own lattice (d, indices local to it).
  const Dims d{work.hi[0] - work.lo[0], work.hi[1] - work.lo[1], work.hi[2] - work.lo[2]};
  const auto np = static_cast<std::size_t>(d.nx * d.ny * d.nz);
  const Index3 lo{0, 0, 0}, hi{d.nx, d.ny, d.nz};
  std::vector<float> g(np);
  field.sample(work, g);
  Bits bits(np);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, np, 1 << 16),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t i = r.begin(); i < r.end(); ++i)
                        bits[i] = static_cast<double>(g[i]) > iso ? 1 : 0;
                    });
  HandleClosingReport rep;
  for (std::size_t p = 0; p < np; ++p) rep.inside_before += bits[p];
  // Euler characteristic of the surface extracted from the region (its cells only).
  auto value_of = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return static_cast<double>(g[static_cast<std::size_t>(d.at(i, j, k))]) - iso;
  };
  rep.euler_before = grey_euler_sum(d, value_of);
  std::int64_t euler = rep.euler_before;  // plus the change of every voxel or set taken
  std::uint64_t budget = static_cast<std::uint64_t>(options.max_changed_fraction *
                                                    static_cast<double>(rep.inside_before));
  if (options.max_changed_voxels) budget = std::min(budget, options.max_changed_voxels);
  rep.budget = budget;
  Index3 clo = hi, chi{0, 0, 0};
  std::vector<float> f;
  std::vector<std::int32_t> label(np, -1);
  Bits side(np), changed(np, 0);
  std::vector<float> proposed;
  std::vector<std::uint32_t> stamp(np, 0);
  std::uint32_t tick = 0;
  Progress mon(options.progress_hook);
  const int sides = (options.fill ? 1 : 0) + (options.carve ? 1 : 0);
  int done = 0;
  for (std::int32_t r = 1; r <= options.max_radius && !rep.budget_exhausted; ++r)
    for (const bool fill : {true, false}) {
      if ((fill && !options.fill) || (!fill && !options.carve) || rep.budget_exhausted) continue;
      mon.report("handles", static_cast<double>(done++) / (options.max_radius * sides));
      HandleClosingStep step;
      step.radius = r;
      step.fill = fill;
      // The solid being closed: F > iso to fill, F <= iso to carve.
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, np, 1 << 16),
                        [&](const tbb::blocked_range<std::size_t>& rr) {
                          for (std::size_t i = rr.begin(); i < rr.end(); ++i)
                            side[i] = fill ? bits[i] : static_cast<std::uint8_t>(1 - bits[i]);
                        });
      const std::vector<std::vector<std::int64_t>> sets = closing_sets(side, d, lo, hi, r, f, label);
      step.candidates = sets.size();
      // The grey closing (opening) at every candidate voxel, from the field before this
      // step; a set is judged by the change of the grey surface's chi with those values.
      std::vector<std::int64_t> cand;
      for (const auto& set : sets) cand.insert(cand.end(), set.begin(), set.end());
      const std::vector<float> value = grey_closing_at(g, d, lo, hi, r, fill, cand, f);
      proposed.resize(np);
      for (std::size_t n = 0; n < cand.size(); ++n) {
        if ((static_cast<double>(value[n]) > iso) != fill)
          throw std::logic_error("close handles: the grey closing disagrees with the binary one");
        proposed[static_cast<std::size_t>(cand[n])] = value[n];
      }
      std::vector<std::int64_t> delta(sets.size(), 0);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, sets.size(), 1),
                        [&](const tbb::blocked_range<std::size_t>& rr) {
                          for (std::size_t s = rr.begin(); s < rr.end(); ++s)
                            delta[s] = grey_euler_change(
                                d, g, iso, sets[s],
                                [&, id = static_cast<std::int32_t>(s)](std::size_t p) {
                                  return label[p] == id;
                                },
                                proposed);
                        });
      std::vector<std::size_t> order;
      for (std::size_t s = 0; s < sets.size(); ++s)
        if (delta[s] > 0 && (!options.max_set_voxels || sets[s].size() <= options.max_set_voxels))
          order.push_back(s);
      std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
        return sets[a].size() != sets[b].size() ? sets[a].size() < sets[b].size()
                                                : sets[a].front() < sets[b].front();
      });
      auto take = [&](std::int64_t q0) {
        const auto p = static_cast<std::size_t>(q0);
        g[p] = proposed[p];
        bits[p] = fill ? 1 : 0;
        side[p] = 1;
        changed[p] = 1;
        const std::int64_t q[3] = {q0 % d.nx, (q0 / d.nx) % d.ny, q0 / (d.nx * d.ny)};
        for (std::size_t a = 0; a < 3; ++a) {
          clo[a] = std::min(clo[a], q[a]);
          chi[a] = std::max(chi[a], q[a] + 1);
        }
      };
      std::vector<std::uint8_t> whole(sets.size(), 0);
      for (const std::size_t s : order) {
        if (rep.changed_voxels + sets[s].size() > budget) {
          rep.budget_exhausted = true;
          break;
        }
        const auto id = static_cast<std::int32_t>(s);
        if (std::any_of(sets[s].begin(), sets[s].end(),
                        [&](std::int64_t p) { return changed[static_cast<std::size_t>(p)] != 0; }))
          continue;
        const auto in_set = [&](std::size_t p) { return label[p] == id; };
        if (!touches_solid(d, side, sets[s], in_set) ||
            !stays_connected(d, side, sets[s], in_set, options.max_search_voxels, stamp, &tick))
          continue;
        ++step.accepted;
        whole[s] = 1;
        euler += delta[s];
        step.voxels += sets[s].size();
        rep.changed_voxels += sets[s].size();
        for (const std::int64_t q0 : sets[s]) take(q0);
      }
      // Then voxel by voxel through the sets not taken whole (in raster order of their
      // first voxels, each in raster order), against the field as it stands: a fold that
      // a closing would fill whole keeps all but the voxel that plugs the tunnel in it.
      std::vector<std::int64_t> one(1);
      for (std::size_t s = 0; s < sets.size() && !rep.budget_exhausted; ++s) {
        if (whole[s]) continue;
        for (const std::int64_t q0 : sets[s]) {
          if (rep.changed_voxels + 1 > budget) {
            rep.budget_exhausted = true;
            break;
          }
          one[0] = q0;
          const auto p0 = static_cast<std::size_t>(q0);
          if (changed[p0]) continue;
          const std::int64_t dv =
              grey_euler_change(d, g, iso, one, [p0](std::size_t p) { return p == p0; }, proposed);
          if (dv <= 0 ||
              !touches_solid(d, side, one, [p0](std::size_t p) { return p == p0; }) ||
              !stays_connected(d, side, one, [p0](std::size_t p) { return p == p0; },
                               options.max_search_voxels, stamp, &tick))
            continue;
          ++step.single;
          euler += dv;
          ++step.voxels;
          ++rep.changed_voxels;
          take(q0);
        }
      }
      (fill ? rep.filled_voxels : rep.carved_voxels) += step.voxels;
      rep.steps.push_back(step);
    }
  rep.euler_after = euler;
  rep.handles_closed = (rep.euler_after - rep.euler_before) / 2;
  if (rep.changed_voxels > 0)
    for (std::size_t a = 0; a < 3; ++a) {
      rep.changed_box.lo[a] = clo[a] + work.lo[a];
      rep.changed_box.hi[a] = chi[a] + work.lo[a];
    }
  Volume out = field.visit([&](auto data) {
    using T = typename decltype(data)::element_type;
    std::vector<std::remove_const_t<T>> v(data.begin(), data.end());
    for (std::int64_t k = clo[2]; k < chi[2]; ++k)
      for (std::int64_t j = clo[1]; j < chi[1]; ++j)
        for (std::int64_t i = clo[0]; i < chi[0]; ++i) {
          const auto q = static_cast<std::size_t>(
              lat.linear(i + work.lo[0], j + work.lo[1], k + work.lo[2]));
          v[q] = static_cast<std::remove_const_t<T>>(g[static_cast<std::size_t>(d.at(i, j, k))]);
        }
    return Volume(lat, Volume::Storage(std::move(v)), field.source() + " (handles closed)");
  });
  rep.seconds = detail::seconds_since(t0);
  if (report) *report = rep;
  return out;
}

}  // namespace isoparam
