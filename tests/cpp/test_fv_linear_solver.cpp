// The block-ILU(0) GMRES solver of dewing::fv against exact linear algebra.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#ifdef _OPENMP
#include <omp.h>
#endif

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
      for (int b = 0; b < 4; ++b)
        t.emplace_back(4 * i + a, 4 * j + b, u(gen) + (a == b ? diag : 0));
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

// 4x4-block 5-point diffusion operator on an n x n grid, with a small diagonal shift (as the
// physical-time term of a step) and a random coupling inside each block: the globally
// coupled, elliptic system on which ILU(0) alone needs many iterations.
// `across`: the couplings between grid rows (i +- 1) relative to those along them (an
// anisotropic operator, as on stretched boundary-layer cells, for across != 1).
SpMat block_grid(int n, double shift, unsigned seed, double across = 1.0) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  std::vector<Triplet> t;
  auto id = [n](int i, int j) { return i * n + j; };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int c = id(i, j);
      for (int a = 0; a < 4; ++a)
        for (int b = 0; b < 4; ++b)
          t.emplace_back(4 * c + a, 4 * c + b, a == b ? 4.0 + shift : u(gen));
      const int nb[4][2] = {{i - 1, j}, {i + 1, j}, {i, j - 1}, {i, j + 1}};
      for (const auto& q : nb)
        if (q[0] >= 0 && q[0] < n && q[1] >= 0 && q[1] < n)
          for (int a = 0; a < 4; ++a)
            t.emplace_back(4 * c + a, 4 * id(q[0], q[1]) + a, q[0] != i ? -across : -1.0);
    }
  SpMat m(4 * n * n, 4 * n * n);
  m.setFromTriplets(t.begin(), t.end());
  // Full 4x4 blocks in the pattern (the solver requires them): explicit zeros.
  std::vector<Triplet> z;
  for (int k = 0; k < m.outerSize(); ++k)
    for (SpMat::InnerIterator it(m, k); it; ++it)
      for (int a = 0; a < 4; ++a)
        z.emplace_back(4 * (it.row() / 4) + a, 4 * (it.col() / 4) + it.col() % 4, 0.0);
  SpMat zero(m.rows(), m.cols());
  zero.setFromTriplets(z.begin(), z.end());
  SpMat full = m + zero;
  full.makeCompressed();
  return full;
}

MultigridOptions ilu_only() {
  MultigridOptions o;
  o.levels = 1;
  o.smoother_partitions = 1;
  return o;
}
}  // namespace

