#pragma once
// Smoothed-aggregation algebraic multigrid for system (6), u and v together, used as the
// preconditioner of a two-column BiCGSTAB (docs/design.md says why this design).
//
// Invariants:
//  - deterministic: every reduction is over fixed blocks summed in order, every smoother
//    is a fixed partition of rows (Gauss-Seidel inside a block, Jacobi across blocks),
//    so results are bit-identical for any number of threads;
//  - workspace for every level is allocated once in setup; a cycle allocates nothing;
//  - the two right-hand sides (u, v) share every pass over a matrix.
#include <Eigen/SparseCore>

#include "isoparam/detail/large_alloc.hpp"

#include <algorithm>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>
#include <vector>

namespace isoparam::detail {

/// Row-major CSR with 32-bit indices, columns sorted within a row, its arrays on huge
/// pages (core/large_alloc.hpp). The accessors follow Eigen's names (outerIndexPtr: row
/// starts, rows() + 1 of them; innerIndexPtr: columns; valuePtr: values).
///
/// A scaled view (scaled_view) owns only its row starts: its columns and values are another
/// matrix's arrays (the assembled system (6)), and entry q of row i reads
/// (value[q] * f1[i]) * f2[i] (row_factors: f2 may be null), formed where it is read
/// (amg_kernels.hpp: with_values) -- the same bits a copy with rows times f1, then times
/// f2, would hold, without the copy. A view's columns and values are read only.
class SparseRowMatrix {
 public:
  SparseRowMatrix() = default;
  SparseRowMatrix(std::int64_t rows, std::int64_t cols) { resize(rows, cols); }
  /// rows x cols with no entries (every row start 0).
  void resize(std::int64_t rows, std::int64_t cols) {
    rows_ = rows;
    cols_ = cols;
    ptr_.assign(static_cast<std::size_t>(rows + 1), 0);
    col_.clear();
    val_.clear();
    fval_.clear();
    view_col_ = nullptr;
    view_val_ = nullptr;
    f1_ = f2_ = nullptr;
    view_nnz_ = 0;
  }
  /// Room for nnz entries, not written here: their columns and values are the caller's to
  /// write, every one (the big blocks are first touched by the caller's own, often
  /// parallel, writes instead of a serial zeroing pass).
  void resizeNonZeros(std::int64_t nnz) {
    col_.resize(static_cast<std::size_t>(nnz));
    val_.resize(static_cast<std::size_t>(nnz));
  }
  /// n x n rows of `ptr` (n + 1 row starts, moved in) over columns and values held by the
  /// caller, which outlive the view; f1 (n factors) and f2 (n, or null) may change later
  /// (the view reads them where it reads a value).
  static SparseRowMatrix scaled_view(std::int64_t n, LargeVector<int> ptr, const int* col,
                                     const double* val, const double* f1, const double* f2) {
    SparseRowMatrix m;
    m.rows_ = m.cols_ = n;
    m.ptr_ = std::move(ptr);
    m.view_col_ = col;
    m.view_val_ = val;
    m.f1_ = f1;
    m.f2_ = f2;
    m.view_nnz_ = n > 0 ? m.ptr_[static_cast<std::size_t>(n)] : 0;
    return m;
  }
  std::int64_t rows() const { return rows_; }
  std::int64_t cols() const { return cols_; }
  std::int64_t nonZeros() const {
    return view_col_ ? view_nnz_ : static_cast<std::int64_t>(col_.size());
  }
  int* outerIndexPtr() { return ptr_.data(); }
  const int* outerIndexPtr() const { return ptr_.data(); }
  int* innerIndexPtr() { return col_.data(); }
  const int* innerIndexPtr() const { return view_col_ ? view_col_ : col_.data(); }
  double* valuePtr() { return val_.data(); }
  /// The stored values: a scaled view's before its row factors.
  const double* valuePtr() const { return view_val_ ? view_val_ : val_.data(); }
  /// A scaled view's row factors (f1 null: a plain matrix).
  const double* rowFactor1() const { return f1_; }
  const double* rowFactor2() const { return f2_; }
  bool is_view() const { return view_col_ != nullptr; }
  /// The row factors, replaced (a view reads them where it reads a value; f1 null: none).
  void set_row_factors(const double* f1, const double* f2) {
    f1_ = f1;
    f2_ = f2;
  }
  /// Its values freed, its pattern kept (the multigrid's restrictions: amg.cpp); valuePtr()
  /// is then null.
  void drop_values() { decltype(val_)().swap(val_); }
  /// Its values in single precision from here on, the doubles freed (the coarse levels'
  /// operators once the setup has read them: amg.cpp): valuePtr() is then null and the
  /// kernels read floatValuePtr() through with_values (amg_kernels.hpp), in double
  /// arithmetic. Not for a view.
  void values_to_float();
  const float* floatValuePtr() const { return fval_.empty() ? nullptr : fval_.data(); }
  /// Bytes of the arrays it owns (a view: its row starts).
  std::uint64_t bytes() const {
    return static_cast<std::uint64_t>(ptr_.size()) * sizeof(int) +
           static_cast<std::uint64_t>(col_.size()) * sizeof(int) +
           static_cast<std::uint64_t>(val_.size()) * sizeof(double) +
           static_cast<std::uint64_t>(fval_.size()) * sizeof(float);
  }

