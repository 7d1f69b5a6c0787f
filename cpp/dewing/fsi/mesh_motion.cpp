#include "dewing/fsi/mesh_motion.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dewing/common/error.h"

namespace dewing::fsi {

MeshMotion::MeshMotion(const Eigen::MatrixX2d& nodes, const std::vector<std::array<int, 2>>& faces,
                       const std::vector<int>& fixed)
    : x0_(nodes) {
  const int n = int(nodes.rows());
  if (faces.empty()) throw InvalidArgument("mesh motion: no moving wall faces");
  is_moving_.assign(n, 0);
  for (const auto& f : faces)
    for (int k : f) {
      if (k < 0 || k >= n)
        throw InvalidArgument("mesh motion: a moving face names a node out of range");
      if (!is_moving_[k]) moving_.push_back(k);
      is_moving_[k] = 1;
    }
  std::vector<char> is_fixed(n, 0);
  for (int k : fixed) {
    if (k < 0 || k >= n) throw InvalidArgument("mesh motion: a fixed node out of range");
    if (!is_moving_[k]) is_fixed[k] = 1;
  }
  face_a_.assign(n, -1);
  face_b_.assign(n, -1);
  t_ = VecX::Zero(n);
  weight_ = VecX::Zero(n);
  std::vector<int> fixed_list;
  for (int k = 0; k < n; ++k)
    if (is_fixed[k]) fixed_list.push_back(k);
#pragma omp parallel for schedule(dynamic, 256)
  for (int k = 0; k < n; ++k) {
    if (is_moving_[k]) {
      weight_(k) = 1.0;
      continue;
    }
    if (is_fixed[k]) continue;
    const Eigen::RowVector2d p = x0_.row(k);
    double dm = std::numeric_limits<double>::infinity();
    for (const auto& f : faces) {
      const Eigen::RowVector2d a = x0_.row(f[0]), b = x0_.row(f[1]);
      const Eigen::RowVector2d ab = b - a;
      const double len2 = ab.squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
      const double d = (p - (a + t * ab)).norm();
      if (d < dm) {
        dm = d;
        face_a_[k] = f[0];
        face_b_[k] = f[1];
        t_(k) = t;
      }
    }
    double df = std::numeric_limits<double>::infinity();
    for (int j : fixed_list) df = std::min(df, (p - x0_.row(j)).norm());
    weight_(k) = std::isinf(df) ? 1.0 : df / (dm + df);
  }
}

Eigen::MatrixX2d MeshMotion::displaced(const Eigen::MatrixX2d& wall) const {
  if (wall.rows() != x0_.rows())
    throw InvalidArgument("mesh motion: one row per mesh node is needed");
  Eigen::MatrixX2d x = x0_;
  const int n = int(x0_.rows());
#pragma omp parallel for schedule(static) if (n > 5000)
  for (int k = 0; k < n; ++k) {
    if (is_moving_[k]) {
      x.row(k) += wall.row(k);
    } else if (face_a_[k] >= 0 && weight_(k) > 0) {
      const double t = t_(k);
      x.row(k) += weight_(k) * ((1 - t) * wall.row(face_a_[k]) + t * wall.row(face_b_[k]));
    }
  }
  return x;
}

}  // namespace dewing::fsi
