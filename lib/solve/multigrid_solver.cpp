// MultigridSolver (solver.hpp): system (6) handed to a Krylov method preconditioned by the
// aggregation multigrid of amg.hpp, the paper's line sweeps smoothing the finest level.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>

#include "isoparam/error.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/detail/timing.hpp"
#include "amg.hpp"
#include "scaled_system.hpp"

namespace isoparam {

namespace {
using detail::Clock;
using detail::seconds_since;

// The paper's red/black line sweep as the fine-level smoother: pre-smoothing runs the
// phases X-even .. Z-odd, post-smoothing the reverse order.
// The multigrid works on the row-scaled system S A x = S b (S = diag(symmetric_scale));
// a line sweep solves rows exactly, so it is the same on A x = b with b = S^-1 (S b): the
// sweep is built with S^-1 as its right-side scale and sweeps (6) itself, in place on the
// cycle's iterate (no rescaling or copy pass).
class LineSweepSmoother final : public detail::PairSmoother {
 public:
  // scale: S, whose 1 / S the sweep forms where it reads it.
  LineSweepSmoother(const ConvexSystem& sys, const FourStarNetwork& net,
                    std::span<const double> scale, const std::function<void()>& on_work,
                    bool single)
      : sweep_(sys, net, scale, on_work, single, /*smoother_scale_divides=*/true),
        n_(sys.unknowns()),
        on_work_(on_work) {}
  void pre(const double* b, double* x) const override { run(b, x, false); }
  void post(const double* b, double* x) const override { run(b, x, true); }
  std::string name() const override { return "line-sweep"; }
  const LineSweepSolver& sweep() const { return sweep_; }

 private:
  void run(const double* b, double* x, bool reverse) const {
    // Vec2 is two doubles: the interleaved pairs are the same bytes.
    static_assert(sizeof(Vec2) == 2 * sizeof(double));
    sweep_.smooth(std::span<const Vec2>(reinterpret_cast<const Vec2*>(b), n_),
                  std::span<Vec2>(reinterpret_cast<Vec2*>(x), n_), reverse, on_work_);
  }
  LineSweepSolver sweep_;
  std::size_t n_;
  std::function<void()> on_work_;  // the caller's hook, between the phases of a sweep
};

// f(r) for r in [0, n), rows in parallel (each row its own: the same for any thread count).
template <class F>
void rows_parallel(std::size_t n, F&& f) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16384), [&](const auto& range) {
    for (std::size_t r = range.begin(); r < range.end(); ++r) f(r);
  });
}

}  // namespace

namespace detail {
SparseRowMatrix scaled_copy(const ConvexSystem& system, const std::vector<double>& scale) {
  const std::size_t n = system.unknowns();
  SparseRowMatrix a(static_cast<std::int64_t>(n), static_cast<std::int64_t>(n));
  a.resizeNonZeros(static_cast<std::int64_t>(system.nonzeros()));
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8192), [&](const auto& range) {
    for (std::size_t r = range.begin(); r < range.end(); ++r) {
      a.outerIndexPtr()[r + 1] = static_cast<int>(system.row_offsets[r + 1]);
      for (std::uint64_t q = system.row_offsets[r]; q < system.row_offsets[r + 1]; ++q) {
        a.innerIndexPtr()[q] = static_cast<int>(system.columns[q]);
        a.valuePtr()[q] = system.values[q] * scale[r];
      }
    }
  });
  return a;
}
}  // namespace detail

