// flatten() from many threads at once: 8 plain std::threads in one process, on different
// inputs and on one shared const field, inside and outside their own tbb::task_arena, each
// result bit for bit the serial one; and the same bits at 1, 3, 7 and 16 threads
// (oversubscribed on small machines). ctest label "concurrency" (run under ThreadSanitizer
// by tools/ci/sanitizers.sh).
#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "isoparam/flatten.hpp"
#include "isoparam/resample.hpp"
#include "isoparam/synthetic.hpp"

namespace isoparam {
namespace {

template <class T, class A>
bool same_bytes(const std::vector<T, A>& a, const std::vector<T, A>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0);
}
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// Everything flatten() computes, compared bit for bit (timings aside).
void expect_same(const FlattenResult& a, const FlattenResult& b, const std::string& what) {
  EXPECT_TRUE(same_bytes(a.surface.mesh.positions, b.surface.mesh.positions)) << what;
  EXPECT_TRUE(same_bytes(a.surface.mesh.triangles, b.surface.mesh.triangles)) << what;
  EXPECT_TRUE(same_bytes(a.uv, b.uv)) << what;
  EXPECT_TRUE(same_bytes(a.boundary, b.boundary)) << what;
  EXPECT_EQ(a.solve.solver, b.solve.solver) << what;
  EXPECT_EQ(a.solve.iterations, b.solve.iterations) << what;
  EXPECT_TRUE(same_bits(a.solve.relative_residual, b.solve.relative_residual)) << what;
  EXPECT_EQ(a.quality.flipped, b.quality.flipped) << what;
  EXPECT_TRUE(same_bits(a.quality.stretch_l2, b.quality.stretch_l2)) << what;
  EXPECT_TRUE(same_bits(a.quality.area_log_rms, b.quality.area_log_rms)) << what;
}

struct Job {
  std::string name;
  const ScalarField* field;
  FlattenOptions options;
};

FlattenOptions example1_options(SolverKind solver = SolverKind::Auto) {
  FlattenOptions o;
  o.iso = synthetic::example1_iso;
  o.param.solver = solver;
  return o;
}

TEST(Concurrency, EightFlattenCallsAtOnceGiveTheSerialBits) {
  // One field shared (const) by four jobs, four fields of their own.
  const Volume shared = materialize(*synthetic::example1(56));
  const auto e40 = synthetic::example1(40), e72 = synthetic::example1(72);
  const auto mold = synthetic::mold(24, 60, 80);
  const auto e48 = synthetic::example1(48);
  FlattenOptions mold_options;
  mold_options.iso = synthetic::mold_iso;
  std::vector<Job> jobs = {
      {"shared auto", &shared, example1_options()},
      {"shared multigrid", &shared, example1_options(SolverKind::Multigrid)},
      {"shared direct", &shared, example1_options(SolverKind::Direct)},
      {"shared square", &shared, example1_options()},
      {"example1 40", e40.get(), example1_options()},
      {"example1 72 multigrid", e72.get(), example1_options(SolverKind::Multigrid)},
      {"mold", mold.get(), mold_options},
      {"example1 48 sweep", e48.get(), example1_options(SolverKind::Sweep)},
  };
  jobs[3].options.param.boundary = BoundaryShape::Square;
  jobs[7].options.param.tolerance = 1e-6;

  std::vector<FlattenResult> serial;
  tbb::task_arena one(1);
  for (const Job& j : jobs) one.execute([&] { serial.push_back(flatten(*j.field, j.options)); });

  for (int round = 0; round < 2; ++round) {
    std::vector<std::unique_ptr<FlattenResult>> got(jobs.size());
    std::vector<std::string> errors(jobs.size());
    std::vector<std::thread> threads;
    for (std::size_t q = 0; q < jobs.size(); ++q)
      threads.emplace_back([&, q] {
        try {
          // Half of the threads in an arena of their own (3 threads), half in the default
          // arena that all of them share.
          if ((q + round) % 2 == 0) {
            tbb::task_arena arena(3);
            arena.execute([&] {
              got[q] = std::make_unique<FlattenResult>(flatten(*jobs[q].field, jobs[q].options));
            });
          } else {
            got[q] = std::make_unique<FlattenResult>(flatten(*jobs[q].field, jobs[q].options));
          }
        } catch (const std::exception& e) {
          errors[q] = e.what();
        }
      });
    for (auto& t : threads) t.join();
    for (std::size_t q = 0; q < jobs.size(); ++q) {
      ASSERT_TRUE(errors[q].empty()) << jobs[q].name << ": " << errors[q];
      ASSERT_TRUE(got[q]);
      expect_same(*got[q], serial[q], jobs[q].name + " (round " + std::to_string(round) + ")");
    }
  }
}

TEST(Concurrency, TheSameBitsAt1_3_7And16Threads) {
  const auto field = synthetic::example1(80);  // > 2e4 unknowns: Auto runs the multigrid
  for (SolverKind k : {SolverKind::Auto, SolverKind::Direct}) {
    std::vector<FlattenResult> r;
    for (int threads : {1, 3, 7, 16}) {
      tbb::task_arena arena(threads);
      arena.execute([&] { r.push_back(flatten(*field, example1_options(k))); });
    }
    for (std::size_t q = 1; q < r.size(); ++q)
      expect_same(r[q], r[0], to_string(k) + " at thread count #" + std::to_string(q));
    // Resampling the result too.
    std::vector<ResampledGrid> g;
    for (int threads : {1, 3, 7, 16}) {
      tbb::task_arena arena(threads);
      arena.execute([&] { g.push_back(resample(r[0].surface.mesh, r[0].uv)); });
    }
    for (std::size_t q = 1; q < g.size(); ++q) {
      EXPECT_TRUE(same_bytes(g[q].positions, g[0].positions));
      EXPECT_TRUE(same_bytes(g[q].triangle, g[0].triangle));
    }
  }
}

}  // namespace
}  // namespace isoparam
