// Eq. (1), Theorem 1, the |a,b,c| weights, the tridiagonal kernels and the boundary map.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <numbers>
#include <random>

#include "isoparam/error.hpp"
#include "isoparam/system.hpp"
#include "solve/tolerances.hpp"
#include "solve/tridiagonal.hpp"

namespace isoparam {
namespace {

constexpr double kAlphas[] = {-0.25, 0.0, 0.5, 0.75, 1.0, 2.0};

/// A 3-D polyline whose segment lengths span two orders of magnitude (seeded).
std::vector<Vec3> random_curve(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> dir(-1.0, 1.0), logl(std::log(0.01), std::log(1.0));
  std::vector<Vec3> p(n);
  p[0] = {0.1, -0.2, 0.3};
  for (std::size_t i = 1; i < n; ++i) {
    Vec3 d{dir(rng), dir(rng), dir(rng)};
    const double len = std::exp(logl(rng)) / std::hypot(d[0], d[1], d[2]);
    for (int c = 0; c < 3; ++c) p[i][c] = p[i - 1][c] + len * d[c];
  }
  return p;
}

double dist(const Vec3& a, const Vec3& b) { return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]); }

/// Theorem 1: solves (3) for the interior parameters with the library's Thomas solver,
/// t_0 = 0 and t_n = 1 (n + 1 points, the last may equal the first for a closed curve).
std::vector<double> solve_system3(const std::vector<Vec3>& p, double alpha) {
  const std::size_t n = p.size() - 1;  // t_0..t_n
  std::vector<double> t(n + 1, 0.0);
  t[n] = 1.0;
  if (n < 2) return t;
  const std::size_t m = n - 1;
  std::vector<double> lower(m), diag(m, -1.0), upper(m), rhs(m, 0.0);
  for (std::size_t i = 1; i <= m; ++i) {
    const CurveWeights w = convex_weights(dist(p[i], p[i - 1]), dist(p[i], p[i + 1]), alpha);
    lower[i - 1] = w.minus;  // alpha_i of (3): the weight of t_{i-1}
    upper[i - 1] = w.plus;   // beta_i
  }
  rhs[0] -= lower[0] * t[0];
  rhs[m - 1] -= upper[m - 1] * t[n];
  detail::Tridiagonal tri(lower, diag, upper);
  EXPECT_TRUE(tri.ok());
  tri.solve(rhs);
  for (std::size_t i = 0; i < m; ++i) t[i + 1] = rhs[i];
  return t;
}

TEST(Weights, MatchThePaperForm) {
  // |a,b,c| = |Pb - Pc|^a / (|Pa - Pb|^a + |Pb - Pc|^a): w- = d+^a / (d-^a + d+^a).
  for (double a : kAlphas) {
    for (auto [dm, dp] : {std::pair{1.0, 2.0}, std::pair{0.003, 0.7}, std::pair{5.0, 5.0}}) {
      const CurveWeights w = convex_weights(dm, dp, a);
      const double ref_minus = std::pow(dp, a) / (std::pow(dm, a) + std::pow(dp, a));
      EXPECT_NEAR(w.minus, ref_minus, 1e-15) << "alpha " << a;
      EXPECT_NEAR(w.plus, 1.0 - ref_minus, 1e-15) << "alpha " << a;
      EXPECT_DOUBLE_EQ(w.minus + w.plus, 1.0);
      EXPECT_GT(w.minus, 0.0);
      EXPECT_GT(w.plus, 0.0);
    }
  }
  EXPECT_DOUBLE_EQ(convex_weights(1.0, 3.0, 0.0).minus, 0.5);  // uniform
  EXPECT_DOUBLE_EQ(convex_weights(1.0, 3.0, 1.0).plus, 0.25);  // chord length: d- / (d- + d+)
}

