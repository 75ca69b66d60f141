// Smoothed-aggregation AMG + BiCGSTAB on systems with the structure of (6).
#include "solve/amg.hpp"
#include "solve/amg_kernels.hpp"

#include <gtest/gtest.h>
#include <tbb/task_arena.h>

#include <Eigen/SparseLU>
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <random>
#include <vector>

#include "grid_system.hpp"

namespace isoparam::detail {
namespace {

std::vector<double> direct(const testing::GridSystem& s) {
  Eigen::SparseMatrix<double> a = detail::to_eigen(s.a);
  Eigen::SparseLU<Eigen::SparseMatrix<double>> lu(a);
  const auto n = a.rows();
  Eigen::MatrixX2d b(n, 2);
  for (Eigen::Index i = 0; i < n; ++i)
    b.row(i) << s.b[static_cast<std::size_t>(2 * i)], s.b[static_cast<std::size_t>(2 * i + 1)];
  Eigen::MatrixX2d x = lu.solve(b);
  std::vector<double> out(static_cast<std::size_t>(2 * n));
  for (Eigen::Index i = 0; i < n; ++i) {
    out[static_cast<std::size_t>(2 * i)] = x(i, 0);
    out[static_cast<std::size_t>(2 * i + 1)] = x(i, 1);
  }
  return out;
}

// n x n with 4 on the diagonal and values uniform in [-1, 1] at offsets -w, -1, 1 and w
// (drawn from rng in row order): the operator of the restriction and Galerkin tests.
SparseRowMatrix banded(int n, int w, std::mt19937& rng) {
  std::uniform_real_distribution<double> val(-1.0, 1.0);
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i)
    for (int d : {-w, -1, 0, 1, w})
      if (i + d >= 0 && i + d < n) t.emplace_back(i, i + d, d == 0 ? 4.0 : val(rng));
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> e(n, n);
  e.setFromTriplets(t.begin(), t.end());
  return from_eigen(e);
}

TEST(Amg, MatchesTheDirectSolveForSeveralAlphas) {
  for (double alpha : {-0.25, 0.0, 0.5, 1.0, 2.0}) {
    SCOPED_TRACE(alpha);
    const auto s = testing::grid_system(60, alpha, 3);
    AmgOptions o;
    o.coarse_size = 200;
    Amg amg(s.a, o, nullptr);
    EXPECT_GE(amg.levels().size(), 2u);
    std::vector<double> x(s.b.size(), 0.0);
    const auto rep = bicgstab_pairs(s.a, s.b.data(), x.data(), 1e-12, 200, 60, &amg);
    EXPECT_TRUE(rep.converged) << rep.status;
    EXPECT_LE(rep.relative_residual, 1e-12);
    const auto ref = direct(s);
    double err = 0;
    for (std::size_t i = 0; i < x.size(); ++i) err = std::max(err, std::abs(x[i] - ref[i]));
    EXPECT_LT(err, 1e-9);
  }
}

// BiCGSTAB on a right side formed where it is read (ScaledPairs: v times one or two row
// factors) follows the same iterates, bit for bit, as on the array of those products, with
// and without a measure's weights and with a preconditioner.
TEST(Amg, BicgstabOnAScaledRightSideIsTheSameBits) {
  const auto s = testing::grid_system(60, 0.5, 3);
  const std::size_t n = s.b.size() / 2;
  std::vector<double> f1(n), f2(n), v(s.b.size()), d(n);
  for (std::size_t i = 0; i < n; ++i) {
    f1[i] = 1.0 + 0.5 * std::sin(0.3 * static_cast<double>(i));
    f2[i] = 0.75 + 0.25 * std::cos(0.7 * static_cast<double>(i));
    d[i] = f1[i] * f2[i];  // the measure's divisors: the rows' scale
    v[2 * i] = s.b[2 * i] / f1[i];
    v[2 * i + 1] = s.b[2 * i + 1] / f1[i];
  }
  AmgOptions o;
  o.coarse_size = 200;
  Amg amg(s.a, o, nullptr);
  for (const bool two : {false, true})
    for (const double* measure : {static_cast<const double*>(nullptr), static_cast<const double*>(d.data())}) {
      SCOPED_TRACE(std::to_string(two) + (measure ? " measure" : ""));
      const ScaledPairs sb{v.data(), f1.data(), two ? f2.data() : nullptr};
      std::vector<double> b(s.b.size());
      for (std::size_t k = 0; k < b.size(); ++k)
        b[k] = v[k] * (two ? f1[k / 2] * f2[k / 2] : f1[k / 2]);
      std::vector<double> x1(b.size(), 0.0), x2(b.size(), 0.0);
      const auto r1 = bicgstab_pairs(s.a, b.data(), x1.data(), 1e-12, 200, 60, &amg, {}, measure);
      const auto r2 = bicgstab_pairs(s.a, sb, x2.data(), 1e-12, 200, 60, &amg, {}, measure);
      EXPECT_TRUE(r1.converged);
      EXPECT_GE(r1.iterations, 3);
      EXPECT_EQ(r1.iterations, r2.iterations);
      EXPECT_TRUE(r1.history == r2.history);
      EXPECT_TRUE(x1 == x2);
    }
}

// The restrictions keep P^T's pattern and where each value sits in P (its place in P's row,
// or where a row of P holds more than 255 entries its index in P's arrays): the restriction
// and the Galerkin product read through those places are the same bits as with P^T's own
// values, in both forms.
TEST(Amg, TheRestrictionReadsPsValuesWhereTheySit) {
  for (const bool wide : {false, true}) {
    SCOPED_TRACE(wide ? "a row of 300 entries" : "narrow rows");
    const int n = 900, m = 400;
    std::mt19937 rng(7);
    std::uniform_int_distribution<int> col(0, m - 1);
    std::uniform_real_distribution<double> val(-1.0, 1.0);
    Eigen::SparseMatrix<double, Eigen::RowMajor, int> pe(n, m);
    std::vector<Eigen::Triplet<double>> t;
    for (int i = 0; i < n; ++i) {
      const int count = wide && i == 17 ? 300 : 3;
      for (int k = 0; k < count; ++k) t.emplace_back(i, wide && i == 17 ? k : col(rng), val(rng));
    }
    pe.setFromTriplets(t.begin(), t.end());
    const SparseRowMatrix p = from_eigen(pe), a = banded(n, 31, rng);
    const SparseRowMatrix r = transpose(p);  // with its values: the reference
    SparseRowMatrix pattern;
    amg_kernels::Places off;
    LargeVector<int> at;
    amg_kernels::restriction(p, pattern, off, at);
    EXPECT_EQ(off.empty(), wide);
    EXPECT_EQ(at.empty(), !wide);
    const std::uint8_t* o = off.empty() ? nullptr : off.data();
    const int* w = at.empty() ? nullptr : at.data();
    // The restriction's pattern is the transpose's, and each place holds P_ij's value.
    ASSERT_EQ(pattern.rows(), r.rows());
    ASSERT_EQ(pattern.nonZeros(), r.nonZeros());
    for (std::int64_t j = 0; j <= r.rows(); ++j) ASSERT_EQ(pattern.outerIndexPtr()[j], r.outerIndexPtr()[j]);
    for (std::int64_t q = 0; q < r.nonZeros(); ++q) {
      ASSERT_EQ(pattern.innerIndexPtr()[q], r.innerIndexPtr()[q]);
      const int i = r.innerIndexPtr()[q];
      const double pij = o ? p.valuePtr()[p.outerIndexPtr()[i] + o[q]] : p.valuePtr()[w[q]];
      ASSERT_EQ(pij, r.valuePtr()[q]);
    }
    // R A P through the places against R's own values, bit for bit.
    const SparseRowMatrix c1 = amg_kernels::galerkin(r, a, p);
    const SparseRowMatrix c2 = amg_kernels::galerkin(pattern, a, p, o, w);
    ASSERT_EQ(c1.nonZeros(), c2.nonZeros());
    for (std::int64_t q = 0; q < c1.nonZeros(); ++q) {
      EXPECT_EQ(c1.innerIndexPtr()[q], c2.innerIndexPtr()[q]);
      EXPECT_EQ(c1.valuePtr()[q], c2.valuePtr()[q]);
    }
    // y = P^T x with R's values made from P's single-precision ones at their places (the
    // cycle's restriction) against R's rows with the same floats.
    std::vector<float> pval(static_cast<std::size_t>(p.nonZeros()));
    for (std::size_t q = 0; q < pval.size(); ++q) pval[q] = static_cast<float>(p.valuePtr()[q]);
    std::vector<double> x(2 * n), y(2 * m), ref(2 * m);
    for (double& v : x) v = val(rng);
    const auto rval = amg_kernels::restriction_values(pattern, p, o, w, pval.data());
    amg_kernels::spmv_rows(pattern, amg_kernels::FloatValues{rval.data()}, x.data(), y.data(), 0, m);
    for (int j = 0; j < m; ++j) {
      double su = 0.0, sv = 0.0;
      for (int q = r.outerIndexPtr()[j]; q < r.outerIndexPtr()[j + 1]; ++q) {
        const double f = static_cast<float>(r.valuePtr()[q]);
        su += f * x[2 * r.innerIndexPtr()[q]];
        sv += f * x[2 * r.innerIndexPtr()[q] + 1];
      }
      ref[2 * j] = su;
      ref[2 * j + 1] = sv;
    }
    EXPECT_TRUE(y == ref);
  }
}

// R A P in one numeric pass per product (A P kept in its threads' chunks, R A P copied
// once): the entries of Eigen's R (A P) to rounding, its pattern exactly, the same bits for
// any thread count. Sizes that span many row blocks and chunks, and a row of P wide enough
// that a block's products outgrow a chunk.
TEST(Amg, TheGalerkinProductIsRAPForAnyThreadCount) {
  const int n = 30000, m = 3500;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> val(-1.0, 1.0);
  std::vector<Eigen::Triplet<double>> t;
  for (int i = 0; i < n; ++i) {
    const int home = static_cast<int>(static_cast<std::int64_t>(i) * m / n);
    const int count = i == 5000 ? 400 : 1 + static_cast<int>(rng() % 4);
    for (int k = 0; k < count; ++k) {
      const int c = i == 5000 ? k : std::clamp(home + static_cast<int>(rng() % 9) - 4, 0, m - 1);
      t.emplace_back(i, c, val(rng));
    }
  }
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> pe(n, m);
  pe.setFromTriplets(t.begin(), t.end());
  const SparseRowMatrix p = from_eigen(pe), a = banded(n, 173, rng);
  const Eigen::SparseMatrix<double, Eigen::RowMajor, int> ae = to_eigen(a);
  SparseRowMatrix r;
  amg_kernels::Places off;
  LargeVector<int> at;
  amg_kernels::restriction(p, r, off, at);
  auto run = [&](int threads) {
    tbb::task_arena arena(threads);
    SparseRowMatrix c;
    arena.execute([&] {
      c = amg_kernels::galerkin(r, a, p, off.empty() ? nullptr : off.data(), at.empty() ? nullptr : at.data());
    });
    return c;
  };
  const SparseRowMatrix c1 = run(1);
  const Eigen::SparseMatrix<double, Eigen::RowMajor, int> ref =
      Eigen::SparseMatrix<double, Eigen::RowMajor, int>(pe.transpose()) * (ae * pe);
  ASSERT_EQ(c1.rows(), m);
  ASSERT_EQ(c1.nonZeros(), ref.nonZeros());
  for (int i = 0; i < m; ++i) {
    int q = c1.outerIndexPtr()[i];
    ASSERT_EQ(c1.outerIndexPtr()[i + 1] - q, ref.outerIndexPtr()[i + 1] - ref.outerIndexPtr()[i]);
    for (Eigen::SparseMatrix<double, Eigen::RowMajor, int>::InnerIterator it(ref, i); it; ++it, ++q) {
      ASSERT_EQ(c1.innerIndexPtr()[q], it.col());
      EXPECT_NEAR(c1.valuePtr()[q], it.value(), 1e-12 * (1.0 + std::abs(it.value())));
    }
  }
  for (const int threads : {2, 3}) {
    const SparseRowMatrix c = run(threads);
    ASSERT_EQ(c.nonZeros(), c1.nonZeros());
    EXPECT_TRUE(std::equal(c.outerIndexPtr(), c.outerIndexPtr() + m + 1, c1.outerIndexPtr()));
    EXPECT_TRUE(std::equal(c.innerIndexPtr(), c.innerIndexPtr() + c.nonZeros(), c1.innerIndexPtr()));
    EXPECT_TRUE(std::equal(c.valuePtr(), c.valuePtr() + c.nonZeros(), c1.valuePtr()));
  }
}

TEST(Amg, IterationsStayFlatAsTheProblemGrows) {
  std::vector<std::int64_t> its;
  for (int m : {34, 102, 318}) {
    const auto s = testing::grid_system(m, 0.5);
    AmgOptions o;
    o.coarse_size = 300;
    Amg amg(s.a, o, nullptr);
    std::vector<double> x(s.b.size(), 0.0);
    const auto rep = bicgstab_pairs(s.a, s.b.data(), x.data(), 1e-10, 500, 60, &amg);
    ASSERT_TRUE(rep.converged);
    its.push_back(rep.iterations);
    EXPECT_LT(amg.operator_complexity(), 2.0);
  }
  // 1e3 -> 1e5 unknowns: a plain sweep would need ~100x more sweeps; here a few more.
  EXPECT_LE(its.back(), its.front() + 6) << its.front() << " -> " << its.back();
}

TEST(Amg, BitIdenticalForAnyThreadCount) {
  const auto s = testing::grid_system(150, 0.5);
  auto run = [&](int threads) {
    tbb::task_arena arena(threads);
    std::vector<double> x(s.b.size(), 0.0);
    KrylovReport rep;
    arena.execute([&] {
      AmgOptions o;
      o.smoother_block = 512;
      Amg amg(s.a, o, nullptr);
      rep = bicgstab_pairs(s.a, s.b.data(), x.data(), 1e-10, 100, 60, &amg);
    });
    return std::pair{x, rep.history};
  };
  const auto a = run(1), b = run(2), c = run(tbb::this_task_arena::max_concurrency());
  EXPECT_EQ(a.first, b.first);
  EXPECT_EQ(a.first, c.first);
  EXPECT_EQ(a.second, b.second);
}

// ||column sums - row sums||_2 of diag(y) a.
double imbalance(const SparseRowMatrix& a, const std::vector<double>& y) {
  std::vector<double> d(static_cast<std::size_t>(a.rows()), 0.0);
  for (std::int64_t i = 0; i < a.rows(); ++i)
    for (int q = a.outerIndexPtr()[i]; q < a.outerIndexPtr()[i + 1]; ++q) {
      const double v = y[static_cast<std::size_t>(i)] * a.valuePtr()[q];
      d[static_cast<std::size_t>(i)] += v;                     // row sum
      d[static_cast<std::size_t>(a.innerIndexPtr()[q])] -= v;  // column sum
    }
  double s = 0.0;
  for (double v : d) s += v * v;
  return std::sqrt(s);
}

// The aggregation by its definition (amg.hpp), serially, each entry's a_ji by search: the
// reference for the kernel's shortcuts (each pair looked up once, the transpose's
// positions on long rows, the marks read in place).
std::vector<int> aggregate_by_definition(const SparseRowMatrix& a, double theta) {
  const std::int64_t n = a.rows();
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  std::vector<double> d(static_cast<std::size_t>(n), 0.0);
  for (std::int64_t i = 0; i < n; ++i) d[static_cast<std::size_t>(i)] = std::abs(amg_kernels::entry(a, i, i));
  std::vector<std::vector<int>> strong(static_cast<std::size_t>(n));
  for (std::int64_t i = 0; i < n; ++i)
    for (int q = ap[i]; q < ap[i + 1]; ++q) {
      const int j = ac[q];
      if (j != i && !(std::abs(a.valuePtr()[q] * amg_kernels::entry(a, j, i)) <
                      theta * theta * d[static_cast<std::size_t>(i)] * d[static_cast<std::size_t>(j)]))
        strong[static_cast<std::size_t>(i)].push_back(j);
    }
  std::vector<int> agg(static_cast<std::size_t>(n), -1);
  int count = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    const auto& s = strong[static_cast<std::size_t>(i)];
    if (agg[static_cast<std::size_t>(i)] >= 0 ||
        !std::all_of(s.begin(), s.end(), [&](int j) { return agg[static_cast<std::size_t>(j)] < 0; }))
      continue;
    agg[static_cast<std::size_t>(i)] = count;
    for (int j : s) agg[static_cast<std::size_t>(j)] = count;
    ++count;
  }
  const std::vector<int> phase1 = agg;
  for (std::int64_t i = 0; i < n; ++i) {
    if (phase1[static_cast<std::size_t>(i)] >= 0) continue;
    double best = -1.0;
    for (int j : strong[static_cast<std::size_t>(i)]) {
      const double v = std::abs(amg_kernels::entry(a, i, j));
      if (phase1[static_cast<std::size_t>(j)] >= 0 && v > best) {
        best = v;
        agg[static_cast<std::size_t>(i)] = phase1[static_cast<std::size_t>(j)];
      }
    }
  }
  for (std::int64_t i = 0; i < n; ++i) {
    if (agg[static_cast<std::size_t>(i)] >= 0) continue;
    agg[static_cast<std::size_t>(i)] = count;
    for (int j : strong[static_cast<std::size_t>(i)])
      if (agg[static_cast<std::size_t>(j)] < 0) agg[static_cast<std::size_t>(j)] = count;
    ++count;
  }
  return agg;
}