 private:
  std::int64_t rows_ = 0, cols_ = 0;
  LargeVector<int> ptr_{0};
  std::vector<int, LargeAllocator<int, true>> col_;  // resize() writes nothing
  std::vector<double, LargeAllocator<double, true>> val_;
  std::vector<float, LargeAllocator<float, true>> fval_;  // values_to_float()'s
  const int* view_col_ = nullptr;
  const double* view_val_ = nullptr;
  const double *f1_ = nullptr, *f2_ = nullptr;
  std::int64_t view_nnz_ = 0;
};

/// Conversions for callers and tests that build with Eigen, and for the coarse LU.
SparseRowMatrix from_eigen(const Eigen::SparseMatrix<double, Eigen::RowMajor, int>& m);
Eigen::SparseMatrix<double> to_eigen(const SparseRowMatrix& m);
/// The caller's work hook inside the setup (AmgOptions::on_work; may be empty). The setup's
/// kernels call it once per block of rows they process (kRowBlock rows in a parallel loop,
/// from any of its threads; every 2^16 rows in a serial one), so a hook that throws
/// Cancelled stops the setup within a block's work, about a millisecond, not at the end of
/// a phase (the Galerkin product of the finest level alone took 0.4 s at 1.1e6 unknowns).
using WorkHook = std::function<void()>;
/// The transpose (columns sorted), built deterministically.
SparseRowMatrix transpose(const SparseRowMatrix& m, const WorkHook& on_work = {});

/// A vector of n (u, v) pairs, interleaved: x[2*i] is u_i, x[2*i+1] is v_i.
using Pairs = LargeVector<double>;
/// The same, left unwritten by resize(): for vectors written before they are read, whose
/// pages are then first touched by the parallel loops that write them (not by a serial
/// zeroing pass at setup: at 1e7 unknowns the Krylov vectors are 1.4 GB).
using RawPairs = std::vector<double, LargeAllocator<double, true>>;

/// The fine-level smoother can be swapped (the paper's line sweeps); it must improve the
/// solution of A x = b for any b (not only the boundary right-hand side).
class PairSmoother {
 public:
  virtual ~PairSmoother() = default;
  /// One smoothing step on A x = b (pre-smoothing), in place.
  virtual void pre(const double* b, double* x) const = 0;
  /// One smoothing step for post-smoothing (e.g. the reverse order of pre()).
  virtual void post(const double* b, double* x) const = 0;
  /// pre() from x = 0 (x of 2 n values, any contents on entry): a cycle's first step,
  /// which a smoother may do without reading x.
  virtual void pre_from_zero(const double* b, double* x, std::int64_t n) const {
    std::fill(x, x + 2 * n, 0.0);
    pre(b, x);
  }
  virtual std::string name() const = 0;
};

struct AmgOptions {
  /// Strong coupling: |a_ij a_ji| >= strength^2 a_ii a_jj (halving per level).
  double strength = 0.08;
  double prolongator_omega = 2.0 / 3.0;  ///< Jacobi smoothing of the tentative prolongator (0: plain)
  std::int64_t coarse_size = 1500;  ///< direct solve at or below this many unknowns
  int max_levels = 25;
  int pre_sweeps = 1, post_sweeps = 1;
  /// The finest level's own counts (-1: pre_sweeps, post_sweeps).
  int fine_pre_sweeps = -1, fine_post_sweeps = -1;
  /// Level l's pre- and post-smoothing steps.
  int pre_at(std::size_t l) const { return l == 0 && fine_pre_sweeps >= 0 ? fine_pre_sweeps : pre_sweeps; }
  int post_at(std::size_t l) const {
    return l == 0 && fine_post_sweeps >= 0 ? fine_post_sweeps : post_sweeps;
  }
  /// How a coarse level is solved inside a cycle: 0 V (one cycle), 1 W (two), 2 K (two
  /// steps of GCR preconditioned by the coarse cycle, Notay's K-cycle; the second step only
  /// when the first left more than kcycle_threshold of the residual).
  int cycle = 0;
  double kcycle_threshold = 0.25;
  /// Rows per Gauss-Seidel block (fixed: determinism). Larger blocks are a stronger smoother
  /// (fewer couplings read from before the sweep) at less parallelism on the small levels
  /// (one of 8,192 rows or fewer is swept by one thread): 2048 -> 8192 took the ch2better
  /// disk's 7th iteration from 1.18e-10 to 4.3e-11 (7.5 -> 7 iterations; setup + solve CPU
  /// 0.92 on one thread, 0.91 on two, loaded VM) and left the six other multigrid_bench
  /// cases' counts as they were, their CPU within 0.96-1.03 (docs/design.md).
  std::int64_t smoother_block = 8192;
  /// Called after each setup phase of each level and at each level of a cycle (the
  /// caller's progress hook: it may throw Cancelled).
  std::function<void()> on_work{};
};

struct AmgLevelInfo {
  std::int64_t rows = 0, nonzeros = 0;
};

class Amg {
 public:
  /// `make_fine_smoother` (may be empty: block Gauss-Seidel) makes level 0's smoother; it
  /// is called once the coarse levels are built, so the hierarchy's products run before the
  /// smoother's arrays exist (faster Galerkin products: docs/design.md).
  Amg(const SparseRowMatrix& a, const AmgOptions& opt,
      const std::function<std::shared_ptr<const PairSmoother>()>& make_fine_smoother);
  ~Amg();
  /// Calls the options' on_work hook, if any (for the Krylov loops around the cycles).
  void work() const {
    if (opt_.on_work) opt_.on_work();
  }
  Amg(const Amg&) = delete;
  Amg& operator=(const Amg&) = delete;