struct MultigridSolver::Impl {
  const ConvexSystem* sys = nullptr;
  MultigridOptions options;
  // S A: (6) with row r times scale_[r] = f1 f2 (f1: symmetric_scale, f2: the column
  // balance's factor), as a view of (6)'s own columns and values (the factor applied where
  // a value is read; a scaled copy held (6) a second time, 64 B per unknown; the view's row
  // starts are 4). One factor of its own, not the system's symmetric_scale and the balance
  // (read as (v f1) f2 until 2026-12-24): the system's array may go with the sweeps' inputs
  // (after_fine_smoother), 8 B per unknown less at the solve's peak.
  detail::SparseRowMatrix a;
  // f1 f2 per row (huge pages, filled row-parallel). The stopping measure's weights and the
  // line sweeps' right-side scale are its 1.0 / s, formed where they are read (an array of
  // them was 8 B per unknown at the solve, flatten's peak: docs/benchmarks.md).
  detail::RawPairs scale_;
  // The right side as pairs, S b (written by solve()), for the nested start only: GCR and
  // BiCGSTAB read (6)'s rhs times the rows' scale where they read b (detail::ScaledPairs,
  // the same bits; 16 B per unknown).
  // GCR around the cycle: always for the K-cycle (keeping kGcrKeep directions), for V and W
  // when options.krylov asks for it (kGcrKeepLinear); else BiCGSTAB (the default).
  bool uses_gcr() const {
    return options.cycle == MultigridOptions::Cycle::K ||
           options.krylov == MultigridOptions::Krylov::Gcr;
  }
  int gcr_keep() const {
    return options.cycle == MultigridOptions::Cycle::K ? detail::kGcrKeep
                                                       : detail::kGcrKeepLinear;
  }
  detail::KrylovWorkspace krylov;  // BiCGSTAB's vectors
  detail::GcrWorkspace gcr;        // GCR's
  std::unique_ptr<detail::Amg> amg;
  std::uint64_t smoother_bytes = 0;
  double setup_seconds = 0.0;
  std::vector<std::pair<std::string, double>> phases;

  // Row r's scale, f1 f2: what multiplies row r of (6) and its right side.
  double scale(std::size_t r) const { return scale_[r]; }