// m with the entries (i, j), i != j, for which drop(i, j) holds removed.
SparseRowMatrix without(const SparseRowMatrix& m, const std::function<bool(int, int)>& drop) {
  std::vector<Eigen::Triplet<double>> t;
  for (std::int64_t i = 0; i < m.rows(); ++i)
    for (int q = m.outerIndexPtr()[i]; q < m.outerIndexPtr()[i + 1]; ++q) {
      const int j = m.innerIndexPtr()[q];
      if (j == i || !drop(static_cast<int>(i), j)) t.emplace_back(static_cast<int>(i), j, m.valuePtr()[q]);
    }
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> e(m.rows(), m.cols());
  e.setFromTriplets(t.begin(), t.end());
  return from_eigen(e);
}

TEST(Amg, AggregatesAreThoseOfTheirDefinition) {
  const auto s = testing::grid_system(120, 0.5, 5);  // 1.4e4 rows of 5 entries
  // A Galerkin level of it: rows of 20-30 entries (the transpose's positions).
  LargeVector<int> agg0;
  const std::int64_t nc = aggregate(s.a, 0.08, agg0);
  const SparseRowMatrix p = amg_kernels::smoothed_prolongator(s.a, agg0, nc, 2.0 / 3.0);
  const SparseRowMatrix coarse = amg_kernels::galerkin(transpose(p), s.a, p);
  ASSERT_GT(coarse.nonZeros(), 8 * coarse.rows());
  // Patterns that are not structurally symmetric: every seventh row loses its entries
  // right of the diagonal (the search path).
  auto one_sided = [](int i, int j) { return i % 7 == 3 && j > i; };
  const SparseRowMatrix fine_cut = without(s.a, one_sided), coarse_cut = without(coarse, one_sided);
  struct Case {
    const char* name;
    const SparseRowMatrix* a;
    double theta;
  };
  for (const Case& c : {Case{"fine", &s.a, 0.08}, Case{"galerkin", &coarse, 0.04},
                        Case{"fine, one-sided rows", &fine_cut, 0.08},
                        Case{"galerkin, one-sided rows", &coarse_cut, 0.04},
                        Case{"galerkin, all strong", &coarse, 0.0}}) {
    SCOPED_TRACE(c.name);
    LargeVector<int> agg;
    const std::int64_t count = aggregate(*c.a, c.theta, agg);
    const std::vector<int> want = aggregate_by_definition(*c.a, c.theta);
    ASSERT_EQ(agg.size(), want.size());
    EXPECT_TRUE(std::equal(agg.begin(), agg.end(), want.begin()));
    EXPECT_EQ(count, *std::max_element(want.begin(), want.end()) + 1);
    EXPECT_LT(count, c.a->rows());
  }
}

