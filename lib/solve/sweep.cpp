// The paper's line-sweep solver (solver.hpp, LineSweepSolver).
//
// Layout. The solver keeps one state array: the unknowns' values (0..n-1) followed by the
// boundary vertices' fixed uv (n..n+nb-1), u and v interleaved, so a line row gathers its
// other-plane neighbours from one array whether they are unknown or fixed. Every line
// piece (a tridiagonal system) is a contiguous run of Row records in phase order; a Row
// holds everything the row needs in one 40-byte record (24 in single precision; see Row):
// its own state index, its two other-plane neighbours and their weight, and its Thomas
// factors. Pieces of one phase are grouped into chunks of at least kChunkRows rows, the unit
// of parallel work; a chunk solves its pieces two at a time, their recurrences interleaved.
//
// Speed: rows stored over their Thomas pivots (one multiply-subtract on each recurrence's
// critical path), two pieces interleaved, 40-byte rows, the smoother's gathers prefetched
// (kSweepAhead); the measurements, and the orders and prefetches tried and dropped, are in
// docs/design.md ("The line-sweep kernel").
//
// Determinism. Within a phase no piece reads a value another piece of the phase writes
// (lines of one family and plane parity never share a vertex, and their rows read only
// vertices of other families or of the neighbouring planes), so every piece computes the
// same bits however the chunks are scheduled. The residual is the blocked deterministic
// one of residual.hpp.
//
// Stability. Each piece's matrix is diag 2 against off-diagonals -w-, -w+ with
// w- + w+ = 1: strictly diagonally dominant, so Thomas needs no pivoting and the periodic
// Sherman-Morrison variant (tridiagonal.hpp) is stable too.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>

#include <atomic>
#include <chrono>
#include <memory>
#include <utility>
#include <exception>
#include <cmath>

#include "isoparam/detail/large_alloc.hpp"
#include "isoparam/error.hpp"
#include "isoparam/solver.hpp"
#include "isoparam/detail/timing.hpp"
#include "residual.hpp"
#include "tridiagonal.hpp"

