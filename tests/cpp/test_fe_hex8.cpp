// The 8-node hybrid (Q1/P0) hexahedron and the follower surface load: consistency of forces and
// tangents with central differences, and homogeneous states against the analytic stress.
#include <gtest/gtest.h>

#include <cmath>

#include "dewing/common/error.h"
#include "dewing/fe/hex8.h"

using namespace dewing;
using namespace dewing::fe;

namespace {
constexpr double kXi[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                              {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};

// Box [0,a] x [0,b] x [0,c] in the element's node order.
Coords8 box(double a, double b, double c) {
  Coords8 X;
  for (int n = 0; n < 8; ++n) {
    X(0, n) = 0.5 * (1 + kXi[n][0]) * a;
    X(1, n) = 0.5 * (1 + kXi[n][1]) * b;
    X(2, n) = 0.5 * (1 + kXi[n][2]) * c;
  }
  return X;
}

// A membrane-like element (37.5 um x 50 um x 1 mm) with a distorted reference and displacement.
struct Case {
  Coords8 X, u;
  Vec3 E0;
};

Case distorted_case(double voltage) {
  Case c;
  c.X = box(37.5e-6, 50e-6, 1e-3);
  c.X(0, 2) += 5e-6;
  c.X(1, 6) -= 4e-6;
  Mat3 F;
  F << 1.02, 0.05, 0.0, -0.03, 0.97, 0.0, 0.0, 0.0, 1.02;
  c.u = (F - Mat3::Identity()) * c.X;
  c.u(1, 1) += 2e-6;
  c.u(0, 7) -= 1e-6;
  c.E0 = Vec3(0.0, voltage / 50e-6, 0.0);
  return c;
}

GentMaterial material() { return GentMaterial{}; }
}  // namespace

TEST(Hex8, ForceIsEnergyGradientAndTangentIsForceGradient) {
  const GentMaterial m = material();
  for (double V : {0.0, 300.0}) {
    const Case c = distorted_case(V);
    const Hex8Reference ref = Hex8Reference::build(c.X);
    Hex8Result r0;
    ASSERT_TRUE(hex8_mixed(m, ref, c.u, c.E0, true, r0));
    const double h = 1e-11;  // 1e-11 m on a 40 um element: a relative step of 2.5e-7
    Vec24 ffd;
    Mat24 Kfd;
    for (int k = 0; k < 24; ++k) {
      Coords8 up = c.u, um = c.u;
      up(k % 3, k / 3) += h;
      um(k % 3, k / 3) -= h;
      Hex8Result rp, rm;
      ASSERT_TRUE(hex8_mixed(m, ref, up, c.E0, false, rp));
      ASSERT_TRUE(hex8_mixed(m, ref, um, c.E0, false, rm));
      ffd(k) = (rp.energy - rm.energy) / (2 * h);
      Kfd.col(k) = (rp.force - rm.force) / (2 * h);
    }
    EXPECT_LT((r0.force - ffd).norm() / r0.force.norm(), 1e-6) << "V = " << V;
    EXPECT_LT((r0.stiffness - Kfd).norm() / Kfd.norm(), 1e-6) << "V = " << V;
    EXPECT_LT((r0.stiffness - r0.stiffness.transpose()).norm(), 1e-9 * r0.stiffness.norm());
  }
}

// Homogeneous deformation of one block: the nodal forces on the face X = a add up to the
// traction resultant P N A0 = J sigma F^{-T} N A0, with sigma from the closed form
// sigma = (mu/g) J^{-5/3} (b - I1/3 I) + 2K (J - 1) I + eps (e (x) e - |e|^2/2 I),  e = F^{-T} E0.
TEST(Hex8, HomogeneousStretchGivesAnalyticStress) {
  const GentMaterial m = material();
  const double a = 2e-3, b = 1e-3, c = 1.5e-3;
  const Coords8 X = box(a, b, c);
  const Hex8Reference ref = Hex8Reference::build(X);
  const double A0 = b * c;
  for (double lam : {1.02, 1.5, 2.0})
    for (int mode = 0; mode < 2; ++mode)  // 0: uniaxial, 1: equibiaxial (x and z)
      for (double V : {0.0, 500.0}) {
        Mat3 F = Mat3::Zero();
        F(0, 0) = lam;
        F(2, 2) = mode == 0 ? 1.0 / std::sqrt(lam) : lam;
        F(1, 1) = 1.0003 / (F(0, 0) * F(2, 2));  // J = 1.0003: a volumetric part too
        const Vec3 E0(0.0, V / b, 0.0);
        const Coords8 u = (F - Mat3::Identity()) * X;
        Hex8Result r;
        ASSERT_TRUE(hex8_mixed(m, ref, u, E0, false, r));
        Vec3 resultant = Vec3::Zero();
        for (int n = 0; n < 8; ++n)
          if (kXi[n][0] > 0) resultant += r.force.segment<3>(3 * n);

        const double J = F.determinant();
        const Mat3 B = F * F.transpose();
        const double I1 = B.trace();
        const double g = 1.0 - (std::pow(J, -2.0 / 3.0) * I1 - 3.0) / m.jm;
        const Vec3 e = F.inverse().transpose() * E0;
        const double eps = m.permittivity();
        const Mat3 sigma =
            (m.mu / g) * std::pow(J, -5.0 / 3.0) * (B - I1 / 3.0 * Mat3::Identity()) +
            2.0 * m.bulk * (J - 1.0) * Mat3::Identity() +
            eps * (e * e.transpose() - 0.5 * e.squaredNorm() * Mat3::Identity());
        const Vec3 expected = J * sigma * F.inverse().transpose() * Vec3::UnitX() * A0;
        EXPECT_LT((resultant - expected).norm(), 1e-9 * expected.norm())
            << "lambda " << lam << " mode " << mode << " V " << V;
        EXPECT_NEAR(r.volume_ratio, J, 1e-12);
      }
}

TEST(Hex8, RigidRotationIsStressFree) {
  const GentMaterial m = material();
  const Coords8 X = box(37.5e-6, 50e-6, 1e-3);
  const Hex8Reference ref = Hex8Reference::build(X);
  const double t = 0.7;
  Mat3 R;
  R << std::cos(t), -std::sin(t), 0, std::sin(t), std::cos(t), 0, 0, 0, 1;
  Hex8Result r;
  ASSERT_TRUE(hex8_mixed(m, ref, (R - Mat3::Identity()) * X, Vec3::Zero(), false, r));
  // Forces of order mu * area = 20e3 * 5e-8 = 1e-3 N would be a failure; round-off is ~1e-12.
  EXPECT_LT(r.force.norm(), 1e-9);
  EXPECT_NEAR(r.energy, 0.0, 1e-18);
}

TEST(Hex8, MassMatrixCarriesTheElementMass) {
  const Coords8 X = box(2e-3, 1e-3, 3e-3);
  const Hex8Reference ref = Hex8Reference::build(X);
  const Mat24 M = hex8_mass(ref, 960.0);
  // A rigid translation along x: 1^T M 1 over the x dofs = rho V.
  Vec24 tx = Vec24::Zero();
  for (int a = 0; a < 8; ++a) tx(3 * a) = 1.0;
  EXPECT_NEAR(tx.dot(M * tx), 960.0 * 6e-9, 1e-12 * 960.0 * 6e-9);
  EXPECT_LT((M - M.transpose()).norm(), 1e-20);
}

TEST(Hex8, InvertedElementIsRejected) {
  Coords8 X = box(1e-3, 1e-3, 1e-3);
  X.col(6).swap(X.col(0));
  EXPECT_THROW(Hex8Reference::build(X), InvalidArgument);
}

TEST(Quad4, FlatFacePressureAndShearResultants) {
  Coords4 x;
  // Face in the plane y = 0, xi along +x, zeta along +z: outward normal along -y.
  x << 0, 2, 2, 0, 0, 0, 0, 0, 0, 0, 3, 3;
  Vec12 f;
  quad4_follower_load(x, Eigen::Vector4d::Constant(5.0), Eigen::Vector4d::Constant(0.5), f,
                      nullptr);
  Vec3 total = Vec3::Zero();
  for (int a = 0; a < 4; ++a) total += f.segment<3>(3 * a);
  // Area 6: pressure 5 against -y gives +30 along y; shear 0.5 along +x gives +3.
  EXPECT_NEAR(total.x(), 3.0, 1e-12);
  EXPECT_NEAR(total.y(), 30.0, 1e-12);
  EXPECT_NEAR(total.z(), 0.0, 1e-12);
}

TEST(Quad4, LoadStiffnessIsForceGradient) {
  Coords4 x;
  x << 0, 2.1, 1.9, 0.1, 0.2, -0.1, 0.3, 0.1, 0, 0.2, 3, 2.9;
  x *= 1e-3;
  const Eigen::Vector4d p(1.0, 2.0, 2.5, 0.5), tau(0.1, -0.2, 0.3, 0.05);
  Vec12 f;
  Mat12 K;
  quad4_follower_load(x, p, tau, f, &K);
  Mat12 Kfd;
  const double h = 1e-10;
  for (int k = 0; k < 12; ++k) {
    Coords4 xp = x, xm = x;
    xp(k % 3, k / 3) += h;
    xm(k % 3, k / 3) -= h;
    Vec12 fp, fm;
    quad4_follower_load(xp, p, tau, fp, nullptr);
    quad4_follower_load(xm, p, tau, fm, nullptr);
    Kfd.col(k) = (fp - fm) / (2 * h);
  }
  EXPECT_LT((K - Kfd).norm() / Kfd.norm(), 1e-6);
}

// With front and back nodes moving together in x, y and z stretched uniformly (the membrane's
// generalised plane strain), the tied forces and stiffness do not depend on zeta, so one Gauss
// point along zeta gives exactly what two do.
TEST(Hex8, OnePointAlongZetaIsExactForTiedNodes) {
  const GentMaterial m = material();
  Coords8 X = box(37.5e-6, 50e-6, 1.0 / 1.02);
  X(0, 2) += 3e-6;
  X(0, 6) += 3e-6;  // an extruded (zeta-independent) distortion
  Coords8 u;
  for (int a = 0; a < 4; ++a) {
    const double ux = 1e-6 * (a + 1) + 0.02 * X(0, a), uy = -2e-6 * a - 0.03 * X(1, a);
    for (int k = 0; k < 2; ++k) {
      u(0, a + 4 * k) = ux;
      u(1, a + 4 * k) = uy;
      u(2, a + 4 * k) = 0.02 * X(2, a + 4 * k);
    }
  }
  const Vec3 E0(0.0, 250.0 / 50e-6, 0.0);
  Hex8Result r2, r1;
  ASSERT_TRUE(hex8_mixed(m, Hex8Reference::build(X, 2), u, E0, true, r2));
  ASSERT_TRUE(hex8_mixed(m, Hex8Reference::build(X, 1), u, E0, true, r1));
  for (int a = 0; a < 4; ++a)
    for (int i = 0; i < 2; ++i) {
      const double t2 = r2.force(3 * a + i) + r2.force(3 * (a + 4) + i);
      const double t1 = r1.force(3 * a + i) + r1.force(3 * (a + 4) + i);
      EXPECT_NEAR(t1, t2, 1e-10 * r2.force.norm());
      for (int b = 0; b < 4; ++b)
        for (int j = 0; j < 2; ++j) {
          double k1 = 0, k2 = 0;
          for (int p = 0; p < 2; ++p)
            for (int q = 0; q < 2; ++q) {
              k1 += r1.stiffness(3 * (a + 4 * p) + i, 3 * (b + 4 * q) + j);
              k2 += r2.stiffness(3 * (a + 4 * p) + i, 3 * (b + 4 * q) + j);
            }
          EXPECT_NEAR(k1, k2, 1e-10 * r2.stiffness.norm());
        }
    }
  EXPECT_NEAR(r1.energy, r2.energy, 1e-12 * std::abs(r2.energy));
}

// The plane kernel returns exactly the tied sums of the general element.
TEST(Hex8, PlaneKernelEqualsTiedGeneralElement) {
  const GentMaterial m = material();
  Coords8 X = box(37.5e-6, 50e-6, 1.0 / 1.02);
  X(0, 2) += 3e-6;
  X(0, 6) += 3e-6;
  X(1, 3) -= 2e-6;
  X(1, 7) -= 2e-6;
  Coords8 u;
  for (int a = 0; a < 4; ++a) {
    const double ux = 1e-6 * (a + 1) + 0.02 * X(0, a) + 0.05 * X(1, a);
    const double uy = -2e-6 * a - 0.03 * X(1, a) + 0.1 * X(0, a);
    for (int k = 0; k < 2; ++k) {
      u(0, a + 4 * k) = ux;
      u(1, a + 4 * k) = uy;
      u(2, a + 4 * k) = 0.02 * X(2, a + 4 * k);
    }
  }
  for (int nz : {1, 2})
    for (double V : {0.0, 400.0}) {
      const Vec3 E0(0.0, V / 50e-6, 0.0);
      const Hex8Reference ref = Hex8Reference::build(X, nz);
      Hex8Result full;
      Hex8PlaneResult plane;
      ASSERT_TRUE(hex8_mixed(m, ref, u, E0, true, full));
      ASSERT_TRUE(hex8_mixed_plane(m, ref, u, E0, true, plane));
      for (int a = 0; a < 4; ++a)
        for (int i = 0; i < 2; ++i) {
          EXPECT_NEAR(plane.force(2 * a + i), full.force(3 * a + i) + full.force(3 * (a + 4) + i),
                      1e-12 * full.force.norm());
          for (int b = 0; b < 4; ++b)
            for (int j = 0; j < 2; ++j) {
              double k = 0;
              for (int p = 0; p < 2; ++p)
                for (int q = 0; q < 2; ++q)
                  k += full.stiffness(3 * (a + 4 * p) + i, 3 * (b + 4 * q) + j);
              EXPECT_NEAR(plane.stiffness(2 * a + i, 2 * b + j), k, 1e-12 * full.stiffness.norm());
            }
        }
      EXPECT_NEAR(plane.energy, full.energy, 1e-12 * std::abs(full.energy));
    }
}

// On a face that does not vary along zeta (x, y equal at both zeta edges, z linear) one point
// along zeta gives the two-point result.
TEST(Quad4, OnePointAlongZetaIsExactForExtrudedFaces) {
  Coords4 x;
  x << 0, 2.1, 2.1, 0, 0.2, -0.1, -0.1, 0.2, 0, 0, 3, 3;
  x *= 1e-3;
  const Eigen::Vector4d p(1.0, 2.0, 2.0, 1.0), tau(0.1, -0.2, -0.2, 0.1);
  Vec12 f1, f2;
  Mat12 K1, K2;
  quad4_follower_load(x, p, tau, f2, &K2, 2);
  quad4_follower_load(x, p, tau, f1, &K1, 1);
  // Summed over the zeta pairs (nodes 0/3 and 1/2) the x, y components agree.
  for (int pair = 0; pair < 2; ++pair)
    for (int i = 0; i < 2; ++i) {
      const int a = pair, b = 3 - pair;
      EXPECT_NEAR(f1(3 * a + i) + f1(3 * b + i), f2(3 * a + i) + f2(3 * b + i), 1e-14);
    }
  EXPECT_LT((f1 - f2).norm(), 1e-9 * f2.norm() + 1e-12);
}

// The closed-form tied face load equals the general quadrilateral's, summed over the tied pairs,
// for both orientations; its stiffness is the derivative of its force.
TEST(Edge2, ClosedFormEqualsTiedQuadrilateral) {
  const Eigen::Vector2d xa(0.1e-3, 0.2e-3), xb(0.14e-3, 0.23e-3);
  const Eigen::Vector2d p(0.7, 1.3), tau(0.05, -0.02);
  const double span = 1.0;
  for (int outward : {1, -1}) {
    // Quadrilateral nodes (xi, zeta) = (-1,-1), (1,-1), (1,1), (-1,1); the outward normal is
    // dx/dxi x dx/dzeta: zeta runs along -z for the upper (outward = +1) face.
    Coords4 xq;
    const double z0 = outward > 0 ? span : 0.0, z1 = outward > 0 ? 0.0 : span;
    xq << xa.x(), xb.x(), xb.x(), xa.x(), xa.y(), xb.y(), xb.y(), xa.y(), z0, z0, z1, z1;
    Vec12 fq;
    quad4_follower_load(xq, Eigen::Vector4d(p(0), p(1), p(1), p(0)),
                        Eigen::Vector4d(tau(0), tau(1), tau(1), tau(0)), fq, nullptr);
    Eigen::Matrix2d x;
    x.col(0) = xa;
    x.col(1) = xb;
    Eigen::Vector4d f;
    Eigen::Matrix4d K;
    edge2_follower_load(x, span, outward, p, tau, f, &K);
    for (int d = 0; d < 2; ++d) {
      EXPECT_NEAR(f(d), fq(d) + fq(9 + d), 1e-12 * fq.norm());          // xi = -1: nodes 0 and 3
      EXPECT_NEAR(f(2 + d), fq(3 + d) + fq(6 + d), 1e-12 * fq.norm());  // xi = +1: nodes 1, 2
    }
    Eigen::Matrix4d Kfd;
    const double h = 1e-11;
    for (int k = 0; k < 4; ++k) {
      Eigen::Matrix2d xp = x, xm = x;
      xp(k % 2, k / 2) += h;
      xm(k % 2, k / 2) -= h;
      Eigen::Vector4d fp, fm;
      edge2_follower_load(xp, span, outward, p, tau, fp, nullptr);
      edge2_follower_load(xm, span, outward, p, tau, fm, nullptr);
      Kfd.col(k) = (fp - fm) / (2 * h);
    }
    EXPECT_LT((K - Kfd).norm() / Kfd.norm(), 1e-6);
  }
}
