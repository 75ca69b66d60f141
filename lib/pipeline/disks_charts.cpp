// flatten_disks()'s rounds of charts: each disk parameterized and measured (charts in
// parallel), an iterative solution with flipped or degenerate uv triangles solved again
// exactly, what is left repaired locally, and a chart that still has them halved for the
// next round.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <exception>
#include <string>
#include <utility>

#include "disks_chain.hpp"
#include "isoparam/detail/budget.hpp"
#include "isoparam/detail/timing.hpp"
#include "isoparam/error.hpp"

namespace isoparam::detail {

namespace {

/// The bytes of a surface's arrays (positions, tags, triangles): what a piece holds.
std::uint64_t mesh_bytes(const IsoSurface& s) {
  return s.mesh.positions.size() * sizeof(Vec3) + s.tags.size() * sizeof(VertexTag) +
         s.mesh.triangles.size() * sizeof(Triangle);
}

Parameterization parameterize_chart(const Chart& ch, const ParamOptions& param) {
  try {
    return parameterize(ch.surface, param);
  } catch (const TopologyError& e) {
    throw TopologyError("disks: " + ch.name + ": " + e.what());
  } catch (const InvalidInput& e) {
    throw InvalidInput("disks: " + ch.name + ": " + e.what());
  }
}

/// Local repair of a map's flipped and degenerate uv triangles (DisksOptions::
/// max_repair_rounds): the trials are judged by their flipped and degenerate triangles (the
/// 3-D degenerate ones are the same in every trial); the full quality is measured once at
/// the end if a trial was kept. Returns the vertices moved; `rounds` counts the trials.
std::uint64_t repair_map(const TriMesh& mesh, std::vector<Vec2>& uv, QualityReport& q,
                         const DisksOptions& options, std::uint32_t& rounds) {
  std::vector<std::uint32_t> bad = q.flipped_triangles;
  bad.insert(bad.end(), q.degenerate_triangles.begin(), q.degenerate_triangles.end());
  std::size_t best = bad.size();
  const std::size_t floor = q.degenerate_3d;
  std::uint64_t moved_kept = 0;
  bool changed = false;
  for (std::uint32_t round = 0; round < options.max_repair_rounds && best > floor; ++round) {
    std::vector<Vec2> trial = uv;
    const std::uint64_t moved = relax_uv(mesh, trial, bad, 1u << round);
    const OrientationReport o = classify_orientation(mesh, trial, options.quality);
    ++rounds;
    if (o.flipped.size() + o.degenerate.size() < best) {
      best = o.flipped.size() + o.degenerate.size();
      uv = std::move(trial);
      moved_kept += moved;
      changed = true;
      bad = o.flipped;
      bad.insert(bad.end(), o.degenerate.begin(), o.degenerate.end());
    }
  }
  if (changed) q = quality(mesh, uv, options.quality);
  return moved_kept;
}

/// Parameterizes and measures one disk: the solve, the local repair of what is left
/// (max_repair_rounds), and only if that leaves flipped or degenerate uv triangles an exact
/// re-solve (exact_if_flipped), repaired the same way, kept if it has fewer. (Repair first:
/// on the whole ch2 T1 at iso 60 the exact re-solve was tried on 17 charts and never kept,
/// while the repair alone cleaned most of them; the LU was a fifth of the chain's CPU.)
void make_chart(Piece& piece, const DisksOptions& options, std::uint64_t param_budget, Chart& ch,
                ChartWork& w) {
  ch.name = piece.name;
  ch.surface = std::move(piece.surface);
  ParamOptions param = options.param;
  if (options.max_bytes) param.max_bytes = param_budget;
  Parameterization pz = parameterize_chart(ch, param);
  ch.uv = std::move(pz.uv);
  ch.boundary = std::move(pz.boundary);
  ch.unknowns = pz.unknowns;
  ch.solve = std::move(pz.solve);
  Clock::time_point tq = Clock::now();
  ch.quality = quality(ch.surface.mesh, ch.uv, options.quality);
  w.broken_before_repair = broken(ch.quality);
  if (w.broken_before_repair > 0 && options.max_repair_rounds > 0)
    ch.repaired_vertices =
        repair_map(ch.surface.mesh, ch.uv, ch.quality, options, w.repair_rounds);
  w.broken_after_repair = broken(ch.quality);
  w.repaired_first = ch.repaired_vertices;
  w.quality_seconds = seconds_since(tq);
  if (options.exact_if_flipped && broken(ch.quality) > 0 &&
      ch.solve.solver != to_string(SolverKind::Direct) &&
      ch.unknowns <= options.exact_max_unknowns) {
    ParamOptions exact = param;
    exact.solver = SolverKind::Direct;
    Parameterization pe = parameterize_chart(ch, exact);
    tq = Clock::now();
    QualityReport qe = quality(ch.surface.mesh, pe.uv, options.quality);
    std::uint64_t moved = 0;
    std::uint32_t rounds = 0;
    if (broken(qe) > 0 && options.max_repair_rounds > 0)
      moved = repair_map(ch.surface.mesh, pe.uv, qe, options, rounds);
    w.quality_seconds += seconds_since(tq);
    w.resolved = true;
    w.first_solver = ch.solve.solver;
    w.flipped_first = ch.quality.flipped;
    w.flipped_exact = qe.flipped;
    w.degenerate_first = ch.quality.degenerate_uv + ch.quality.nonfinite;
    w.degenerate_exact = qe.degenerate_uv + qe.nonfinite;
    if (broken(qe) < broken(ch.quality)) {
      ch.uv = std::move(pe.uv);
      ch.boundary = std::move(pe.boundary);
      ch.solve = std::move(pe.solve);
      ch.quality = std::move(qe);
      ch.repaired_vertices = moved;
    }
  }
  const Topology t = analyze_topology(ch.surface.mesh, options.param.progress_hook);
  ch.boundary_loops = static_cast<std::uint32_t>(t.boundary_loops.size());
  ch.euler = t.euler;
  ch.area = t.components.empty() ? 0.0 : t.components.front().area;
}

}  // namespace

std::vector<Chart> chart_rounds(std::vector<Piece> disks, const DisksOptions& options,
                                Progress& mon, std::vector<DisksStep>& steps,
                                double& quality_seconds) {
  for (std::size_t i = 0; i < disks.size(); ++i)
    disks[i].order.insert(disks[i].order.begin(), static_cast<std::uint32_t>(i));
  std::vector<std::pair<std::vector<std::uint32_t>, Chart>> done;
  std::uint32_t round = 0;
  while (!disks.empty()) {
    mon.report("charts", static_cast<double>(round++) / (options.max_chart_splits + 1.0));
    std::vector<Chart> charts(disks.size());
    std::vector<ChartWork> work(disks.size());
    // The budget of this round: what is left once the pieces and the finished charts are
    // held, shared by the charts in proportion to their vertices (deterministic: not by
    // how many happen to run at once).
    std::vector<std::uint64_t> budget(disks.size(), 0);
    if (options.max_bytes) {
      std::uint64_t held = 0, vertices = 0;
      for (const Piece& p : disks) {
        held += mesh_bytes(p.surface);
        vertices += p.surface.mesh.num_vertices();
      }
      for (const auto& d : done)
        held += mesh_bytes(d.second.surface) + d.second.uv.size() * sizeof(Vec2);
      const std::uint64_t left = detail::budget_left(options.max_bytes, held);
      for (std::size_t i = 0; i < disks.size(); ++i)
        budget[i] = std::max<std::uint64_t>(
            1,
            static_cast<std::uint64_t>(static_cast<double>(left) *
                                       static_cast<double>(disks[i].surface.mesh.num_vertices()) /
                                       static_cast<double>(std::max<std::uint64_t>(vertices, 1))));
    }
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, disks.size(), 1),
                      [&](const tbb::blocked_range<std::size_t>& range) {
                        for (std::size_t i = range.begin(); i < range.end(); ++i) {
                          try {
                            make_chart(disks[i], options, budget[i], charts[i], work[i]);
                          } catch (...) {
                            work[i].error = std::current_exception();
                          }
                        }
                      });
    for (const ChartWork& w : work)
      if (w.error) std::rethrow_exception(w.error);
    std::vector<Piece> next;
    for (std::size_t i = 0; i < charts.size(); ++i) {
      Chart& ch = charts[i];
      const ChartWork& w = work[i];
      quality_seconds += w.quality_seconds;
      ch.splits = disks[i].splits;
      if (w.repair_rounds > 0) steps.push_back(repair_step(ch, w));
      if (w.resolved) steps.push_back(resolve_exact_step(ch, w));
      steps.push_back(parameterize_step(ch));
      const std::uint64_t bad = broken(ch.quality);
      if (bad == 0) {
        done.emplace_back(std::move(disks[i].order), std::move(ch));
        continue;
      }
      if (disks[i].splits >= options.max_chart_splits || ch.surface.mesh.num_triangles() < 2) {
        done.emplace_back(std::move(disks[i].order), std::move(ch));
        continue;
      }
      Piece p;
      p.name = ch.name;
      p.surface = ch.surface;
      p.auto_cut = disks[i].auto_cut;
      p.splits = disks[i].splits + 1;
      p.order = disks[i].order;
      // Halve through the first bad triangle: seeds on it and on its neighbours across its
      // edges, so the border runs past it and its vertices end on the new boundary.
      const std::uint32_t first = !ch.quality.flipped_triangles.empty()
                                      ? ch.quality.flipped_triangles.front()
                                      : ch.quality.degenerate_triangles.front();
      std::vector<std::uint32_t> seeds{first};
      {
        const Triangle& b = ch.surface.mesh.triangles[first];
        for (int e = 0; e < 3; ++e) {
          const std::uint32_t a0 = b[e], a1 = b[(e + 1) % 3];
          for (std::size_t u = 0; u < ch.surface.mesh.num_triangles(); ++u) {
            const Triangle& o = ch.surface.mesh.triangles[u];
            if (u == first) continue;
            const bool has0 = o[0] == a0 || o[1] == a0 || o[2] == a0;
            const bool has1 = o[0] == a1 || o[1] == a1 || o[2] == a1;
            if (has0 && has1) {
              seeds.push_back(static_cast<std::uint32_t>(u));
              break;
            }
          }
        }
      }
      std::vector<Piece> halves =
          split_piece(std::move(p), 2, "split_chart",
                      std::to_string(ch.quality.flipped) + " flipped and " +
                          std::to_string(ch.quality.degenerate_uv + ch.quality.nonfinite) +
                          " degenerate uv triangles: halved past triangle " + std::to_string(first),
                      steps, seeds);
      if (halves.size() < 2) {  // a single cell patch: nothing to halve
        done.emplace_back(std::move(disks[i].order), std::move(ch));
        continue;
      }
      std::vector<Piece> to_cut;
      for (Piece& h : halves) {
        const Topology t = analyze_topology(h.surface.mesh);
        if (t.is_disk())
          next.push_back(std::move(h));
        else
          to_cut.push_back(std::move(h));
      }
      open_regions(to_cut, options.cut_graph, steps);
      for (Piece& h : to_cut) next.push_back(std::move(h));
    }
    disks = std::move(next);
  }
  std::stable_sort(done.begin(), done.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<Chart> charts;
  charts.reserve(done.size());
  for (auto& [key, ch] : done) charts.push_back(std::move(ch));
  return charts;
}

}  // namespace isoparam::detail