  void build(const ConvexSystem& system, const FourStarNetwork* net) {
    const auto t0 = Clock::now();
    sys = &system;
    const std::size_t n = system.unknowns();
    if (system.nonzeros() >= static_cast<std::size_t>(std::numeric_limits<int>::max()) ||
        n >= static_cast<std::size_t>(std::numeric_limits<int>::max()))
      throw InvalidInput("multigrid: system too large for 32-bit indices (" + std::to_string(n) +
                         " unknowns); use ParamOptions::solver = SolverKind::Sweep");
    if (options.sweeps < 1 || options.sweeps > 16)
      throw InvalidInput("multigrid: sweeps must be in 1..16, got " +
                         std::to_string(options.sweeps));
    for (const int f : {options.fine_pre_sweeps, options.fine_post_sweeps})
      if (f < -1 || f > 16)
        throw InvalidInput("multigrid: the finest level's sweeps must be in 0..16 (or -1: "
                           "sweeps), got " + std::to_string(f));
    if (options.coarse_pre_sweeps < -1 || options.coarse_pre_sweeps > 16)
      throw InvalidInput("multigrid: the coarse levels' pre-smoothing steps must be in 0..16 "
                         "(or -1: none with W-cycles, sweeps otherwise), got " +
                         std::to_string(options.coarse_pre_sweeps));
    if (options.fine_pre_sweeps == 0 && options.fine_post_sweeps == 0)
      throw InvalidInput("multigrid: the finest level needs a pre- or a post-smoothing step");
    if (options.smoother == MultigridOptions::Smoother::LineSweep && net == nullptr)
      throw InvalidInput("multigrid: the line-sweep smoother needs the 4*-network; pass it "
                         "or choose the Gauss-Seidel smoother");
    const bool has_scale = system.symmetric_scale.size() == n;
    scale_.resize(n);
    rows_parallel(n, [&](std::size_t r) { scale_[r] = has_scale ? system.symmetric_scale[r] : 1.0; });
    for (std::size_t r = 0; r < n; ++r)
      if (!(std::isfinite(scale_[r]) && scale_[r] > 0.0))
        throw InvalidInput("multigrid: row scale " + std::to_string(scale_[r]) + " of unknown " +
                           std::to_string(r) + " is not a positive finite number");
    if (n == 0) {
      setup_seconds = seconds_since(t0);
      return;
    }
    {
      detail::LargeVector<int> ptr(n + 1);
      tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n + 1, 16384), [&](const auto& range) {
        for (std::size_t r = range.begin(); r < range.end(); ++r)
          ptr[r] = static_cast<int>(system.row_offsets[r]);
      });
      // (6)'s columns are uint32 below 2^31 (checked above): the same bits as int.
      a = detail::SparseRowMatrix::scaled_view(
          static_cast<std::int64_t>(n), std::move(ptr),
          reinterpret_cast<const int*>(system.columns.data()), system.values.data(),
          scale_.data(), nullptr);
    }
    double mark = 0.0;  // the end of the last phase recorded (seconds since t0)
    auto phase = [&](const char* name) {
      const double now = seconds_since(t0);
      phases.emplace_back(name, now - mark);
      mark = now;
      if (options.on_work) options.on_work();
    };
    phase("scaled_view");
    if (options.balance) {
      // The rows' factors for the column balance (see MultigridOptions::balance), folded
      // into the view's one factor; the stopping measure and the line sweeps' right side
      // follow the final scale.
      const std::vector<double> balance = detail::column_balance(a, options.on_work);
      rows_parallel(n, [&](std::size_t r) { scale_[r] *= balance[r]; });
    }
    phase("balance");
    // The line sweeps first, then the hook that frees what only they read (the network, the
    // system's neighbours, weights and vertex maps), then the hierarchy: its finest Galerkin
    // product A P, the setup's peak, then no longer shares the memory with them. On the 1e6
    // relief the process's RSS at that product was 491 MiB with the sweeps made after it,
    // against a solve's 504.
    std::shared_ptr<const detail::PairSmoother> fine;
    if (options.smoother == MultigridOptions::Smoother::LineSweep) {
      auto s = std::make_shared<LineSweepSmoother>(system, *net, scale_, options.on_work,
                                                   options.single_precision_sweeps);
      // Rows (24 B each in single precision, 40 in double; two per unknown), the periodic
      // pieces' Sherman-Morrison vectors, the pieces (no state array: the smoother works
      // in place).
      smoother_bytes = s->sweep().bytes();
      fine = std::move(s);
      phase("line_sweep");
    }
    if (options.after_fine_smoother) {
      options.after_fine_smoother();
      mark = seconds_since(t0);  // the hook's time is the caller's
    }
    std::function<std::shared_ptr<const detail::PairSmoother>()> make_fine;
    if (fine) make_fine = [&] { return fine; };
    detail::AmgOptions o;
    o.pre_sweeps = o.post_sweeps = options.sweeps;
    if (options.coarse_pre_sweeps >= 0)
      o.pre_sweeps = options.coarse_pre_sweeps;
    else if (options.cycle == MultigridOptions::Cycle::W &&
             options.krylov == MultigridOptions::Krylov::Bicgstab)
      o.pre_sweeps = 0;
    o.fine_pre_sweeps = options.fine_pre_sweeps;
    o.fine_post_sweeps = options.fine_post_sweeps;
    o.strength = options.strength;
    o.on_work = options.on_work;
    o.cycle = options.cycle == MultigridOptions::Cycle::V   ? 0
              : options.cycle == MultigridOptions::Cycle::W ? 1
                                                            : 2;
    const double hierarchy_start = mark;
    try {
      amg = std::make_unique<detail::Amg>(a, o, make_fine);
    } catch (const Cancelled&) {  // the caller's hook (options.on_work) asked to stop
      throw;
    } catch (const ResourceError&) {
      throw;
    } catch (const std::runtime_error& e) {  // a singular coarse operator, too many entries
      throw InvalidInput(std::string("multigrid: the hierarchy cannot be built (") + e.what() +
                         "); solve with ParamOptions::solver = SolverKind::Direct");
    }
    // The hierarchy's phases, and what its constructor spent outside them (freeing its
    // temporaries on return: a few ms at 1.1e6) in "hierarchy_rest", so the phases tile the
    // setup: a preemption between two clock reads cannot leave time uncounted.
    mark = seconds_since(t0);
    double in_phases = 0.0;
    for (const auto& [name, seconds] : amg->setup_phases()) {
      if (name == "fine_smoother") continue;  // only hands over the sweeps made above
      in_phases += seconds;
      phases.emplace_back(name, seconds);
    }
    phases.emplace_back("hierarchy_rest", std::max(0.0, mark - hierarchy_start - in_phases));
    if (!fine) phases.emplace_back("line_sweep", 0.0);
    // Sized, not written: solve() and BiCGSTAB write them before reading, in parallel,
    // so their pages are first touched there.
    if (!uses_gcr()) {
      // (Not rhat: the shadow residual is b, a vector of its own only after a restart.)
      for (auto* v : {&krylov.r, &krylov.p, &krylov.v, &krylov.y}) v->resize(2 * n);
    } else {
      const auto keep = static_cast<std::size_t>(gcr_keep());
      gcr.c.resize(keep);
      gcr.v.resize(keep);
      for (auto* set : {&gcr.c, &gcr.v})
        for (auto& v : *set) v.resize(2 * n);
      gcr.r.resize(2 * n);
    }
    phase("workspace");
    setup_seconds = mark;  // the phases sum to it, less the after_fine_smoother hook's time
  }
};