TEST(Amg, TheSmoothedProlongatorIsOneJacobiStepOnP0) {
  const auto s = testing::grid_system(80, 0.5, 2);
  LargeVector<int> agg;
  const std::int64_t nc = aggregate(s.a, 0.08, agg);
  // A row without its diagonal whose neighbours lie in other aggregates: no entry of its
  // own aggregate (and with omega = 0 no entry at all).
  const int lonely = 1234;
  const SparseRowMatrix a = without(s.a, [&](int i, int j) {
    return i == lonely && agg[static_cast<std::size_t>(j)] == agg[static_cast<std::size_t>(i)];
  });
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> ae = [&] {
    Eigen::SparseMatrix<double, Eigen::RowMajor, int> e(a.rows(), a.cols());
    std::vector<Eigen::Triplet<double>> t;
    for (std::int64_t i = 0; i < a.rows(); ++i)
      for (int q = a.outerIndexPtr()[i]; q < a.outerIndexPtr()[i + 1]; ++q)
        if (a.innerIndexPtr()[q] != i || i != lonely) t.emplace_back(static_cast<int>(i), a.innerIndexPtr()[q], a.valuePtr()[q]);
    e.setFromTriplets(t.begin(), t.end());
    return e;
  }();
  const SparseRowMatrix a_lonely = from_eigen(ae);
  for (const double omega : {0.0, 2.0 / 3.0}) {
    SCOPED_TRACE(omega);
    const SparseRowMatrix p = amg_kernels::smoothed_prolongator(a_lonely, agg, nc, omega);
    ASSERT_EQ(p.rows(), a_lonely.rows());
    ASSERT_EQ(p.cols(), nc);
    for (std::int64_t i = 0; i < p.rows(); ++i) {
      // Row i of (I - omega D^-1 A) P0, its exact zeros left out, columns in order.
      std::map<int, double> want;
      const double d = amg_kernels::entry(a_lonely, i, i);
      const double f = omega / (d != 0.0 ? d : 1.0);
      const int own = agg[static_cast<std::size_t>(i)];
      for (int q = a_lonely.outerIndexPtr()[i]; q < a_lonely.outerIndexPtr()[i + 1]; ++q) {
        const int g = agg[static_cast<std::size_t>(a_lonely.innerIndexPtr()[q])];
        want.try_emplace(g, g == own ? 1.0 : 0.0).first->second -= f * a_lonely.valuePtr()[q];
      }
      std::erase_if(want, [](const auto& e) { return e.second == 0.0; });
      const int b = p.outerIndexPtr()[i], e = p.outerIndexPtr()[i + 1];
      ASSERT_EQ(e - b, static_cast<int>(want.size())) << "row " << i;
      int x = b;
      for (const auto& [col, v] : want) {
        EXPECT_EQ(p.innerIndexPtr()[x], col) << "row " << i;
        EXPECT_EQ(p.valuePtr()[x], v) << "row " << i;
        ++x;
      }
      if (omega == 0.0) {
        EXPECT_EQ(e - b, i == lonely ? 0 : 1) << "row " << i;
      }
    }
  }
}

