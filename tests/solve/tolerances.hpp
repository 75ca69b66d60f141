#pragma once
// Tolerances of the parameterization tests, in one place. Each says what it bounds and why
// it is that size.
namespace isoparam::testing::tol {

/// Theorem 1: |t (tridiagonal solve of (3)) - t (closed form (1))|, t in [0, 1], curves of up
/// to 200 points whose segment lengths span 100x. That is round-off times the conditioning
/// of (3): it is only weakly diagonally dominant, and at alpha = 2 its weights span 1e4, so
/// Thomas loses about four digits there (observed 5e-12 at alpha = 2, <= 1e-14 for
/// alpha <= 1).
inline constexpr double kTheorem1 = 2e-11;

/// Direct tridiagonal / periodic solves of (6)-like rows (diag 2, off-diagonals summing to
/// 1): relative error against the known solution. ||A^{-1}||_inf <= 1, so round-off only.
inline constexpr double kLineSolve = 1e-13;

/// Iterative solvers are run to this relative residual of (6) in the comparisons...
inline constexpr double kIterativeResidual = 1e-12;
/// ...and must then agree with the direct solution to this max uv distance. The error is at
/// most ||A^{-1}|| times the residual; ||A^{-1}|| of (6) grows like the number of unknowns
/// (a Laplacian-like operator), so 1e-12 in residual leaves ~1e-9 in uv on these sizes.
inline constexpr double kUvAgreement = 1e-8;

/// Direct solve of (6): relative residual reached (LU plus refinement).
inline constexpr double kDirectResidual = 1e-13;

}  // namespace isoparam::testing::tol
