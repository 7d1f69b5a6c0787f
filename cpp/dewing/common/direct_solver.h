#pragma once
/// \file direct_solver.h
/// Direct solution of the sparse systems of the structural solvers. Membrane matrices are
/// banded (the chordwise numbering couples only neighbouring sections), so a banded LU with
/// partial pivoting from SUNDIALS (SUNLinSol_Band) factorises them in O(n b^2), about ten times
/// faster than a general sparse LU at n_chord = 800. Matrices with a wide band fall back to
/// Eigen's SparseLU. One SUNDIALS context per solver object, released with it (RAII).
#include <memory>

#include <Eigen/SparseLU>

#include "dewing/common/types.h"

namespace dewing {

class DirectSolver {
public:
  /// Largest half-bandwidth for which the band solver is used.
  static constexpr int kMaxBand = 128;

  DirectSolver();
  ~DirectSolver();
  DirectSolver(const DirectSolver&) = delete;
  DirectSolver& operator=(const DirectSolver&) = delete;

  /// Factorises A (square). Throws dewing::Error if A is singular.
  void factorize(const SpMat& A);
  /// Solves A x = b with the last factorisation.
  VecX solve(const VecX& b) const;
  /// True when the band path is in use.
  bool banded() const { return band_ != nullptr; }

private:
  struct Band;
  std::unique_ptr<Band> band_;
  Eigen::SparseLU<SpMat> lu_;
  bool lu_analysed_ = false;
  int lu_size_ = -1;
};

}  // namespace dewing
