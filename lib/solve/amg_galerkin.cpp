// The multigrid's Galerkin products R A P: row-block parallel sparse products whose rows
// accumulate in a fixed order (the same bits for any thread count), and the restriction
// R = P^T's pattern they read.
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include "amg.hpp"
#include "amg_kernels.hpp"

namespace isoparam::detail::amg_kernels {
namespace {

static_assert(kRowBlock == 4096, "BlockRows indexes a row's block by a shift");
constexpr int kRowBlockShift = 12;
// A thread's arena takes chunks of kChunk entries (4 MiB of columns, 8 of values: whole
// huge pages), more where one block needs more. Chunks that started at 32k entries and
// doubled put their small ones in malloc's heap, which kept them: flatten's peak on the 1e6
// relief (2 threads, later in the call) rose by 10 B per vertex; with one size it is today's.
constexpr std::int64_t kChunk = std::int64_t{1} << 20;

// Rows of a CSR matrix, for a product's right factor.
struct CsrRows {
  const int* ptr;
  const int* col;
  const double* val;
  explicit CsrRows(const SparseRowMatrix& m)
      : ptr(m.outerIndexPtr()), col(m.innerIndexPtr()), val(m.valuePtr()) {}
  std::int64_t size(std::int64_t k) const { return ptr[k + 1] - ptr[k]; }
  const int* cols(std::int64_t k) const { return col + ptr[k]; }
  const double* vals(std::int64_t k) const { return val + ptr[k]; }
};

// A product's rows as it made them: blocks of kRowBlock rows, each block's entries
// contiguous in a chunk of the arena of the thread that computed it, at offsets local to
// the block (row i of block b starts at start[i + b], ends at start[i + b + 1]). No counting
// pass sizes it: A P is read in this form by R (A P), and R A P is copied once into its CSR.
struct BlockRows {
  struct Chunk {
    std::vector<int, LargeAllocator<int, true>> col;  // resize() writes nothing
    std::vector<double, LargeAllocator<double, true>> val;
    explicit Chunk(std::int64_t cap) : col(static_cast<std::size_t>(cap)), val(static_cast<std::size_t>(cap)) {}
  };
  std::int64_t rows = 0;
  LargeVector<int> start;  // rows + blocks entries
  std::vector<const int*> bcol;
  std::vector<const double*> bval;
  std::vector<Chunk> chunks;
  std::int64_t block_nnz(std::int64_t b) const {
    const std::int64_t end = std::min(rows, (b + 1) * kRowBlock);
    return start[static_cast<std::size_t>(end + b)];
  }
  std::int64_t base(std::int64_t k) const { return start[static_cast<std::size_t>(k + (k >> kRowBlockShift))]; }
  std::int64_t size(std::int64_t k) const {
    const std::size_t x = static_cast<std::size_t>(k + (k >> kRowBlockShift));
    return start[x + 1] - start[x];
  }
  const int* cols(std::int64_t k) const { return bcol[static_cast<std::size_t>(k >> kRowBlockShift)] + base(k); }
  const double* vals(std::int64_t k) const { return bval[static_cast<std::size_t>(k >> kRowBlockShift)] + base(k); }
};

// A thread's dense accumulator of the products' width (allocated once per Galerkin
// product, reset row by row: a row's result does not depend on which thread computes it).
struct Scratch {
  std::vector<double> acc;
  std::vector<char> used;
  std::vector<int> touched;
};
// A thread's arena: its chunks and the room left in the last.
struct Arena {
  std::vector<BlockRows::Chunk> chunks;
  std::int64_t used = 0, cap = 0;  // the current block's start in the last chunk; its size
};

// C = A * B (A's values through av: a scaled view's are formed here; B's rows through b),
// parallel over row blocks, in one pass. Each row accumulates in the fixed order of A's row
// and B's rows in a dense per-thread array, and its columns are sorted, so the result is
// the same for any number of threads. A block's rows go to its thread's arena; where its
// chunk has no room for the next row, the block so far moves to a new chunk (so a chunk
// is used to within a row, each of its huge pages written whole). The caller's hook runs
// before each block.
template <class AV, class B>
BlockRows product(const SparseRowMatrix& a, const AV& av, const B& b, std::int64_t m,
                  tbb::enumerable_thread_specific<Scratch>& scratch, const WorkHook& on_work, bool trim) {
  const std::int64_t n = a.rows();
  const std::int64_t nblocks = (n + kRowBlock - 1) / kRowBlock;
  const int* ap = a.outerIndexPtr();
  const int* ac = a.innerIndexPtr();
  BlockRows c;
  c.rows = n;
  c.start.resize(static_cast<std::size_t>(n + nblocks));
  c.bcol.resize(static_cast<std::size_t>(nblocks));
  c.bval.resize(static_cast<std::size_t>(nblocks));
  tbb::enumerable_thread_specific<Arena> arenas;
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    Scratch& sc = scratch.local();
    if (sc.acc.empty()) {
      sc.acc.assign(static_cast<std::size_t>(m), 0.0);
      sc.used.assign(static_cast<std::size_t>(m), 0);
      sc.touched.resize(static_cast<std::size_t>(m) + 1);  // one past: the branch-free store
    }
    double* acc = sc.acc.data();
    char* used = sc.used.data();
    int* touched = sc.touched.data();
    Arena& arena = arenas.local();
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      work(on_work);
      const std::int64_t lo = blk * kRowBlock, hi = std::min(n, lo + kRowBlock);
      int* out_c = nullptr;
      double* out_v = nullptr;
      if (!arena.chunks.empty()) {
        out_c = arena.chunks.back().col.data() + arena.used;
        out_v = arena.chunks.back().val.data() + arena.used;
      }
      int* start = c.start.data() + lo + blk;
      int o = 0;  // the block's entries so far
      for (std::int64_t i = lo; i < hi; ++i) {
        start[i - lo] = o;
        int nt = 0;
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const double w = av(i, q);
          const int k = ac[q];
          const int* bc = b.cols(k);
          const double* bv = b.vals(k);
          const std::int64_t len = b.size(k);
          for (std::int64_t z = 0; z < len; ++z) {
            const int j = bc[z];
            touched[nt] = j;  // kept where j is new (branch-free: which is unpredictable)
            nt += used[j] ^ 1;
            used[j] = 1;
            acc[j] += w * bv[z];
          }
        }
        if (o > std::numeric_limits<int>::max() - nt) throw std::runtime_error("multigrid: operator too large");
        if (arena.cap - arena.used - o < nt) {
          // The chunk is full: the block so far moves to a new one (the old one's unused
          // tail is less than a row; its copy of the block's rows is the only waste).
          const std::int64_t cap = std::max<std::int64_t>(kChunk, 2 * (std::int64_t{o} + nt));
          BlockRows::Chunk& ch = arena.chunks.emplace_back(cap);
          std::copy_n(out_c, o, ch.col.data());
          std::copy_n(out_v, o, ch.val.data());
          out_c = ch.col.data();
          out_v = ch.val.data();
          arena.used = 0;
          arena.cap = cap;
        }
        if (nt <= 32) {  // rows have a few dozen entries: insertion sort
          for (int x = 1; x < nt; ++x) {
            const int t = touched[x];
            int y = x;
            for (; y > 0 && touched[y - 1] > t; --y) touched[y] = touched[y - 1];
            touched[y] = t;
          }
        } else {
          std::sort(touched, touched + nt);
        }
        for (int x = 0; x < nt; ++x) {
          // Structural zeros are kept (callers rely on the pattern).
          const int j = touched[x];
          out_c[o] = j;
          out_v[o] = acc[j];
          ++o;
          acc[j] = 0.0;
          used[j] = 0;
        }
      }
      start[hi - lo] = o;
      c.bcol[static_cast<std::size_t>(blk)] = out_c;
      c.bval[static_cast<std::size_t>(blk)] = out_v;
      arena.used += o;
    }
  });
  for (Arena& arena : arenas) {
    if (arena.chunks.empty() || !trim) {
      for (BlockRows::Chunk& ch : arena.chunks) c.chunks.push_back(std::move(ch));
      continue;
    }
    // The last chunk's rows into one of their size (trim: A P, which R (A P) reads while
    // it makes the setup's peak): a chunk in part written holds its last huge page whole,
    // up to 2 MiB per array and thread; the exact block's tail is on small pages
    // (large_alloc.hpp). The setup's peak on the 1e6 relief at 2 threads: 398 -> 392 MiB.
    BlockRows::Chunk& last = arena.chunks.back();
    const int* from = last.col.data();
    const std::int64_t used = arena.used;
    BlockRows::Chunk exact(used);
    for (std::int64_t blk = 0; blk < nblocks; ++blk) {  // its blocks, the hook before each
      const auto x = static_cast<std::size_t>(blk);
      if (c.bcol[x] >= from && c.bcol[x] < from + used) {
        work(on_work);
        const std::ptrdiff_t d = c.bcol[x] - from;
        const std::int64_t nnz = c.block_nnz(blk);
        std::copy_n(c.bcol[x], nnz, exact.col.data() + d);
        std::copy_n(c.bval[x], nnz, exact.val.data() + d);
        c.bcol[x] = exact.col.data() + d;
        c.bval[x] = exact.val.data() + d;
      }
    }
    last = std::move(exact);
    for (BlockRows::Chunk& ch : arena.chunks) c.chunks.push_back(std::move(ch));
  }
  return c;
}

