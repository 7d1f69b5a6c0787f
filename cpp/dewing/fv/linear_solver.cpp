#include "dewing/fv/linear_solver.h"

#include <algorithm>
#include <cmath>

#include "dewing/common/error.h"

namespace dewing::fv {

BlockIluGmres::BlockIluGmres(const SpMat& p) {
  if (p.rows() % 4 != 0 || p.rows() != p.cols())
    throw InvalidArgument("block ILU: the matrix must be square with 4x4 blocks");
  n_ = int(p.rows() / 4);
  std::vector<std::vector<int>> cols(n_);
  for (int c = 0; c < p.outerSize(); c += 4)
    for (SpMat::InnerIterator it(p, c); it; ++it)
      if (it.row() % 4 == 0) cols[it.row() / 4].push_back(c / 4);
  row_start_.assign(n_ + 1, 0);
  diag_.assign(n_, -1);
  for (int i = 0; i < n_; ++i) {
    std::sort(cols[i].begin(), cols[i].end());
    row_start_[i + 1] = row_start_[i] + int(cols[i].size());
    for (int j : cols[i]) {
      if (j == i) diag_[i] = int(col_.size());
      col_.push_back(j);
    }
    if (diag_[i] < 0) throw InvalidArgument("block ILU: a diagonal block is missing");
  }
  auto find = [&](int bi, int bj) {
    const auto b = col_.begin() + row_start_[bi], e = col_.begin() + row_start_[bi + 1];
    const auto it = std::lower_bound(b, e, bj);
    if (it == e || *it != bj) throw InvalidArgument("block ILU: the pattern is not 4x4 blocks");
    return int(it - col_.begin());
  };
  value_map_.resize(p.nonZeros());
  for (int c = 0; c < p.outerSize(); ++c)
    for (SpMat::InnerIterator it(p, c); it; ++it) {
      const int k = int(&it.value() - p.valuePtr());
      value_map_[k] = 16 * find(int(it.row() / 4), c / 4) + 4 * (c % 4) + int(it.row() % 4);
    }
  a_.assign(col_.size(), Block::Zero());
  lu_ = a_;
  diag_inverse_.assign(n_, Block::Zero());
}

bool BlockIluGmres::factorize(const SpMat& a) {
  if (a.nonZeros() != Eigen::Index(value_map_.size()))
    throw InvalidArgument("block ILU: the matrix pattern changed");
  const double* v = a.valuePtr();
  for (auto& b : a_) b.setZero();
  for (size_t k = 0; k < value_map_.size(); ++k) a_[value_map_[k] / 16].data()[value_map_[k] % 16] = v[k];
  lu_ = a_;
  std::vector<int> pos(n_, -1);
  for (int i = 0; i < n_; ++i) {
    for (int q = row_start_[i]; q < row_start_[i + 1]; ++q) pos[col_[q]] = q;
    for (int q = row_start_[i]; q < row_start_[i + 1]; ++q) {
      const int k = col_[q];
      if (k >= i) break;
      lu_[q] = lu_[q] * diag_inverse_[k];
      for (int r = diag_[k] + 1; r < row_start_[k + 1]; ++r) {
        const int j = col_[r];
        if (pos[j] >= 0) lu_[pos[j]] -= lu_[q] * lu_[r];
      }
    }
    Eigen::FullPivLU<Block> d(lu_[diag_[i]]);
    if (!d.isInvertible()) return false;
    diag_inverse_[i] = d.inverse();
    for (int q = row_start_[i]; q < row_start_[i + 1]; ++q) pos[col_[q]] = -1;
  }
  return true;
}

void BlockIluGmres::apply_matrix(const VecX& x, VecX& y) const {
  y.resize(4 * n_);
  // Serial: called once per Krylov iteration, too little work to amortise a parallel region
  // on a loaded 2-core machine.
  for (int i = 0; i < n_; ++i) {
    Eigen::Vector4d s = Eigen::Vector4d::Zero();
    for (int q = row_start_[i]; q < row_start_[i + 1]; ++q)
      s += a_[q] * x.segment<4>(4 * col_[q]);
    y.segment<4>(4 * i) = s;
  }
}

void BlockIluGmres::apply_preconditioner(const VecX& b, VecX& x) const {
  x.resize(4 * n_);
  for (int i = 0; i < n_; ++i) {  // unit lower triangle
    Eigen::Vector4d s = b.segment<4>(4 * i);
    for (int q = row_start_[i]; q < diag_[i]; ++q) s -= lu_[q] * x.segment<4>(4 * col_[q]);
    x.segment<4>(4 * i) = s;
  }
  for (int i = n_ - 1; i >= 0; --i) {  // upper triangle
    Eigen::Vector4d s = x.segment<4>(4 * i);
    for (int q = diag_[i] + 1; q < row_start_[i + 1]; ++q)
      s -= lu_[q] * x.segment<4>(4 * col_[q]);
    x.segment<4>(4 * i) = diag_inverse_[i] * s;
  }
}

int BlockIluGmres::solve(const VecX& b, VecX& x, const GmresOptions& opt, double& residual,
                         const Operator& op) const {
  auto apply = [&](const VecX& in, VecX& out) {
    if (op)
      op(in, out);
    else
      apply_matrix(in, out);
  };
  const int n = 4 * n_;
  x = VecX::Zero(n);
  const double bnorm = b.norm();
  residual = 0;
  if (bnorm == 0) return 0;
  const int m = std::max(1, opt.restart);
  std::vector<VecX> v(m + 1), z(m);
  MatX h = MatX::Zero(m + 1, m);
  VecX cs(m), sn(m), g(m + 1);
  VecX r = b, w;
  int total = 0;
  double rnorm = bnorm;
  while (total < opt.max_iterations) {
    v[0] = r / rnorm;
    g.setZero();
    g(0) = rnorm;
    int k = 0;
    for (; k < m && total < opt.max_iterations; ++k, ++total) {
      apply_preconditioner(v[k], z[k]);
      apply(z[k], w);
      for (int j = 0; j <= k; ++j) {  // modified Gram-Schmidt
        h(j, k) = w.dot(v[j]);
        w -= h(j, k) * v[j];
      }
      h(k + 1, k) = w.norm();
      v[k + 1] = h(k + 1, k) > 0 ? VecX(w / h(k + 1, k)) : VecX(VecX::Zero(n));
      for (int j = 0; j < k; ++j) {  // previous Givens rotations
        const double t = cs(j) * h(j, k) + sn(j) * h(j + 1, k);
        h(j + 1, k) = -sn(j) * h(j, k) + cs(j) * h(j + 1, k);
        h(j, k) = t;
      }
      const double d = std::hypot(h(k, k), h(k + 1, k));
      cs(k) = d > 0 ? h(k, k) / d : 1.0;
      sn(k) = d > 0 ? h(k + 1, k) / d : 0.0;
      h(k, k) = d;
      h(k + 1, k) = 0;
      g(k + 1) = -sn(k) * g(k);
      g(k) = cs(k) * g(k);
      if (std::abs(g(k + 1)) <= opt.relative_tolerance * bnorm || h(k, k) == 0) {
        ++k;
        ++total;
        break;
      }
    }
    // x += Z y with H y = g (upper triangular k x k).
    VecX y = h.topLeftCorner(k, k).triangularView<Eigen::Upper>().solve(g.head(k));
    for (int j = 0; j < k; ++j) x += y(j) * z[j];
    apply(x, w);
    r = b - w;
    rnorm = r.norm();
    residual = rnorm / bnorm;
    if (residual <= opt.relative_tolerance || !std::isfinite(rnorm)) break;
  }
  return total;
}

}  // namespace dewing::fv
