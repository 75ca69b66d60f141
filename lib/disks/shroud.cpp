// Shroud smoothing (shroud.hpp).
//
// Colouring: greedy in vertex order (each vertex takes the smallest colour not used by its
// already coloured neighbours, or neighbours within distance 2 for the umbrella energy).
// Within a colour the updates read only vertices of other colours, so running them in
// parallel gives exactly the serial result. Energies are summed over fixed blocks in block
// order (deterministic for any thread count).
#include "isoparam/shroud.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "detail/mesh_graph.hpp"
#include "isoparam/error.hpp"
#include "isoparam/format.hpp"
#include "isoparam/vec.hpp"
#include "isoparam/detail/timing.hpp"

namespace isoparam {

using detail::Adjacency;

void ShroudOptions::validate() const {
  if (max_iterations < 0) throw InvalidInput("shroud: max_iterations must be >= 0");
  if (!(std::isfinite(tolerance) && tolerance >= 0.0))
    throw InvalidInput("shroud: tolerance must be a finite number >= 0, got " +
                       format_double(tolerance));
  if (!(edge_clamp >= 1e-3 && edge_clamp <= 0.45))
    throw InvalidInput("shroud: edge_clamp must be in [1e-3, 0.45], got " +
                       format_double(edge_clamp));
}

namespace {

constexpr std::size_t kBlock = 4096;

/// Sum of f(i) over [0, n), in fixed blocks added in order.
template <class F>
double block_sum(std::size_t n, const F& f) {
  const std::size_t nb = (n + kBlock - 1) / kBlock;
  std::vector<double> part(nb, 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nb, 1),
                    [&](const tbb::blocked_range<std::size_t>& r) {
                      for (std::size_t b = r.begin(); b < r.end(); ++b) {
                        double s = 0.0;
                        const std::size_t hi = std::min(n, (b + 1) * kBlock);
                        for (std::size_t i = b * kBlock; i < hi; ++i) s += f(i);
                        part[b] = s;
                      }
                    });
  double s = 0.0;
  for (double x : part) s += x;
  return s;
}

Vec3 neighbour_mean(const Adjacency& adj, const MeshArray<Vec3>& p, std::uint32_t v) {
  Vec3 m{0, 0, 0};
  const std::uint32_t d = adj.degree(v);
  if (d == 0) return p[v];
  for (std::uint32_t i = adj.offset[v]; i < adj.offset[v + 1]; ++i)
    for (std::size_t f = 0; f < 3; ++f) m[f] += p[adj.nbr[i]][f];
  for (std::size_t f = 0; f < 3; ++f) m[f] /= static_cast<double>(d);
  return m;
}

double energy_of(const Adjacency& adj, const MeshArray<Vec3>& p, ShroudEnergy kind) {
  const std::size_t n = p.size();
  if (kind == ShroudEnergy::Membrane)
    return block_sum(n, [&](std::size_t v) {
      double s = 0.0;
      for (std::uint32_t i = adj.offset[v]; i < adj.offset[v + 1]; ++i) {
        const std::uint32_t w = adj.nbr[i];
        if (w <= v) continue;  // each edge once
        for (std::size_t f = 0; f < 3; ++f) s += (p[v][f] - p[w][f]) * (p[v][f] - p[w][f]);
      }
      return s;
    });
  return block_sum(n, [&](std::size_t v) {
    if (adj.degree(static_cast<std::uint32_t>(v)) == 0) return 0.0;
    const Vec3 m = neighbour_mean(adj, p, static_cast<std::uint32_t>(v));
    double s = 0.0;
    for (std::size_t f = 0; f < 3; ++f) s += (p[v][f] - m[f]) * (p[v][f] - m[f]);
    return s;
  });
}

std::vector<std::uint32_t> colour_graph(const Adjacency& adj, std::size_t n, bool distance2,
                                        std::uint32_t& colours) {
  std::vector<std::uint32_t> colour(n, detail::kNil);
  std::vector<std::uint32_t> mark;  // mark[c] == v + 1: colour c is taken for v
  colours = 0;
  auto take = [&](std::uint32_t w, std::uint32_t v) {
    const std::uint32_t c = colour[w];
    if (c != detail::kNil) mark[c] = v + 1;
  };
  for (std::uint32_t v = 0; v < n; ++v) {
    mark.resize(colours + 1, 0);
    for (std::uint32_t i = adj.offset[v]; i < adj.offset[v + 1]; ++i) {
      const std::uint32_t w = adj.nbr[i];
      take(w, v);
      if (distance2)
        for (std::uint32_t j = adj.offset[w]; j < adj.offset[w + 1]; ++j)
          if (adj.nbr[j] != v) take(adj.nbr[j], v);
    }
    std::uint32_t c = 0;
    while (c < colours && mark[c] == v + 1) ++c;
    colour[v] = c;
    if (c == colours) ++colours;
  }
  return colour;
}

struct EdgeCoord {
  std::vector<double> lo, hi;  ///< bounds of the coordinate along the vertex's edge axis
};

}  // namespace