namespace isoparam {

namespace {

using detail::Clock;
using detail::seconds_since;

constexpr std::uint32_t kNone = kNoVertex;
constexpr std::uint32_t kChunkRows = 2048;
// Rows: the setup's prefetch distance. Its inputs per row (the vertex's lines, the
// unknown's weights and neighbours) are scattered reads; fetching them 8 rows ahead halved
// the setup (BM_SweepSetup in bench/solver_bench.cpp; 16 rows ahead did less).
constexpr std::size_t kSetupAhead = 8;
// Rows: the smoother's prefetch distance. Its forward recurrence gathers five scattered
// values per row (b and the scale d at the row's vertex, x there for the write, x at its two
// other-plane neighbours); fetching all five 32 rows ahead cut the multigrid's solve by a
// fifth (example1_760, one thread, cpu_solve_s 1.70-1.76 -> 1.36-1.42 s, the same bits;
// 16, 24, 48 rows within noise of 32). Without d's fetch the gain was 3 %: the out-of-order
// window alone covers only a few rows' misses.
constexpr std::uint32_t kSweepAhead = 32;

// Leaves trivially constructible elements uninitialized on resize, on huge pages: the row
// arrays are written in parallel by the phases, so their pages are first touched there, not
// by a serial zeroing pass (first touch is most of the cost of 100+ MB arrays).
template <class T>
using DefaultInitAllocator = detail::LargeAllocator<T, true>;

// A line row j of a piece, 2 x_j - w-_j x_{j-1} - w+_j x_{j+1} = ow0 x_o0 + ow1 x_o1 (+ 2 b_j),
// is stored divided by its Thomas pivot d_j, so the forward recurrence is one multiply and
// one subtract on its critical path, y_j = t_j - l_j y_{j-1} with t_j = p0 x_o0 + p1 x_o1
// (+ c b_j) computed off it; the backward one is x_j = y_j - g_j x_{j+1} with x_{j+1} kept
// in registers. (Before: y_j = (t_j - lower_j y_{j-1}) / d_j and x_{j+1} reloaded, about
// 1.3x slower in cache.)
//
// The sweep streams its rows (two per unknown), so their size is its memory traffic; a row
// is 40 bytes. Both weight pairs sum to one (convex_weights: the larger is one minus the
// smaller), so with q = 1 / d_j: p1 = ow1 q = q - p0 and g = -w+ q = -q - l, and they are
// not stored. The line matrices are factored with w+ = 1 - w- for the same reason, so the
// factors and the rows agree; either differs from (6)'s stored weight by at most an ulp
// of the row, which moves the plain sweep's fixed point by a relative residual of ~1e-16.
//
// The multigrid's smoother may hold its factors in single precision (24-byte rows, 32 B per
// unknown less; single_precision_rows): the sweep is then the exact Thomas solve of lines
// whose factors are rounded to float, still a fixed linear map, which is all a
// preconditioner needs; every operation is done in double on the rounded factors.
template <class T>
struct RowOf {
  std::uint32_t self;    // state index of this row's vertex
  std::uint32_t o0, o1;  // state indices of its neighbours in its other plane (>= n: fixed)
  T l;                   // lower_j q (lower = -w-_j); unused in a piece's row 0 (y_{-1} = 0)
  T p0;                  // ow0 q
  T q;                   // 1 / d_j
};
using Row = RowOf<double>;
using RowF = RowOf<float>;
static_assert(sizeof(Row) == 40 && sizeof(RowF) == 24);

struct Piece {
  std::uint32_t begin, end;   // rows
  std::uint32_t left, right;  // Dirichlet ends (state indices); periodic: row 0's vertex
  std::uint32_t z;            // periodic: its Sherman-Morrison vector, z[z .. z + end - begin)
  double wl, wr;              // their weights over the end rows' pivots (0 for periodic pieces)
  double sm, v_last;          // Sherman-Morrison scalars (periodic)
  bool periodic;
};

}  // namespace

struct LineSweepSolver::Impl {
  const ConvexSystem* sys = nullptr;
  std::uint32_t unknowns = 0;
  // The smoother scale d (the caller's array, which outlives the solver), or null. A row's
  // right-side factor c_j = 2 q_j d_self is formed where it is used, from d gathered at the
  // row's vertex beside b's value there (it was a stream of its own, one double per row:
  // 16 B per unknown; the same operations, so the same bits). divide: the array holds
  // 1 / d (the multigrid's row scale S), and d_self = 1.0 / S_self is formed there too:
  // the same bits as an array of 1 / S, without it (8 B per unknown). Its cost, one
  // division per row off the recurrence's critical path (callgrind: 2 % more of the sweep's
  // instructions on example1_240), was not measurable in time (multigrid_bench
  // example1_760/multigrid/1, cpu_solve_s 1.25-1.34 s against 1.26-1.31 s, three
  // alternations).
  const double* scale = nullptr;
  bool divide = false;
  // The rows in double, or (single_precision_rows) in float: one of the two is empty.
  std::vector<Row, DefaultInitAllocator<Row>> rows;
  std::vector<RowF, DefaultInitAllocator<RowF>> rows_f;
  bool single = false;
  // The periodic pieces' Sherman-Morrison vectors, one value per row of theirs (open
  // pieces have none: 8 bytes per row saved); with single-precision rows in float (z_f;
  // z empty), like the rows' own factors: 3.3 B per unknown on the 1e6 Example 1, whose
  // closed curves make 39 % of the rows periodic.
  std::vector<double> z;
  std::vector<float> z_f;
  std::vector<Piece> pieces;
  std::vector<std::uint32_t> chunk_begin;        // piece index where each chunk starts
  std::array<std::uint32_t, 7> phase_chunk{};    // chunks of phase p: [phase_chunk[p], [p+1])
  // The plain solver's: unknowns then fixed boundary values, and the residual's scratch;
  // made by its first sweep() or solve() (the smoother, in place on the cycle's iterate,
  // needs neither: 16 bytes per unknown saved).
  std::vector<Vec2> state;
  std::vector<double> partial;
  std::size_t periodic = 0;
  double setup_seconds = 0.0;

