// The block-ILU(0) GMRES solver of dewing::fv against exact linear algebra.
#include <gtest/gtest.h>

#include <random>

#include <Eigen/SparseLU>

#include "dewing/fv/linear_solver.h"

using namespace dewing;
using namespace dewing::fv;

namespace {
// 4x4-block matrix on a ring of n blocks (each coupled to its two neighbours, plus the
// optional wrap-around that makes ILU(0) inexact), diagonally dominant.
SpMat block_ring(int n, bool wrap, unsigned seed) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Triplet> t;
  auto block = [&](int i, int j, double diag) {
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) t.emplace_back(4 * i + a, 4 * j + b, u(gen) + (a == b ? diag : 0));
  };
  for (int i = 0; i < n; ++i) {
    block(i, i, 12.0);
    if (i + 1 < n || wrap) {
      block(i, (i + 1) % n, 0.0);
      block((i + 1) % n, i, 0.0);
    }
  }
  SpMat m(4 * n, 4 * n);
  m.setFromTriplets(t.begin(), t.end());
  m.makeCompressed();
  return m;
}
}  // namespace

TEST(FvLinearSolver, IluIsExactOnBlockTridiagonal) {
  // No fill-in outside the pattern: ILU(0) = LU, so one GMRES iteration solves to round-off.
  const SpMat a = block_ring(50, false, 3);
  BlockIluGmres s(a);
  ASSERT_TRUE(s.factorize(a));
  const VecX b = VecX::LinSpaced(a.rows(), -1.0, 2.0);
  VecX x;
  double res = 0;
  GmresOptions opt;
  opt.relative_tolerance = 1e-12;
  const int its = s.solve(b, x, opt, res);
  EXPECT_LE(its, 2);
  EXPECT_LT((a * x - b).norm() / b.norm(), 1e-12);
}

TEST(FvLinearSolver, GmresMatchesSparseLuWithFillIn) {
  const SpMat a = block_ring(80, true, 9);
  BlockIluGmres s(a);
  ASSERT_TRUE(s.factorize(a));
  const VecX b = VecX::Random(a.rows());
  VecX x;
  double res = 0;
  GmresOptions opt;
  opt.relative_tolerance = 1e-11;
  opt.restart = 10;  // exercise restarts
  s.solve(b, x, opt, res);
  Eigen::SparseLU<SpMat> lu(a);
  const VecX xe = lu.solve(b);
  EXPECT_LT(res, 1e-11);
  // Relative error <= cond(A) * residual; A is strongly diagonally dominant (cond ~ 2).
  EXPECT_LT((x - xe).norm() / xe.norm(), 1e-9);
  // A matrix-free operator equal to A gives the same solution.
  VecX x2;
  s.solve(b, x2, opt, res, [&](const VecX& v, VecX& y) { y = a * v; });
  EXPECT_LT((x2 - xe).norm() / xe.norm(), 1e-9);
}
