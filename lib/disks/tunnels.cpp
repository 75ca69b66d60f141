// Closing tunnels in a binary mask (disks.hpp: close_tunnels, mask_surface_euler). The
// local Euler characteristic and the distance transforms: detail/voxel_euler.hpp.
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

void TunnelClosingOptions::validate() const {
  if (!std::isfinite(iso)) throw InvalidInput("close tunnels: iso must be finite");
  if (max_radius < 1 || max_radius > 64)
    throw InvalidInput("close tunnels: max_radius must be in [1, 64] voxels, got " +
                       std::to_string(max_radius));
  if (!(max_changed_fraction >= 0.0 && max_changed_fraction <= 1.0))
    throw InvalidInput("close tunnels: max_changed_fraction must be in [0, 1], got " +
                       format_double(max_changed_fraction));
  mc.validate();
}

namespace {

using detail::Bits;
using detail::cell_term;
using detail::closing_sets;
using detail::Dims;
using detail::edge_term;
using detail::euler_sum;
using detail::face_term;
using detail::touched_elements;

Bits binarize(const Volume& v, double iso) {
  Bits out(static_cast<std::size_t>(v.lattice().points()));
  v.visit([&](auto data) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, out.size(), 1 << 16),
                      [&](const tbb::blocked_range<std::size_t>& r) {
                        for (std::size_t i = r.begin(); i < r.end(); ++i)
                          out[i] = static_cast<double>(data[i]) > iso ? 1 : 0;
                      });
  });
  return out;
}

/// Change of chi when the voxels `set` (linear indices) become inside. The elements
/// touched are those with a corner in the set; each is counted once (by its key).
std::int64_t euler_change(const Dims& d, const Bits& mask, const std::vector<std::int64_t>& set,
                          const std::vector<std::int32_t>& label, std::int32_t id) {
  std::vector<std::int64_t> cells, faces, edges;  // keys: linear * 3 + axis for faces/edges
  touched_elements(d, set, cells, faces, edges);
  auto before = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return mask[static_cast<std::size_t>(d.at(i, j, k))] != 0;
  };
  auto after = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    const auto p = static_cast<std::size_t>(d.at(i, j, k));
    return mask[p] != 0 || label[p] == id;
  };
  std::int64_t delta = 0;
  auto split = [&](std::int64_t lin, std::int64_t& i, std::int64_t& j, std::int64_t& k) {
    i = lin % d.nx;
    j = (lin / d.nx) % d.ny;
    k = lin / (d.nx * d.ny);
  };
  std::int64_t i = 0, j = 0, k = 0;
  for (const std::int64_t c : cells) {
    split(c, i, j, k);
    delta += cell_term(d, i, j, k, after) - cell_term(d, i, j, k, before);
  }
  for (const std::int64_t f : faces) {
    split(f / 3, i, j, k);
    const int ax = static_cast<int>(f % 3);
    delta += face_term(d, ax, i, j, k, after) - face_term(d, ax, i, j, k, before);
  }
  for (const std::int64_t e : edges) {
    split(e / 3, i, j, k);
    const int ax = static_cast<int>(e % 3);
    delta += edge_term(d, ax, i, j, k, after) - edge_term(d, ax, i, j, k, before);
  }
  return delta;
}

/// Euler change of bits' surface for each set (independent: two sets share no cell).
std::vector<std::int64_t> set_euler_changes(const Dims& d, const Bits& bits,
                                            const std::vector<std::vector<std::int64_t>>& sets,
                                            const std::vector<std::int32_t>& label) {
  std::vector<std::int64_t> delta(sets.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, sets.size(), 1),
                    [&](const tbb::blocked_range<std::size_t>& rr) {
                      for (std::size_t s = rr.begin(); s < rr.end(); ++s)
                        delta[s] = euler_change(d, bits, sets[s], label, static_cast<std::int32_t>(s));
                    });
  return delta;
}

std::int64_t genus_of(const Bits& mask, const Lattice& lat, const McOptions& mc,
                      std::uint32_t component, bool& exists) {
  Volume v(lat, Volume::Storage(mask), "tunnel-closing mask");
  const IsoSurface s = extract_isosurface(v, 0.5, mc);
  const Topology t = analyze_topology(s.mesh);
  exists = component < t.components.size();
  return exists ? t.components[component].genus : 0;
}

}  // namespace

std::int64_t mask_surface_euler(const Volume& mask, double iso) {
  if (!std::isfinite(iso)) throw InvalidInput("mask euler: iso must be finite");
  const Bits bits = binarize(mask, iso);
  const Lattice& lat = mask.lattice();
  const Dims d{lat.dims[0], lat.dims[1], lat.dims[2]};
  return euler_sum(d, [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return bits[static_cast<std::size_t>(d.at(i, j, k))] != 0;
  });
}

