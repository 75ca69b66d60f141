// The Krylov methods around the multigrid (amg.hpp): BiCGSTAB and flexible GCR on both
// columns at once, and the stationary cycle iteration; every reduction is a fixed-block
// sum, so the iterates are the same bits for any thread count.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <stdexcept>
#include <string>
#include <type_traits>

#include "amg.hpp"
#include "amg_kernels.hpp"
#include "isoparam/detail/timing.hpp"

namespace isoparam::detail {
using namespace amg_kernels;

// ---------------------------------------------------------------------------------------
// Shared by the Krylov methods and the stationary iteration.
namespace {

// ||W b||^2 of both columns (W = diag(1 / d)): norms2_pairs's sums, of an array or of a
// ScaledPairs (the same products, so the same bits as on the array of its values).
template <class B>
std::array<double, 2> norms2_of(const B& b, std::int64_t n, const double* d) {
  if constexpr (std::is_pointer_v<B>) {
    return norms2_pairs(b, n, d);
  } else {
    return block_sums(n, [&](std::int64_t i) {
      const double w = d ? 1.0 / d[i] : 1.0;
      const double u = d ? w * b[2 * i] : b[2 * i];
      const double v = d ? w * b[2 * i + 1] : b[2 * i + 1];
      return std::array<double, 2>{u * u, v * v};
    });
  }
}

// r = b - A x: residual_pairs, of an array or of a ScaledPairs (the same loop).
template <class B>
void residual_of(const SparseRowMatrix& a, const B& b, const double* x, double* r) {
  if constexpr (std::is_pointer_v<B>) {
    residual_pairs(a, b, x, r);
  } else {
    residual_rows(a, b, x, r);
  }
}

// ||W b||_F; for a zero right side x = 0 is the solution and rep says converged.
template <class B>
double rhs_norm(const B& b, double* x, std::int64_t n, const double* measure, KrylovReport& rep) {
  const auto bn = norms2_of(b, n, measure);
  const double bnorm = std::sqrt(bn[0] + bn[1]);
  if (bnorm == 0.0) {
    std::fill(x, x + 2 * n, 0.0);
    rep.converged = true;
    rep.status = "converged";
  }
  return bnorm;
}

// The checks at the top of an iteration: the caps and the caller's progress callback;
// sets rep.status for the time cap and cancellation (max_iterations is preset).
bool should_stop(KrylovReport& rep, Clock::time_point t0, std::int64_t max_iterations,
                 double max_seconds, const std::function<bool(std::int64_t, double)>& progress,
                 double rel) {
  if (rep.iterations >= max_iterations) return true;
  if (seconds_since(t0) > max_seconds) {
    rep.status = "max_seconds";
    return true;
  }
  if (progress && !progress(rep.iterations, rel)) {
    rep.status = "cancelled";
    return true;
  }
  return false;
}

// A block of fused_block_sums's rows (kSumBlock pairs, 256 KiB: in cache), one per thread:
// where BiCGSTAB's t = A z lives while its block is summed and used.
double* block_scratch() {
  thread_local std::vector<double> buf;
  if (buf.size() != static_cast<std::size_t>(2 * kSumBlock))
    buf.resize(static_cast<std::size_t>(2 * kSumBlock));
  return buf.data();
}

// (w_i x_2i)^2 and (w_i x_2i+1)^2 with w_i = 1.0 / d_i (d null: 1), terms of ||W x||^2 for
// fused_block_sums, the sums norms2_pairs makes on its own pass: the weights of one block
// made by its `pre` step in this thread's buffer (a pass of divisions the compiler
// vectorizes), read by its terms: the bits of an array of 1 / d, without it (the
// multigrid's 8 B per unknown). A division in each term measured about +1 % of cpu_solve_s
// at 1.1e5 (example1_240, one thread, noisy); this way the solve's CPU was within noise of
// the array's at 1.1e5 and 1.1e6 (2026-12-24, docs/benchmarks.md).
struct BlockWeights {
  const double* w = nullptr;  // null: no measure
  std::int64_t i0 = 0;
  void make(const double* d, std::int64_t b, std::int64_t e) {
    w = nullptr;
    if (!d) return;
    thread_local std::vector<double> buf;
    if (buf.size() != static_cast<std::size_t>(kSumBlock))
      buf.resize(static_cast<std::size_t>(kSumBlock));
    double* out = buf.data();
    for (std::int64_t i = b; i < e; ++i) out[i - b] = 1.0 / d[i];
    w = out;
    i0 = b;
  }
  std::array<double, 2> squares(const double* x, std::int64_t i) const {
    const double s = w ? w[i - i0] : 1.0;
    const double u = s * x[2 * i], v = s * x[2 * i + 1];
    return {u * u, v * v};
  }
};

}  // namespace

namespace {
// BiCGSTAB on b, an array or a ScaledPairs (bicgstab_pairs's two forms).
template <class B>
KrylovReport bicgstab_on(const SparseRowMatrix& a, const B& b, double* x, double tol,
                         std::int64_t max_iterations, double max_seconds, const Amg* precond,
                         const std::function<bool(std::int64_t, double)>& progress,
                         const double* measure, KrylovWorkspace* workspace) {
  const auto t0 = Clock::now();
  const std::int64_t n = a.rows();
  const auto sz = static_cast<std::size_t>(2 * n);
  KrylovWorkspace local;
  KrylovWorkspace& ws = workspace ? *workspace : local;
  // Every vector is written before it is read (r by the residual, p and v zeroed, y by the
  // preconditioner).
  for (auto* vec : {&ws.r, &ws.p, &ws.v, &ws.y})
    if (vec->size() != sz) vec->resize(sz);
  // s = r - alpha v is kept in r (r is not read again before r = s - omega t), and z = M s
  // in y: x takes its alpha y in the pass that forms s, so y is free when z is made (one
  // pair vector less: 16 B per unknown). t = A z has no vector: each block of it is made
  // in a block of cache where t . s and t . t are summed, and made again (the same bits)
  // where r = s - omega t reads it: one more SpMV per iteration for 16 B per unknown less.
  // With the shadow below, four in all.
  RawPairs &r = ws.r, &p = ws.p, &v = ws.v, &y = ws.y;
  RawPairs& z = ws.y;
  // Fills and copies row-parallel (they first touch fresh pages).
  auto fill_zero = [&](RawPairs& q) {
    double* d = q.data();
    parallel_rows(
        n, [&](std::int64_t r0, std::int64_t r1) { std::fill(d + 2 * r0, d + 2 * r1, 0.0); });
  };
  auto copy = [&](const RawPairs& from, RawPairs& to) {
    const double* f = from.data();
    double* d = to.data();
    parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
      std::copy(f + 2 * r0, f + 2 * r1, d + 2 * r0);
    });
  };
  // The hierarchy's hook (the caller's cancellation check) between the vector passes: at
  // 1.1e6 unknowns the passes before the first cycle took 0.26 s of wall time (first touch
  // of the vectors) and one iteration's passes outside the cycles 0.1 s, on the loaded VM.
  auto work = [&] {
    if (precond) precond->work();
  };
  work();
  fill_zero(p);  // the recurrences start from p = v = 0
  work();
  fill_zero(v);
  work();
  KrylovReport rep;
  const double bnorm = rhs_norm(b, x, n, measure, rep);
  if (bnorm == 0.0) return rep;
  work();
  residual_of(a, b, x, r.data());
  // The shadow residual: b itself, not r0 = b - A x0 (any vector not orthogonal to r0 will
  // do; from x0 = 0 they are the same bits), so it has no vector of its own (16 B per
  // unknown) until a restart makes it the residual of then (rh: null while it is b).
  const double* rh = nullptr;
  if constexpr (std::is_pointer_v<B>) rh = b;
  auto shadow = [&](std::int64_t k) { return rh ? rh[k] : b[k]; };
  auto shadow_dots = [&](const RawPairs& q) {
    const double* qp = q.data();
    return block_sums(n, [&](std::int64_t i) {
      return std::array<double, 2>{shadow(2 * i) * qp[2 * i], shadow(2 * i + 1) * qp[2 * i + 1]};
    });
  };
  auto set_shadow = [&] {
    if (ws.rhat.size() != sz) ws.rhat.resize(sz);
    copy(r, ws.rhat);
    rh = ws.rhat.data();
  };
  RawPairs().swap(ws.rhat);  // a previous solve's restart shadow
  std::array<double, 2> rho{1.0, 1.0}, alpha{1.0, 1.0}, omega{1.0, 1.0};
  auto relres = [&](const RawPairs& rr) {
    const auto q = norms2_pairs(rr.data(), n, measure);
    return std::sqrt(q[0] + q[1]) / bnorm;
  };
  double rel = relres(r);
  rep.history.push_back(rel);
  auto apply_m = [&](const RawPairs& in, RawPairs& out) {
    if (precond)
      precond->apply(in.data(), out.data());
    else
      copy(in, out);
  };
  work();
  // rhat . r for the next iteration, computed with the update of r (fused_block_sums).
  std::array<double, 2> rho_next = shadow_dots(r);
  rep.status = "max_iterations";
  while (rel > tol) {
    if (should_stop(rep, t0, max_iterations, max_seconds, progress, rel)) break;
    const auto rho_new = rho_next;
    std::array<double, 2> beta{};
    bool restart = false;
    for (int c = 0; c < 2; ++c) {
      if (rho_new[c] == 0.0 || rho[c] == 0.0 || omega[c] == 0.0) {
        beta[c] = 0.0;
        restart |= rho_new[c] == 0.0;
      } else {
        beta[c] = (rho_new[c] / rho[c]) * (alpha[c] / omega[c]);
      }
    }
    if (restart) {  // Lost bi-orthogonality: restart with the current residual as shadow.
      set_shadow();
      fill_zero(p);
      fill_zero(v);
      rho = {1.0, 1.0};
      alpha = {1.0, 1.0};
      omega = {1.0, 1.0};
      rho_next = shadow_dots(r);
      if (rho_next[0] + rho_next[1] == 0.0) {
        rep.status = "breakdown";
        break;
      }
      continue;
    }
    {
      double* pp = p.data();
      const double* rp = r.data();
      const double* vp = v.data();
      const std::array<double, 2> bo{beta[0] * omega[0], beta[1] * omega[1]};
      parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
        for (std::int64_t i = r0; i < r1; ++i) {
          pp[2 * i] = rp[2 * i] + beta[0] * pp[2 * i] - bo[0] * vp[2 * i];
          pp[2 * i + 1] = rp[2 * i + 1] + beta[1] * pp[2 * i + 1] - bo[1] * vp[2 * i + 1];
        }
      });
    }
    rho = rho_new;
    work();
    apply_m(p, y);
    double* vp = v.data();
    const auto rv = fused_block_sums<2>(
        n, [&](std::int64_t i0, std::int64_t i1) { spmv_rows(a, y.data(), vp, i0, i1); },
        [&](std::int64_t i) {
          return std::array<double, 2>{shadow(2 * i) * vp[2 * i], shadow(2 * i + 1) * vp[2 * i + 1]};
        });
    for (int c = 0; c < 2; ++c) alpha[c] = rv[c] != 0.0 ? rho[c] / rv[c] : 0.0;
    work();
    double* sp = r.data();  // s, in place of r
    const double* yp = y.data();
    // s = r - alpha v and x += alpha y, with ||W s||^2 in the same pass: where s is already
    // below the tolerance, x is the solution and the iteration stops half way (the second
    // cycle, the two SpMVs of t and the last pass saved; without the check BiCGSTAB's count
    // moves in steps of two cycles).
    thread_local BlockWeights bw;  // this thread's block (see BlockWeights)
    const auto sn = fused_block_sums<2>(
        n,
        [&](std::int64_t r0, std::int64_t r1) {
          for (std::int64_t i = r0; i < r1; ++i) {
            sp[2 * i] -= alpha[0] * vp[2 * i];
            sp[2 * i + 1] -= alpha[1] * vp[2 * i + 1];
            x[2 * i] += alpha[0] * yp[2 * i];
            x[2 * i + 1] += alpha[1] * yp[2 * i + 1];
          }
          bw.make(measure, r0, r1);
        },
        [&](std::int64_t i) { return bw.squares(sp, i); });
    if (const double srel = std::sqrt(sn[0] + sn[1]) / bnorm; srel <= tol) {
      ++rep.iterations;
      rep.history.push_back(srel);
      break;
    }
    work();
    apply_m(r, z);
    // t = A z, block by block in cache, with t . s and t . t (columns u, v) in the same pass
    // (tb: this thread's block of t, rows from t0 on).
    thread_local double* tb = nullptr;
    thread_local std::int64_t tb0 = 0;
    const auto tst = fused_block_sums<4>(
        n,
        [&](std::int64_t i0, std::int64_t i1) {
          tb = block_scratch();
          tb0 = i0;
          spmv_rows(a, z.data(), tb, i0, i1, i0);
        },
        [&](std::int64_t i) {
          const double tu = tb[2 * (i - tb0)], tv = tb[2 * (i - tb0) + 1];
          return std::array<double, 4>{tu * sp[2 * i], tv * sp[2 * i + 1], tu * tu, tv * tv};
        });
    for (int c = 0; c < 2; ++c) omega[c] = tst[2 + c] != 0.0 ? tst[c] / tst[2 + c] : 0.0;
    work();
    // x (its omega z) and r updated, with ||W r||^2 and rhat . r of the new r in the same pass.
    double* rp = r.data();
    const double* zp = z.data();
    const auto upd = fused_block_sums<4>(
        n,
        [&](std::int64_t i0, std::int64_t i1) {
          double* tq = block_scratch();
          spmv_rows(a, zp, tq, i0, i1, i0);  // t's block again
          for (std::int64_t i = i0; i < i1; ++i)
            for (int c = 0; c < 2; ++c) {
              const std::int64_t k = 2 * i + c;
              x[k] += omega[c] * zp[k];
              rp[k] = sp[k] - omega[c] * tq[2 * (i - i0) + c];  // rp == sp: in place
            }
          bw.make(measure, i0, i1);
        },
        [&](std::int64_t i) {
          const auto q = bw.squares(rp, i);
          return std::array<double, 4>{q[0], q[1], shadow(2 * i) * rp[2 * i],
                                       shadow(2 * i + 1) * rp[2 * i + 1]};
        });
    rho_next = {upd[2], upd[3]};
    ++rep.iterations;
    rel = std::sqrt(upd[0] + upd[1]) / bnorm;
    rep.history.push_back(rel);
  }
  // Report the true residual, not the recurrence's.
  residual_of(a, b, x, r.data());
  rep.relative_residual = relres(r);
  rep.converged = rep.relative_residual <= tol;
  if (rep.converged) rep.status = "converged";
  return rep;
}
}  // namespace

