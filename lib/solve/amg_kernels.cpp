// The multigrid's sparse kernels: conversions, the transpose, products and residuals of
// (u, v) pairs, deterministic norms, and the block Gauss-Seidel smoother.
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/SparseCore>
#include <algorithm>
#include <type_traits>
#include <atomic>
#include <stdexcept>
#include <string>

#include "amg.hpp"
#include "amg_kernels.hpp"

namespace isoparam::detail {
using namespace amg_kernels;

SparseRowMatrix from_eigen(const Eigen::SparseMatrix<double, Eigen::RowMajor, int>& m) {
  SparseRowMatrix r(m.rows(), m.cols());
  r.resizeNonZeros(m.nonZeros());
  std::int64_t o = 0;
  for (Eigen::Index i = 0; i < m.outerSize(); ++i) {
    std::vector<std::pair<int, double>> row;  // uncompressed input: entries in any order
    for (Eigen::SparseMatrix<double, Eigen::RowMajor, int>::InnerIterator it(m, i); it; ++it)
      row.emplace_back(static_cast<int>(it.col()), it.value());
    std::sort(row.begin(), row.end(), [](const auto& x, const auto& y) { return x.first < y.first; });
    for (const auto& [c, v] : row) {
      r.innerIndexPtr()[o] = c;
      r.valuePtr()[o] = v;
      ++o;
    }
    r.outerIndexPtr()[i + 1] = static_cast<int>(o);
  }
  return r;
}

Eigen::SparseMatrix<double> to_eigen(const SparseRowMatrix& m) {
  std::vector<Eigen::Triplet<double, int>> t;
  t.reserve(static_cast<std::size_t>(m.nonZeros()));
  with_values(m, [&](const auto& val) {
    for (std::int64_t i = 0; i < m.rows(); ++i)
      for (int q = m.outerIndexPtr()[i]; q < m.outerIndexPtr()[i + 1]; ++q)
        t.emplace_back(static_cast<int>(i), m.innerIndexPtr()[q], val(i, q));
  });
  Eigen::SparseMatrix<double> e(m.rows(), m.cols());
  e.setFromTriplets(t.begin(), t.end());
  e.makeCompressed();
  return e;
}

// Counting sort by column: rows are visited in order, so each row of the transpose comes
// out with its columns sorted; serial (a fraction of the setup: 0.05 s of 1.4 s at 1.1e6).
SparseRowMatrix transpose(const SparseRowMatrix& m, const WorkHook& on_work) {
  if (m.is_view()) throw std::invalid_argument("transpose: not of a scaled view");
  SparseRowMatrix t(m.cols(), m.rows());
  t.resizeNonZeros(m.nonZeros());
  int* tp = t.outerIndexPtr();
  const int* mp = m.outerIndexPtr();
  const int* mc = m.innerIndexPtr();
  const double* mv = m.valuePtr();
  for (std::int64_t q = 0; q < m.nonZeros(); ++q) ++tp[mc[q] + 1];
  for (std::int64_t c = 0; c < m.cols(); ++c) tp[c + 1] += tp[c];
  LargeVector<int> next(tp, tp + m.cols());
  work(on_work);
  for (std::int64_t i = 0; i < m.rows(); ++i) {
    if (i % kSerialRows == 0) work(on_work);
    for (int q = mp[i]; q < mp[i + 1]; ++q) {
      const int o = next[static_cast<std::size_t>(mc[q])]++;
      t.innerIndexPtr()[o] = static_cast<int>(i);
      t.valuePtr()[o] = mv[q];
    }
  }
  return t;
}

void spmv_pairs(const SparseRowMatrix& a, const double* x, double* y) {
  parallel_rows(a.rows(), [&](std::int64_t r0, std::int64_t r1) { spmv_rows(a, x, y, r0, r1); });
}

void residual_pairs(const SparseRowMatrix& a, const double* b, const double* x, double* r) {
  residual_rows(a, b, x, r);
}

std::array<double, 2> norms2_pairs(const double* x, std::int64_t n, const double* d) {
  if (!d) return dots_pairs(x, x, n);
  return block_sums(n, [&](std::int64_t i) {
    const double w = 1.0 / d[i];
    const double u = w * x[2 * i], v = w * x[2 * i + 1];
    return std::array<double, 2>{u * u, v * v};
  });
}

namespace amg_kernels {

std::array<double, 2> dots_pairs(const double* x, const double* y, std::int64_t n) {
  return block_sums(n, [&](std::int64_t i) {
    return std::array<double, 2>{x[2 * i] * y[2 * i], x[2 * i + 1] * y[2 * i + 1]};
  });
}

// ---------------------------------------------------------------------------------------
// Block Gauss-Seidel: rows in fixed blocks; inside a block the newest values, across
// blocks the values from before the sweep. The result depends on the blocks only.
namespace {

class BlockGaussSeidel final : public PairSmoother {
 public:
  BlockGaussSeidel(const SparseRowMatrix& a, std::int64_t block) : a_(a), block_(block) {
    const std::int64_t n = a.rows();
    inv_diag_.assign(static_cast<std::size_t>(n), 0.0);
    const int* ptr = a.outerIndexPtr();
    const int* col = a.innerIndexPtr();
    std::atomic<bool> zero{false};  // any zero diagonal (order-free: a flag)
    with_values(a, [&](const auto& val) {
      parallel_rows(n, [&](std::int64_t r0, std::int64_t r1) {
        bool z = false;
        for (std::int64_t i = r0; i < r1; ++i) {
          double d = 0.0;
          for (int q = ptr[i]; q < ptr[i + 1]; ++q)
            if (col[q] == i) d = val(i, q);
          z |= d == 0.0;
          inv_diag_[static_cast<std::size_t>(i)] = d != 0.0 ? 1.0 / d : 0.0;
        }
        if (z) zero.store(true, std::memory_order_relaxed);
      });
    });
    if (zero.load()) throw std::runtime_error("multigrid: zero diagonal in a coarse operator");
    old_.assign(static_cast<std::size_t>(2 * n), 0.0);
  }
  void pre(const double* b, double* x) const override {
    with_values(a_, [&](const auto& val) { sweep<false>(val, b, x, false); });
  }
  void post(const double* b, double* x) const override {
    with_values(a_, [&](const auto& val) { sweep<false>(val, b, x, true); });
  }
  void pre_from_zero(const double* b, double* x, std::int64_t) const override {
    with_values(a_, [&](const auto& val) { sweep<true>(val, b, x, false); });
  }
  std::string name() const override { return "block-gauss-seidel"; }