TEST(Weights, ExtremeAlphaStaysFiniteAndConvex) {
  for (double a : {50.0, -50.0, 400.0, -1e6, 1e300}) {
    for (auto [dm, dp] : {std::pair{1e-3, 1.0}, std::pair{1.0, 1e-3}, std::pair{1.0, 1.0 + 1e-12}}) {
      const CurveWeights w = convex_weights(dm, dp, a);
      EXPECT_TRUE(std::isfinite(w.minus) && std::isfinite(w.plus)) << a;
      EXPECT_GE(w.minus, 0.0);
      EXPECT_GE(w.plus, 0.0);
      EXPECT_LE(w.minus, 1.0);
      EXPECT_NEAR(w.minus + w.plus, 1.0, 3e-16);
    }
  }
  // alpha = 50, ratio 1000: the small weight is 1e-150, not rounded to zero.
  const CurveWeights w = convex_weights(1.0, 1e3, 50.0);
  EXPECT_NEAR(w.plus / 1e-150, 1.0, 1e-10);
}

TEST(Weights, RejectNonFiniteAlphaAndDegenerateDistances) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(convex_weights(1.0, 1.0, nan), InvalidInput);
  EXPECT_THROW(convex_weights(1.0, 1.0, inf), InvalidInput);
  EXPECT_THROW(convex_weights(1.0, 1.0, -inf), InvalidInput);
  EXPECT_THROW(convex_weights(0.0, 1.0, 0.5), InvalidInput);
  EXPECT_THROW(convex_weights(1.0, -1.0, 0.5), InvalidInput);
  EXPECT_THROW(convex_weights(1.0, nan, 0.5), InvalidInput);
}

TEST(Theorem1, OpenCurvesSolutionEqualsClosedForm) {
  for (std::size_t n : {2u, 3u, 4u, 10u, 57u, 200u}) {
    const auto p = random_curve(n, static_cast<unsigned>(n));
    for (double a : kAlphas) {
      const std::vector<double> closed_form = curve_parameters(p, a, false);
      const std::vector<double> solved = solve_system3(p, a);
      ASSERT_EQ(closed_form.size(), n);
      EXPECT_EQ(closed_form.front(), 0.0);
      EXPECT_EQ(closed_form.back(), 1.0);
      double worst = 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        worst = std::max(worst, std::abs(closed_form[i] - solved[i]));
        if (i > 0) {
          EXPECT_GT(closed_form[i], closed_form[i - 1]) << "increasing";
        }
      }
      EXPECT_LE(worst, testing::tol::kTheorem1) << "n " << n << " alpha " << a;
      // And (1) itself: t_{i+1} - t_i proportional to |P_i - P_{i+1}|^alpha.
      for (std::size_t i = 1; i + 1 < n; ++i) {
        const double lhs = (closed_form[i + 1] - closed_form[i]) / (closed_form[1] - closed_form[0]);
        const double rhs = std::pow(dist(p[i], p[i + 1]) / dist(p[0], p[1]), a);
        EXPECT_NEAR(lhs / rhs, 1.0, 1e-9) << "n " << n << " alpha " << a << " i " << i;
      }
    }
  }
}

TEST(Theorem1, ClosedCurvesSolutionEqualsClosedForm) {
  // A closed curve P_0..P_{n-1} (back to P_0): the convex-combination system on the polygon
  // opened at P_0 (t_0 = 0, t_n = 1 at the same point) against the closed form on the loop.
  for (std::size_t n : {3u, 5u, 16u, 120u}) {
    auto p = random_curve(n, 100u + static_cast<unsigned>(n));
    for (double a : kAlphas) {
      const std::vector<double> closed_form = curve_parameters(p, a, true);
      auto unrolled = p;
      unrolled.push_back(p[0]);
      const std::vector<double> solved = solve_system3(unrolled, a);
      ASSERT_EQ(closed_form.size(), n);
      double worst = 0.0;
      for (std::size_t i = 0; i < n; ++i) worst = std::max(worst, std::abs(closed_form[i] - solved[i]));
      EXPECT_LE(worst, testing::tol::kTheorem1) << "n " << n << " alpha " << a;
      EXPECT_LT(closed_form.back(), 1.0);
    }
  }
  // A regular polygon: every alpha gives t_i = i / n.
  std::vector<Vec3> poly(12);
  for (std::size_t i = 0; i < poly.size(); ++i) {
    const double t = 2 * std::numbers::pi * static_cast<double>(i) / 12.0;
    poly[i] = {3 * std::cos(t), 3 * std::sin(t), 1.0};
  }
  for (double a : kAlphas) {
    const auto t = curve_parameters(poly, a, true);
    for (std::size_t i = 0; i < 12; ++i) EXPECT_NEAR(t[i], static_cast<double>(i) / 12.0, 1e-14);
  }
}

