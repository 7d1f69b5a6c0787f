// Gent + volumetric + Maxwell constitutive model: derivatives against central finite
// differences, and stresses against the closed-form expressions of the paper (Eqs. 1-2).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <vector>

#include "dewing/materials/gent.h"

using namespace dewing;

namespace {
// Relative error of a central difference with step h ~ 1e-6 is O(h^2) + O(eps/h) ~ 1e-10;
// 1e-6 leaves room for the conditioning of the Gent term near its limit.
constexpr double kFdTol = 1e-6;

std::vector<Mat3> sample_deformations() {
  std::vector<Mat3> out;
  out.push_back(Mat3::Identity());
  Mat3 F = Mat3::Identity();
  F(0, 0) = 2.0;
  F(1, 1) = F(2, 2) = 1.0 / std::sqrt(2.0);  // uniaxial, stretch 2
  out.push_back(F);
  F = Mat3::Identity();
  F(0, 0) = F(2, 2) = 1.8;
  F(1, 1) = 1.0 / (1.8 * 1.8) * 1.01;  // equibiaxial, slightly compressible
  out.push_back(F);
  F << 1.1, 0.3, -0.05, 0.02, 0.95, 0.1, 0.04, -0.2, 1.05;  // general
  out.push_back(F);
  return out;
}

Mat3 fd_gradient(const std::function<double(const Mat3&)>& f, const Mat3& F, double h) {
  Mat3 G;
  for (int i = 0; i < 3; ++i)
    for (int K = 0; K < 3; ++K) {
      Mat3 Fp = F, Fm = F;
      Fp(i, K) += h;
      Fm(i, K) -= h;
      G(i, K) = (f(Fp) - f(Fm)) / (2 * h);
    }
  return G;
}

Mat9 fd_tangent(const std::function<Mat3(const Mat3&)>& P, const Mat3& F, double h) {
  Mat9 A;
  for (int j = 0; j < 3; ++j)
    for (int L = 0; L < 3; ++L) {
      Mat3 Fp = F, Fm = F;
      Fp(j, L) += h;
      Fm(j, L) -= h;
      const Mat3 dP = (P(Fp) - P(Fm)) / (2 * h);
      for (int i = 0; i < 3; ++i)
        for (int K = 0; K < 3; ++K) A(3 * i + K, 3 * j + L) = dP(i, K);
    }
  return A;
}
}  // namespace

TEST(Materials, DeviatoricStressIsEnergyGradient) {
  GentMaterial m;
  for (const Mat3& F : sample_deformations()) {
    const Mat3 P = m.deviatoric_stress(F);
    const Mat3 Pfd = fd_gradient([&](const Mat3& G) { return m.deviatoric_energy(G); }, F, 1e-6);
    EXPECT_LT((P - Pfd).norm(), kFdTol * std::max(1.0, P.norm())) << F;
  }
}

TEST(Materials, DeviatoricTangentIsStressGradient) {
  GentMaterial m;
  for (const Mat3& F : sample_deformations()) {
    const Mat9 A = m.deviatoric_tangent(F);
    const Mat9 Afd = fd_tangent([&](const Mat3& G) { return m.deviatoric_stress(G); }, F, 1e-6);
    EXPECT_LT((A - Afd).norm() / Afd.norm(), kFdTol) << F;
    EXPECT_LT((A - A.transpose()).norm(), 1e-12 * A.norm());  // a Hessian is symmetric
  }
}

TEST(Materials, ElectricStressAndTangentAreDerivatives) {
  GentMaterial m;
  const Vec3 E0(0.0, 1.0e7, 0.0);  // 500 V across 50 um
  for (const Mat3& F : sample_deformations()) {
    const Mat3 P = m.electric_stress(F, E0);
    const Mat3 Pfd = fd_gradient([&](const Mat3& G) { return m.electric_energy(G, E0); }, F, 1e-6);
    EXPECT_LT((P - Pfd).norm(), kFdTol * P.norm()) << F;
    const Mat9 A = m.electric_tangent(F, E0);
    const Mat9 Afd = fd_tangent([&](const Mat3& G) { return m.electric_stress(G, E0); }, F, 1e-6);
    EXPECT_LT((A - Afd).norm() / Afd.norm(), kFdTol) << F;
  }
}

