#include "dewing/fsi/interface.h"

#include <algorithm>
#include <cmath>

#include "dewing/common/error.h"

namespace dewing::fsi {
namespace {
// Integral over [a, b] (station units) of the hat function of station i.
double hat_integral(int i, double a, double b) {
  auto F = [i](double x) {  // antiderivative of max(0, 1 - |x - i|), from i - 1
    const double t = std::clamp(x - i, -1.0, 1.0);
    return t <= 0 ? 0.5 * (t + 1) * (t + 1) : 0.5 + t - 0.5 * t * t;
  };
  return F(b) - F(a);
}
}  // namespace

InterfaceMap::InterfaceMap(int n, double h, const VecX& node_x,
                           std::vector<std::array<int, 2>> faces)
    : n_(n), faces_(std::move(faces)) {
  if (n < 1 || !(h > 0))
    throw InvalidArgument("interface: need n_elements >= 1 and a positive spacing");
  xi_ = node_x / h;
  const double tol = 1e-9 * n;
  for (Eigen::Index k = 0; k < xi_.size(); ++k) {
    if (!std::isfinite(xi_(k)) || xi_(k) < -tol || xi_(k) > n + tol)
      throw InvalidArgument("interface: fluid wall node " + std::to_string(k) +
                            " at x = " + std::to_string(node_x(k)) +
                            " m lies outside the structure [0, " + std::to_string(n * h) + "] m");
    xi_(k) = std::clamp(xi_(k), 0.0, double(n));
  }
  face_weights_.resize(faces_.size());
  for (size_t f = 0; f < faces_.size(); ++f) {
    const auto [a, b] = faces_[f];
    if (a < 0 || b < 0 || a >= xi_.size() || b >= xi_.size())
      throw InvalidArgument("interface: face " + std::to_string(f) + " names a node out of range");
    double lo = std::min(xi_(a), xi_(b)), hi = std::max(xi_(a), xi_(b));
    std::vector<Weight>& w = face_weights_[f];
    if (hi - lo < 1e-14) {  // a degenerate interval: the point value
      const int e = std::min(int(std::floor(lo)), n - 1);
      const double s = lo - e;
      w = {{e, 1 - s}, {e + 1, s}};
      continue;
    }
    const int i0 = std::max(0, int(std::floor(lo))), i1 = std::min(n, int(std::ceil(hi)));
    for (int i = i0; i <= i1; ++i) {
      const double v = hat_integral(i, lo, hi) / (hi - lo);
      if (v > 0) w.push_back({i, v});
    }
  }
}

Eigen::MatrixX2d InterfaceMap::interpolate(const Eigen::MatrixX2d& st) const {
  if (st.rows() != n_ + 1) throw InvalidArgument("interface: station values need n + 1 rows");
  Eigen::MatrixX2d out(xi_.size(), 2);
  for (Eigen::Index k = 0; k < xi_.size(); ++k) {
    const int e = std::min(int(std::floor(xi_(k))), n_ - 1);
    const double s = xi_(k) - e;
    out.row(k) = (1 - s) * st.row(e) + s * st.row(e + 1);
  }
  return out;
}

Eigen::MatrixX2d InterfaceMap::distribute(const Eigen::MatrixX2d& F, const Eigen::MatrixX2d& nodes,
                                          const Eigen::MatrixX2d& st) const {
  if (F.rows() != n_faces() || nodes.rows() != n_nodes() || st.rows() != n_ + 1)
    throw InvalidArgument("interface: wrong sizes for the load transfer");
  Eigen::MatrixX2d out = Eigen::MatrixX2d::Zero(n_ + 1, 2);
  for (int f = 0; f < n_faces(); ++f) {
    const auto& w = face_weights_[f];
    const Eigen::RowVector2d Ff = F.row(f);
    Eigen::RowVector2d rbar(0, 0);
    for (const Weight& p : w) {
      out.row(p.station) += p.w * Ff;
      rbar += p.w * st.row(p.station);
    }
    // The moment defect (face centre - weighted station mean) x F_f, removed by a couple of
    // vertical forces linear in x over the face's stations (zero sum).
    if (w.size() < 2) continue;
    const Eigen::RowVector2d c = 0.5 * (nodes.row(faces_[f][0]) + nodes.row(faces_[f][1]));
    const Eigen::RowVector2d d = c - rbar;
    const double dM = d(0) * Ff(1) - d(1) * Ff(0);
    double xm = 0, sw = 0;
    for (const Weight& p : w) xm += st(p.station, 0), sw += 1;
    xm /= sw;
    double s2 = 0;
    for (const Weight& p : w) s2 += (st(p.station, 0) - xm) * (st(p.station, 0) - xm);
    if (s2 <= 0) continue;
    const double alpha = dM / s2;
    for (const Weight& p : w) out(p.station, 1) += alpha * (st(p.station, 0) - xm);
  }
  return out;
}

}  // namespace dewing::fsi