TEST(FvLinearSolver, IluIsExactOnBlockTridiagonal) {
  // No fill-in outside the pattern: ILU(0) = LU, so one GMRES iteration solves to round-off.
  const SpMat a = block_ring(50, false, 3);
  BlockIluGmres s(a, ilu_only());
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

TEST(FvLinearSolver, MultigridCutsIterationsOnDiffusion) {
  // The V-cycle's coarse levels carry the smooth error that ILU(0) damps slowly: on a 64 x 64
  // grid the iterations to 1e-8 fall by more than half (measured: 202 -> 35), and both solve
  // the system (error <= cond * residual; cond ~ 1e3 here).
  const SpMat a = block_grid(64, 1e-3, 5);
  const VecX b = VecX::Random(a.rows());
  const VecX xe = Eigen::SparseLU<SpMat>(a).solve(b);
  GmresOptions opt;
  opt.relative_tolerance = 1e-8;
  opt.max_iterations = 1000;
  opt.restart = 60;
  double res = 0;
  VecX x1, x2;
  BlockIluGmres ilu(a, ilu_only());
  ASSERT_TRUE(ilu.factorize(a));
  const int its_ilu = ilu.solve(b, x1, opt, res);
  EXPECT_LT(res, 1e-8);
  BlockIluGmres mg(a);
  ASSERT_TRUE(mg.factorize(a));
  const int its_mg = mg.solve(b, x2, opt, res);
  EXPECT_LT(res, 1e-8);
  EXPECT_LT(2 * its_mg, its_ilu) << "ILU(0) " << its_ilu << ", V-cycle " << its_mg;
  std::printf("64 x 64 diffusion: GMRES iterations %d (ILU(0)), %d (V-cycle), levels", its_ilu,
              its_mg);
  for (int n : mg.level_sizes()) std::printf(" %d", n);
  std::printf("\n");
  EXPECT_LT((x1 - xe).norm() / xe.norm(), 1e-4);
  EXPECT_LT((x2 - xe).norm() / xe.norm(), 1e-4);
  // Aggregation groups ~5 rows per level (>= 3 on this grid) down to the coarsest size.
  const auto sizes = mg.level_sizes();
  ASSERT_GE(sizes.size(), 3u);
  for (size_t l = 1; l < sizes.size(); ++l) EXPECT_LE(3 * sizes[l], sizes[l - 1]);
  EXPECT_LE(sizes.back(), MultigridOptions{}.coarsest_rows);
}

TEST(FvLinearSolver, PartitionedSmootherSolvesAndIsThreadIndependent) {
  // Dropping the coupling between the smoother's partitions keeps GMRES convergent, and the
  // result does not depend on the number of threads (the partitions are fixed).
  const SpMat a = block_grid(40, 1e-2, 8);
  const VecX b = VecX::LinSpaced(a.rows(), -1.0, 1.0);
  GmresOptions opt;
  opt.relative_tolerance = 1e-10;
  opt.max_iterations = 500;
  MultigridOptions mo;
  mo.smoother_partitions = 3;
  BlockIluGmres s(a, mo);
  ASSERT_TRUE(s.factorize(a));
  double res = 0;
  VecX x1, x2;
#ifdef _OPENMP
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
#endif
  s.solve(b, x1, opt, res);
  EXPECT_LT(res, 1e-10);
#ifdef _OPENMP
  omp_set_num_threads(2);
  ASSERT_TRUE(s.factorize(a));
  s.solve(b, x2, opt, res);
  omp_set_num_threads(saved);
  EXPECT_EQ((x1 - x2).cwiseAbs().maxCoeff(), 0.0);
#endif
  const VecX xe = Eigen::SparseLU<SpMat>(a).solve(b);
  EXPECT_LT((x1 - xe).norm() / xe.norm(), 1e-7);
}

TEST(FvLinearSolver, PartitionsAreCutAtTheWeakestCoupling) {
  // Rows of an n x n grid numbered row by row, strongly coupled across the rows (1 against
  // 0.05 along them) except between rows w and w + 1 (1e-3). The even cut, at row n / 2,
  // would drop a whole row's strong couplings: with the strength threshold the cut moves to
  // the weak ones (within the window), without it it stays even.
  const int n = 20, w = n / 2 - 3;
  std::vector<Triplet> t;
  auto add = [&](int c, int d, double v) {
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) t.emplace_back(4 * c + a, 4 * d + b, a == b ? v : 0.0);
  };
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const int c = i * n + j;
      double diag = 0.1;
      auto couple = [&](int i2, int j2, double s) {
        if (i2 < 0 || i2 >= n || j2 < 0 || j2 >= n) return;
        add(c, i2 * n + j2, -s);
        diag += s;
      };
      couple(i, j - 1, 0.05);
      couple(i, j + 1, 0.05);
      couple(i - 1, j, i - 1 == w ? 1e-3 : 1.0);
      couple(i + 1, j, i == w ? 1e-3 : 1.0);
      add(c, c, diag);
    }
  SpMat a(4 * n * n, 4 * n * n);
  a.setFromTriplets(t.begin(), t.end());
  a.makeCompressed();
  MultigridOptions mo;
  mo.strength = 0.25;
  EXPECT_EQ(BlockIluGmres(a, mo).partition_starts(0), (std::vector<int>{0, (w + 1) * n, n * n}));
  mo.partition_window = 0;
  EXPECT_EQ(BlockIluGmres(a, mo).partition_starts(0), (std::vector<int>{0, n * n / 2, n * n}));
  mo.partition_window = 0.2;
  mo.strength = 0;  // no values: the even cut
  EXPECT_EQ(BlockIluGmres(a, mo).partition_starts(0), (std::vector<int>{0, n * n / 2, n * n}));
}

TEST(FvLinearSolver, ScaledResidualKeepsTheSolution) {
  // The residual scaling changes the norm GMRES minimises, not the system it solves.
  const SpMat a = block_grid(24, 0.1, 2);
  const VecX b = VecX::Random(a.rows());
  const VecX xe = Eigen::SparseLU<SpMat>(a).solve(b);
  BlockIluGmres s(a);
  s.set_unknown_scales(Eigen::Vector4d(1e3, 1.0, 1.0, 1e-4));
  ASSERT_TRUE(s.factorize(a));
  GmresOptions opt;
  opt.relative_tolerance = 1e-12;
  double res = 0;
  VecX x;
  s.solve(b, x, opt, res);
  EXPECT_LT((x - xe).norm() / xe.norm(), 1e-9);
}

