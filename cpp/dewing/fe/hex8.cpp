#include "dewing/fe/hex8.h"

#include <cmath>

#include "dewing/common/error.h"

namespace dewing::fe {

namespace {
constexpr double kXi[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                              {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
const double kGauss = 1.0 / std::sqrt(3.0);

// Kinematics at every Gauss point of the element; false if any is inadmissible (an inverted
// point or I1bar - 3 >= Jm).
bool gauss_kinematics(const GentMaterial& material, const Hex8Reference& ref, const Coords8& u,
                      std::array<Kinematics, 8>& kin) {
  for (int g = 0; g < ref.n_gauss; ++g) {
    kin[g] = Kinematics(Mat3::Identity() + u * ref.dNdX[g]);
    if (!(kin[g].J > 0.0) || !(kin[g].i1bar() - 3.0 < material.jm)) return false;
  }
  return true;
}

// First Piola-Kirchhoff stress (Gent deviatoric + Maxwell) at a Gauss point; adds w times the
// energy density to `energy`.
Mat3 gauss_stress(const GentMaterial& material, const Kinematics& k, const Vec3& E0, bool electric,
                  double w, double& energy) {
  Mat3 P = material.deviatoric_stress(k);
  energy += w * material.deviatoric_energy(k);
  if (electric) {
    P += material.electric_stress(k, E0);
    energy += w * material.electric_energy(k, E0);
  }
  return P;
}

inline Mat3 skew(const Vec3& v) {
  Mat3 S;
  S << 0, -v(2), v(1), v(2), 0, -v(0), -v(1), v(0), 0;
  return S;
}
}  // namespace

Hex8Reference Hex8Reference::build(const Coords8& X, int points_zeta) {
  if (points_zeta != 1 && points_zeta != 2)
    throw InvalidArgument("points_zeta must be 1 or 2, got " + std::to_string(points_zeta));
  Hex8Reference ref;
  ref.n_gauss = 4 * points_zeta;
  const double wz = points_zeta == 1 ? 2.0 : 1.0;
  int g = 0;
  for (int gz = 0; gz < points_zeta; ++gz)
    for (int gy = 0; gy < 2; ++gy)
      for (int gx = 0; gx < 2; ++gx, ++g) {
        const double qz = points_zeta == 1 ? 0.0 : (gz ? 1 : -1) * kGauss;
        const double q[3] = {(gx ? 1 : -1) * kGauss, (gy ? 1 : -1) * kGauss, qz};
        Eigen::Matrix<double, 8, 3> dNdxi;
        for (int a = 0; a < 8; ++a) {
          const double s0 = 1 + kXi[a][0] * q[0], s1 = 1 + kXi[a][1] * q[1],
                       s2 = 1 + kXi[a][2] * q[2];
          ref.N[g](a) = 0.125 * s0 * s1 * s2;
          dNdxi(a, 0) = 0.125 * kXi[a][0] * s1 * s2;
          dNdxi(a, 1) = 0.125 * s0 * kXi[a][1] * s2;
          dNdxi(a, 2) = 0.125 * s0 * s1 * kXi[a][2];
        }
        const Mat3 J0 = X * dNdxi;  // dX/dxi
        const double det = J0.determinant();
        if (!(det > 0.0))
          throw InvalidArgument(
              "mesh: inverted or degenerate hexahedron (det dX/dxi = " + std::to_string(det) + ")");
        ref.dNdX[g] = dNdxi * J0.inverse();
        ref.weight[g] = wz * det;  // in-plane Gauss weights are 1 for the 2-point rule
        ref.volume += wz * det;
      }
  return ref;
}

bool hex8_mixed(const GentMaterial& material, const Hex8Reference& ref, const Coords8& u,
                const Vec3& E0, bool with_tangent, Hex8Result& out) {
  const bool electric = E0.squaredNorm() > 0.0;
  out.force.setZero();
  if (with_tangent) out.stiffness.setZero();
  out.energy = 0.0;

  // First pass: the current volume v_e and its gradient dv/dx.
  std::array<Kinematics, 8> kin;
  if (!gauss_kinematics(material, ref, u, kin)) return false;
  Vec24 dv = Vec24::Zero();
  double v = 0.0;
  std::array<Eigen::Matrix<double, 8, 3>, 8> g_gp;  // spatial gradients dN_a/dx
  for (int g = 0; g < ref.n_gauss; ++g) {
    const double J = kin[g].J;
    g_gp[g] = ref.dNdX[g] * kin[g].FinvT.transpose();  // row a: (F^{-T} dN_a/dX)^T
    v += ref.weight[g] * J;
    for (int a = 0; a < 8; ++a)
      dv.segment<3>(3 * a) += ref.weight[g] * J * g_gp[g].row(a).transpose();
  }
  const double theta = v / ref.volume;
  const double p = material.volumetric_pressure(theta);
  out.volume_ratio = theta;
  out.pressure = p;
  out.energy = ref.volume * material.volumetric_energy(theta);
  out.force += p * dv;

  for (int g = 0; g < ref.n_gauss; ++g) {
    const Kinematics& k = kin[g];
    const double w = ref.weight[g];
    const Mat3 P = gauss_stress(material, k, E0, electric, w, out.energy);
    const auto& dN = ref.dNdX[g];
    for (int a = 0; a < 8; ++a) out.force.segment<3>(3 * a) += w * P * dN.row(a).transpose();

    if (!with_tangent) continue;
    Mat9 A = material.deviatoric_tangent(k);
    if (electric) A += material.electric_tangent(k, E0);
    // K_ab(i,j) = w sum_KL A(iK, jL) dN_a,K dN_b,L, contracted in two steps.
    for (int a = 0; a < 8; ++a) {
      Eigen::Matrix<double, 3, 9> Ta = Eigen::Matrix<double, 3, 9>::Zero();
      for (int i = 0; i < 3; ++i)
        for (int K = 0; K < 3; ++K) Ta.row(i) += dN(a, K) * A.row(3 * i + K);
      for (int b = 0; b < 8; ++b) {
        Mat3 Kab;
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j)
            Kab(i, j) =
                Ta(i, 3 * j) * dN(b, 0) + Ta(i, 3 * j + 1) * dN(b, 1) + Ta(i, 3 * j + 2) * dN(b, 2);
        out.stiffness.block<3, 3>(3 * a, 3 * b) += w * Kab;
      }
    }
    // Geometric part of the volume constraint: p d^2 v / dx dx.
    const double c = p * w * k.J;
    const auto& gs = g_gp[g];
    for (int a = 0; a < 8; ++a)
      for (int b = 0; b < 8; ++b) {
        const Vec3 ga = gs.row(a).transpose(), gb = gs.row(b).transpose();
        out.stiffness.block<3, 3>(3 * a, 3 * b) += c * (ga * gb.transpose() - gb * ga.transpose());
      }
  }
  if (with_tangent)
    out.stiffness += (material.volumetric_stiffness(theta) / ref.volume) * dv * dv.transpose();
  return true;
}

bool hex8_mixed_plane(const GentMaterial& material, const Hex8Reference& ref, const Coords8& u,
                      const Vec3& E0, bool with_tangent, Hex8PlaneResult& out) {
  const bool electric = E0.squaredNorm() > 0.0;
  out.force.setZero();
  if (with_tangent) out.stiffness.setZero();
  Eigen::Matrix<double, 8, 1> dv = Eigen::Matrix<double, 8, 1>::Zero();
  double v = 0.0;
  std::array<Kinematics, 8> kin;
  if (!gauss_kinematics(material, ref, u, kin)) return false;
  std::array<Eigen::Matrix<double, 4, 3>, 8> G_gp;   // tied reference gradients g_c
  std::array<Eigen::Matrix<double, 4, 3>, 8> gs_gp;  // tied spatial gradients F^{-T} g_c
  for (int g = 0; g < ref.n_gauss; ++g) {
    const double J = kin[g].J;
    G_gp[g] = ref.dNdX[g].topRows<4>() + ref.dNdX[g].bottomRows<4>();
    gs_gp[g] = G_gp[g] * kin[g].FinvT.transpose();
    v += ref.weight[g] * J;
    for (int c = 0; c < 4; ++c) {
      dv(2 * c) += ref.weight[g] * J * gs_gp[g](c, 0);
      dv(2 * c + 1) += ref.weight[g] * J * gs_gp[g](c, 1);
    }
  }
  const double theta = v / ref.volume;
  const double p = material.volumetric_pressure(theta);
  out.volume_ratio = theta;
  out.pressure = p;
  out.energy = ref.volume * material.volumetric_energy(theta);
  out.force += p * dv;
  for (int g = 0; g < ref.n_gauss; ++g) {
    const Kinematics& k = kin[g];
    const double w = ref.weight[g];
    const Mat3 P = gauss_stress(material, k, E0, electric, w, out.energy);
    const auto& G = G_gp[g];
    for (int c = 0; c < 4; ++c) {
      const Vec3 t = w * P * G.row(c).transpose();
      out.force(2 * c) += t(0);
      out.force(2 * c + 1) += t(1);
    }
    if (!with_tangent) continue;
    // g_c has no z component for an extruded element, so the in-plane block of A suffices.
    Mat9 A = material.deviatoric_tangent(k, 2);
    if (electric) A += material.electric_tangent(k, E0, 2);
    const auto& gs = gs_gp[g];
    const double cgeo = p * w * k.J;
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b)
        for (int i = 0; i < 2; ++i)
          for (int j = 0; j < 2; ++j) {
            double kab = 0.0;
            for (int K = 0; K < 2; ++K)
              for (int L = 0; L < 2; ++L) kab += A(3 * i + K, 3 * j + L) * G(a, K) * G(b, L);
            kab = w * kab + cgeo * (gs(a, i) * gs(b, j) - gs(b, i) * gs(a, j));
            out.stiffness(2 * a + i, 2 * b + j) += kab;
          }
  }
  if (with_tangent)
    out.stiffness += (material.volumetric_stiffness(theta) / ref.volume) * dv * dv.transpose();
  return true;
}

void edge2_follower_load(const Eigen::Matrix2d& x, double span, int outward,
                         const Eigen::Vector2d& pressure, const Eigen::Vector2d& shear,
                         Eigen::Vector4d& force, Eigen::Matrix4d* stiffness) {
  // t = dx/dxi is constant on a straight edge; the area vector per unit xi is span * R t with R
  // the rotation by +-90 degrees, and |m| / |t| = span. Linear p and tau integrate exactly with
  // the 1D consistent matrix int N_a N_b dxi = [2/3 1/3; 1/3 2/3].
  const Eigen::Vector2d t = 0.5 * (x.col(1) - x.col(0));
  Eigen::Matrix2d R;
  R << 0.0, -1.0, 1.0, 0.0;
  if (outward < 0) R = -R;
  const Eigen::Vector2d Rt = R * t;
  const double Mp[2] = {(2.0 * pressure(0) + pressure(1)) / 3.0,
                        (pressure(0) + 2.0 * pressure(1)) / 3.0};
  const double Mt[2] = {(2.0 * shear(0) + shear(1)) / 3.0, (shear(0) + 2.0 * shear(1)) / 3.0};
  for (int a = 0; a < 2; ++a) force.segment<2>(2 * a) = span * (-Mp[a] * Rt + Mt[a] * t);
  if (!stiffness) return;
  for (int a = 0; a < 2; ++a) {
    const Eigen::Matrix2d dfa_dt = span * (-Mp[a] * R + Mt[a] * Eigen::Matrix2d::Identity());
    stiffness->block<2, 2>(2 * a, 0) = -0.5 * dfa_dt;  // dt/dx_0 = -I/2
    stiffness->block<2, 2>(2 * a, 2) = 0.5 * dfa_dt;   // dt/dx_1 = +I/2
  }
}

Mat24 hex8_mass(const Hex8Reference& ref, double density) {
  Mat24 M = Mat24::Zero();
  for (int g = 0; g < ref.n_gauss; ++g)
    for (int a = 0; a < 8; ++a)
      for (int b = 0; b < 8; ++b) {
        const double m = density * ref.weight[g] * ref.N[g](a) * ref.N[g](b);
        for (int i = 0; i < 3; ++i) M(3 * a + i, 3 * b + i) += m;
      }
  return M;
}

void quad4_follower_load(const Coords4& x, const Eigen::Vector4d& pressure,
                         const Eigen::Vector4d& shear, Vec12& force, Mat12* stiffness,
                         int points_zeta) {
  static constexpr double kS[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  force.setZero();
  if (stiffness) stiffness->setZero();
  const double wz = points_zeta == 1 ? 2.0 : 1.0;
  for (int gx = 0; gx < 2; ++gx)
    for (int gz = 0; gz < points_zeta; ++gz) {
      const double q[2] = {(gx ? 1 : -1) * kGauss, points_zeta == 1 ? 0.0 : (gz ? 1 : -1) * kGauss};
      Eigen::Vector4d N, dNx, dNz;
      for (int a = 0; a < 4; ++a) {
        N(a) = 0.25 * (1 + kS[a][0] * q[0]) * (1 + kS[a][1] * q[1]);
        dNx(a) = 0.25 * kS[a][0] * (1 + kS[a][1] * q[1]);
        dNz(a) = 0.25 * (1 + kS[a][0] * q[0]) * kS[a][1];
      }
      const Vec3 t1 = x * dNx, t2 = x * dNz;
      const Vec3 m = t1.cross(t2);  // area vector per unit (xi, zeta) area
      const double mn = m.norm(), t1n = t1.norm();
      const double s = mn / t1n;  // |m| / |t1|: shear traction = tau * s * t1
      const double p = N.dot(pressure), tau = N.dot(shear);
      const Vec3 traction = wz * (-p * m + tau * s * t1);
      for (int a = 0; a < 4; ++a) force.segment<3>(3 * a) += N(a) * traction;
      if (!stiffness) continue;
      const Mat3 S1 = skew(t1), S2 = skew(t2);
      for (int b = 0; b < 4; ++b) {
        const Mat3 dm = -S2 * dNx(b) + S1 * dNz(b);  // d m / d x_b
        const Eigen::RowVector3d ds =
            (m.transpose() / mn) * dm / t1n - mn * t1.transpose() * dNx(b) / (t1n * t1n * t1n);
        const Mat3 dtr = wz * (-p * dm + tau * (s * dNx(b) * Mat3::Identity() + t1 * ds));
        for (int a = 0; a < 4; ++a) stiffness->block<3, 3>(3 * a, 3 * b) += N(a) * dtr;
      }
    }
}

}  // namespace dewing::fe
