#pragma once
// Tridiagonal solvers for the line sweeps and for the curve parameterization (Theorem 1).
//
// A system of size m reads, for row j,
//     lower[j] * x[j-1] + diag[j] * x[j] + upper[j] * x[j+1] = r[j],
// with lower[0] and upper[m-1] unused (open system) or the corner couplings x[m-1] in row 0
// and x[0] in row m-1 (periodic system).
//
// The systems met here are diagonally dominant M-matrices: along a line of (6) the row is
// 2 x_j - w-_j x_{j-1} - w+_j x_{j+1} with w- + w+ = 1 (strictly dominant), and the curve
// system (3) of Theorem 1 is weakly dominant and irreducible with Dirichlet ends. Thomas
// elimination without pivoting is stable for both: every pivot d_j stays >= the row's
// dominance margin, so the factors are bounded (|g_j| <= 1).
//
// The factorization depends on the matrix only, so it is computed once (factor_*) and reused
// for every right-hand side (solve_*): the sweeps revisit each line with the same matrix
// thousands of times. The kernels work on caller-owned spans so that the sweep can keep all
// lines' factors in a few flat arrays, allocated once.
//
// Periodic systems use Sherman-Morrison: A = T + u v^T with u = (gamma, 0..0, c_last),
// v = (1, 0..0, c_first / gamma), gamma = -diag[0], where c_first = A(0, m-1) and
// c_last = A(m-1, 0); T differs from A's tridiagonal part in its two corner diagonal
// entries (diag[0] - gamma and diag[m-1] - c_last c_first / gamma). With gamma = -diag[0],
// T stays diagonally dominant (its first pivot doubles), so the same Thomas kernel applies;
// z = T^{-1} u and the scalar 1 / (1 + v.z) are part of the stored factorization, and each
// solve is one Thomas solve, one dot product of two entries and one axpy.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace isoparam::detail {

/// Thomas factorization of an open tridiagonal system: fills inv_d (1 / pivot) and g
/// (upper / pivot). Returns false if a pivot is zero or not finite (singular or not
/// diagonally dominant); the matrices built by this project never hit that.
inline bool factor_tridiagonal(std::span<const double> lower, std::span<const double> diag,
                               std::span<const double> upper, std::span<double> inv_d,
                               std::span<double> g) {
  const std::size_t m = diag.size();
  double g_prev = 0.0;
  for (std::size_t j = 0; j < m; ++j) {
    const double d = diag[j] - (j > 0 ? lower[j] * g_prev : 0.0);
    if (!(std::isfinite(d) && d != 0.0)) return false;
    inv_d[j] = 1.0 / d;
    g[j] = j + 1 < m ? upper[j] * inv_d[j] : 0.0;
    g_prev = g[j];
  }
  return true;
}

/// Solves in place (x holds r on entry) with the factors of factor_tridiagonal.
/// `stride` and `components` let one call solve interleaved u, v right-hand sides
/// (x[j * stride + c] for c < components).
inline void solve_tridiagonal(std::span<const double> lower, std::span<const double> inv_d,
                              std::span<const double> g, double* x, std::size_t stride = 1,
                              std::size_t components = 1) {
  const std::size_t m = inv_d.size();
  if (m == 0) return;
  for (std::size_t c = 0; c < components; ++c) {
    double y_prev = x[c] * inv_d[0];
    x[c] = y_prev;
    for (std::size_t j = 1; j < m; ++j) {
      double& xj = x[j * stride + c];
      y_prev = (xj - lower[j] * y_prev) * inv_d[j];
      xj = y_prev;
    }
    for (std::size_t j = m - 1; j-- > 0;) x[j * stride + c] -= g[j] * x[(j + 1) * stride + c];
  }
}