TEST(FvLinearSolver, SingularDiagonalBlockIsReported) {
  SpMat a = block_ring(60, false, 4);
  for (int k = 0; k < a.outerSize(); ++k)
    for (SpMat::InnerIterator it(a, k); it; ++it)
      if (it.row() / 4 == 7) it.valueRef() = 0.0;  // block row 7: a zero pivot
  BlockIluGmres s(a, ilu_only());
  EXPECT_FALSE(s.factorize(a));
}

TEST(FvLinearSolver, FusedSmoothingIsTheIluPreconditioner) {
  // On a grid graph (no triangles: ILU(0) has no fill) the fused smoothing stores only the
  // lower factor and the pivots and shares passes over A. Plain ILU(0) is then bitwise the
  // general factor's solve; the multigrid cycles differ only by the single-precision rounding
  // of their residuals (relative 1e-4: float eps 6e-8 times the growth through the levels).
  const SpMat a = block_grid(48, 1e-3, 11);
  const VecX b = VecX::Random(a.rows());
  auto general_of = [](MultigridOptions g) {
    g.fused_smoothing = false;
    return g;
  };
  {
    BlockIluGmres general(a, general_of(ilu_only())), fused(a, ilu_only());
    ASSERT_TRUE(general.factorize(a));
    ASSERT_TRUE(fused.factorize(a));
    VecX x1, x2;
    general.apply_preconditioner(b, x1);
    fused.apply_preconditioner(b, x2);
    EXPECT_EQ((x1 - x2).cwiseAbs().maxCoeff(), 0.0);
  }
  for (int cycle = 1; cycle <= 2; ++cycle)
    for (int parts : {1, 2}) {
      MultigridOptions mo;
      mo.cycle = cycle;
      mo.smoother_partitions = parts;
      BlockIluGmres general(a, general_of(mo)), fused(a, mo);
      ASSERT_TRUE(general.factorize(a));
      ASSERT_TRUE(fused.factorize(a));
      VecX x1, x2;
      general.apply_preconditioner(b, x1);
      fused.apply_preconditioner(b, x2);
      ASSERT_GT(x1.norm(), 0.0);
      EXPECT_LT((x1 - x2).norm() / x1.norm(), 1e-4) << "cycle " << cycle << ", parts " << parts;
      EXPECT_GT((x1 - x2).norm(), 0.0);  // the fused path did run (it rounds differently)
    }
}

TEST(FvLinearSolver, CoarseStrengthChangesOnlyTheCoarseLevels) {
  // An anisotropic operator (couplings across the grid rows 0.1 of those along them): with
  // strength 0.5 the finest level's aggregates run along the rows only; a coarse-level
  // threshold of 0 aggregates every neighbour below it. The first coarse level is the same
  // either way, the next ones coarser, and GMRES still solves (the finest level's
  // anisotropy is what the strict threshold is for).
  const SpMat a = block_grid(48, 1e-3, 4, 0.1);
  const VecX b = VecX::LinSpaced(a.rows(), -1.0, 1.0);
  GmresOptions opt;
  opt.relative_tolerance = 1e-8;
  opt.max_iterations = 400;
  opt.restart = 100;
  MultigridOptions strict;
  strict.strength = 0.5;
  strict.cycle = 2;
  MultigridOptions mixed = strict;
  mixed.coarse_strength = 0.0;
  BlockIluGmres s1(a, strict), s2(a, mixed);
  ASSERT_TRUE(s1.factorize(a));
  ASSERT_TRUE(s2.factorize(a));
  const auto l1 = s1.level_sizes(), l2 = s2.level_sizes();
  ASSERT_GE(l1.size(), 3u);
  ASSERT_GE(l2.size(), 3u);
  EXPECT_EQ(l1[1], l2[1]);
  EXPECT_LT(l2[2], l1[2]);
  // Along the rows only: aggregates of ~3 rows (a row and its two neighbours), not ~5.
  EXPECT_GT(l1[1], a.rows() / 4 / 4);
  VecX x1, x2;
  double r1 = 0, r2 = 0;
  const int i1 = s1.solve(b, x1, opt, r1), i2 = s2.solve(b, x2, opt, r2);
  EXPECT_LT(r1, 1e-8);
  EXPECT_LT(r2, 1e-8);
  std::printf("anisotropic 48 x 48: levels");
  for (int n : l1) std::printf(" %d", n);
  std::printf(" / coarse 0:");
  for (int n : l2) std::printf(" %d", n);
  std::printf("; GMRES iterations %d / %d\n", i1, i2);
}