double shroud_energy(const IsoSurface& surface, ShroudEnergy energy) {
  const detail::EdgeTable table = detail::build_edge_table(surface.mesh, "shroud energy");
  const Adjacency adj = detail::build_adjacency(table, surface.mesh.num_vertices());
  return energy_of(adj, surface.mesh.positions, energy);
}

ShroudReport smooth_shroud(IsoSurface& surface, const ShroudOptions& options) {
  options.validate();
  const auto t_start = std::chrono::steady_clock::now();
  TriMesh& mesh = surface.mesh;
  const std::size_t n = mesh.num_vertices();
  if (surface.tags.size() != n)
    throw InvalidInput("shroud: the surface has " + std::to_string(surface.tags.size()) +
                       " tags for " + std::to_string(n) + " vertices");
  const Lattice& lat = surface.lattice;
  const double delta = options.edge_clamp;
  ShroudReport rep;

  // Bounds per edge vertex, after checking that it lies on its lattice edge.
  EdgeCoord ec;
  ec.lo.assign(n, 0.0);
  ec.hi.assign(n, 0.0);
  for (std::size_t v = 0; v < n; ++v) {
    const VertexTag& t = surface.tags[v];
    if (!t.on_edge()) {
      ++rep.cell_vertices;
      continue;
    }
    ++rep.edge_vertices;
    const Vec3 a = lat.world(t.i(), t.j(), t.k());
    const auto ax = static_cast<std::size_t>(t.axis());
    for (std::size_t f = 0; f < 3; ++f) {
      const double h = lat.spacing[f];
      const double x = mesh.positions[v][f];
      const bool ok = f == ax ? (x >= a[f] - 1e-9 * h && x <= a[f] + h * (1.0 + 1e-9))
                              : std::abs(x - a[f]) <= 1e-9 * (std::abs(a[f]) + h);
      if (!ok)
        throw InvalidInput("shroud: vertex " + std::to_string(v) + " at (" +
                           format_double(mesh.positions[v][0]) + ", " +
                           format_double(mesh.positions[v][1]) + ", " +
                           format_double(mesh.positions[v][2]) + ") is not on its lattice edge (" +
                           std::to_string(t.i()) + "," + std::to_string(t.j()) + "," +
                           std::to_string(t.k()) + ", axis " + std::to_string(t.axis()) +
                           "); the surface must come from marching cubes with its tags");
    }
    ec.lo[v] = lat.origin[ax] +
               lat.spacing[ax] * (static_cast<double>(detail::tag_coord(t, t.axis())) + delta);
    ec.hi[v] =
        lat.origin[ax] +
        lat.spacing[ax] * (static_cast<double>(detail::tag_coord(t, t.axis())) + 1.0 - delta);
  }
  const MeshArray<Vec3> start = mesh.positions;

  const detail::EdgeTable table = detail::build_edge_table(mesh, "shroud");
  const Adjacency adj = detail::build_adjacency(table, n);
  const bool umbrella = options.energy == ShroudEnergy::Umbrella;
  const std::vector<std::uint32_t> colour = colour_graph(adj, n, umbrella, rep.colours);
  std::vector<std::uint32_t> off(std::size_t{rep.colours} + 1, 0), order(n);
  for (std::size_t v = 0; v < n; ++v) ++off[colour[v] + 1];
  for (std::uint32_t c = 0; c < rep.colours; ++c) off[c + 1] += off[c];
  {
    std::vector<std::uint32_t> fill(off.begin(), off.end() - 1);
    for (std::uint32_t v = 0; v < n; ++v) order[fill[colour[v]]++] = v;
  }

  MeshArray<Vec3>& p = mesh.positions;
  // Clamp into [delta, 1 - delta] first: a start outside moves onto the bound.
  for (std::size_t v = 0; v < n; ++v)
    if (surface.tags[v].on_edge()) {
      const auto ax = static_cast<std::size_t>(surface.tags[v].axis());
      p[v][ax] = std::clamp(p[v][ax], ec.lo[v], ec.hi[v]);
    }
  rep.energy_initial = energy_of(adj, p, options.energy);
  double e_prev = rep.energy_initial;

  auto update = [&](std::uint32_t v) {
    const std::uint32_t d = adj.degree(v);
    if (d == 0) return;
    const VertexTag& t = surface.tags[v];
    Vec3 target;
    if (!umbrella) {
      target = neighbour_mean(adj, p, v);
    } else {
      // delta = -(sum_k c_k u_k) / sum_k c_k^2, k in {v} and N(v); c_v = 1, c_k = -1/deg k.
      const Vec3 mv = neighbour_mean(adj, p, v);
      Vec3 num{p[v][0] - mv[0], p[v][1] - mv[1], p[v][2] - mv[2]};
      double den = 1.0;
      for (std::uint32_t i = adj.offset[v]; i < adj.offset[v + 1]; ++i) {
        const std::uint32_t k = adj.nbr[i];
        const std::uint32_t dk = adj.degree(k);
        const double ck = -1.0 / static_cast<double>(dk);
        const Vec3 mk = neighbour_mean(adj, p, k);
        for (std::size_t f = 0; f < 3; ++f) num[f] += ck * (p[k][f] - mk[f]);
        den += ck * ck;
      }
      for (std::size_t f = 0; f < 3; ++f) target[f] = p[v][f] - num[f] / den;
    }
    if (t.on_edge()) {
      const auto ax = static_cast<std::size_t>(t.axis());
      p[v][ax] = std::clamp(target[ax], ec.lo[v], ec.hi[v]);
    } else {
      p[v] = target;
    }
  };

  for (std::int64_t it = 0; it < options.max_iterations; ++it) {
    for (std::uint32_t c = 0; c < rep.colours; ++c) {
      tbb::parallel_for(tbb::blocked_range<std::uint32_t>(off[c], off[c + 1], 2048),
                        [&](const tbb::blocked_range<std::uint32_t>& r) {
                          for (std::uint32_t i = r.begin(); i < r.end(); ++i) update(order[i]);
                        });
    }
    const double e = energy_of(adj, p, options.energy);
    rep.energy_history.push_back(e);
    rep.iterations = it + 1;
    const double decrease = e_prev - e;
    e_prev = e;
    if (options.progress && !options.progress(it + 1, e)) break;
    if (decrease <= options.tolerance * std::max(rep.energy_initial, 1e-300)) {
      rep.converged = true;
      break;
    }
  }
  if (options.max_iterations == 0) rep.converged = true;
  // Cell vertices: the mean of their loop.
  for (std::uint32_t v = 0; v < n; ++v)
    if (!surface.tags[v].on_edge() && adj.degree(v) > 0) p[v] = neighbour_mean(adj, p, v);
  rep.energy_final = energy_of(adj, p, options.energy);
  for (std::size_t v = 0; v < n; ++v) {
    rep.max_move = std::max(rep.max_move, detail::distance(p[v], start[v]));
    if (surface.tags[v].on_edge()) {
      const auto ax = static_cast<std::size_t>(surface.tags[v].axis());
      if (p[v][ax] <= ec.lo[v] || p[v][ax] >= ec.hi[v]) ++rep.clamped;
    }
  }
  rep.seconds = detail::seconds_since(t_start);
  return rep;
}

}  // namespace isoparam
