// The distributed solve of system (6) with hypre (hypre_solve.hpp).
#include "hypre_solve.hpp"

#include <HYPRE.h>
#include <HYPRE_krylov.h>
#include <HYPRE_parcsr_ls.h>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "isoparam/detail/timing.hpp"
#include "isoparam/error.hpp"

namespace isoparam::detail {

namespace {

// Collective: every rank calls it at the same point with its own hypre status, and all
// throw if one failed (a throw on that rank alone would leave the others waiting in hypre's
// next collective).
void check_hypre(MPI_Comm comm, HYPRE_Int err, const char* what) {
  const bool failed = err && !HYPRE_CheckError(err, HYPRE_ERROR_CONV);
  HYPRE_ClearAllErrors();
  collectively(comm, [&] {
    if (failed)
      throw std::runtime_error(std::string("flatten (distributed): hypre failed in ") + what +
                               " on rank " + std::to_string(comm_rank(comm)) +
                               " (error " + std::to_string(err) + ")");
  });
}

// hypre's objects of one solve, destroyed on every path out (an error agreed by
// check_hypre throws on every rank, so every rank destroys them).
struct HypreObjects {
  HYPRE_IJMatrix A = nullptr;
  HYPRE_IJVector b[2] = {nullptr, nullptr}, xv[2] = {nullptr, nullptr};
  HYPRE_Solver amg = nullptr, gmres = nullptr;
  HypreObjects() = default;
  HypreObjects(const HypreObjects&) = delete;
  HypreObjects& operator=(const HypreObjects&) = delete;
  ~HypreObjects() {
    if (gmres) HYPRE_ParCSRGMRESDestroy(gmres);
    if (amg) HYPRE_BoomerAMGDestroy(amg);
    for (int c = 0; c < 2; ++c) {
      if (b[c]) HYPRE_IJVectorDestroy(b[c]);
      if (xv[c]) HYPRE_IJVectorDestroy(xv[c]);
    }
    if (A) HYPRE_IJMatrixDestroy(A);
  }
};

// GMRES's preconditioner when the caller gave a hook: BoomerAMG, unless the ranks agree
// (one allreduce per call, next to GMRES's own reductions) that a hook asked to stop;
// from then on it returns zero, so the rest of the GMRES cycle is matrix products only.
struct AmgHook {
  HYPRE_Solver amg;
  CollectiveCancel* cancel;
  bool stopped = false;
  double fraction = 0.0;
};

HYPRE_Int amg_or_stop(HYPRE_Solver s, HYPRE_ParCSRMatrix A, HYPRE_ParVector b,
                      HYPRE_ParVector x) {
  AmgHook& h = *reinterpret_cast<AmgHook*>(s);
  if (!h.stopped) h.stopped = h.cancel->stop_agreed("solve", h.fraction);
  if (h.stopped) return HYPRE_ParVectorSetConstantValues(x, 0.0);
  return HYPRE_BoomerAMGSolve(h.amg, A, b, x);
}

HYPRE_Int amg_setup(HYPRE_Solver s, HYPRE_ParCSRMatrix A, HYPRE_ParVector b,
                    HYPRE_ParVector x) {
  return HYPRE_BoomerAMGSetup(reinterpret_cast<AmgHook*>(s)->amg, A, b, x);
}

}  // namespace

void check_hypre_rows(std::uint64_t rows) {
  if (rows > static_cast<std::uint64_t>(std::numeric_limits<HYPRE_BigInt>::max()))
    throw ResourceError("flatten (distributed): " + std::to_string(rows) +
                        " unknowns are more than this hypre's " +
                        std::to_string(sizeof(HYPRE_BigInt) * 8) + "-bit indices allow");
}

HypreSolve solve_with_hypre(MPI_Comm comm, std::uint64_t row0, std::size_t n,
                            const std::function<const SystemRow&(std::size_t)>& row,
                            double tolerance, int max_it, std::vector<Vec2>& x,
                            CollectiveCancel& cancel) {
  HypreSolve out;
  const auto lo = static_cast<HYPRE_BigInt>(row0);
  const auto hi = static_cast<HYPRE_BigInt>(row0 + n) - 1;  // lo - 1 when none
  HypreObjects h;
  HYPRE_IJMatrix& A = h.A;
  check_hypre(comm, HYPRE_IJMatrixCreate(comm, lo, hi, lo, hi, &A), "IJMatrixCreate");
  HYPRE_IJMatrixSetObjectType(A, HYPRE_PARCSR);
  std::vector<HYPRE_Int> sizes(n);
  std::vector<HYPRE_BigInt> row_ids(n), cols;
  std::vector<HYPRE_Real> vals;
  for (std::size_t r = 0; r < n; ++r) {
    sizes[r] = row(r).count;
    row_ids[r] = lo + static_cast<HYPRE_BigInt>(r);
    for (std::uint8_t k = 0; k < row(r).count; ++k) {
      cols.push_back(static_cast<HYPRE_BigInt>(row(r).columns[k]));
      vals.push_back(row(r).values[k]);
    }
  }
  HYPRE_IJMatrixSetRowSizes(A, sizes.data());
  HYPRE_IJMatrixInitialize(A);
  if (!n == 0)
    HYPRE_IJMatrixSetValues(A, static_cast<HYPRE_Int>(n), sizes.data(), row_ids.data(),
                            cols.data(), vals.data());
  check_hypre(comm, HYPRE_IJMatrixAssemble(A), "IJMatrixAssemble");
  HYPRE_ParCSRMatrix pa;
  HYPRE_IJMatrixGetObject(A, reinterpret_cast<void**>(&pa));
  auto make_vec = [&](int c, bool initial) {
    HYPRE_IJVector vec;
    HYPRE_IJVectorCreate(comm, lo, hi, &vec);
    HYPRE_IJVectorSetObjectType(vec, HYPRE_PARCSR);
    HYPRE_IJVectorInitialize(vec);
    std::vector<HYPRE_Real> val(n);
    for (std::size_t r = 0; r < n; ++r)
      val[r] = initial ? x[r][static_cast<std::size_t>(c)] : row(r).rhs[static_cast<std::size_t>(c)];
    if (!n == 0)
      HYPRE_IJVectorSetValues(vec, static_cast<HYPRE_Int>(n), row_ids.data(), val.data());
    HYPRE_IJVectorAssemble(vec);
    return vec;
  };
  HYPRE_IJVector(&b)[2] = h.b;
  HYPRE_IJVector(&xv)[2] = h.xv;
  for (int c = 0; c < 2; ++c) {
    b[c] = make_vec(c, false);
    xv[c] = make_vec(c, true);
  }
  HYPRE_ParVector pb[2], px[2];
  for (int c = 0; c < 2; ++c) {
    HYPRE_IJVectorGetObject(b[c], reinterpret_cast<void**>(&pb[c]));
    HYPRE_IJVectorGetObject(xv[c], reinterpret_cast<void**>(&px[c]));
  }
  HYPRE_Solver& amg = h.amg;
  HYPRE_Solver& gmres = h.gmres;
  HYPRE_BoomerAMGCreate(&amg);
  HYPRE_BoomerAMGSetCoarsenType(amg, 10);  // HMIS
  HYPRE_BoomerAMGSetInterpType(amg, 6);    // extended+i
  HYPRE_BoomerAMGSetPMaxElmts(amg, 4);
  HYPRE_BoomerAMGSetAggNumLevels(amg, 1);
  HYPRE_BoomerAMGSetStrongThreshold(amg, 0.25);
  HYPRE_BoomerAMGSetRelaxType(amg, 6);
  HYPRE_BoomerAMGSetNumSweeps(amg, 1);
  HYPRE_BoomerAMGSetMaxIter(amg, 1);
  HYPRE_BoomerAMGSetTol(amg, 0.0);
  HYPRE_BoomerAMGSetPrintLevel(amg, 0);
  HYPRE_ParCSRGMRESCreate(comm, &gmres);
  HYPRE_ParCSRGMRESSetKDim(gmres, 30);
  HYPRE_ParCSRGMRESSetTol(gmres, tolerance);
  HYPRE_ParCSRGMRESSetMaxIter(gmres, max_it);
  HYPRE_ParCSRGMRESSetPrintLevel(gmres, 0);
  HYPRE_ParCSRGMRESSetLogging(gmres, 1);
  // With a hook, BoomerAMG is called through amg_or_stop (every rank agrees at every
  // preconditioner call whether to stop) and GMRES runs in calls of one restart cycle
  // (30 iterations, from the last x: the restart GMRES(30) makes anyway), so a stop ends
  // the solve within one cycle of cheap iterations.
  AmgHook hook{.amg = amg, .cancel = &cancel};
  if (cancel.active())
    HYPRE_ParCSRGMRESSetPrecond(gmres, amg_or_stop, amg_setup,
                                reinterpret_cast<HYPRE_Solver>(&hook));
  else
    HYPRE_ParCSRGMRESSetPrecond(gmres, HYPRE_BoomerAMGSolve, HYPRE_BoomerAMGSetup, amg);
  const Clock::time_point ts = Clock::now();
  check_hypre(comm, HYPRE_ParCSRGMRESSetup(gmres, pa, pb[0], px[0]), "GMRES setup");
  out.setup_seconds = seconds_since(ts);
  hook.stopped = cancel.stop_agreed("solver_setup", 1.0);
  const int cycle = cancel.active() ? 30 : max_it;
  for (int c = 0; c < 2 && !hook.stopped; ++c) {
    hook.fraction = 0.5 * c;
    int done = 0;
    for (;;) {
      const int run = std::min(cycle, max_it - done);
      HYPRE_ParCSRGMRESSetMaxIter(gmres, run);
      const HYPRE_Int err = HYPRE_ParCSRGMRESSolve(gmres, pa, pb[c], px[c]);
      if (hook.stopped) {  // the stopped cycle's x is not used
        HYPRE_ClearAllErrors();
        break;
      }
      check_hypre(comm, err, "GMRES solve");
      HYPRE_Int n_it = 0;
      HYPRE_Real rel = 0.0;
      HYPRE_ParCSRGMRESGetNumIterations(gmres, &n_it);
      HYPRE_ParCSRGMRESGetFinalRelativeResidualNorm(gmres, &rel);
      done += static_cast<int>(n_it);
      if (n_it < run || rel <= tolerance || done >= max_it) break;
    }
    out.iterations[c] = done;
    if (hook.stopped) break;
    std::vector<HYPRE_Real> val(n);
    if (!n == 0)
      HYPRE_IJVectorGetValues(xv[c], static_cast<HYPRE_Int>(n), row_ids.data(), val.data());
    for (std::size_t r = 0; r < n; ++r) x[r][static_cast<std::size_t>(c)] = val[r];
  }
  out.stopped = hook.stopped;
  return out;  // h destroys hypre's objects
}

}  // namespace isoparam::detail