TEST(Amg, ColumnBalanceLeavesASymmetricMatrixAlone) {
  // alpha 0: every weight 1/2 per curve, the scaled rows 4, -1, -1, -1, -1: symmetric.
  const auto s = testing::grid_system(40, 0.0);
  const std::vector<double> y = column_balance(s.a);
  ASSERT_EQ(static_cast<std::int64_t>(y.size()), s.a.rows());
  for (double v : y) EXPECT_NEAR(v, 1.0, 1e-12);
}

TEST(Amg, ColumnBalanceBringsColumnSumsToRowSums) {
  for (double alpha : {0.5, 1.0, 2.0}) {
    SCOPED_TRACE(alpha);
    const auto s = testing::grid_system(60, alpha, 3);
    const std::vector<double> ones(static_cast<std::size_t>(s.a.rows()), 1.0);
    const std::vector<double> y = column_balance(s.a);
    const double before = imbalance(s.a, ones), after = imbalance(s.a, y);
    EXPECT_GT(before, 0.0);
    EXPECT_LT(after, 0.5 * before) << before << " -> " << after;
    for (double v : y) {
      EXPECT_GE(v, 0.125);
      EXPECT_LE(v, 8.0);
    }
    // scale_rows applies the factors row by row.
    SparseRowMatrix b = s.a;
    scale_rows(b, y);
    EXPECT_NEAR(imbalance(b, ones), after, 1e-12 * before);
  }
}

