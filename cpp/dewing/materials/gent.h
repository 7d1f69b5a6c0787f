#pragma once
/// \file gent.h
/// Constitutive model of the dielectric elastomer (paper, section II.A):
///  - Gent deviatoric energy on the isochoric invariant, Eq. (1):
///      W_dev = -(mu Jm / 2) ln(1 - (I1bar - 3)/Jm),  I1bar = J^{-2/3} tr(F^T F);
///  - volumetric penalty U(J) = K (J - 1)^2 (exactly as the paper writes it, so the small-strain
///    bulk modulus is 2K);
///  - the Maxwell stress of Eq. (2), derived from the electrical free energy at fixed voltage
///      Omega(F) = -(eps/2) J |F^{-T} E0|^2,
///    whose Cauchy stress is eps (e (x) e) - (eps/2)(e.e) I with the spatial field e = F^{-T} E0.
///    E0 is the nominal (reference) field: for electrodes on the two faces of a sheet of
///    stress-free thickness h0 at voltage V, E0 = (V/h0) N with N the reference normal, so that
///    e = (V/h) n with h the *current* thickness and n the current normal.
/// Tensors of order four are stored as 9x9 matrices with row 3*i+K and column 3*j+L for
/// A_{iKjL} = d^2 W / dF_{iK} dF_{jL}.
#include <Eigen/Core>

#include "dewing/common/types.h"

namespace dewing {

using Mat9 = Eigen::Matrix<double, 9, 9>;

/// Quantities of F that every stress evaluation needs, computed once per Gauss point.
struct Kinematics {
  Kinematics() : Kinematics(Mat3::Identity()) {}
  explicit Kinematics(const Mat3& F_);
  Mat3 F, FinvT;  ///< F and F^{-T}
  double J;       ///< det F
  double Jm23;    ///< J^{-2/3}
  double I1;      ///< tr(F^T F)
  double i1bar() const { return Jm23 * I1; }
};

/// Material constants, SI units. Defaults: VHB 4905 as fitted in the paper; density from the
/// VHB 4905 datasheet (the paper gives none).
struct GentMaterial {
  double mu = 20.0e3;      ///< shear modulus (Pa)
  double jm = 100.0;       ///< Gent limiting-stretch constant (-)
  double bulk = 3.8e8;     ///< K in U = K (J - 1)^2 (Pa)
  double eps_r = 2.7;      ///< relative permittivity (-)
  double density = 960.0;  ///< reference mass density (kg/m^3)

  /// Absolute permittivity eps = eps_r eps_0 (F/m).
  double permittivity() const { return eps_r * kVacuumPermittivity; }
  /// Throws InvalidArgument naming the first non-physical constant.
  void validate() const;

  /// Isochoric first invariant I1bar of F. Requires det F > 0.
  static double i1bar(const Mat3& F);
  /// True when det F > 0 and I1bar - 3 < Jm (the Gent energy is finite).
  bool admissible(const Mat3& F) const;

  /// Deviatoric energy density W_dev (J/m^3 of reference volume), Eq. (1).
  double deviatoric_energy(const Mat3& F) const { return deviatoric_energy(Kinematics(F)); }
  double deviatoric_energy(const Kinematics& k) const;
  Mat3 deviatoric_stress(const Kinematics& k) const;
  Mat9 deviatoric_tangent(const Kinematics& k, int dim = 3) const;
  double electric_energy(const Kinematics& k, const Vec3& E0) const;
  Mat3 electric_stress(const Kinematics& k, const Vec3& E0) const;
  Mat9 electric_tangent(const Kinematics& k, const Vec3& E0, int dim = 3) const;
  /// First Piola-Kirchhoff stress dW_dev/dF (Pa).
  Mat3 deviatoric_stress(const Mat3& F) const { return deviatoric_stress(Kinematics(F)); }
  /// Tangent d^2 W_dev / dF dF (Pa), 9x9. With dim = 2 only the entries with all four indices
  /// in {0, 1} are computed (the rest are zero): all a plane kernel needs.
  Mat9 deviatoric_tangent(const Mat3& F, int dim = 3) const {
    return deviatoric_tangent(Kinematics(F), dim);
  }

  /// Volumetric energy U(J) = K (J-1)^2 and its first two derivatives.
  double volumetric_energy(double J) const { return bulk * (J - 1.0) * (J - 1.0); }
  double volumetric_pressure(double J) const { return 2.0 * bulk * (J - 1.0); }
  double volumetric_stiffness(double /*J*/) const { return 2.0 * bulk; }

  /// Electrical free energy at fixed voltage, Omega = -(eps/2) J |F^{-T} E0|^2 (J/m^3).
  double electric_energy(const Mat3& F, const Vec3& E0) const {
    return electric_energy(Kinematics(F), E0);
  }
  /// dOmega/dF: the first Piola-Kirchhoff form of the Maxwell stress, Eq. (2) (Pa).
  Mat3 electric_stress(const Mat3& F, const Vec3& E0) const {
    return electric_stress(Kinematics(F), E0);
  }
  /// d^2 Omega / dF dF (Pa), 9x9; `dim` as for deviatoric_tangent.
  Mat9 electric_tangent(const Mat3& F, const Vec3& E0, int dim = 3) const {
    return electric_tangent(Kinematics(F), E0, dim);
  }

  /// Cauchy stress of a homogeneous deformation F with nominal field E0 (Pa):
  /// sigma = J^{-1} P_dev F^T + U'(J) I + Maxwell(e). Used to check the element against
  /// analytic homogeneous states.
  Mat3 cauchy_stress(const Mat3& F, const Vec3& E0) const;
};

}  // namespace dewing