// The CSR of a product's rows (its one copy), rows in parallel.
SparseRowMatrix to_csr(const BlockRows& c, std::int64_t m, const WorkHook& on_work) {
  const std::int64_t n = c.rows;
  const std::int64_t nblocks = (n + kRowBlock - 1) / kRowBlock;
  std::vector<std::int64_t> base(static_cast<std::size_t>(nblocks) + 1, 0);
  for (std::int64_t b = 0; b < nblocks; ++b)
    base[static_cast<std::size_t>(b + 1)] = base[static_cast<std::size_t>(b)] + c.block_nnz(b);
  if (base.back() > std::numeric_limits<int>::max()) throw std::runtime_error("multigrid: operator too large");
  SparseRowMatrix out(n, m);
  out.resizeNonZeros(base.back());
  int* cp = out.outerIndexPtr();
  int* cc = out.innerIndexPtr();
  double* cv = out.valuePtr();
  tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nblocks, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
    for (std::int64_t b = r.begin(); b < r.end(); ++b) {
      work(on_work);
      const std::int64_t lo = b * kRowBlock, hi = std::min(n, lo + kRowBlock);
      const auto o = static_cast<int>(base[static_cast<std::size_t>(b)]);
      const int* start = c.start.data() + lo + b;
      for (std::int64_t i = lo; i < hi; ++i) cp[i + 1] = o + start[i - lo + 1];
      const std::int64_t nnz = c.block_nnz(b);
      std::copy_n(c.bcol[static_cast<std::size_t>(b)], nnz, cc + o);
      std::copy_n(c.bval[static_cast<std::size_t>(b)], nnz, cv + o);
    }
  });
  return out;
}