MultigridSolver::MultigridSolver(const ConvexSystem& system, const FourStarNetwork& network,
                                 const MultigridOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  impl_->build(system, &network);
}

MultigridSolver::MultigridSolver(const ConvexSystem& system, const MultigridOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->options = options;
  impl_->build(system, nullptr);
}

MultigridSolver::~MultigridSolver() = default;
MultigridSolver::MultigridSolver(MultigridSolver&&) noexcept = default;
MultigridSolver& MultigridSolver::operator=(MultigridSolver&&) noexcept = default;

double MultigridSolver::setup_seconds() const { return impl_->setup_seconds; }
std::size_t MultigridSolver::levels() const { return impl_->amg ? impl_->amg->levels().size() : 0; }

std::vector<std::pair<std::string, double>> MultigridSolver::setup_phases() const {
  return impl_->phases;
}

std::vector<std::int64_t> MultigridSolver::level_sizes() const {
  std::vector<std::int64_t> s;
  if (impl_->amg)
    for (const auto& l : impl_->amg->levels()) s.push_back(l.rows);
  return s;
}

double MultigridSolver::bytes_per_unknown() const {
  const auto n = static_cast<double>(impl_->sys->unknowns());
  if (!impl_->amg || n == 0) return 0.0;
  // Hierarchy + the view of (6) (its row starts; the values are the system's) and its
  // factors + smoother + the Krylov method's vectors.
  const double mat = static_cast<double>(impl_->a.bytes()) + n * 8.0;  // + the row scale
  // BiCGSTAB's four pair vectors (its shadow residual is b, t = A z is made in blocks of
  // cache; a fifth after a restart), or GCR's kept directions and their images and r (the
  // nested start borrows one of them for S b).
  const double krylov_vectors = impl_->uses_gcr() ? 2.0 * impl_->gcr_keep() + 1.0 : 4.0;
  return (static_cast<double>(impl_->amg->bytes() + impl_->smoother_bytes) + mat) / n +
         krylov_vectors * 2.0 * 8.0;
}

