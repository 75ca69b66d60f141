#pragma once
// System (6) on a flat m x m grid network: every interior node lies on one horizontal and
// one vertical curve, weights w- + w+ = 1 per curve from random (seeded) chord lengths
// raised to alpha, boundary nodes fixed on the unit circle. The same structure as (6),
// each row times its symmetric_scale (system.hpp) as MultigridSolver hands it to the AMG.
#include <cmath>
#include <random>
#include <vector>

#include "solve/amg.hpp"

namespace isoparam::testing {

struct GridSystem {
  detail::SparseRowMatrix a;
  std::vector<double> b;  // pairs
};

inline GridSystem grid_system(int m, double alpha, unsigned seed = 1) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> len(0.3, 1.7);
  // Node positions jittered so the chord lengths vary.
  std::vector<double> xs(static_cast<std::size_t>(m)), ys(static_cast<std::size_t>(m));
  double acc = 0;
  for (auto& x : xs) x = (acc += len(rng));
  acc = 0;
  for (auto& y : ys) y = (acc += len(rng));
  auto id = [&](int i, int j) { return (i - 1) + (m - 2) * (j - 1); };
  const int n = (m - 2) * (m - 2);
  std::vector<Eigen::Triplet<double, int>> t;
  GridSystem s;
  s.b.assign(static_cast<std::size_t>(2 * n), 0.0);
  auto boundary_uv = [&](int i, int j) {
    const double a = std::atan2(ys[static_cast<std::size_t>(j)] - ys[static_cast<std::size_t>(m / 2)],
                                xs[static_cast<std::size_t>(i)] - xs[static_cast<std::size_t>(m / 2)]);
    return std::array<double, 2>{std::cos(a), std::sin(a)};
  };
  for (int j = 1; j + 1 < m; ++j)
    for (int i = 1; i + 1 < m; ++i) {
      const int r = id(i, j);
      t.emplace_back(r, r, 1.0);
      auto couple = [&](int i2, int j2, double w) {
        if (i2 == 0 || j2 == 0 || i2 == m - 1 || j2 == m - 1) {
          const auto uv = boundary_uv(i2, j2);
          s.b[static_cast<std::size_t>(2 * r)] += w * uv[0];
          s.b[static_cast<std::size_t>(2 * r + 1)] += w * uv[1];
        } else {
          t.emplace_back(r, id(i2, j2), -w);
        }
      };
      const double dl = std::pow(xs[static_cast<std::size_t>(i)] - xs[static_cast<std::size_t>(i - 1)], alpha);
      const double dr = std::pow(xs[static_cast<std::size_t>(i + 1)] - xs[static_cast<std::size_t>(i)], alpha);
      const double dd = std::pow(ys[static_cast<std::size_t>(j)] - ys[static_cast<std::size_t>(j - 1)], alpha);
      const double du = std::pow(ys[static_cast<std::size_t>(j + 1)] - ys[static_cast<std::size_t>(j)], alpha);
      // Weight on the left neighbour is d_right / (d_left + d_right) (Theorem 1).
      const double sc = std::sqrt(2.0 * (1.0 / dl + 1.0 / dr) * 2.0 * (1.0 / dd + 1.0 / du));
      const std::size_t first = t.size() - 1;  // this row's diagonal
      const double b0 = s.b[static_cast<std::size_t>(2 * r)], b1 = s.b[static_cast<std::size_t>(2 * r + 1)];
      couple(i - 1, j, 0.5 * dr / (dl + dr));
      couple(i + 1, j, 0.5 * dl / (dl + dr));
      couple(i, j - 1, 0.5 * du / (dd + du));
      couple(i, j + 1, 0.5 * dd / (dd + du));
      for (std::size_t k = first; k < t.size(); ++k) t[k] = {t[k].row(), t[k].col(), t[k].value() * sc};
      s.b[static_cast<std::size_t>(2 * r)] = b0 + (s.b[static_cast<std::size_t>(2 * r)] - b0) * sc;
      s.b[static_cast<std::size_t>(2 * r + 1)] = b1 + (s.b[static_cast<std::size_t>(2 * r + 1)] - b1) * sc;
    }
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> e(n, n);
  e.setFromTriplets(t.begin(), t.end());
  s.a = detail::from_eigen(e);
  return s;
}

}  // namespace isoparam::testing