KrylovReport bicgstab_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                            std::int64_t max_iterations, double max_seconds, const Amg* precond,
                            const std::function<bool(std::int64_t, double)>& progress,
                            const double* measure, KrylovWorkspace* workspace) {
  return bicgstab_on(a, b, x, tol, max_iterations, max_seconds, precond, progress, measure,
                     workspace);
}

KrylovReport bicgstab_pairs(const SparseRowMatrix& a, const ScaledPairs& b, double* x, double tol,
                            std::int64_t max_iterations, double max_seconds, const Amg* precond,
                            const std::function<bool(std::int64_t, double)>& progress,
                            const double* measure, KrylovWorkspace* workspace) {
  return bicgstab_on(a, b, x, tol, max_iterations, max_seconds, precond, progress, measure,
                     workspace);
}

namespace {
// GCR on b, an array or a ScaledPairs (gcr_pairs's two forms). Each iteration: z = M r;
// w = A z with w . v_j for the kept directions j in the same pass (block by block);
// w -= sum beta_j v_j and z -= sum beta_j c_j with w . w and w . r in one pass (classical
// Gram-Schmidt: the kept v_j are orthogonal to each other, each having been made
// orthogonal to those before it in the window, so it equals the modified form in exact
// arithmetic; with two kept directions, one previous, the two are the same); then x, r and
// ||W r||^2 in one pass. Three passes over the vectors besides the cycle and the SpMV
// (there were seven, each dot its own pass).
template <class B>
KrylovReport gcr_on(const SparseRowMatrix& a, const B& b, double* x, double tol,
                    std::int64_t max_iterations, double max_seconds, const Amg& precond, int keep,
                    const std::function<bool(std::int64_t, double)>& progress,
                    const double* measure, GcrWorkspace* workspace) {
  const auto t0 = Clock::now();
  const std::int64_t n = a.rows();
  const auto sz = static_cast<std::size_t>(2 * n);
  if (keep < 1 || keep > kGcrMaxKeep)
    throw std::invalid_argument("gcr: keep must be in 1.." + std::to_string(kGcrMaxKeep));
  const auto m = static_cast<std::size_t>(keep);
  GcrWorkspace local;
  GcrWorkspace& ws = workspace ? *workspace : local;
  // Sized, not written: z by the cycle, w by the SpMV, r by the residual, each before it is
  // read (their pages first touched by those parallel passes).
  for (auto* set : {&ws.c, &ws.v}) {
    if (set->size() != m) set->resize(m);
    for (RawPairs& q : *set)
      if (q.size() != sz) q.resize(sz);
  }
  if (ws.r.size() != sz) ws.r.resize(sz);
  std::vector<RawPairs>& c = ws.c;
  std::vector<RawPairs>& v = ws.v;
  double* r = ws.r.data();
  std::vector<std::array<double, 2>> vv(m);  // v_j . v_j per column
  KrylovReport rep;
  const double bnorm = rhs_norm(b, x, n, measure, rep);
  if (bnorm == 0.0) return rep;
  residual_of(a, b, x, r);
  auto relres = [&] {
    const auto q = norms2_pairs(r, n, measure);
    return std::sqrt(q[0] + q[1]) / bnorm;
  };
  double rel = relres();
  rep.history.push_back(rel);
  rep.status = "max_iterations";
  std::size_t k = 0;  // directions made so far (the last min(k, m) are kept)
  constexpr std::size_t kDots = 2 * (kGcrMaxKeep - 1);
  while (rel > tol) {
    if (should_stop(rep, t0, max_iterations, max_seconds, progress, rel)) break;
    const std::size_t slot = k % m;
    double* z = c[slot].data();
    double* w = v[slot].data();
    // The kept previous directions, oldest first.
    const std::size_t nprev = std::min(k, m - 1);
    std::array<const double*, kGcrMaxKeep - 1> vj{}, cj{};
    std::array<std::size_t, kGcrMaxKeep - 1> sj{};
    for (std::size_t j = 0; j < nprev; ++j) {
      sj[j] = (k - nprev + j) % m;
      vj[j] = v[sj[j]].data();
      cj[j] = c[sj[j]].data();
    }
    precond.apply(r, z);
    const auto wv = fused_block_sums<kDots>(
        n, [&](std::int64_t i0, std::int64_t i1) { spmv_rows(a, z, w, i0, i1); },
        [&](std::int64_t i) {
          std::array<double, kDots> t{};
          for (std::size_t j = 0; j < nprev; ++j) {
            t[2 * j] = w[2 * i] * vj[j][2 * i];
            t[2 * j + 1] = w[2 * i + 1] * vj[j][2 * i + 1];
          }
          return t;
        });
    std::array<std::array<double, 2>, kGcrMaxKeep - 1> beta{};
    for (std::size_t j = 0; j < nprev; ++j)
      for (std::size_t q = 0; q < 2; ++q)
        beta[j][q] = vv[sj[j]][q] > 0.0 ? wv[2 * j + q] / vv[sj[j]][q] : 0.0;
    const auto ww = fused_block_sums<4>(
        n,
        [&](std::int64_t i0, std::int64_t i1) {
          for (std::size_t j = 0; j < nprev; ++j)
            for (std::int64_t e = 2 * i0; e < 2 * i1; ++e) {
              w[e] -= beta[j][e & 1] * vj[j][e];
              z[e] -= beta[j][e & 1] * cj[j][e];
            }
        },
        [&](std::int64_t i) {
          return std::array<double, 4>{w[2 * i] * w[2 * i], w[2 * i + 1] * w[2 * i + 1],
                                       w[2 * i] * r[2 * i], w[2 * i + 1] * r[2 * i + 1]};
        });
    vv[slot] = {ww[0], ww[1]};
    std::array<double, 2> al{};
    for (std::size_t q = 0; q < 2; ++q) al[q] = ww[q] > 0.0 ? ww[2 + q] / ww[q] : 0.0;
    if (al[0] == 0.0 && al[1] == 0.0) {
      rep.status = "breakdown";
      break;
    }
    thread_local BlockWeights bw;  // this thread's block (see BlockWeights)
    const auto rr = fused_block_sums<2>(
        n,
        [&](std::int64_t i0, std::int64_t i1) {
          for (std::int64_t e = 2 * i0; e < 2 * i1; ++e) {
            x[e] += al[e & 1] * z[e];
            r[e] -= al[e & 1] * w[e];
          }
          bw.make(measure, i0, i1);
        },
        [&](std::int64_t i) { return bw.squares(r, i); });
    ++k;
    ++rep.iterations;
    rel = std::sqrt(rr[0] + rr[1]) / bnorm;
    rep.history.push_back(rel);
  }
  // Report the true residual, not the recurrence's.
  residual_of(a, b, x, r);
  rep.relative_residual = relres();
  rep.converged = rep.relative_residual <= tol;
  if (rep.converged) rep.status = "converged";
  return rep;
}
}  // namespace

