// The solvers' storage: huge-page backed blocks (core/large_alloc.hpp) and the CSR matrix.
#include <gtest/gtest.h>

#include <cstdint>
#include <numeric>
#include <random>
#include <vector>

#include "isoparam/detail/large_alloc.hpp"
#include "solve/amg.hpp"

namespace isoparam::detail {
namespace {

TEST(LargeAlloc, BlocksAreAlignedWritableAndZeroWhenMapped) {
  for (std::size_t bytes : {std::size_t{1}, std::size_t{4096}, kLargePage - 8, kLargePage,
                            kLargePage + 1, 5 * kLargePage + 12345}) {
    SCOPED_TRACE(bytes);
    auto* p = static_cast<unsigned char*>(large_allocate(bytes));
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % alignof(std::max_align_t), 0u);
#if defined(__linux__)
    if (bytes >= kLargePage) {
      EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % kLargePage, 0u);
      // Fresh anonymous mappings read as zero: the first and last bytes of the block.
      EXPECT_EQ(p[0], 0);
      EXPECT_EQ(p[bytes - 1], 0);
    }
#endif
    p[0] = 1;
    p[bytes - 1] = 2;
    EXPECT_EQ(p[0] + p[bytes - 1], bytes == 1 ? 4 : 3);
    large_free(p, bytes);
  }
}

TEST(LargeAlloc, VectorsGrowAcrossTheThresholdAndKeepTheirValues) {
  LargeVector<std::int64_t> v;
  const std::size_t n = 3 * kLargePage / sizeof(std::int64_t) + 7;
  for (std::size_t i = 0; i < n; ++i) v.push_back(static_cast<std::int64_t>(i) * 3);
  for (std::size_t i = 0; i < n; i += 4099) ASSERT_EQ(v[i], static_cast<std::int64_t>(i) * 3);
  LargeVector<double> z(n, 0.0);  // value-initialized like std::vector
  EXPECT_EQ(std::accumulate(z.begin(), z.end(), 0.0), 0.0);
  LargeVector<double> copy = z;
  copy.back() = 1.0;
  EXPECT_EQ(z.back(), 0.0);
  EXPECT_THROW(large_allocate(static_cast<std::size_t>(-1) - 1), std::bad_alloc);
}

// The advice and the parallel backing change no byte, at any alignment, partly written or
// not (marching cubes calls them on a vector's reserved storage before resize()).
TEST(LargeAlloc, HugePageAdviceAndParallelBackingKeepContents) {
  const std::size_t n = 5 * kLargePage + 4097;
  std::vector<unsigned char> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<unsigned char>(i * 7 + 3);
  advise_huge_pages(v.data() + 3, n - 5);
  populate_parallel(v.data() + 1, n - 2);
  for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(v[i], static_cast<unsigned char>(i * 7 + 3)) << i;
  std::vector<double> fresh;
  fresh.reserve(n);
  advise_huge_pages(fresh.data(), n * sizeof(double));
  populate_parallel(fresh.data(), n * sizeof(double));
  fresh.resize(n);
  EXPECT_EQ(std::accumulate(fresh.begin(), fresh.end(), 0.0), 0.0);
  advise_huge_pages(nullptr, 0);
  populate_parallel(nullptr, 0);
  populate_parallel(v.data() + 5, 100);  // no whole page inside: nothing to do
  EXPECT_EQ(v[5], static_cast<unsigned char>(5 * 7 + 3));
}

TEST(SparseRowMatrix, TransposeAndEigenRoundTrip) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> col(0, 49);
  std::uniform_real_distribution<double> val(-1.0, 1.0);
  std::vector<Eigen::Triplet<double, int>> t;
  for (int i = 0; i < 80; ++i)
    for (int k = 0; k < 6; ++k) t.emplace_back(i, col(rng), val(rng));
  Eigen::SparseMatrix<double, Eigen::RowMajor, int> e(80, 50);
  e.setFromTriplets(t.begin(), t.end());
  const SparseRowMatrix m = from_eigen(e);
  ASSERT_EQ(m.rows(), 80);
  ASSERT_EQ(m.cols(), 50);
  ASSERT_EQ(m.nonZeros(), e.nonZeros());
  for (std::int64_t i = 0; i < m.rows(); ++i)
    for (int q = m.outerIndexPtr()[i]; q + 1 < m.outerIndexPtr()[i + 1]; ++q)
      ASSERT_LT(m.innerIndexPtr()[q], m.innerIndexPtr()[q + 1]);  // sorted, no repeats
  const Eigen::SparseMatrix<double> back = to_eigen(m);
  EXPECT_EQ((Eigen::SparseMatrix<double>(e) - back).norm(), 0.0);
  const SparseRowMatrix mt = transpose(m);
  ASSERT_EQ(mt.rows(), 50);
  ASSERT_EQ(mt.cols(), 80);
  const Eigen::SparseMatrix<double> et = Eigen::SparseMatrix<double>(e).transpose();
  EXPECT_EQ((et - to_eigen(mt)).norm(), 0.0);
  for (std::int64_t i = 0; i < mt.rows(); ++i)
    for (int q = mt.outerIndexPtr()[i]; q + 1 < mt.outerIndexPtr()[i + 1]; ++q)
      ASSERT_LT(mt.innerIndexPtr()[q], mt.innerIndexPtr()[q + 1]);
}

}  // namespace
}  // namespace isoparam::detail