TEST(Amg, ColumnBalanceIsTheSameForAnyThreadCount) {
  const auto s = testing::grid_system(150, 1.0);  // 2.2e4 rows: several blocks
  auto run = [&](int threads) {
    tbb::task_arena arena(threads);
    std::vector<double> y;
    arena.execute([&] { y = column_balance(s.a); });
    return y;
  };
  EXPECT_EQ(run(1), run(2));
  EXPECT_EQ(run(1), run(tbb::this_task_arena::max_concurrency()));
}

TEST(Amg, StationaryVCyclesConvergeToo) {
  const auto s = testing::grid_system(80, 1.0);
  Amg amg(s.a, {}, nullptr);
  std::vector<double> x(s.b.size(), 0.0);
  const auto rep = vcycles_pairs(s.a, s.b.data(), x.data(), 1e-9, 300, 60, amg);
  EXPECT_TRUE(rep.converged);
  for (std::size_t k = 1; k < rep.history.size(); ++k)
    EXPECT_LT(rep.history[k], rep.history[k - 1]);
}

TEST(Amg, GcrReusesItsWorkspaceAndAgreesWithoutIt) {
  const auto s = testing::grid_system(90, 0.5);
  AmgOptions o;
  o.cycle = 2;  // K-cycle: GCR is its outer method
  Amg amg(s.a, o, nullptr);
  std::vector<double> fresh(s.b.size(), 0.0);
  const auto ref = gcr_pairs(s.a, s.b.data(), fresh.data(), 1e-10, 200, 60, amg, kGcrKeep);
  ASSERT_TRUE(ref.converged) << ref.status;
  GcrWorkspace ws;
  std::vector<const double*> first;
  for (int solve = 0; solve < 2; ++solve) {
    std::vector<double> x(s.b.size(), 0.0);
    const auto rep =
        gcr_pairs(s.a, s.b.data(), x.data(), 1e-10, 200, 60, amg, kGcrKeep, {}, nullptr, &ws);
    EXPECT_EQ(x, fresh);  // leftovers of the last solve change nothing
    EXPECT_EQ(rep.history, ref.history);
    std::vector<const double*> now{ws.r.data()};
    for (const auto& p : ws.c) now.push_back(p.data());
    for (const auto& p : ws.v) now.push_back(p.data());
    if (solve == 0)
      first = now;
    else
      EXPECT_EQ(now, first);  // the second solve allocated nothing
  }
  ASSERT_EQ(ws.c.size(), static_cast<std::size_t>(kGcrKeep));
}

TEST(Amg, NonConvergenceIsAStatus) {
  const auto s = testing::grid_system(80, 0.5);
  std::vector<double> x(s.b.size(), 0.0);
  const auto rep = bicgstab_pairs(s.a, s.b.data(), x.data(), 1e-14, 3, 60, nullptr);
  EXPECT_FALSE(rep.converged);
  EXPECT_EQ(rep.status, "max_iterations");  // the kernel's name; SolveReport has the value
  EXPECT_EQ(rep.iterations, 3);
}

}  // namespace
}  // namespace isoparam::detail
