// Mesh geometry and quality checks of dewing::fv.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "dewing/common/error.h"
#include "dewing/fv/flow_solver.h"
#include "fv_test_meshes.h"

using namespace dewing;
using namespace dewing::fv;
using dewing::fv::testing::box_mesh;
using dewing::fv::testing::box_nodes;

constexpr double kEps = std::numeric_limits<double>::epsilon();

TEST(FvMesh, VolumesAndClosedCellsOnDistortedMixedMesh) {
  const Mesh m = box_mesh(12, 9, 2.0, 1.5, 0.3, true, 7);
  double total = 0;
  for (double v : m.volumes()) total += v;
  // The cells tile the 2 x 1.5 box exactly: only summation round-off.
  EXPECT_NEAR(total, 3.0, 100 * kEps * 3.0);
  for (int c = 0; c < m.n_cells(); ++c) {
    Vec2 s = Vec2::Zero();
    for (int f : m.cell_faces()[c]) {
      const Face& fc = m.faces()[f];
      s += (fc.owner == c ? 1.0 : -1.0) * fc.normal * fc.area;
    }
    EXPECT_LT(s.norm(), 10 * kEps);  // a closed polygon: sum of n dA = 0
  }
  EXPECT_EQ(m.group_faces(m.group_index("left")).size(), 9u);
  EXPECT_EQ(m.group_index("nope"), -1);
}

TEST(FvMesh, InvertedCellIsRejected) {
  auto x = box_nodes(2, 1, 1, 1, 0, 1);
  std::vector<std::vector<int>> cells = {{0, 1, 4, 3}, {1, 2, 5, 4}};
  std::vector<std::array<int, 2>> edges = {{0, 1}, {1, 2}, {2, 5}, {5, 4}, {4, 3}, {3, 0}};
  std::vector<int> grp(6, 0);
  EXPECT_NO_THROW(Mesh(x, cells, edges, grp, {"all"}));
  cells[1] = {1, 4, 5, 2};  // clockwise
  try {
    Mesh(x, cells, edges, grp, {"all"});
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("inverted"), std::string::npos) << e.what();
  }
}

TEST(FvMesh, SkewedCellAndUntaggedEdgeAreRejected) {
  auto x = box_nodes(1, 1, 1, 1, 0, 1);
  x.row(3) << 5.0, 0.1;  // a very flat quadrilateral
  std::vector<std::array<int, 2>> edges = {{0, 1}, {1, 3}, {3, 2}, {2, 0}};
  std::vector<int> grp(4, 0);
  EXPECT_THROW(Mesh(x, {{0, 1, 3, 2}}, edges, grp, {"all"}), InvalidArgument);
  auto y = box_nodes(1, 1, 1, 1, 0, 1);
  edges.pop_back();
  grp.pop_back();
  EXPECT_THROW(Mesh(y, {{0, 1, 3, 2}}, edges, grp, {"all"}), InvalidArgument);
}

TEST(FvMesh, SweptAreasSumToVolumeChange) {
  Mesh m = box_mesh(10, 8, 1.0, 1.0, 0.3, true, 3);
  const Eigen::MatrixX2d x0 = m.nodes();
  Eigen::MatrixX2d x1 = x0;
  for (int i = 0; i < x1.rows(); ++i) {
    x1(i, 0) += 0.02 * std::sin(3 * x0(i, 1) + 1) + 0.01 * x0(i, 0);
    x1(i, 1) += 0.03 * std::cos(2 * x0(i, 0)) * x0(i, 1);
  }
  const std::vector<double> v0 = m.volumes();
  const VecX s = swept_areas(m, x0, x1);
  m.set_nodes(x1);
  for (int c = 0; c < m.n_cells(); ++c) {
    double sum = 0;
    for (int f : m.cell_faces()[c]) sum += (m.faces()[f].owner == c ? 1.0 : -1.0) * s(f);
    EXPECT_NEAR(sum, m.volumes()[c] - v0[c], 100 * kEps * v0[c]);
  }
}