  // The tridiagonal solves of L pieces at once, on the state array x, their recurrences
  // interleaved: one piece's Thomas recurrences are a chain of dependent multiply-subtracts
  // (latency bound), two independent pieces fill the pipeline (measured in
  // bench/solver_bench BM_SweepOnly). Lane k runs its own piece to its own length; the
  // arithmetic of each piece is exactly that of a one-lane solve, so the pairing changes no
  // bit. kRhs: the smoother form, rows = (other plane) + 2 b_j (scaled: c b_j), on x of the
  // unknowns only (boundary values are zero in A x = b: fixed neighbours and the ends are
  // skipped); otherwise b is unused and x is the whole state, fixed boundary uv included.
  template <bool kRhs, bool kDivide, int L, class R>
  void solve_pieces(const R* all_rows, const Piece* const* p, Vec2* x, const Vec2* b) const {
    const std::uint32_t n = unknowns;
    const double* const sc = scale;
    const R* r[L];
    std::uint32_t m[L];
    double yu[L], yv[L];
    std::uint32_t longest = 0;
    for (int k = 0; k < L; ++k) {
      r[k] = all_rows + p[k]->begin;
      m[k] = p[k]->end - p[k]->begin;
      yu[k] = yv[k] = 0.0;
      longest = std::max(longest, m[k]);
    }
    for (std::uint32_t j = 0; j < longest; ++j) {
      for (int k = 0; k < L; ++k) {
        if (j >= m[k]) continue;
        const R& q = r[k][j];
        if constexpr (kRhs) {
          // The row kSweepAhead rows on: its scattered reads fetched now (see kSweepAhead).
          if (j + kSweepAhead < m[k]) {
            const R& a = r[k][j + kSweepAhead];
            __builtin_prefetch(&b[a.self]);
            __builtin_prefetch(&x[a.self], 1);
            __builtin_prefetch(&x[a.o0]);
            __builtin_prefetch(&x[a.o1]);
            if (sc) __builtin_prefetch(&sc[a.self]);
          }
        }
        double tu, tv;
        const double qq = q.q, p0 = q.p0, ql = q.l;
        const double p1 = qq - p0;
        if constexpr (kRhs) {
          // A fixed neighbour (state index >= n) reads the row's own vertex with weight 0:
          // selects, no branch.
          const bool f0 = q.o0 >= n, f1 = q.o1 >= n;
          const std::uint32_t i0 = f0 ? q.self : q.o0;
          const std::uint32_t i1 = f1 ? q.self : q.o1;
          const double w0 = f0 ? 0.0 : p0;
          const double w1 = f1 ? 0.0 : p1;
          const double c = !sc      ? 2.0 * qq
                           : kDivide ? 2.0 * qq * (1.0 / sc[q.self])
                                     : 2.0 * qq * sc[q.self];
          tu = w0 * x[i0][0] + w1 * x[i1][0] + c * b[q.self][0];
          tv = w0 * x[i0][1] + w1 * x[i1][1] + c * b[q.self][1];
        } else {
          tu = p0 * x[q.o0][0] + p1 * x[q.o1][0];
          tv = p0 * x[q.o0][1] + p1 * x[q.o1][1];
          if (j == 0) {
            tu += p[k]->wl * x[p[k]->left][0];
            tv += p[k]->wl * x[p[k]->left][1];
          }
          if (j + 1 == m[k]) {
            tu += p[k]->wr * x[p[k]->right][0];
            tv += p[k]->wr * x[p[k]->right][1];
          }
        }
        yu[k] = tu - ql * yu[k];
        yv[k] = tv - ql * yv[k];
        x[q.self] = {yu[k], yv[k]};
      }
    }
    // Backward: yu, yv hold each piece's last value x_{m-1}.
    for (std::uint32_t s = 1; s < longest; ++s) {
      for (int k = 0; k < L; ++k) {
        if (s >= m[k]) continue;
        const R& q = r[k][m[k] - 1 - s];
        Vec2& xj = x[q.self];
        const double qq = q.q, ql = q.l;
        const double g = -qq - ql;
        yu[k] = xj[0] - g * yu[k];
        yv[k] = xj[1] - g * yv[k];
        xj = {yu[k], yv[k]};
      }
    }
    for (int k = 0; k < L; ++k) {
      if (!p[k]->periodic) continue;
      const R* rk = r[k];
      const Vec2& x0 = x[rk[0].self];
      const Vec2& xl = x[rk[m[k] - 1].self];
      const double su = (x0[0] + p[k]->v_last * xl[0]) * p[k]->sm;
      const double sv = (x0[1] + p[k]->v_last * xl[1]) * p[k]->sm;
      auto correct = [&](const auto* zz) {
        for (std::uint32_t j = 0; j < m[k]; ++j) {
          Vec2& xj = x[rk[j].self];
          const double zj = zz[j];
          xj[0] -= su * zj;
          xj[1] -= sv * zj;
        }
      };
      if (single)
        correct(z_f.data() + p[k]->z);
      else
        correct(z.data() + p[k]->z);
    }
  }

