#pragma once
/// \file types.h
/// Scalar and Eigen aliases used throughout dewing.
#include <Eigen/Dense>
#include <Eigen/SparseCore>

namespace dewing {

using Vec3 = Eigen::Vector3d;
using Mat3 = Eigen::Matrix3d;
using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;
/// Column-major compressed sparse matrix (what Eigen's direct solvers take).
using SpMat = Eigen::SparseMatrix<double>;
using Triplet = Eigen::Triplet<double>;

/// Vacuum permittivity (F/m).
inline constexpr double kVacuumPermittivity = 8.8541878128e-12;

}  // namespace dewing