// R A P: A P, then R (A P), then its CSR once A P is freed (the copy then never coexists
// with A P, the setup's peak). One scratch per thread serves both products (both are P's
// width).
// Measured against two passes per product (a counting pass, ~30 % of the CPU, sizing each
// product exactly; then the numeric one, rows of up to 48 products summed by an insertion
// sort of their products, 30 % of the instructions; the serial transpose with values, then a
// search of each entry's place in P): the same bits; Example 1 at 1.1e6, one thread
// (multigrid_bench example1_760/multigrid_setup/1, the Galerkin phase), 0.50-0.58 ->
// 0.22-0.31 s, two threads 0.26-0.30 -> 0.15-0.18 s (docs/benchmarks.md). The branch-free
// `touched` store: 8 % of the products' CPU.
template <class RV>
SparseRowMatrix rap(const SparseRowMatrix& r, const RV& rv, const SparseRowMatrix& a,
                    const SparseRowMatrix& p, const WorkHook& on_work) {
  tbb::enumerable_thread_specific<Scratch> scratch;
  BlockRows c;
  {
    const BlockRows ap = with_values(
        a, [&](const auto& val) { return product(a, val, CsrRows(p), p.cols(), scratch, on_work, true); });
    c = product(r, rv, ap, p.cols(), scratch, on_work, false);
  }
  return to_csr(c, p.cols(), on_work);
}

}  // namespace

// The Galerkin operator R A P with R's own values.
SparseRowMatrix galerkin(const SparseRowMatrix& r, const SparseRowMatrix& a,
                         const SparseRowMatrix& p, const WorkHook& on_work) {
  return rap(r, PlainValues{r.valuePtr()}, a, p, on_work);
}

