// The alpha search on planted objectives, its JSON, and on the paper's surfaces (its plot:
// tests/viz/pictures_test.cpp).
#include "isoparam/alpha_search.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "isoparam/error.hpp"
#include "isoparam/synthetic.hpp"

namespace isoparam {
namespace {

TEST(AlphaSearch, FindsAPlantedMinimum) {
  int calls = 0;
  const AlphaObjective f = [&](double a) {
    ++calls;
    return (a - 0.7) * (a - 0.7) + 1.0;
  };
  const AlphaSearchResult r = search_alpha(f, {}, "planted");
  EXPECT_NEAR(r.best_alpha, 0.7, 1e-3);
  EXPECT_NEAR(r.best_objective, 1.0, 1e-6);
  EXPECT_TRUE(r.converged);
  EXPECT_LE(r.bracket_hi - r.bracket_lo, 1e-3);
  EXPECT_LE(r.bracket_lo, 0.7);
  EXPECT_GE(r.bracket_hi, 0.7);
  EXPECT_EQ(r.evaluations, static_cast<std::uint32_t>(calls));
  EXPECT_LE(r.evaluations, 30u);  // 7 scan points, then golden section from a width of 1
  EXPECT_EQ(r.objective, "planted");
  ASSERT_GE(r.curve.size(), 7u);
  for (std::size_t i = 1; i < r.curve.size(); ++i)
    EXPECT_LT(r.curve[i - 1].alpha, r.curve[i].alpha);
  EXPECT_EQ(r.curve.front().alpha, -0.5);
  EXPECT_EQ(r.curve.back().alpha, 2.5);
  // A tighter tolerance goes further.
  AlphaSearchOptions tight;
  tight.tolerance = 1e-7;
  const AlphaSearchResult t = search_alpha(f, tight);
  EXPECT_NEAR(t.best_alpha, 0.7, 1e-7);
}

TEST(AlphaSearch, ScanFindsTheBetterOfTwoBasins) {
  // Local minimum at 0 (value 0.5), global at 2 (value 0): golden section alone on
  // [-0.5, 2.5] would converge to the wrong one.
  const AlphaObjective f = [](double a) { return std::min(a * a + 0.5, (a - 2.0) * (a - 2.0)); };
  const AlphaSearchResult r = search_alpha(f);
  EXPECT_NEAR(r.best_alpha, 2.0, 1e-3);
  EXPECT_NEAR(r.best_objective, 0.0, 1e-6);
}

TEST(AlphaSearch, MinimumAtAnEndOfTheInterval) {
  AlphaSearchOptions o;
  o.lo = 1.0;
  o.hi = 3.0;
  const AlphaSearchResult r = search_alpha([](double a) { return a; }, o);
  EXPECT_NEAR(r.best_alpha, 1.0, 1e-3);
  EXPECT_GE(r.best_alpha, 1.0);
}

TEST(AlphaSearch, FailedEvaluationsAreRecordedNotFatal) {
  const AlphaObjective f = [](double a) -> double {
    if (a < 0.0) throw AlphaEvaluationFailed("negative alpha rejected");
    if (a > 2.2) return std::nan("");
    return (a - 1.2) * (a - 1.2);
  };
  const AlphaSearchResult r = search_alpha(f);
  EXPECT_NEAR(r.best_alpha, 1.2, 1e-3);
  std::size_t failed = 0;
  for (const AlphaSample& s : r.curve)
    if (std::isnan(s.objective)) {
      ++failed;
      EXPECT_FALSE(s.error.empty());
    }
  EXPECT_EQ(failed, 2u);  // -0.5 and 2.5 from the scan
  const auto j = nlohmann::json::parse(to_json(r));
  EXPECT_TRUE(j["curve"][0]["objective"].is_null());
  EXPECT_EQ(j["curve"][0]["error"].get<std::string>(), "negative alpha rejected");
  // Every evaluation failing: no best, not converged.
  const AlphaSearchResult none = search_alpha([](double) -> double { throw InvalidInput("no"); });
  EXPECT_TRUE(std::isnan(none.best_alpha));
  EXPECT_FALSE(none.converged);
  EXPECT_EQ(none.evaluations, 7u);
  // Other exceptions propagate.
  EXPECT_THROW(search_alpha([](double) -> double { throw Cancelled("stop"); }), Cancelled);
}

TEST(AlphaSearch, JsonHasTheCurveAndTheBest) {
  const AlphaSearchResult r =
      search_alpha([](double a) { return std::abs(a - 0.25) + 3.0; }, {}, "abs");
  const auto j = nlohmann::json::parse(to_json(r));
  EXPECT_EQ(j["objective"], "abs");
  EXPECT_EQ(j["interval"][0].get<double>(), -0.5);
  EXPECT_EQ(j["interval"][1].get<double>(), 2.5);
  EXPECT_NEAR(j["best"]["alpha"].get<double>(), 0.25, 1e-3);
  EXPECT_NEAR(j["best"]["objective"].get<double>(), 3.0, 1e-3);
  EXPECT_EQ(j["curve"].size(), r.curve.size());
  EXPECT_EQ(j["evaluations"].get<std::uint32_t>(), r.evaluations);
  EXPECT_TRUE(j["converged"].get<bool>());
}

TEST(AlphaSearch, RejectsBadOptions) {
  const AlphaObjective f = [](double a) { return a; };
  AlphaSearchOptions o;
  o.lo = 1.0;
  o.hi = 1.0;
  EXPECT_THROW(search_alpha(f, o), InvalidInput);
  o = {};
  o.tolerance = 0.0;
  EXPECT_THROW(search_alpha(f, o), InvalidInput);
  o = {};
  o.scan_points = 2;
  EXPECT_THROW(search_alpha(f, o), InvalidInput);
  o = {};
  o.max_evaluations = 5;
  EXPECT_THROW(search_alpha(f, o), InvalidInput);
  EXPECT_THROW(search_alpha(AlphaObjective{}), InvalidInput);
  EXPECT_EQ(parse_alpha_criterion("angle"), AlphaCriterion::AngleDistortion);
  EXPECT_EQ(to_string(AlphaCriterion::ResampleRms), "rms");
  EXPECT_THROW(parse_alpha_criterion("beauty"), InvalidInput);
}

// ---- On the paper's surfaces ----------------------------------------------------------

struct Paired {
  AlphaSearchResult angle, resampling;
};

/// The best alpha for the triangulation (area-weighted sigma1 / sigma2) and for resampling
/// (symmetric RMS distance of an n x n grid to the surface), on a coarse search: the point is
/// that they differ, not their last digit.
Paired search_both(const IsoSurface& s, BoundaryShape boundary, std::uint32_t grid,
                   double tolerance) {
  AlphaSearchOptions so;
  so.tolerance = tolerance;
  so.scan_points = 5;
  AlphaObjectiveOptions ao;
  ao.param.boundary = boundary;
  ao.param.solver = SolverKind::Direct;
  ao.criterion = AlphaCriterion::AngleDistortion;
  Paired p;
  p.angle = search_alpha(make_alpha_objective(s, ao), so, "angle");
  ao.criterion = AlphaCriterion::ResampleRms;
  ao.resample.rows = ao.resample.cols = grid;
  ao.resample.domain =
      boundary == BoundaryShape::Disk ? GridDomain::UnitDisk : GridDomain::UnitSquare;
  ao.distance.triangle_samples = 1;
  p.resampling = search_alpha(make_alpha_objective(s, ao), so, "rms");
  return p;
}

TEST(AlphaSearchOnSurfaces, Example1BestAlphasForAnglesAndResamplingDiffer) {
  const auto field = synthetic::example1(32);
  const IsoSurface s = extract_isosurface(*field, synthetic::example1_iso);
  const Paired p = search_both(s, BoundaryShape::Disk, 50, 0.05);
  ASSERT_TRUE(p.angle.converged);
  ASSERT_TRUE(p.resampling.converged);
  std::cout << "example1 32^3, disk: best alpha for angle distortion " << p.angle.best_alpha << " ("
            << p.angle.best_objective << "), for the 50x50 resampling RMS distance "
            << p.resampling.best_alpha << " (" << p.resampling.best_objective << ")\n";
  EXPECT_GT(std::abs(p.angle.best_alpha - p.resampling.best_alpha), 0.2);
}

TEST(AlphaSearchOnSurfaces, MoldBestAlphasForAnglesAndResamplingDiffer) {
  const auto field = synthetic::mold(15, 60, 80);
  const IsoSurface s = extract_isosurface(*field, synthetic::mold_iso);
  const Paired p = search_both(s, BoundaryShape::Square, 40, 0.1);
  ASSERT_TRUE(p.angle.converged);
  ASSERT_TRUE(p.resampling.converged);
  std::cout << "mold 15x60x80, square: best alpha for angle distortion " << p.angle.best_alpha
            << " (" << p.angle.best_objective << "), for the 40x40 resampling RMS distance "
            << p.resampling.best_alpha << " (" << p.resampling.best_objective << ")\n";
  EXPECT_GT(std::abs(p.angle.best_alpha - p.resampling.best_alpha), 0.2);
}

}  // namespace
}  // namespace isoparam