TEST(CurveParameters, HugeAlphaAndBadInput) {
  const auto p = random_curve(30, 7);
  for (double a : {50.0, -50.0, 300.0}) {
    const auto t = curve_parameters(p, a, false);
    for (double x : t) EXPECT_TRUE(std::isfinite(x)) << a;
    EXPECT_EQ(t.back(), 1.0);
  }
  EXPECT_THROW(curve_parameters(p, std::numeric_limits<double>::quiet_NaN(), false), InvalidInput);
  std::vector<Vec3> one{{0, 0, 0}};
  EXPECT_THROW(curve_parameters(one, 1.0, false), InvalidInput);
  auto dup = p;
  dup[5] = dup[4];
  try {
    curve_parameters(dup, 1.0, false);
    FAIL() << "coincident points accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("points 4 and 5"), std::string::npos) << e.what();
  }
}

/// (6)-like rows: 2 x_j - w-_j x_{j-1} - w+_j x_{j+1}, weights from a curve.
void line_rows(std::size_t m, double alpha, unsigned seed, std::vector<double>& lower,
               std::vector<double>& diag, std::vector<double>& upper) {
  const auto p = random_curve(m + 2, seed);
  lower.assign(m, 0.0);
  diag.assign(m, 2.0);
  upper.assign(m, 0.0);
  for (std::size_t j = 0; j < m; ++j) {
    const CurveWeights w = convex_weights(dist(p[j + 1], p[j]), dist(p[j + 1], p[j + 2]), alpha);
    lower[j] = -w.minus;
    upper[j] = -w.plus;
  }
}

TEST(Tridiagonal, OpenAndPeriodicMatchDenseSolve) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> val(-1.0, 1.0);
  for (std::size_t m : {1u, 2u, 3u, 4u, 7u, 100u}) {
    for (double a : {-0.25, 1.0, 2.0}) {
      std::vector<double> lower, diag, upper;
      line_rows(m, a, static_cast<unsigned>(m * 7), lower, diag, upper);
      std::vector<double> xref(m);
      for (auto& v : xref) v = val(rng);
      for (int periodic = 0; periodic < 2; ++periodic) {
        if (periodic && m < 3) continue;
        Eigen::MatrixXd A = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(m), static_cast<Eigen::Index>(m));
        for (std::size_t j = 0; j < m; ++j) {
          const auto J = static_cast<Eigen::Index>(j);
          A(J, J) = diag[j];
          if (j > 0) A(J, J - 1) = lower[j];
          if (j + 1 < m) A(J, J + 1) = upper[j];
        }
        if (periodic) {
          A(0, static_cast<Eigen::Index>(m - 1)) = lower[0];
          A(static_cast<Eigen::Index>(m - 1), 0) = upper[m - 1];
        }
        Eigen::VectorXd x = Eigen::Map<Eigen::VectorXd>(xref.data(), static_cast<Eigen::Index>(m));
        Eigen::VectorXd b = A * x;
        std::vector<double> sol(b.data(), b.data() + m);
        if (periodic) {
          detail::PeriodicTridiagonal t(lower, diag, upper);
          ASSERT_TRUE(t.ok());
          t.solve(sol);
        } else {
          detail::Tridiagonal t(lower, diag, upper);
          ASSERT_TRUE(t.ok());
          t.solve(sol);
        }
        double err = 0.0, nx = 0.0;
        for (std::size_t j = 0; j < m; ++j) {
          err = std::max(err, std::abs(sol[j] - xref[j]));
          nx = std::max(nx, std::abs(xref[j]));
        }
        EXPECT_LE(err / nx, testing::tol::kLineSolve) << "m " << m << " periodic " << periodic;
      }
    }
  }
}