 private:
  // kZero: x is all zero before the sweep (it is not read: the block's rows not yet
  // updated and every other block count as zero), so neither x nor its copy is touched.
  template <bool kZero, class V>
  void sweep(const V& val, const double* b, double* x, bool reverse) const {
    const std::int64_t n = a_.rows();
    double* old = old_.data();
    if constexpr (!kZero) {
      tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, 2 * n, 1 << 15),
                        [&](const tbb::blocked_range<std::int64_t>& r) {
                          std::copy(x + r.begin(), x + r.end(), old + r.begin());
                        });
    }
    const int* ptr = a_.outerIndexPtr();
    const int* col = a_.innerIndexPtr();
    const std::int64_t nb = (n + block_ - 1) / block_;
    tbb::parallel_for(tbb::blocked_range<std::int64_t>(0, nb, 1), [&](const tbb::blocked_range<std::int64_t>& r) {
      for (std::int64_t blk = r.begin(); blk < r.end(); ++blk) {
        const std::int64_t lo = blk * block_, hi = std::min(n, lo + block_);
        for (std::int64_t s = 0; s < hi - lo; ++s) {
          const std::int64_t i = reverse ? hi - 1 - s : lo + s;
          double su = b[2 * i], sv = b[2 * i + 1];
          for (int q = ptr[i]; q < ptr[i + 1]; ++q) {
            const std::int64_t j = col[q];
            if (j == i) continue;
            const bool in_block = j >= lo && j < hi;
            if constexpr (kZero) {
              if (!in_block || (reverse ? j < i : j > i)) continue;  // still zero
            }
            const double* src = in_block ? x : old;
            const double w = val(i, q);
            su -= w * src[2 * j];
            sv -= w * src[2 * j + 1];
          }
          const double id = inv_diag_[static_cast<std::size_t>(i)];
          x[2 * i] = su * id;
          x[2 * i + 1] = sv * id;
        }
      }
    });
  }
  const SparseRowMatrix& a_;
  std::int64_t block_;
  LargeVector<double> inv_diag_;
  mutable Pairs old_;
};

}  // namespace

std::unique_ptr<PairSmoother> make_block_gauss_seidel(const SparseRowMatrix& a, std::int64_t block) {
  return std::make_unique<BlockGaussSeidel>(a, block);
}

// ---------------------------------------------------------------------------------------
// R's values from P's at their places (amg_galerkin.cpp: restriction).
std::vector<float, LargeAllocator<float, true>> restriction_values(const SparseRowMatrix& r,
                                                                  const SparseRowMatrix& p,
                                                                  const std::uint8_t* off,
                                                                  const int* at,
                                                                  const float* pval) {
  std::vector<float, LargeAllocator<float, true>> v(static_cast<std::size_t>(r.nonZeros()));
  const int* rp = r.outerIndexPtr();
  const int* rc = r.innerIndexPtr();
  const int* pp = p.outerIndexPtr();
  float* out = v.data();
  parallel_rows(r.rows(), [&](std::int64_t r0, std::int64_t r1) {
    for (int q = rp[r0]; q < rp[r1]; ++q) out[q] = pval[off ? pp[rc[q]] + off[q] : at[q]];
  });
  return v;
}

}  // namespace amg_kernels
}  // namespace isoparam::detail
