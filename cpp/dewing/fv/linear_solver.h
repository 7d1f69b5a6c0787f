#pragma once
/// \file linear_solver.h
/// Restarted GMRES, right-preconditioned by a block ILU(0) factorisation with 4x4 blocks: the
/// linear solver of the pseudo-time iterations. The matrix comes as an Eigen sparse matrix
/// with a 4x4 block pattern (FlowModel::jacobian_pattern()); the blocks are copied into a
/// block-CSR array whose layout is fixed at construction.
#include <functional>
#include <vector>

#include <Eigen/Dense>

#include "dewing/common/types.h"

namespace dewing::fv {

struct GmresOptions {
  /// ||b - A x|| <= tol ||b|| (inexact Newton). 0.01 is robust for steady solves (0.1
  /// stagnates on the 48k-cell membrane mesh); physical steps converge with 0.1.
  double relative_tolerance = 0.01;
  int restart = 40;                  ///< Krylov vectors per cycle
  int max_iterations = 200;          ///< total GMRES iterations
};

class BlockIluGmres {
public:
  /// \param pattern  sparse matrix whose nonzeros are full 4x4 blocks, including the diagonal
  explicit BlockIluGmres(const SpMat& pattern);
  /// Copy the values of `a` (same pattern as at construction) and factorise ILU(0).
  /// Returns false if a diagonal block is singular.
  bool factorize(const SpMat& a);
  /// y = A x for a matrix-free operator (GMRES then solves with it, preconditioned by the
  /// factorised matrix).
  using Operator = std::function<void(const VecX& x, VecX& y)>;
  /// Solve A x = b approximately; x starts at zero. Returns the iterations used; `residual`
  /// gets the final relative residual norm. `op`, when given, replaces the stored matrix.
  int solve(const VecX& b, VecX& x, const GmresOptions& opt, double& residual,
            const Operator& op = nullptr) const;

private:
  using Block = Eigen::Matrix4d;
  void apply_matrix(const VecX& x, VecX& y) const;      // y = A x (original values)
  void apply_preconditioner(const VecX& b, VecX& x) const;  // x = (LU)^-1 b

  int n_ = 0;                       // block rows
  std::vector<int> row_start_, col_;  // block CSR
  std::vector<int> diag_;           // index of the diagonal block in each row
  std::vector<int> value_map_;      // SpMat value k -> 16 * block + 4 * col_local + row_local
  std::vector<Block> a_, lu_;       // original and factorised blocks
  std::vector<Block> diag_inverse_;
};

}  // namespace dewing::fv