TEST(Tridiagonal, FactorizationIsReusedAcrossRightHandSides) {
  std::vector<double> lower, diag, upper;
  line_rows(50, 0.5, 11, lower, diag, upper);
  detail::PeriodicTridiagonal t(lower, diag, upper);
  ASSERT_TRUE(t.ok());
  // Linearity: solving b1, b2 and b1 + b2 with the same factors.
  std::vector<double> b1(50), b2(50), b3(50);
  for (std::size_t j = 0; j < 50; ++j) {
    b1[j] = std::sin(static_cast<double>(j));
    b2[j] = std::cos(0.3 * static_cast<double>(j));
    b3[j] = b1[j] + b2[j];
  }
  t.solve(b1);
  t.solve(b2);
  t.solve(b3);
  for (std::size_t j = 0; j < 50; ++j) EXPECT_NEAR(b3[j], b1[j] + b2[j], 1e-14);
}

TEST(Tridiagonal, SingularSystemIsReported) {
  detail::Tridiagonal t({0.0, 1.0}, {0.0, 1.0}, {1.0, 0.0});
  EXPECT_FALSE(t.ok());
  detail::PeriodicTridiagonal p({1, 1}, {2, 2}, {1, 1});  // too small to be periodic
  EXPECT_FALSE(p.ok());
}

// ---------------------------------------------------------------------------------------
// Boundary map.

TriMesh loop_mesh(const std::vector<Vec3>& pts) {
  TriMesh m;
  m.positions.assign(pts.begin(), pts.end());
  return m;
}

std::vector<std::uint32_t> iota_loop(std::size_t n) {
  std::vector<std::uint32_t> l(n);
  for (std::size_t i = 0; i < n; ++i) l[i] = static_cast<std::uint32_t>(i);
  return l;
}

TEST(BoundaryMap, DiskIsEq1OnTheUnitCircleCounterClockwise) {
  const auto pts = random_curve(40, 5);
  const TriMesh mesh = loop_mesh(pts);
  const auto loop = iota_loop(40);
  for (double a : kAlphas) {
    const BoundaryMap m = map_boundary(mesh, loop, a, BoundaryShape::Disk);
    const auto t = curve_parameters(pts, a, true);
    ASSERT_EQ(m.uv.size(), 40u);
    EXPECT_EQ(m.uv[0][0], 1.0);
    EXPECT_EQ(m.uv[0][1], 0.0);
    for (std::size_t i = 0; i < 40; ++i) {
      EXPECT_NEAR(std::hypot(m.uv[i][0], m.uv[i][1]), 1.0, 1e-15);
      double ang = std::atan2(m.uv[i][1], m.uv[i][0]);
      if (ang < 0) ang += 2 * std::numbers::pi;
      EXPECT_NEAR(ang, 2 * std::numbers::pi * t[i], 1e-12);
      EXPECT_EQ(m.t[i], t[i]);
    }
  }
}