  /// x = M^-1 b: one cycle from a zero initial guess (b, x of size 2 * rows()).
  void apply(const double* b, double* x) const;
  /// Nested iteration: b restricted to every level, solved on the coarsest, then on each
  /// level up the prolongated solution corrected by one cycle; x gets the finest level's
  /// prolongated start (the Krylov method corrects it).
  void nested_start(const double* b, double* x) const;
  std::int64_t rows() const;
  const std::vector<AmgLevelInfo>& levels() const { return info_; }
  /// Bytes held by the hierarchy (matrices, transfer operators, workspace).
  std::uint64_t bytes() const;
  double operator_complexity() const;
  /// Setup seconds by phase, summed over levels: aggregate, prolongator, transpose,
  /// galerkin (the two products), coarse_lu, fine_smoother (make_fine_smoother's),
  /// smoothers (the Gauss-Seidel ones).
  const std::vector<std::pair<std::string, double>>& setup_phases() const { return phases_; }

 private:
  struct Level;
  // x = B_l b from x = 0; from_x (levels with pre-smoothing only): from the x given, which
  // the pre-smoothing starts from.
  void cycle(std::size_t l, const double* b, double* x, bool from_x = false) const;
  void coarse_solve(std::size_t l, const double* b, double* x) const;
  void restrict_level(std::size_t l, const double* x, double* y) const;  // y = P_l^T x
  std::vector<std::unique_ptr<Level>> levels_;
  std::vector<AmgLevelInfo> info_;
  std::shared_ptr<const PairSmoother> fine_;
  struct Coarse;
  std::unique_ptr<Coarse> coarse_;
  AmgOptions opt_;
  std::vector<std::pair<std::string, double>> phases_;
};

/// y = A x for interleaved pairs, row-parallel (deterministic).
void spmv_pairs(const SparseRowMatrix& a, const double* x, double* y);
/// r = b - A x.
void residual_pairs(const SparseRowMatrix& a, const double* b, const double* x, double* r);
/// Sums of squares of the u and v columns, over fixed blocks in order; with d (per
/// unknown, may be null) of (w_i x_i)^2, w_i = 1.0 / d_i formed where it is read.
std::array<double, 2> norms2_pairs(const double* x, std::int64_t n, const double* d = nullptr);

/// The aggregation of one level (Amg's, exposed for diagnostics): rows coupled by
/// |a_ij a_ji| >= theta^2 |a_ii a_jj| grouped around roots; agg gets each row's aggregate,
/// the return value is their number. Deterministic: roots are picked serially in row
/// order, the rest runs row-parallel with the same result for any thread count.
std::int64_t aggregate(const SparseRowMatrix& a, double theta, LargeVector<int>& agg,
                       const WorkHook& on_work = {});

/// Row factors y for the column balance of a: diag(y) a has column sums close to its row
/// sums, so that its symmetric part is (nearly) a weakly diagonally dominant M-matrix. One
/// Gauss-Seidel sweep on a^T y = a 1 from y = 1, over fixed blocks of rows (Jacobi across
/// blocks: the same factors for any number of threads); a needs a structurally symmetric
/// pattern (a_ji is looked up where a_ij is stored). Factors are clamped to [1/8, 8].
std::vector<double> column_balance(const SparseRowMatrix& a, const WorkHook& on_work = {});
/// Row i of a times y[i], rows in parallel.
void scale_rows(SparseRowMatrix& a, const std::vector<double>& y);

/// Search directions kept by the GCR of the K-cycle solver.
inline constexpr int kGcrKeep = 4;
/// ... and by the GCR around a V- or W-cycle (MultigridOptions::krylov): the current
/// direction and one before it (ORTHOMIN(1)). Four kept did no better in iterations on
/// Example 1 at 1.1e5 / 1.1e6 and cost more orthogonalization (docs/design.md).
inline constexpr int kGcrKeepLinear = 2;
/// The most directions gcr_pairs keeps (its fused dot products are sized for it).
inline constexpr int kGcrMaxKeep = 4;

struct KrylovReport {
  std::int64_t iterations = 0;
  double relative_residual = 0.0;
  bool converged = false;
  std::string status;
  std::vector<double> history;
};

/// Preconditioned BiCGSTAB on both columns at once (each its own scalars; one SpMV and
/// one preconditioner pass serve both). Stops when ||B - AX||_F / ||B||_F <= tol.
/// `precond` == nullptr: unpreconditioned.
/// BiCGSTAB's pair vectors (s shares r's, z y's, t = A z has none: krylov.cpp), kept by a
/// solver so that repeated solves allocate nothing (sized on first use).
struct KrylovWorkspace {
  RawPairs r, rhat, p, v, y;  // s shares r, z = M s shares y; rhat after a restart
};

/// A right side formed where it is read: value k (pair k / 2, column k % 2) is
/// v[k] * (f1[k / 2] * f2[k / 2]) (f2 null: v[k] * f1[k / 2]), the bits of an array that held
/// those products (a row-scaled system's S b), without the array: 16 B per unknown.
struct ScaledPairs {
  const double* v;
  const double* f1;
  const double* f2;  // may be null
  double operator[](std::int64_t k) const {
    const std::int64_t i = k >> 1;
    const double s = f2 ? f1[i] * f2[i] : f1[i];
    return v[k] * s;
  }
};

/// `measure` (may be null: 1): per-unknown divisors d of the stopping measure,
/// ||W (B - AX)||_F / ||W B||_F with W = diag(1 / d) (each 1.0 / d_i formed where it is
/// read: no array of its own); a row-scaled system passes its scale, so it stops on the
/// unscaled system's relative residual.
KrylovReport bicgstab_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                            std::int64_t max_iterations, double max_seconds, const Amg* precond,
                            const std::function<bool(std::int64_t, double)>& progress = {},
                            const double* measure = nullptr, KrylovWorkspace* workspace = nullptr);