Volume close_tunnels(const Volume& mask, const TunnelClosingOptions& options,
                     TunnelClosingReport* report) {
  options.validate();
  const auto t0 = std::chrono::steady_clock::now();
  const Lattice& lat = mask.lattice();
  const Dims d{lat.dims[0], lat.dims[1], lat.dims[2]};
  const auto np = static_cast<std::size_t>(lat.points());
  Bits bits = binarize(mask, options.iso);
  TunnelClosingReport rep;
  Index3 blo{d.nx, d.ny, d.nz}, bhi{0, 0, 0};
  for (std::int64_t k = 0; k < d.nz; ++k)
    for (std::int64_t j = 0; j < d.ny; ++j)
      for (std::int64_t i = 0; i < d.nx; ++i)
        if (bits[static_cast<std::size_t>(d.at(i, j, k))]) {
          ++rep.inside_before;
          const std::int64_t q[3] = {i, j, k};
          for (std::size_t a = 0; a < 3; ++a) {
            blo[a] = std::min(blo[a], q[a]);
            bhi[a] = std::max(bhi[a], q[a] + 1);
          }
        }
  if (rep.inside_before == 0)
    throw InvalidInput("close tunnels: the mask " + mask.describe() + " has no voxel above " +
                       format_double(options.iso));
  bool exists = false;
  rep.genus_before = genus_of(bits, lat, options.mc, options.component, exists);
  if (!exists)
    throw InvalidInput("close tunnels: component " + std::to_string(options.component) +
                       " does not exist in the surface of " + mask.describe() + " at " +
                       format_double(options.iso));
  rep.genus_after = rep.genus_before;
  std::uint64_t budget = static_cast<std::uint64_t>(options.max_changed_fraction *
                                                    static_cast<double>(rep.inside_before));
  if (options.max_changed_voxels) budget = std::min(budget, options.max_changed_voxels);
  rep.budget = budget;
  Index3 clo{d.nx, d.ny, d.nz}, chi{0, 0, 0};

  std::vector<float> f;
  std::vector<std::int32_t> label(np, -1);
  Progress mon(options.progress_hook);
  for (std::int32_t r = 1; r <= options.max_radius && rep.genus_after > 0; ++r) {
    mon.report("tunnels", static_cast<double>(r - 1) / options.max_radius);
    TunnelClosingStep step;
    step.radius = r;
    Index3 lo, hi;
    for (std::size_t a = 0; a < 3; ++a) {
      lo[a] = std::max<std::int64_t>(0, blo[a] - r - 1);
      hi[a] = std::min<std::int64_t>(lat.dims[a], bhi[a] + r + 1);
    }
    const std::vector<std::vector<std::int64_t>> sets = closing_sets(bits, d, lo, hi, r, f, label);
    step.candidates = sets.size();
    const std::vector<std::int64_t> delta = set_euler_changes(d, bits, sets, label);
    // Smallest first (ties by first voxel), within the budget.
    std::vector<std::size_t> order;
    for (std::size_t s = 0; s < sets.size(); ++s)
      if (delta[s] > 0) order.push_back(s);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return sets[a].size() != sets[b].size() ? sets[a].size() < sets[b].size()
                                              : sets[a].front() < sets[b].front();
    });
    for (const std::size_t s : order) {
      if (rep.changed_voxels + sets[s].size() > budget) {
        rep.budget_exhausted = true;
        break;
      }
      ++step.accepted;
      step.voxels += sets[s].size();
      rep.changed_voxels += sets[s].size();
      for (const std::int64_t p : sets[s]) {
        bits[static_cast<std::size_t>(p)] = 1;
        const std::int64_t q[3] = {p % d.nx, (p / d.nx) % d.ny, p / (d.nx * d.ny)};
        for (std::size_t a = 0; a < 3; ++a) {
          clo[a] = std::min(clo[a], q[a]);
          chi[a] = std::max(chi[a], q[a] + 1);
          blo[a] = std::min(blo[a], q[a]);
          bhi[a] = std::max(bhi[a], q[a] + 1);
        }
      }
    }
    if (step.accepted > 0)
      rep.genus_after = genus_of(bits, lat, options.mc, options.component, exists);
    step.genus_after = rep.genus_after;
    rep.steps.push_back(step);
    if (rep.budget_exhausted) break;
  }
  if (rep.changed_voxels > 0) rep.changed_box = Box{clo, chi};
  rep.seconds = detail::seconds_since(t0);
  if (report) *report = rep;
  return Volume(lat, Volume::Storage(std::move(bits)), mask.source() + " (tunnels closed)");
}

}  // namespace isoparam