// Eq. (2): sigma_e = eps (E (x) E) - eps/2 (E.E) I with E = V/h along the current normal.
TEST(Materials, MaxwellStressMatchesEq2) {
  GentMaterial m;
  const double h0 = 50e-6, V = 400.0;
  const double l1 = 1.3, l3 = 1.1, l2 = 1.0 / (l1 * l3);
  Mat3 F = Mat3::Zero();
  F(0, 0) = l1;
  F(1, 1) = l2;
  F(2, 2) = l3;
  const Vec3 E0(0.0, V / h0, 0.0);
  const Mat3 P = m.electric_stress(F, E0);
  const Mat3 sigma = P * F.transpose() / F.determinant();
  const double E = V / (h0 * l2);  // current thickness h = h0 * l2
  const double eps = m.permittivity();
  EXPECT_NEAR(sigma(1, 1), 0.5 * eps * E * E, 1e-12 * eps * E * E);
  EXPECT_NEAR(sigma(0, 0), -0.5 * eps * E * E, 1e-12 * eps * E * E);
  EXPECT_NEAR(sigma(2, 2), -0.5 * eps * E * E, 1e-12 * eps * E * E);
  EXPECT_NEAR(sigma(0, 1), 0.0, 1e-12 * eps * E * E);
}

// Incompressible Gent in principal stretches: sigma_i - sigma_j = mu (l_i^2 - l_j^2) / g,
// g = 1 - (l1^2 + l2^2 + l3^2 - 3)/Jm.
TEST(Materials, GentPrincipalStressDifferences) {
  GentMaterial m;
  for (double l : {1.02, 1.5, 2.0}) {
    for (int uniaxial = 0; uniaxial < 2; ++uniaxial) {
      Mat3 F = Mat3::Zero();
      F(0, 0) = l;
      F(2, 2) = uniaxial ? 1.0 / std::sqrt(l) : l;
      F(1, 1) = 1.0 / (F(0, 0) * F(2, 2));  // J = 1: the volumetric part is zero
      const Mat3 s = m.cauchy_stress(F, Vec3::Zero());
      const double I1 = F.squaredNorm();
      const double g = 1.0 - (I1 - 3.0) / m.jm;
      const double expected = m.mu * (F(0, 0) * F(0, 0) - F(1, 1) * F(1, 1)) / g;
      EXPECT_NEAR(s(0, 0) - s(1, 1), expected, 1e-9 * std::abs(expected));
      EXPECT_NEAR(s.trace(), 0.0, 1e-8 * m.mu);  // deviatoric at J = 1
    }
  }
}

TEST(Materials, GentLimitIsInadmissible) {
  GentMaterial m;
  m.jm = 2.5;
  Mat3 F = Mat3::Identity();
  F(0, 0) = 2.0;
  F(1, 1) = F(2, 2) = 1.0 / std::sqrt(2.0);  // I1 - 3 = 2 < 2.5
  EXPECT_TRUE(m.admissible(F));
  F(0, 0) = 2.5;
  F(1, 1) = F(2, 2) = 1.0 / std::sqrt(2.5);  // I1 - 3 = 4.05 > 2.5
  EXPECT_FALSE(m.admissible(F));
  EXPECT_FALSE(m.admissible(-Mat3::Identity()));
}

TEST(Materials, ValidateNamesTheField) {
  GentMaterial m;
  m.bulk = -1.0;
  try {
    m.validate();
    FAIL();
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("bulk"), std::string::npos);
  }
}

TEST(Materials, KinematicsPowerIsExact) {
  for (double J : {0.5, 0.951, 0.97, 0.999999, 1.0, 1.000001, 1.03, 1.049, 2.0}) {
    Mat3 F = Mat3::Identity();
    F(1, 1) = J;
    const Kinematics k(F);
    EXPECT_NEAR(k.Jm23, std::pow(J, -2.0 / 3.0), 4e-16 * std::pow(J, -2.0 / 3.0)) << J;
    EXPECT_NEAR(k.J, J, 1e-15);
  }
}