KrylovReport gcr_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                       std::int64_t max_iterations, double max_seconds, const Amg& precond,
                       int keep, const std::function<bool(std::int64_t, double)>& progress,
                       const double* measure, GcrWorkspace* workspace) {
  return gcr_on(a, b, x, tol, max_iterations, max_seconds, precond, keep, progress, measure,
                workspace);
}

KrylovReport gcr_pairs(const SparseRowMatrix& a, const ScaledPairs& b, double* x, double tol,
                       std::int64_t max_iterations, double max_seconds, const Amg& precond,
                       int keep, const std::function<bool(std::int64_t, double)>& progress,
                       const double* measure, GcrWorkspace* workspace) {
  return gcr_on(a, b, x, tol, max_iterations, max_seconds, precond, keep, progress, measure,
                workspace);
}

KrylovReport vcycles_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                           std::int64_t max_iterations, double max_seconds, const Amg& amg,
                           const std::function<bool(std::int64_t, double)>& progress) {
  const auto t0 = Clock::now();
  const std::int64_t n = a.rows();
  const auto sz = static_cast<std::size_t>(2 * n);
  Pairs r(sz), e(sz);
  KrylovReport rep;
  const auto bn = norms2_pairs(b, n);
  const double bnorm = std::sqrt(bn[0] + bn[1]);
  rep.status = "max_iterations";
  for (;;) {
    residual_pairs(a, b, x, r.data());
    const auto q = norms2_pairs(r.data(), n);
    const double rel = bnorm > 0.0 ? std::sqrt(q[0] + q[1]) / bnorm : 0.0;
    rep.history.push_back(rel);
    rep.relative_residual = rel;
    if (rel <= tol) {
      rep.converged = true;
      rep.status = "converged";
      break;
    }
    if (should_stop(rep, t0, max_iterations, max_seconds, progress, rel)) break;
    amg.apply(r.data(), e.data());
    for (std::size_t i = 0; i < sz; ++i) x[i] += e[i];
    ++rep.iterations;
  }
  return rep;
}


}  // namespace isoparam::detail
