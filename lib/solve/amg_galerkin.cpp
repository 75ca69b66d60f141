// The multigrid's Galerkin products R A P: row-block parallel sparse products whose rows
// accumulate in a fixed order (the same bits for any thread count), and the restriction
// R = P^T's pattern they read.
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <utility>
#include <vector>

#include "amg.hpp"
#include "amg_kernels.hpp"

namespace isoparam::detail::amg_kernels {
namespace {

// Rows per block of a product (BlockRows indexes a row's block by a shift). 1024, not the
// 4096 of the row loops: a block's rows wait in its thread's buffer before they go to the
// shared chunks, and on the 1e5 relief two threads' buffers of 4096 rows were ~2 MB of the
// setup's peak: flatten's peak there 439-442 -> 429-438 B per vertex, the 1e6 relief's
// 391-394 either way, the Galerkin phase unchanged (1.1e6, 1 and 2 threads; 1.1e5).
// Alternated with main's binaries, three times.
constexpr int kBlockShift = 10;
constexpr std::int64_t kBlock = std::int64_t{1} << kBlockShift;
// A product's first chunk (SharedChunks): whole huge pages. (Per-thread chunks that started
// at 32k entries and doubled put their small ones in malloc's heap, which kept them:
// flatten's peak on the 1e6 relief, 2 threads, later in the call, rose by 10 B per vertex.)
constexpr std::int64_t kChunkWords = std::int64_t{3} << 19;  // 12 MiB, then each twice the last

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

// A product's rows as it made them: blocks of kBlock rows, each block's entries
// contiguous in a chunk of the arena of the thread that computed it, at offsets local to
// the block (row i of block b starts at start[i + b], ends at start[i + b + 1]). No counting
// pass sizes it: A P is read in this form by R (A P), and R A P is copied once into its CSR.
struct BlockRows {
  // One of the product's chunks of 8-byte words (huge pages: large_alloc.hpp; or a spare
  // block of the setup's), shared by its threads: each block's columns (padded to a whole
  // word), then its values.
  struct Chunk {
    LargeBlock block;
    double* w = nullptr;
    std::int64_t cap = 0;  // words
    explicit Chunk(std::int64_t words) : block(static_cast<std::size_t>(words) * sizeof(double)), w(block.as<double>()), cap(words) {}
    explicit Chunk(LargeBlock&& b)
        : block(std::move(b)), w(block.as<double>()), cap(static_cast<std::int64_t>(block.bytes() / sizeof(double))) {}
  };
  std::int64_t rows = 0;
  LargeVector<int> start;  // rows + blocks entries
  std::vector<const int*> bcol;
  std::vector<const double*> bval;
  std::vector<Chunk> chunks;
  std::int64_t nonzeros() const {
    std::int64_t s = 0;
    for (std::int64_t b = 0; b * kBlock < rows; ++b) s += block_nnz(b);
    return s;
  }
  std::int64_t block_nnz(std::int64_t b) const {
    const std::int64_t end = std::min(rows, (b + 1) * kBlock);
    return start[static_cast<std::size_t>(end + b)];
  }
  std::int64_t base(std::int64_t k) const { return start[static_cast<std::size_t>(k + (k >> kBlockShift))]; }
  std::int64_t size(std::int64_t k) const {
    const std::size_t x = static_cast<std::size_t>(k + (k >> kBlockShift));
    return start[x + 1] - start[x];
  }
  const int* cols(std::int64_t k) const { return bcol[static_cast<std::size_t>(k >> kBlockShift)] + base(k); }
  const double* vals(std::int64_t k) const { return bval[static_cast<std::size_t>(k >> kBlockShift)] + base(k); }
  // Its rows for a product's right factor (a view a kernel copies into its locals).
  struct View {
    const int* start;
    const int* const* bcol;
    const double* const* bval;
    std::int64_t at(std::int64_t k) const { return k + (k >> kBlockShift); }
    std::int64_t size(std::int64_t k) const { return start[at(k) + 1] - start[at(k)]; }
    const int* cols(std::int64_t k) const { return bcol[k >> kBlockShift] + start[at(k)]; }
    const double* vals(std::int64_t k) const { return bval[k >> kBlockShift] + start[at(k)]; }
  };
  View view() const { return {start.data(), bcol.data(), bval.data()}; }
};
inline CsrRows rows_view(const CsrRows& b) { return b; }
inline BlockRows::View rows_view(const BlockRows& b) { return b.view(); }

// A thread's dense accumulator of the products' width (allocated once per Galerkin
// product, reset row by row: a row's result does not depend on which thread computes it),
// and its block's rows before they go to the product's chunks.
struct Scratch {
  LargeVector<double> acc;
  std::vector<char> used;
  LargeVector<int> touched;
  std::vector<int> col;
  std::vector<double> val;
};
// The products' chunks, shared by their threads: a finished block takes the next words of
// the last chunk (a lock per block of kBlock rows), or a new chunk twice the last's size;
// R (A P) goes on in A P's last chunk. The first chunks are the prolongator's work arrays
// (`spare`: A's size, written, so resident): on Example 1 at 1.1e6 they hold level 0's A P
// (67 MB) and level 1's two products (26 MB), which took fresh pages before, whose first
// touch costs 0.1-0.2 ms per MB on this VM (~15 ms of the setup; not resolved in its wall
// time at load 5-7). flatten's peak is unchanged (1e6 relief 382-384 B per vertex). With a chunk per thread (before), each thread's
// last left the last huge page of its columns and of its values in part written, resident
// whole: up to 2 MiB per array, thread and product; now one for both products. The
// block's copy from the thread's buffer (in cache) is the price.
struct SharedChunks {
  std::vector<BlockRows::Chunk>* chunks = nullptr;  // the product's, the last one filling
  SpareBlocks* spare = nullptr;  // written blocks to fill first (the prolongator's)
  std::size_t next_spare = 0;
  std::mutex lock;
  std::int64_t used = 0, cap = 0, next = kChunkWords;
  double* take(std::int64_t words) {
    std::lock_guard<std::mutex> hold(lock);
    if (cap - used < words) {
      bool adopted = false;
      while (spare && next_spare < spare->size()) {
        LargeBlock& b = (*spare)[next_spare++];
        if (static_cast<std::int64_t>(b.bytes() / sizeof(double)) >= words) {
          chunks->emplace_back(std::move(b));
          adopted = true;
          break;
        }
      }
      if (!adopted) {
        const std::int64_t size = std::max(next, words);
        chunks->emplace_back(size);
        next = 2 * size;
      }
      used = 0;
      cap = chunks->back().cap;
    }
    double* at = chunks->back().w + used;
    used += words;
    return at;
  }
};

// C = A * B (A's values through av: a scaled view's are formed here; B's rows through b),
// parallel over row blocks, in one pass. Each row accumulates in the fixed order of A's row
// and B's rows in a dense per-thread array, and its columns are sorted (`sorted`) or in
// the order first met, so the result is the same for any number of threads. A block's rows
// go to its thread's buffer, then to the product's shared chunks. The caller's hook runs
// before each block.
template <class AV, class B>
void product(const SparseRowMatrix& a, const AV& av, const B& b, std::int64_t m,
             tbb::enumerable_thread_specific<Scratch>& scratch, SharedChunks& shared, BlockRows& c,
             const WorkHook& on_work, bool sorted) {
  const std::int64_t n = a.rows();
  const std::int64_t nblocks = (n + kBlock - 1) / kBlock;
  c.rows = n;
  c.start.resize(static_cast<std::size_t>(n + nblocks));
  c.bcol.resize(static_cast<std::size_t>(nblocks));
  c.bval.resize(static_cast<std::size_t>(nblocks));
  shared.chunks = &c.chunks;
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
    // Locals, not the captures: the char stores to `used` may alias anything reached
    // through a reference, which the compiler then reloads at every product.
    const int* ap = a.outerIndexPtr();
    const int* ac = a.innerIndexPtr();
    const AV val = av;
    const auto rows = rows_view(b);
    for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
      work(on_work);
      const std::int64_t lo = blk * kBlock, hi = std::min(n, lo + kBlock);
      int* out_c = sc.col.data();
      double* out_v = sc.val.data();
      std::int64_t room = static_cast<std::int64_t>(sc.col.size());
      int* start = c.start.data() + lo + blk;
      int o = 0;  // the block's entries so far
      for (std::int64_t i = lo; i < hi; ++i) {
        start[i - lo] = o;
        int nt = 0;
        for (int q = ap[i]; q < ap[i + 1]; ++q) {
          const double w = val(i, q);
          const int k = ac[q];
          const int* bc = rows.cols(k);
          const double* bv = rows.vals(k);
          const std::int64_t len = rows.size(k);
          for (std::int64_t z = 0; z < len; ++z) {
            const int j = bc[z];
            touched[nt] = j;  // kept where j is new (branch-free: which is unpredictable)
            nt += used[j] ^ 1;
            used[j] = 1;
            acc[j] += w * bv[z];
          }
        }
        if (o > std::numeric_limits<int>::max() - nt) throw std::runtime_error("multigrid: operator too large");
        if (room - o < nt) {  // the buffer grows (kept for the thread's next blocks)
          room = std::max<std::int64_t>(std::int64_t{1} << 12, 2 * (std::int64_t{o} + nt));
          sc.col.resize(static_cast<std::size_t>(room));
          sc.val.resize(static_cast<std::size_t>(room));
          out_c = sc.col.data();
          out_v = sc.val.data();
        }
        if (sorted && nt <= 32) {
          // Rows have a few dozen entries: each column goes to its rank among the row's
          // (distinct) columns, counted without a branch (an insertion sort's compares
          // mispredict).
          for (int x = 0; x < nt; ++x) {
            const int j = touched[x];
            int rank = 0;
            for (int y = 0; y < nt; ++y) rank += touched[y] < j ? 1 : 0;
            out_c[o + rank] = j;
            out_v[o + rank] = acc[j];
            acc[j] = 0.0;
            used[j] = 0;
          }
          o += nt;
          continue;
        }
        // Unsorted: columns in the order first met (A P: R (A P) sums each of its columns
        // over A P's rows in R's row order, one term per row of A P, whatever the order
        // inside it).
        if (sorted) std::sort(touched, touched + nt);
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
      const std::int64_t col_words = (std::int64_t{o} + 1) / 2;
      double* at = shared.take(col_words + o);
      int* to_c = reinterpret_cast<int*>(at);
      std::copy_n(out_c, o, to_c);
      std::copy_n(out_v, o, at + col_words);
      c.bcol[static_cast<std::size_t>(blk)] = to_c;
      c.bval[static_cast<std::size_t>(blk)] = at + col_words;
    }
  });
}