namespace {
// R's values read from P where they sit (TransposeValues' positions): the same doubles.
struct TransposedValues {
  const int* rcol;
  const int* pptr;
  const std::uint8_t* off;
  const int* at;
  const double* pv;
  double operator()(std::int64_t, std::int64_t q) const {
    return off ? pv[pptr[rcol[q]] + off[q]] : pv[at[q]];
  }
};
}  // namespace

SparseRowMatrix galerkin(const SparseRowMatrix& r, const SparseRowMatrix& a,
                         const SparseRowMatrix& p, const std::uint8_t* r_off, const int* r_at,
                         const WorkHook& on_work) {
  const TransposedValues rv{r.innerIndexPtr(), p.outerIndexPtr(), r_off, r_at, p.valuePtr()};
  return rap(r, rv, a, p, on_work);
}

// A counting sort by column over fixed parts of P's rows, counted and then scattered in
// parallel (each part's rows go after the earlier parts' in every column: the transpose is
// one matrix whatever the parts), writing each entry's place in P as it goes: one pass over
// P, where the transpose with its values and a search of each entry's place in P's row after
// it took two (and the values, then dropped).
void restriction(const SparseRowMatrix& p, SparseRowMatrix& r, Places& off, LargeVector<int>& at,
                 const WorkHook& on_work) {
  if (p.is_view()) throw std::invalid_argument("restriction: not of a scaled view");
  const std::int64_t n = p.rows(), m = p.cols(), nnz = p.nonZeros();
  const int* pp = p.outerIndexPtr();
  const int* pc = p.innerIndexPtr();
  std::int64_t widest = 0;  // p's longest row
  for (std::int64_t i = 0; i < n; ++i) widest = std::max<std::int64_t>(widest, pp[i + 1] - pp[i]);
  const bool in_row = widest <= 255;
  r = SparseRowMatrix(m, n);
  r.resizeNonZeros(nnz);
  r.drop_values();  // (mapped, never written: no page of it was touched)
  if (in_row) {
    LargeVector<int>().swap(at);
    off.resize(static_cast<std::size_t>(nnz));
  } else {
    Places().swap(off);
    at.resize(static_cast<std::size_t>(nnz));
  }
  int* rp = r.outerIndexPtr();
  int* rc = r.innerIndexPtr();
  const std::int64_t parts = std::clamp<std::int64_t>(
      std::min<std::int64_t>(tbb::this_task_arena::max_concurrency(), n / kSerialRows), 1, 8);
  std::vector<std::vector<int>> next(static_cast<std::size_t>(parts));
  auto part_rows = [&](std::int64_t t) { return std::pair{n * t / parts, n * (t + 1) / parts}; };
  tbb::parallel_for(std::int64_t{0}, parts, [&](std::int64_t t) {
    std::vector<int>& cnt = next[static_cast<std::size_t>(t)];
    cnt.assign(static_cast<std::size_t>(m), 0);
    const auto [lo, hi] = part_rows(t);
    for (std::int64_t b0 = lo; b0 < hi; b0 += kSerialRows) {
      work(on_work);
      const int* c0 = pc + pp[b0];
      const int* c1 = pc + pp[std::min(hi, b0 + kSerialRows)];
      for (const int* x = c0; x < c1; ++x) ++cnt[static_cast<std::size_t>(*x)];
    }
  });
  work(on_work);
  int o = 0;
  for (std::int64_t c = 0; c < m; ++c) {
    rp[c] = o;
    for (std::int64_t t = 0; t < parts; ++t) {
      int& x = next[static_cast<std::size_t>(t)][static_cast<std::size_t>(c)];
      const int k = x;
      x = o;
      o += k;
    }
  }
  rp[m] = o;
  tbb::parallel_for(std::int64_t{0}, parts, [&](std::int64_t t) {
    int* nx = next[static_cast<std::size_t>(t)].data();
    const auto [lo, hi] = part_rows(t);
    for (std::int64_t b0 = lo; b0 < hi; b0 += kSerialRows) {
      work(on_work);
      for (std::int64_t i = b0; i < std::min(hi, b0 + kSerialRows); ++i)
        for (int q = pp[i]; q < pp[i + 1]; ++q) {
          const int x = nx[pc[q]]++;
          rc[x] = static_cast<int>(i);
          if (in_row)
            off[static_cast<std::size_t>(x)] = static_cast<std::uint8_t>(q - pp[i]);
          else
            at[static_cast<std::size_t>(x)] = q;
        }
    }
  });
}

}  // namespace isoparam::detail::amg_kernels