/// The same on a right side formed where it is read (the same iterates as on the array of
/// its values).
KrylovReport bicgstab_pairs(const SparseRowMatrix& a, const ScaledPairs& b, double* x, double tol,
                            std::int64_t max_iterations, double max_seconds, const Amg* precond,
                            const std::function<bool(std::int64_t, double)>& progress = {},
                            const double* measure = nullptr, KrylovWorkspace* workspace = nullptr);

/// GCR's kept directions (c: preconditioned, v: their images) and residual, kept by a
/// solver so that repeated solves allocate nothing (sized on first use).
struct GcrWorkspace {
  std::vector<RawPairs> c, v;
  RawPairs r;
};

/// Flexible GCR on both columns (each its own coefficients), keeping the last `keep`
/// search directions (ORTHOMIN(keep)): one preconditioner pass and one SpMV per iteration;
/// the preconditioner may change from one application to the next (K-cycle).
/// keep: 1..kGcrMaxKeep (std::invalid_argument otherwise).
KrylovReport gcr_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                       std::int64_t max_iterations, double max_seconds, const Amg& precond,
                       int keep, const std::function<bool(std::int64_t, double)>& progress = {},
                       const double* measure = nullptr, GcrWorkspace* workspace = nullptr);
/// The same on a right side formed where it is read (the same iterates as on the array of
/// its values).
KrylovReport gcr_pairs(const SparseRowMatrix& a, const ScaledPairs& b, double* x, double tol,
                       std::int64_t max_iterations, double max_seconds, const Amg& precond,
                       int keep, const std::function<bool(std::int64_t, double)>& progress = {},
                       const double* measure = nullptr, GcrWorkspace* workspace = nullptr);

/// Stationary iteration x <- x + M^-1 (b - A x) with V-cycles.
KrylovReport vcycles_pairs(const SparseRowMatrix& a, const double* b, double* x, double tol,
                           std::int64_t max_iterations, double max_seconds, const Amg& amg,
                           const std::function<bool(std::int64_t, double)>& progress = {});

}  // namespace isoparam::detail
