#include "dewing/common/direct_solver.h"

#include <algorithm>
#include <cstdlib>
#include <string>

#include <nvector/nvector_serial.h>
#include <sundials/sundials_config.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_band.h>
#include <sunmatrix/sunmatrix_band.h>

#include "dewing/common/error.h"

namespace dewing {

struct DirectSolver::Band {
  SUNContext ctx = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver ls = nullptr;
  N_Vector x = nullptr, b = nullptr;
  int n = 0, mu = 0, ml = 0;

  Band(int n_, int mu_, int ml_) : n(n_), mu(mu_), ml(ml_) {
#if SUNDIALS_VERSION_MAJOR >= 7
    if (SUNContext_Create(SUN_COMM_NULL, &ctx) != 0)
      throw Error("SUNDIALS: SUNContext_Create failed");
#else
    if (SUNContext_Create(nullptr, &ctx) != 0) throw Error("SUNDIALS: SUNContext_Create failed");
#endif
    x = N_VNew_Serial(n, ctx);
    b = N_VNew_Serial(n, ctx);
    A = SUNBandMatrix(n, mu, ml, ctx);  // storage for the LU fill (mu + ml above)
    ls = (x && A) ? SUNLinSol_Band(x, A, ctx) : nullptr;
    if (!x || !b || !A || !ls) {
      release();
      throw Error("SUNDIALS: could not allocate a band solver of size " + std::to_string(n));
    }
  }
  ~Band() { release(); }
  void release() {
    if (ls) SUNLinSolFree(ls);
    if (A) SUNMatDestroy(A);
    if (x) N_VDestroy(x);
    if (b) N_VDestroy(b);
    if (ctx) SUNContext_Free(&ctx);
    ls = nullptr;
    A = nullptr;
    x = b = nullptr;
  }
};

DirectSolver::DirectSolver() = default;
DirectSolver::~DirectSolver() = default;

void DirectSolver::factorize(const SpMat& A) {
  if (A.rows() != A.cols()) throw InvalidArgument("DirectSolver: matrix is not square");
  const int n = static_cast<int>(A.rows());
  int mu = 0, ml = 0;
  for (int j = 0; j < A.outerSize(); ++j)
    for (SpMat::InnerIterator it(A, j); it; ++it) {
      mu = std::max(mu, j - static_cast<int>(it.row()));
      ml = std::max(ml, static_cast<int>(it.row()) - j);
    }
  if (std::max(mu, ml) <= kMaxBand) {
    if (!band_ || band_->n != n || band_->mu != mu || band_->ml != ml)
      band_ = std::make_unique<Band>(n, mu, ml);
    SUNMatZero(band_->A);
    for (int j = 0; j < A.outerSize(); ++j)
      for (SpMat::InnerIterator it(A, j); it; ++it)
        SM_ELEMENT_B(band_->A, static_cast<sunindextype>(it.row()), j) = it.value();
    if (SUNLinSolSetup(band_->ls, band_->A) != 0)
      throw Error("DirectSolver: singular matrix (zero pivot in column " +
                  std::to_string(SUNLinSolLastFlag(band_->ls)) + ")");
    return;
  }
  band_.reset();
  if (!lu_analysed_ || lu_size_ != n) {
    lu_.analyzePattern(A);
    lu_analysed_ = true;
    lu_size_ = n;
  }
  lu_.factorize(A);
  if (lu_.info() != Eigen::Success) throw Error("DirectSolver: singular matrix (sparse LU)");
}

VecX DirectSolver::solve(const VecX& rhs) const {
  if (band_ && rhs.size() != band_->n)
    throw InvalidArgument("DirectSolver: right-hand side has " + std::to_string(rhs.size()) +
                          " entries, the matrix " + std::to_string(band_->n));
  if (!band_ && rhs.size() != lu_size_)
    throw InvalidArgument("DirectSolver: right-hand side does not match the factorised matrix");
  if (band_) {
    std::copy(rhs.data(), rhs.data() + rhs.size(), N_VGetArrayPointer(band_->b));
    const int flag = SUNLinSolSolve(band_->ls, band_->A, band_->x, band_->b, 0.0);
    if (flag != 0)
      throw Error("DirectSolver: band solve failed (flag " + std::to_string(flag) + ")");
    const double* xp = N_VGetArrayPointer(band_->x);
    return Eigen::Map<const VecX>(xp, rhs.size());
  }
  return lu_.solve(rhs);
}

}  // namespace dewing
