#pragma once
/// \file mesh_motion.h
/// Motion of the fluid mesh with the membrane (the paper's section II.C): every node that is
/// not on the moving wall is displaced by w times the displacement of its closest point on the
/// moving wall (interpolated along the wall face), with the weight of its distances to the
/// moving and the fixed boundaries, w = d_fixed / (d_moving + d_fixed): 1 on the moving wall,
/// 0 on the fixed boundaries (far field, rigid supports), linear in between. Closest points and
/// weights are computed once (O(nodes x boundary nodes)); each update is O(nodes).
#include <array>
#include <vector>

#include "dewing/common/types.h"

namespace dewing::fsi {

class MeshMotion {
public:
  /// \param nodes         the reference mesh (n_nodes x 2, m)
  /// \param moving_faces  the moving wall faces as node pairs
  /// \param fixed_nodes   the nodes held in place (fixed boundaries)
  MeshMotion(const Eigen::MatrixX2d& nodes, const std::vector<std::array<int, 2>>& moving_faces,
             const std::vector<int>& fixed_nodes);

  /// The mesh for the moving wall nodes displaced by `wall` (n_nodes x 2; only the rows of
  /// moving nodes are read).
  Eigen::MatrixX2d displaced(const Eigen::MatrixX2d& wall) const;
  const std::vector<int>& moving_nodes() const { return moving_; }
  const VecX& weights() const { return weight_; }

private:
  Eigen::MatrixX2d x0_;
  std::vector<int> moving_;
  std::vector<char> is_moving_;
  std::vector<int> face_a_, face_b_;  // per node: the closest moving face's end nodes
  VecX t_;                            // and the parameter of the closest point on it
  VecX weight_;
};

}  // namespace dewing::fsi