  // Six phases in order (reverse: Z-odd first). The pieces of a chunk are solved two at a
  // time, in order (the last alone when their count is odd).
  // (divide: a kernel of its own, not a branch in each row: 4 % more of the sweep's
  // instructions, callgrind on example1_240.)
  template <bool kRhs>
  void sweep_on(Vec2* x, const Vec2* b, bool reverse,
                const std::function<void()>& between_phases = {}) const {
    if (kRhs && divide) {
      if (single)
        sweep_rows<kRhs, true>(rows_f.data(), x, b, reverse, between_phases);
      else
        sweep_rows<kRhs, true>(rows.data(), x, b, reverse, between_phases);
    } else if (single) {
      sweep_rows<kRhs, false>(rows_f.data(), x, b, reverse, between_phases);
    } else {
      sweep_rows<kRhs, false>(rows.data(), x, b, reverse, between_phases);
    }
  }
  template <bool kRhs, bool kDivide, class R>
  void sweep_rows(const R* all_rows, Vec2* x, const Vec2* b, bool reverse,
                  const std::function<void()>& between_phases) const {
    for (int k = 0; k < 6; ++k) {
      if (k > 0 && between_phases) between_phases();
      const int phase = reverse ? 5 - k : k;
      const std::uint32_t c0 = phase_chunk[static_cast<std::size_t>(phase)];
      const std::uint32_t c1 = phase_chunk[static_cast<std::size_t>(phase) + 1];
      if (c0 == c1) continue;
      tbb::parallel_for(
          tbb::blocked_range<std::uint32_t>(c0, c1, 1),
          [&](const tbb::blocked_range<std::uint32_t>& range) {
            for (std::uint32_t c = range.begin(); c < range.end(); ++c) {
              std::uint32_t p = chunk_begin[c];
              const std::uint32_t e = chunk_begin[c + 1];
              for (; p + 2 <= e; p += 2) {
                const Piece* two[2] = {&pieces[p], &pieces[p + 1]};
                solve_pieces<kRhs, kDivide, 2>(all_rows, two, x, b);
              }
              if (p < e) {
                const Piece* one[1] = {&pieces[p]};
                solve_pieces<kRhs, kDivide, 1>(all_rows, one, x, b);
              }
            }
          },
          tbb::simple_partitioner());
    }
  }

  void sweep() { sweep_on<false>(state.data(), nullptr, false); }

  // sweep() and solve() iterate the sweep to (6)'s own solution: not on rounded factors.
  void refuse_single(const char* what) const {
    if (single)
      throw InvalidInput(std::string("line sweep: ") + what +
                         " iterates to the solution of (6) and needs the rows in double "
                         "precision; this solver holds them in single precision, for smooth() "
                         "only (construct it with single_precision_rows = false)");
  }

  void make_state() {
    if (!state.empty() || sys->unknowns() + sys->boundary.size() == 0) return;
    const std::size_t n = sys->unknowns();
    state.assign(n + sys->boundary.size(), Vec2{0.0, 0.0});
    for (std::size_t i = 0; i < sys->boundary.size(); ++i) state[n + i] = sys->boundary_uv[i];
    partial.assign(detail::residual_blocks(*sys), 0.0);
  }