// The CSR of a product's rows (its one copy), rows in parallel.
SparseRowMatrix to_csr(const BlockRows& c, std::int64_t m, const WorkHook& on_work) {
  const std::int64_t n = c.rows;
  const std::int64_t nblocks = (n + kBlock - 1) / kBlock;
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
      const std::int64_t lo = b * kBlock, hi = std::min(n, lo + kBlock);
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
// `touched` store: 8 % of the products' CPU. Then (2026-12-24, the same bits): A P's rows
// left unsorted, R A P's columns placed by their rank instead of an insertion sort, the
// kernel's pointers in locals (the char stores had the compiler reload them at every
// product), the chunks shared: the Galerkin phase, one thread, 0.0225 -> 0.0189 s at
// 1.1e5 (best of 20), 0.320 -> 0.278 s at 1.1e6 (best of 9, load 4-6), two threads
// 0.326 -> 0.270 s; flatten's peak on the 1e5 relief 455-474 -> 440-444 B per vertex, the
// 1e6 relief's 381-384 either way (old and new binaries alternated).
template <class RV>
SparseRowMatrix rap(const SparseRowMatrix& r, const RV& rv, const SparseRowMatrix& a,
                    const SparseRowMatrix& p, const WorkHook& on_work, SpareBlocks* spare) {
  tbb::enumerable_thread_specific<Scratch> scratch;
  SharedChunks shared;
  shared.spare = spare;
  BlockRows c;
  {
    BlockRows ap;
    with_values(a, [&](const auto& val) {
      product(a, val, CsrRows(p), p.cols(), scratch, shared, ap, on_work, false);
    });
    if (!ap.chunks.empty()) {  // (R (A P) fills it on; A P's rows there stay until c goes)
      c.chunks.push_back(std::move(ap.chunks.back()));
      ap.chunks.pop_back();
    }
    product(r, rv, ap, p.cols(), scratch, shared, c, on_work, true);
  }
  return to_csr(c, p.cols(), on_work);
}

}  // namespace

// The Galerkin operator R A P with R's own values.
SparseRowMatrix galerkin(const SparseRowMatrix& r, const SparseRowMatrix& a,
                         const SparseRowMatrix& p, const WorkHook& on_work) {
  return rap(r, PlainValues{r.valuePtr()}, a, p, on_work, nullptr);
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
                         const WorkHook& on_work, SpareBlocks* spare) {
  const TransposedValues rv{r.innerIndexPtr(), p.outerIndexPtr(), r_off, r_at, p.valuePtr()};
  return rap(r, rv, a, p, on_work, spare);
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
