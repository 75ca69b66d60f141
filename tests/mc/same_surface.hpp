#pragma once
// Two extractions compared bit for bit (the same vertices, positions and tags, in the same
// order; the same triangles; the same cell counts), and an extraction on a given number of
// threads: what identical_test (the rewrite against the reference) and streamed_mc_test (a
// streamed volume against the one in memory) both check.
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <string>

#include "isoparam/marching_cubes.hpp"

namespace isoparam::testing {

inline void expect_same_surface(const IsoSurface& a, const IsoSurface& b, const std::string& what) {
  ASSERT_EQ(a.mesh.num_vertices(), b.mesh.num_vertices()) << what;
  ASSERT_EQ(a.mesh.num_triangles(), b.mesh.num_triangles()) << what;
  for (std::size_t v = 0; v < a.mesh.num_vertices(); ++v) {
    ASSERT_EQ(a.mesh.positions[v], b.mesh.positions[v]) << what << ": vertex " << v;
    ASSERT_EQ(a.tags[v], b.tags[v]) << what << ": tag " << v;
  }
  ASSERT_EQ(a.mesh.triangles, b.mesh.triangles) << what;
  EXPECT_EQ(a.stats.cell_vertices, b.stats.cell_vertices) << what;
  EXPECT_EQ(a.stats.active_cells, b.stats.active_cells) << what;
  EXPECT_EQ(a.stats.ambiguous_faces, b.stats.ambiguous_faces) << what;
}

/// extract_isosurface(f, tau, o) in an arena of `threads` threads.
inline IsoSurface extract_on_threads(int threads, const ScalarField& f, double tau,
                                     const McOptions& o) {
  tbb::task_arena arena(threads);
  IsoSurface s;
  arena.execute([&] { s = extract_isosurface(f, tau, o); });
  return s;
}

}  // namespace isoparam::testing