  double residual() {
    return detail::relative_residual(*sys, std::span<const Vec2>(state.data(), sys->unknowns()),
                                     partial);
  }
};

LineSweepSolver::LineSweepSolver(const ConvexSystem& sys, const FourStarNetwork& net,
                                 std::span<const double> smoother_scale,
                                 const std::function<void()>& on_work,
                                 bool single_precision_rows, bool smoother_scale_divides)
    : impl_(std::make_unique<Impl>()) {
  const auto t0 = Clock::now();
  Impl& s = *impl_;
  s.sys = &sys;
  s.single = single_precision_rows;
  const std::size_t n = sys.unknowns();
  if (n + sys.boundary.size() >= kNone)
    throw InvalidInput("line sweep: " + std::to_string(n + sys.boundary.size()) +
                       " unknowns and boundary vertices do not fit 32-bit state indices");
  s.unknowns = static_cast<std::uint32_t>(n);
  if (net.num_vertices != sys.num_vertices)
    throw InvalidInput("line sweep: the network and the system come from different surfaces");
  if (!smoother_scale.empty()) {
    if (smoother_scale.size() != n)
      throw InvalidInput("line sweep: " + std::to_string(smoother_scale.size()) +
                         " smoother right-side scales for " + std::to_string(n) + " unknowns");
    for (std::size_t i = 0; i < n; ++i)
      if (!(std::isfinite(smoother_scale[i]) && smoother_scale[i] > 0.0))
        throw InvalidInput("line sweep: smoother right-side scale " + std::to_string(i) +
                           " is not a positive finite number");
    s.scale = smoother_scale.data();
    s.divide = smoother_scale_divides;
  }
  // The hook also runs between the serial steps before the phases (on the finest level of
  // 1.1e6 unknowns they were 80 ms of wall time without a call, on the loaded 2-core VM).
  auto work = [&] {
    if (on_work) on_work();
  };
  work();
  // State index of every vertex on the network: unknowns first, then boundary vertices.
  auto state_index = [&](std::uint32_t v) -> std::uint32_t {
    if (sys.vertex_unknown[v] != kNone) return sys.vertex_unknown[v];
    if (sys.vertex_boundary[v] != kNone)
      return static_cast<std::uint32_t>(n) + sys.vertex_boundary[v];
    throw InvalidInput("line sweep: network vertex " + std::to_string(v) +
                       " is neither an unknown nor a boundary vertex of the system");
  };

  // Lines are sorted by family then plane; gather them per phase = 2 * family + colour.
  std::array<std::vector<std::uint32_t>, 6> phase_lines;
  for (std::size_t l = 0; l < net.num_lines(); ++l)
    phase_lines[2u * net.line_family[l] + net.line_colour[l]].push_back(
        static_cast<std::uint32_t>(l));
  work();

  // The six phases are built concurrently, each into its own arrays (a phase's rows are
  // one row per unknown on a line of its family and colour), then concatenated in phase
  // order: the same arrays for any thread count. An error is rethrown for the first
  // phase, in phase order, that has one.
  struct PhaseOut {
    std::size_t base = 0;    // the phase's first row in s.rows
    std::uint32_t rows = 0;  // rows written so far
    std::vector<Piece> pieces;
    std::size_t z_base = 0;  // its periodic pieces' first value in s.z / s.z_f
    std::size_t z_rows = 0;  // values written so far
    std::size_t periodic = 0;
    std::exception_ptr error;
  };
  std::array<PhaseOut, 6> outs;
  // The caller's hook, every kHookRows rows of a phase; once it has thrown (Cancelled),
  // the other phases stop at their next call. Errors of the build itself do not stop the
  // others (the first phase's error is the one reported, whatever the timing).
  constexpr std::uint32_t kHookRows = 1u << 14;
  std::atomic<bool> hook_threw{false};
  // Rows per phase (one per unknown on each of its lines), and the Sherman-Morrison values
  // of its periodic pieces (one per row of a closed line with no fixed vertex), so every
  // phase writes its rows and values in place: no regrowth, no concatenation copy. (The
  // values grew in per-phase vectors, then were copied: on the 1e6 Example 1, whose closed
  // curves make 39 % of the rows periodic, 7.4 MB of doubling growth per phase, freed into
  // a worker thread's malloc arena whose top glibc keeps resident: ~9 B per vertex of
  // flatten's peak at the solve.)
  {
    std::size_t base = 0, z_base = 0;
    for (int phase = 0; phase < 6; ++phase) {
      work();
      outs[static_cast<std::size_t>(phase)].base = base;
      outs[static_cast<std::size_t>(phase)].z_base = z_base;
      for (std::uint32_t l : phase_lines[static_cast<std::size_t>(phase)]) {
        const std::uint32_t* lv = net.line_begin(l);
        const std::uint32_t m = net.line_size(l);
        std::uint32_t unknown = 0;
        for (std::uint32_t k = 0; k < m; ++k) unknown += sys.vertex_unknown[lv[k]] != kNone;
        base += unknown;
        if (unknown == m && net.line_closed[l]) z_base += m;
      }
    }
    // Uninitialized: every row is written by its phase.
    if (s.single) {
      s.rows_f.resize(base);
      s.z_f.resize(z_base);
    } else {
      s.rows.resize(base);
      s.z.resize(z_base);
    }
  }
  auto build_phase = [&](int phase, PhaseOut& out) {
  std::vector<double> lower, diag, upper, inv_d, g, zz, p0w;
  // Row k of the phase (k < out.rows), in whichever precision the rows are held.
  auto put_row = [&](std::size_t k, std::uint32_t self, std::uint32_t o0, std::uint32_t o1) {
    if (s.single)
      s.rows_f[out.base + k] = RowF{self, o0, o1, 0.0f, 0.0f, 0.0f};
    else
      s.rows[out.base + k] = Row{self, o0, o1, 0.0, 0.0, 0.0};
  };
  auto set_factors = [&](std::size_t k, double l, double p0, double q) {
    if (s.single) {
      RowF& r = s.rows_f[out.base + k];
      r.l = static_cast<float>(l);
      r.p0 = static_cast<float>(p0);
      r.q = static_cast<float>(q);
    } else {
      Row& r = s.rows[out.base + k];
      r.l = l;
      r.p0 = p0;
      r.q = q;
    }
  };
  auto self_of = [&](std::size_t k) {
    return s.single ? s.rows_f[out.base + k].self : s.rows[out.base + k].self;
  };
  // Emits one piece: the unknown vertices seq[0..m) of line l in order, with Dirichlet ends
  // (mesh vertex ids; kNone for a periodic piece).
  auto emit = [&](const std::vector<std::uint32_t>& seq, int family, std::uint32_t left,
                  std::uint32_t right) {
    const std::size_t m = seq.size();
    const bool periodic = left == kNone;
    Piece p{};
    p.begin = out.rows;
    p.end = p.begin + static_cast<std::uint32_t>(m);
    p.periodic = periodic;
    lower.assign(m, 0.0);
    diag.assign(m, 2.0);
    upper.assign(m, 0.0);
    inv_d.assign(m, 0.0);
    g.assign(m, 0.0);
    p0w.assign(m, 0.0);
    for (std::size_t j = 0; j < m; ++j) {
      if (j + kSetupAhead < m) {
        // The row's inputs are scattered by vertex and unknown: fetch a few rows ahead.
        const std::uint32_t va = seq[j + kSetupAhead];
        const std::uint32_t ra = sys.vertex_unknown[va];
        __builtin_prefetch(&net.line_of[va]);
        __builtin_prefetch(&sys.neighbours[ra]);
        __builtin_prefetch(&sys.weights[ra]);
      }
      const std::uint32_t v = seq[j];
      const std::uint32_t r = sys.vertex_unknown[v];
      // The slot of this line's plane in the vertex (its planes are in increasing family).
      const std::size_t slot =
          (net.line_of[v][0] != kNoLine && net.line_family[net.line_of[v][0]] == family) ? 0
                                                                                          : 1;
      const std::size_t other = 1 - slot;
      const auto& w = sys.weights[r];
      const auto& nb = sys.neighbours[r];
      lower[j] = -w[2 * slot];
      upper[j] = -(1.0 - w[2 * slot]);  // w+ = 1 - w- (see Row)
      put_row(out.rows++, r, state_index(nb[2 * other]), state_index(nb[2 * other + 1]));
      p0w[j] = w[2 * other];  // divided by the pivot below
      if (j == 0 && !periodic) p.wl = w[2 * slot];
      if (j + 1 == m && !periodic) p.wr = 1.0 - w[2 * slot];
    }
    bool ok;
    if (periodic) {
      zz.assign(m, 0.0);
      ok = detail::factor_periodic(lower, diag, upper, inv_d, g, zz, p.sm, p.v_last);
      const std::size_t at = out.z_base + out.z_rows;  // counted above: in range
      p.z = static_cast<std::uint32_t>(at);
      if (s.single)
        for (std::size_t j = 0; j < m; ++j) s.z_f[at + j] = static_cast<float>(zz[j]);
      else
        std::copy(zz.begin(), zz.end(), s.z.begin() + static_cast<std::ptrdiff_t>(at));
      out.z_rows += m;
      p.left = p.right = self_of(p.begin);
      ++out.periodic;
    } else {
      ok = detail::factor_tridiagonal(lower, diag, upper, inv_d, g);
      p.left = state_index(left);
      p.right = state_index(right);
    }
    if (!ok)
      throw InvalidInput("line sweep: the tridiagonal system of a line through vertex " +
                         std::to_string(seq[0]) + " is singular (non-finite weights?)");
    for (std::size_t j = 0; j < m; ++j)
      set_factors(p.begin + j, lower[j] * inv_d[j], p0w[j] * inv_d[j], inv_d[j]);
    p.wl *= inv_d[0];
    p.wr *= inv_d[m - 1];
    out.pieces.push_back(p);
  };

  std::vector<std::uint32_t> seq;
  {
    const int family = phase / 2;
    std::uint32_t next_hook = 0;
    for (std::uint32_t l : phase_lines[static_cast<std::size_t>(phase)]) {
      if (on_work && out.rows >= next_hook) {
        if (hook_threw.load(std::memory_order_relaxed)) return;
        try {
          on_work();
        } catch (...) {
          hook_threw.store(true, std::memory_order_relaxed);
          throw;
        }
        next_hook = out.rows + kHookRows;
      }
      const std::uint32_t m = net.line_size(l);
      const std::uint32_t* lv = net.line_begin(l);
      auto fixed = [&](std::uint32_t v) { return sys.vertex_unknown[v] == kNone; };
      std::uint32_t start = 0;  // a fixed vertex to start from, if any
      bool any_fixed = false;
      for (std::uint32_t p = 0; p < m; ++p)
        if (fixed(lv[p])) {
          start = p;
          any_fixed = true;
          break;
        }
      if (!any_fixed) {
        if (!net.line_closed[l])
          throw InvalidInput("line sweep: open line " + std::to_string(l) +
                             " has no boundary vertex at its ends (Theorem 2 violated)");
        seq.assign(lv, lv + m);
        emit(seq, family, kNone, kNone);
        continue;
      }
      if (!net.line_closed[l] && start != 0)
        throw InvalidInput("line sweep: open line " + std::to_string(l) +
                           " starts at an interior vertex (Theorem 2 violated)");
      // Cut at the fixed vertices: runs of unknowns between consecutive fixed vertices,
      // cyclically for a closed line.
      const std::uint32_t count = net.line_closed[l] ? m : m - start;
      std::uint32_t left = lv[start];
      seq.clear();
      for (std::uint32_t k = 1; k <= count; ++k) {
        if (!net.line_closed[l] && start + k >= m) break;
        const std::uint32_t v = lv[(start + k) % m];
        if (fixed(v)) {
          if (!seq.empty()) emit(seq, family, left, v);
          seq.clear();
          left = v;
        } else {
          seq.push_back(v);
        }
      }
      if (!seq.empty())
        throw InvalidInput("line sweep: open line " + std::to_string(l) +
                           " ends at an interior vertex (Theorem 2 violated)");
    }
    }
  };
  tbb::parallel_for(0, 6, [&](int phase) {
    PhaseOut& out = outs[static_cast<std::size_t>(phase)];
    try {
      build_phase(phase, out);
    } catch (...) {
      out.error = std::current_exception();
    }
  });
  for (const PhaseOut& out : outs)
    if (out.error) std::rethrow_exception(out.error);
  std::size_t total_pieces = 0;
  for (const PhaseOut& out : outs) total_pieces += out.pieces.size();
  s.pieces.reserve(total_pieces);
  for (int phase = 0; phase < 6; ++phase) {
    work();
    PhaseOut& out = outs[static_cast<std::size_t>(phase)];
    const auto row0 = static_cast<std::uint32_t>(out.base);
    const std::size_t first_piece = s.pieces.size();
    for (Piece p : out.pieces) {
      p.begin += row0;
      p.end += row0;
      s.pieces.push_back(p);
    }
    s.periodic += out.periodic;
    out = PhaseOut{};
    // Chunks of this phase.
    s.phase_chunk[static_cast<std::size_t>(phase)] =
        static_cast<std::uint32_t>(s.chunk_begin.size());
    std::uint32_t rows_in_chunk = kChunkRows;
    for (std::size_t p = first_piece; p < s.pieces.size(); ++p) {
      if (rows_in_chunk >= kChunkRows) {
        s.chunk_begin.push_back(static_cast<std::uint32_t>(p));
        rows_in_chunk = 0;
      }
      rows_in_chunk += s.pieces[p].end - s.pieces[p].begin;
    }
  }
  s.phase_chunk[6] = static_cast<std::uint32_t>(s.chunk_begin.size());
  s.chunk_begin.push_back(static_cast<std::uint32_t>(s.pieces.size()));
  s.setup_seconds = seconds_since(t0);
}

LineSweepSolver::~LineSweepSolver() = default;
LineSweepSolver::LineSweepSolver(LineSweepSolver&&) noexcept = default;
LineSweepSolver& LineSweepSolver::operator=(LineSweepSolver&&) noexcept = default;

double LineSweepSolver::setup_seconds() const { return impl_->setup_seconds; }
std::size_t LineSweepSolver::pieces() const { return impl_->pieces.size(); }
std::size_t LineSweepSolver::periodic_pieces() const { return impl_->periodic; }
std::size_t LineSweepSolver::rows() const { return impl_->rows.size() + impl_->rows_f.size(); }

std::size_t LineSweepSolver::bytes() const {
  const Impl& s = *impl_;
  return s.rows.capacity() * sizeof(Row) + s.rows_f.capacity() * sizeof(RowF) +
         s.z.capacity() * sizeof(double) + s.z_f.capacity() * sizeof(float) +
         s.pieces.capacity() * sizeof(Piece) +
         s.chunk_begin.capacity() * sizeof(std::uint32_t) + s.state.capacity() * sizeof(Vec2) +
         s.partial.capacity() * sizeof(double);
}

void LineSweepSolver::smooth(std::span<const Vec2> b, std::span<Vec2> x, bool reverse,
                             const std::function<void()>& between_phases) const {
  const Impl& s = *impl_;
  const std::size_t n = s.sys->unknowns();
  if (x.size() != n || b.size() != n)
    throw InvalidInput("line sweep smoother: " + std::to_string(x.size()) + " values and " +
                       std::to_string(b.size()) + " right sides for " + std::to_string(n) +
                       " unknowns");
  // In place on x: the rows skip fixed neighbours (state index >= n), so no state copy is
  // needed.
  s.sweep_on<true>(x.data(), b.data(), reverse, between_phases);
}

void LineSweepSolver::sweep(std::span<Vec2> x) {
  Impl& s = *impl_;
  s.refuse_single("sweep()");
  const std::size_t n = s.sys->unknowns();
  if (x.size() != n)
    throw InvalidInput("line sweep: " + std::to_string(x.size()) + " values for " +
                       std::to_string(n) + " unknowns");
  s.make_state();
  std::copy(x.begin(), x.end(), s.state.begin());
  s.sweep();
  std::copy(s.state.begin(), s.state.begin() + static_cast<std::ptrdiff_t>(n), x.begin());
}

SolveReport LineSweepSolver::solve(std::span<Vec2> x, const SolveControl& control) {
  control.validate();
  Impl& s = *impl_;
  s.refuse_single("solve()");
  const std::size_t n = s.sys->unknowns();
  if (x.size() != n)
    throw InvalidInput("line sweep: " + std::to_string(x.size()) + " values for " +
                       std::to_string(n) + " unknowns");
  SolveReport rep;
  rep.solver = "sweep";
  rep.setup_seconds = s.setup_seconds;
  const auto t0 = Clock::now();
  s.make_state();
  std::copy(x.begin(), x.end(), s.state.begin());
  double res = s.residual();
  rep.status = SolveStatus::MaxIterations;
  if (res <= control.tolerance) {
    rep.status = SolveStatus::Converged;
    rep.converged = true;
  }
  std::int64_t it = 0;
  while (!rep.converged && it < control.max_iterations) {
    s.sweep();
    ++it;
    const bool out_of_time = seconds_since(t0) > control.max_seconds;
    if (it % control.residual_every == 0 || it == control.max_iterations || out_of_time) {
      res = s.residual();
      if (detail::residual_says_stop(rep, res, it, control)) break;
    }
    if (out_of_time) {
      rep.status = SolveStatus::MaxSeconds;
      break;
    }
  }
  std::copy(s.state.begin(), s.state.begin() + static_cast<std::ptrdiff_t>(n), x.begin());
  rep.iterations = it;
  rep.relative_residual = res;
  rep.solve_seconds = seconds_since(t0);
  return rep;
}

}  // namespace isoparam