TEST(BoundaryMap, SquareDefaultCornersAndSides) {
  // A regular 16-gon, alpha 0: equal shares, corners at 0, 4, 8, 12.
  std::vector<Vec3> poly(16);
  for (std::size_t i = 0; i < 16; ++i) {
    const double t = 2 * std::numbers::pi * static_cast<double>(i) / 16.0;
    poly[i] = {std::cos(t), std::sin(t), 0.0};
  }
  const TriMesh mesh = loop_mesh(poly);
  const BoundaryMap m = map_boundary(mesh, iota_loop(16), 0.0, BoundaryShape::Square);
  EXPECT_EQ(m.corners, (std::array<std::uint32_t, 4>{0, 4, 8, 12}));
  const Vec2 corners[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(m.uv[m.corners[k]][0], corners[k][0]);
    EXPECT_EQ(m.uv[m.corners[k]][1], corners[k][1]);
  }
  EXPECT_NEAR(m.uv[2][0], 0.5, 1e-15);  // side 0, halfway
  EXPECT_NEAR(m.uv[2][1], 0.0, 1e-15);
  // Random loop, every alpha: every point on the square's boundary, sides monotone.
  const auto pts = random_curve(37, 9);
  const TriMesh m2 = loop_mesh(pts);
  for (double a : kAlphas) {
    const BoundaryMap b = map_boundary(m2, iota_loop(37), a, BoundaryShape::Square);
    for (const Vec2& uv : b.uv) {
      const bool on = uv[0] == 0.0 || uv[0] == 1.0 || uv[1] == 0.0 || uv[1] == 1.0;
      EXPECT_TRUE(on && uv[0] >= 0 && uv[0] <= 1 && uv[1] >= 0 && uv[1] <= 1);
    }
    // Counter-clockwise: the signed area of the boundary polygon is +1.
    double area = 0.0;
    for (std::size_t i = 0; i < 37; ++i) {
      const Vec2& p = b.uv[i];
      const Vec2& q = b.uv[(i + 1) % 37];
      area += p[0] * q[1] - q[0] * p[1];
    }
    EXPECT_NEAR(0.5 * area, 1.0, 1e-12) << a;
    // Each side spaced by eq. (1) on its own part of the loop.
    const std::size_t c0 = b.corners[0], c1 = b.corners[1];
    std::vector<Vec3> side(pts.begin() + static_cast<std::ptrdiff_t>(c0),
                           pts.begin() + static_cast<std::ptrdiff_t>(c1) + 1);
    const auto s = curve_parameters(side, a, false);
    for (std::size_t i = 0; i < s.size(); ++i) EXPECT_NEAR(b.uv[c0 + i][0], s[i], 1e-15);
  }
}

TEST(BoundaryMap, SquareCornersOverrideAndValidation) {
  const auto pts = random_curve(20, 1);
  const TriMesh mesh = loop_mesh(pts);
  const auto loop = iota_loop(20);
  const std::array<std::uint32_t, 4> c{17, 2, 6, 11};  // cyclic order starting at 17
  const BoundaryMap m = map_boundary(mesh, loop, 1.0, BoundaryShape::Square, c);
  EXPECT_EQ(m.corners, c);
  EXPECT_EQ(m.uv[17], (Vec2{0, 0}));
  EXPECT_EQ(m.uv[2], (Vec2{1, 0}));
  EXPECT_EQ(m.uv[6], (Vec2{1, 1}));
  EXPECT_EQ(m.uv[11], (Vec2{0, 1}));
  EXPECT_THROW(map_boundary(mesh, loop, 1.0, BoundaryShape::Square,
                            std::array<std::uint32_t, 4>{0, 5, 5, 9}),
               InvalidInput);
  EXPECT_THROW(map_boundary(mesh, loop, 1.0, BoundaryShape::Square,
                            std::array<std::uint32_t, 4>{0, 9, 5, 12}),
               InvalidInput);
  EXPECT_THROW(map_boundary(mesh, loop, 1.0, BoundaryShape::Square,
                            std::array<std::uint32_t, 4>{0, 5, 9, 20}),
               InvalidInput);
  EXPECT_THROW(map_boundary(mesh, iota_loop(3), 1.0, BoundaryShape::Square), InvalidInput);
  EXPECT_THROW(map_boundary(mesh, iota_loop(2), 1.0, BoundaryShape::Disk), InvalidInput);
  EXPECT_THROW(map_boundary(mesh, loop, std::numeric_limits<double>::infinity(), BoundaryShape::Disk),
               InvalidInput);
}

TEST(BoundaryMap, CoincidentBoundaryPointsAreNamed) {
  auto pts = random_curve(10, 2);
  pts[7] = pts[6];
  const TriMesh mesh = loop_mesh(pts);
  try {
    map_boundary(mesh, iota_loop(10), 0.5, BoundaryShape::Disk);
    FAIL() << "accepted";
  } catch (const InvalidInput& e) {
    EXPECT_NE(std::string(e.what()).find("6 and 7"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace isoparam
