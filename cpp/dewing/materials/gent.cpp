#include "dewing/materials/gent.h"

#include <cmath>
#include <string>

#include "dewing/common/error.h"

namespace dewing {

namespace {
inline int idx(int i, int K) { return 3 * i + K; }

void require_positive(double value, const char* name) {
  if (!(value > 0.0) || !std::isfinite(value))
    throw InvalidArgument(std::string("material: ") + name + " must be positive and finite, got " +
                          std::to_string(value));
}
}  // namespace

void GentMaterial::validate() const {
  require_positive(mu, "mu");
  require_positive(jm, "jm");
  require_positive(bulk, "bulk");
  require_positive(eps_r, "eps_r");
  require_positive(density, "density");
}

Kinematics::Kinematics(const Mat3& F_) : F(F_) {
  // Cofactor matrix: F^{-T} = cof(F) / J, and J from the first row.
  Mat3 cof;
  cof(0, 0) = F(1, 1) * F(2, 2) - F(1, 2) * F(2, 1);
  cof(0, 1) = F(1, 2) * F(2, 0) - F(1, 0) * F(2, 2);
  cof(0, 2) = F(1, 0) * F(2, 1) - F(1, 1) * F(2, 0);
  cof(1, 0) = F(0, 2) * F(2, 1) - F(0, 1) * F(2, 2);
  cof(1, 1) = F(0, 0) * F(2, 2) - F(0, 2) * F(2, 0);
  cof(1, 2) = F(0, 1) * F(2, 0) - F(0, 0) * F(2, 1);
  cof(2, 0) = F(0, 1) * F(1, 2) - F(0, 2) * F(1, 1);
  cof(2, 1) = F(0, 2) * F(1, 0) - F(0, 0) * F(1, 2);
  cof(2, 2) = F(0, 0) * F(1, 1) - F(0, 1) * F(1, 0);
  J = F.row(0).dot(cof.row(0));
  FinvT = cof / J;
  // J^{-2/3}: the material is nearly incompressible, so two Newton steps on y^3 J^2 = 1 from
  // the second-order Taylor value are exact to round-off for |J - 1| < 0.05, and much cheaper
  // than cbrt; elsewhere cbrt.
  const double d = J - 1.0;
  if (std::abs(d) < 0.05) {
    const double c = 1.0 / (J * J);
    double y = 1.0 - (2.0 / 3.0) * d + (5.0 / 9.0) * d * d;
    y -= (y * y * y - c) / (3.0 * y * y);
    y -= (y * y * y - c) / (3.0 * y * y);
    Jm23 = y;
  } else {
    Jm23 = std::cbrt(1.0 / (J * J));
  }
  I1 = F.squaredNorm();
}

double GentMaterial::i1bar(const Mat3& F) {
  const double J = F.determinant();
  return std::pow(J, -2.0 / 3.0) * F.squaredNorm();
}

bool GentMaterial::admissible(const Mat3& F) const {
  const double J = F.determinant();
  if (!(J > 0.0)) return false;
  return i1bar(F) - 3.0 < jm;
}

double GentMaterial::deviatoric_energy(const Kinematics& k) const {
  const double arg = 1.0 - (k.i1bar() - 3.0) / jm;
  return -0.5 * mu * jm * std::log(arg);
}

Mat3 GentMaterial::deviatoric_stress(const Kinematics& k) const {
  const Mat3& F = k.F;
  const Mat3& FinvT = k.FinvT;
  const double Jm23 = k.Jm23, I1 = k.I1;
  const double psi1 = 0.5 * mu / (1.0 - (k.i1bar() - 3.0) / jm);  // dW/dI1bar
  const Mat3 D1 = Jm23 * (2.0 * F - (2.0 / 3.0) * I1 * FinvT);    // dI1bar/dF
  return psi1 * D1;
}

Mat9 GentMaterial::deviatoric_tangent(const Kinematics& k, int dim) const {
  const Mat3& F = k.F;
  const Mat3& FinvT = k.FinvT;
  const double Jm23 = k.Jm23, I1 = k.I1;
  const double g = 1.0 - (k.i1bar() - 3.0) / jm;
  const double psi1 = 0.5 * mu / g;
  const double psi11 = 0.5 * mu / (jm * g * g);
  const Mat3 D1 = Jm23 * (2.0 * F - (2.0 / 3.0) * I1 * FinvT);
  Mat9 A;
  if (dim < 3) A.setZero();
  for (int i = 0; i < dim; ++i)
    for (int K = 0; K < dim; ++K)
      for (int j = 0; j < dim; ++j)
        for (int L = 0; L < dim; ++L) {
          // Second derivative of I1bar = J^(-2/3) F:F with respect to F_iK and F_jL.
          double H = -(4.0 / 3.0) * Jm23 * (F(i, K) * FinvT(j, L) + FinvT(i, K) * F(j, L)) +
                     (4.0 / 9.0) * Jm23 * I1 * FinvT(i, K) * FinvT(j, L) +
                     (2.0 / 3.0) * Jm23 * I1 * FinvT(i, L) * FinvT(j, K);
          if (i == j && K == L) H += 2.0 * Jm23;
          A(idx(i, K), idx(j, L)) = psi1 * H + psi11 * D1(i, K) * D1(j, L);
        }
  return A;
}

double GentMaterial::electric_energy(const Kinematics& k, const Vec3& E0) const {
  const Vec3 e = k.FinvT * E0;
  return -0.5 * permittivity() * k.J * e.squaredNorm();
}

Mat3 GentMaterial::electric_stress(const Kinematics& k, const Vec3& E0) const {
  const double J = k.J;
  const Mat3& FinvT = k.FinvT;
  const Vec3 e = FinvT * E0;
  const Vec3 f = FinvT.transpose() * e;  // C^{-1} E0
  return permittivity() * J * (e * f.transpose() - 0.5 * e.squaredNorm() * FinvT);
}

Mat9 GentMaterial::electric_tangent(const Kinematics& k, const Vec3& E0, int dim) const {
  const double J = k.J;
  const Mat3& FinvT = k.FinvT;
  const Mat3 Cinv = FinvT.transpose() * FinvT;
  const Vec3 e = FinvT * E0;
  const Vec3 f = FinvT.transpose() * e;
  const double ee = e.squaredNorm();
  const double c = permittivity() * J;
  Mat9 A;
  if (dim < 3) A.setZero();
  for (int i = 0; i < dim; ++i)
    for (int K = 0; K < dim; ++K)
      for (int j = 0; j < dim; ++j)
        for (int L = 0; L < dim; ++L) {
          A(idx(i, K), idx(j, L)) =
              c *
              (FinvT(j, L) * e(i) * f(K) + FinvT(i, K) * e(j) * f(L) - FinvT(i, L) * e(j) * f(K) -
               FinvT(j, K) * e(i) * f(L) - e(i) * e(j) * Cinv(K, L) -
               0.5 * ee * FinvT(j, L) * FinvT(i, K) + 0.5 * ee * FinvT(i, L) * FinvT(j, K));
        }
  return A;
}

Mat3 GentMaterial::cauchy_stress(const Mat3& F, const Vec3& E0) const {
  const double J = F.determinant();
  const Mat3 P = deviatoric_stress(F) + electric_stress(F, E0);
  return P * F.transpose() / J + volumetric_pressure(J) * Mat3::Identity();
}

}  // namespace dewing