/// Sherman-Morrison factorization of a periodic tridiagonal system of size m >= 3
/// (corner couplings lower[0] = A(0, m-1) and upper[m-1] = A(m-1, 0)). Fills inv_d, g,
/// z (= T^{-1} u) and returns through `sm_factor` 1 / (1 + v.z) and through `v_last`
/// v's last entry (lower[0] / gamma). Returns false on a zero or non-finite pivot.
inline bool factor_periodic(std::span<const double> lower, std::span<const double> diag,
                            std::span<const double> upper, std::span<double> inv_d,
                            std::span<double> g, std::span<double> z, double& sm_factor,
                            double& v_last) {
  const std::size_t m = diag.size();
  if (m < 3) return false;
  const double gamma = -diag[0];
  const double c_first = lower[0];     // A(0, m-1)
  const double c_last = upper[m - 1];  // A(m-1, 0)
  // T's diagonal is A's with its two corner entries patched; factor T directly.
  double g_prev = 0.0;
  for (std::size_t j = 0; j < m; ++j) {
    double dj = diag[j];
    if (j == 0) dj -= gamma;
    if (j == m - 1) dj -= c_last * c_first / gamma;
    const double d = dj - (j > 0 ? lower[j] * g_prev : 0.0);
    if (!(std::isfinite(d) && d != 0.0)) return false;
    inv_d[j] = 1.0 / d;
    g[j] = j + 1 < m ? upper[j] * inv_d[j] : 0.0;
    g_prev = g[j];
  }
  for (std::size_t j = 0; j < m; ++j) z[j] = 0.0;
  z[0] = gamma;
  z[m - 1] = c_last;
  solve_tridiagonal(lower, inv_d, g, z.data());
  v_last = c_first / gamma;
  const double denom = 1.0 + z[0] + v_last * z[m - 1];
  if (!(std::isfinite(denom) && denom != 0.0)) return false;
  sm_factor = 1.0 / denom;
  return true;
}

/// Solves a periodic system in place with the factors of factor_periodic.
inline void solve_periodic(std::span<const double> lower, std::span<const double> inv_d,
                           std::span<const double> g, std::span<const double> z,
                           double sm_factor, double v_last, double* x, std::size_t stride = 1,
                           std::size_t components = 1) {
  const std::size_t m = inv_d.size();
  solve_tridiagonal(lower, inv_d, g, x, stride, components);
  for (std::size_t c = 0; c < components; ++c) {
    const double s = (x[c] + v_last * x[(m - 1) * stride + c]) * sm_factor;
    for (std::size_t j = 0; j < m; ++j) x[j * stride + c] -= s * z[j];
  }
}

/// Owning wrappers, for callers that solve one system many times (curve parameterization,
/// tests). Constructors throw nothing: check ok().
class Tridiagonal {
 public:
  Tridiagonal(std::vector<double> lower, const std::vector<double>& diag,
              const std::vector<double>& upper)
      : lower_(std::move(lower)), inv_d_(diag.size()), g_(diag.size()) {
    ok_ = lower_.size() == diag.size() && upper.size() == diag.size() &&
          factor_tridiagonal(lower_, diag, upper, inv_d_, g_);
  }
  bool ok() const { return ok_; }
  std::size_t size() const { return inv_d_.size(); }
  void solve(std::span<double> x) const { solve_tridiagonal(lower_, inv_d_, g_, x.data()); }

 private:
  std::vector<double> lower_, inv_d_, g_;
  bool ok_ = false;
};

class PeriodicTridiagonal {
 public:
  PeriodicTridiagonal(std::vector<double> lower, const std::vector<double>& diag,
                      const std::vector<double>& upper)
      : lower_(std::move(lower)), inv_d_(diag.size()), g_(diag.size()), z_(diag.size()) {
    ok_ = lower_.size() == diag.size() && upper.size() == diag.size() &&
          factor_periodic(lower_, diag, upper, inv_d_, g_, z_, sm_, v_last_);
  }
  bool ok() const { return ok_; }
  std::size_t size() const { return inv_d_.size(); }
  void solve(std::span<double> x) const {
    solve_periodic(lower_, inv_d_, g_, z_, sm_, v_last_, x.data());
  }

 private:
  std::vector<double> lower_, inv_d_, g_, z_;
  double sm_ = 0.0, v_last_ = 0.0;
  bool ok_ = false;
};

}  // namespace isoparam::detail