namespace {
// The Krylov kernels' status names (lib/solve/krylov.cpp) as the report's value; a
// kernel that says converged while (6)'s own residual is above the tolerance (it measures
// the scaled system) ran out of iterations.
SolveStatus krylov_status(const std::string& s) {
  if (s == "max_seconds") return SolveStatus::MaxSeconds;
  if (s == "cancelled") return SolveStatus::Cancelled;
  if (s == "breakdown") return SolveStatus::Breakdown;
  return SolveStatus::MaxIterations;
}
}  // namespace

SolveReport MultigridSolver::solve(std::span<Vec2> x, const SolveControl& control) {
  control.validate();
  const ConvexSystem& sys = *impl_->sys;
  if (x.size() != sys.unknowns())
    throw InvalidInput("multigrid solver: " + std::to_string(x.size()) + " values for " +
                       std::to_string(sys.unknowns()) + " unknowns");
  SolveReport rep;
  rep.solver = "multigrid";
  rep.setup_seconds = impl_->setup_seconds;
  const auto t0 = Clock::now();
  if (sys.unknowns() == 0) {
    rep.converged = true;
    rep.status = SolveStatus::Converged;
    return rep;
  }
  const std::size_t n = sys.unknowns();
  // The iterate is x itself: Vec2 is two doubles, so x's values are the interleaved pairs
  // (no copy of x in and out: 16 B per unknown).
  static_assert(sizeof(Vec2) == 2 * sizeof(double) && alignof(Vec2) == alignof(double));
  double* xp = reinterpret_cast<double*>(x.data());
  const Impl& im = *impl_;
  // The nested start (from a zero x only) restricts S b from an array: one of the Krylov
  // method's vectors, which it writes before it reads them (BiCGSTAB's y, GCR's r), so the
  // start holds no vector of its own (it held b, 16 B per unknown). The Krylov method then
  // forms S b where it reads it, the bits of that array.
  impl_->amg->work();
  if (im.options.nested) {
    double* sb = im.uses_gcr() ? impl_->gcr.r.data() : impl_->krylov.y.data();
    std::atomic<bool> zero_start{true};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 16384), [&](const auto& range) {
      bool zero = true;
      for (std::size_t i = range.begin(); i < range.end(); ++i) {
        const double s = im.scale(i);
        sb[2 * i] = sys.rhs[i][0] * s;
        sb[2 * i + 1] = sys.rhs[i][1] * s;
        zero &= x[i][0] == 0.0 && x[i][1] == 0.0;
      }
      if (!zero) zero_start.store(false, std::memory_order_relaxed);
    });
    if (zero_start.load()) impl_->amg->nested_start(sb, xp);
  }
  // rhs's values as pairs (Vec2 is two doubles), times the rows' scale where read.
  const detail::ScaledPairs scaled_rhs{reinterpret_cast<const double*>(sys.rhs.data()),
                                       im.scale_.data(), nullptr};
  auto krylov = [&](const auto& rhs) {
    return im.uses_gcr()
               ? detail::gcr_pairs(impl_->a, rhs, xp, control.tolerance, control.max_iterations,
                                   control.max_seconds, *impl_->amg, im.gcr_keep(),
                                   control.progress, impl_->scale_.data(), &impl_->gcr)
               : detail::bicgstab_pairs(impl_->a, rhs, xp, control.tolerance,
                                        control.max_iterations, control.max_seconds,
                                        impl_->amg.get(), control.progress,
                                        impl_->scale_.data(), &impl_->krylov);
  };
  const detail::KrylovReport k = krylov(scaled_rhs);
  rep.iterations = k.iterations;
  rep.residual_history = k.history;
  rep.relative_residual = relative_residual(sys, x);  // the common measure of every solver
  rep.converged = std::isfinite(rep.relative_residual) && rep.relative_residual <= control.tolerance;
  rep.status = rep.converged ? SolveStatus::Converged : krylov_status(k.status);
  rep.solve_seconds = seconds_since(t0);
  return rep;
}

}  // namespace isoparam
