// Load and motion transfer between the membrane and the fluid's wall faces, and mesh motion.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "dewing/common/error.h"
#include "dewing/fsi/interface.h"
#include "dewing/fsi/mesh_motion.h"

using namespace dewing;
using namespace dewing::fsi;

namespace {
// A cambered polyline through n + 1 stations, and m fluid faces on it (their nodes on it).
struct Case {
  int n, m;
  double c = 0.03;
  Eigen::MatrixX2d stations;
  VecX node_x;
  std::vector<std::array<int, 2>> faces;
};

Case make_case(int n, int m, unsigned seed) {
  Case k;
  k.n = n;
  k.m = m;
  k.stations.resize(n + 1, 2);
  for (int i = 0; i <= n; ++i) {
    const double x = k.c * i / n;
    k.stations(i, 0) = x * (1 + 1e-3 * std::sin(7.0 * i));  // stretched a little, unevenly
    k.stations(i, 1) = 0.02 * k.c * 4 * (x / k.c) * (1 - x / k.c) + 1e-5 * std::cos(3.0 * i);
  }
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  k.node_x.resize(m + 1);
  for (int j = 0; j <= m; ++j)
    k.node_x(j) = k.c * std::clamp((j + (j > 0 && j < m ? jitter(rng) : 0.0)) / m, 0.0, 1.0);
  for (int j = 0; j < m; ++j) k.faces.push_back({j, j + 1});
  return k;
}
}  // namespace

TEST(InterfaceMap, ConservesForceAndMomentForEitherRefinement) {
  for (auto [n, m] :
       {std::pair{800, 400}, std::pair{40, 400}, std::pair{100, 100}, std::pair{7, 3}}) {
    const Case k = make_case(n, m, 11u + n);
    const InterfaceMap map(n, k.c / n, k.node_x, k.faces);
    const Eigen::MatrixX2d nodes = map.interpolate(k.stations);
    // Fluid forces on the faces: a pressure of varying sign along the normal, plus shear.
    Eigen::MatrixX2d F(m, 2);
    Eigen::Vector2d total(0, 0);
    double moment = 0;  // about (0.01, 0.002)
    const Eigen::Vector2d o(0.01, 0.002);
    for (int f = 0; f < m; ++f) {
      const Eigen::Vector2d a = nodes.row(k.faces[f][0]).transpose(),
                            b = nodes.row(k.faces[f][1]).transpose();
      const Eigen::Vector2d t = b - a, nrm(-t(1), t(0));
      const double s = double(f) / m;
      F.row(f) = (std::cos(5 * s) * nrm + 0.01 * std::sin(3 * s) * t).transpose();
      total += F.row(f).transpose();
      const Eigen::Vector2d r = 0.5 * (a + b) - o;
      moment += r(0) * F(f, 1) - r(1) * F(f, 0);
    }
    const Eigen::MatrixX2d Fs = map.distribute(F, nodes, k.stations);
    Eigen::Vector2d total_s(0, 0);
    double moment_s = 0;
    for (int i = 0; i <= n; ++i) {
      total_s += Fs.row(i).transpose();
      const Eigen::Vector2d r = k.stations.row(i).transpose() - o;
      moment_s += r(0) * Fs(i, 1) - r(1) * Fs(i, 0);
    }
    const double fscale = F.cwiseAbs().sum();
    EXPECT_LT((total_s - total).norm(), 1e-14 * fscale) << n << " " << m;
    EXPECT_LT(std::abs(moment_s - moment), 1e-14 * fscale * k.c) << n << " " << m;
  }
}

TEST(InterfaceMap, InterpolatesLinearFieldsExactlyAndRefusesNodesOffTheStructure) {
  const int n = 10;
  const Case k = make_case(n, 17, 3u);
  const InterfaceMap map(n, k.c / n, k.node_x, k.faces);
  Eigen::MatrixX2d lin(n + 1, 2);
  for (int i = 0; i <= n; ++i) lin.row(i) << 2.0 + 3.0 * i, -1.0 * i;
  const Eigen::MatrixX2d at = map.interpolate(lin);
  for (int j = 0; j < at.rows(); ++j) {
    const double xi = k.node_x(j) / (k.c / n);
    EXPECT_NEAR(at(j, 0), 2.0 + 3.0 * xi, 1e-12);
    EXPECT_NEAR(at(j, 1), -xi, 1e-12);
  }
  VecX bad = k.node_x;
  bad(3) = 1.5 * k.c;
  EXPECT_THROW(InterfaceMap bad_map(n, k.c / n, bad, k.faces), InvalidArgument);
}

TEST(MeshMotion, MovesTheWallKeepsTheFixedBoundaryAndBlendsBetween) {
  // A column of nodes above a moving wall segment, the top row fixed.
  const int nx = 5, ny = 6;
  Eigen::MatrixX2d x(nx * ny, 2);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) x.row(j * nx + i) << i, j;
  std::vector<std::array<int, 2>> wall;
  for (int i = 0; i + 1 < nx; ++i) wall.push_back({i, i + 1});
  std::vector<int> fixed;
  for (int i = 0; i < nx; ++i) fixed.push_back((ny - 1) * nx + i);
  const MeshMotion mm(x, wall, fixed);
  Eigen::MatrixX2d d = Eigen::MatrixX2d::Zero(x.rows(), 2);
  for (int i = 0; i < nx; ++i) d(i, 1) = 0.1;  // the wall moves up uniformly
  const Eigen::MatrixX2d y = mm.displaced(d);
  for (int i = 0; i < nx; ++i) {
    EXPECT_EQ(y(i, 1), 0.1);                             // the wall
    EXPECT_EQ(y((ny - 1) * nx + i, 1), double(ny - 1));  // the fixed top
    for (int j = 1; j < ny - 1; ++j)  // w = d_fixed / (d_moving + d_fixed) = 1 - j / (ny - 1)
      EXPECT_NEAR(y(j * nx + i, 1) - j, 0.1 * (1.0 - double(j) / (ny - 1)), 1e-14);
  }
}
