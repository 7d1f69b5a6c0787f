#pragma once
/// \file hex8.h
/// The 8-node hexahedral hybrid (mixed displacement-pressure) element of the paper, section II.A.
///
/// Displacements are trilinear; the pressure is one independent value per element (Q1/P0) and is
/// condensed at element level, which is the mean-dilatation method: with the element volume ratio
/// theta = v_e / V_e, the element energy is
///     Pi_e = sum_gp w [W_dev(F) + Omega(F)] + V_e U(theta),   p = U'(theta),
/// so the volumetric constraint is enforced once per element and the element does not lock at
/// K/mu ~ 2e4. Total-Lagrangian: gradients are taken on the reference (stress-free) element.
/// Node order: xi, eta, zeta in {-1, +1}, nodes 0..3 on zeta = -1 counter-clockwise from
/// (-1,-1), nodes 4..7 above them on zeta = +1. Degrees of freedom are ordered 3*a + i.
#include <array>

#include <Eigen/Core>

#include "dewing/common/types.h"
#include "dewing/materials/gent.h"

namespace dewing::fe {

using Vec24 = Eigen::Matrix<double, 24, 1>;
using Mat24 = Eigen::Matrix<double, 24, 24>;
using Coords8 = Eigen::Matrix<double, 3, 8>;
using Vec12 = Eigen::Matrix<double, 12, 1>;
using Mat12 = Eigen::Matrix<double, 12, 12>;
using Coords4 = Eigen::Matrix<double, 3, 4>;

/// Reference-configuration data of one element, built once. Full 2x2x2 Gauss quadrature by
/// default; `points_zeta = 1` uses one point (weight 2) along zeta, which is exact when the
/// integrand does not vary along zeta, as in the membrane model, whose front and back nodes move
/// together (generalised plane strain), and halves the cost.
struct Hex8Reference {
  int n_gauss = 8;                                  ///< Gauss points in use (8 or 4)
  std::array<Eigen::Matrix<double, 8, 3>, 8> dNdX;  ///< per Gauss point: dN_a/dX (1/m)
  std::array<Eigen::Matrix<double, 8, 1>, 8> N;     ///< per Gauss point: N_a
  std::array<double, 8> weight{};                   ///< per Gauss point: w det(dX/dxi) (m^3)
  double volume = 0.0;                              ///< reference volume V_e (m^3)

  /// Builds the data; throws InvalidArgument if the element is inverted or degenerate.
  static Hex8Reference build(const Coords8& X, int points_zeta = 2);
};

/// What one evaluation of the element returns.
struct Hex8Result {
  Vec24 force;                ///< internal force dPi_e/dx (N)
  Mat24 stiffness;            ///< tangent d^2 Pi_e/dx dx (N/m), filled only when asked for
  double energy = 0.0;        ///< Pi_e (J)
  double volume_ratio = 1.0;  ///< theta = v_e / V_e
  double pressure = 0.0;      ///< element pressure p = U'(theta) (Pa)
};

/// Evaluates the mixed element at nodal displacements u (3x8, m) with nominal electric field
/// E0 (V/m, reference frame; zero for an element without electrode). Returns false, leaving
/// `out` unspecified, when the state is inadmissible (an inverted Gauss point or I1bar-3 >= Jm),
/// so that a Newton line search can step back.
/// F = I + u dN/dX is formed from displacements, not positions, so that round-off in the
/// (much larger) coordinates is not amplified by the stiff volumetric term.
bool hex8_mixed(const GentMaterial& material, const Hex8Reference& ref, const Coords8& u,
                const Vec3& E0, bool with_tangent, Hex8Result& out);

/// Follower load on a face extruded along z over the span `span` (m), i.e. the membrane's tied
/// faces, in closed form: the face is the straight edge from x.col(0) (xi = -1) to x.col(1)
/// (xi = +1) in the (x, y) plane. `outward` = +1 when the outward normal is the tangent turned by
/// +90 degrees (the upper face, tangent along +x), -1 for the lower face. Pressure and shear
/// (Pa) are linear along the edge, given at its ends; signs as for quad4_follower_load. Returns
/// the force (4 = 2 ends x (x, y), N) and optionally its derivative (N/m). Equals the sums of
/// quad4_follower_load over the tied node pairs (tested).
void edge2_follower_load(const Eigen::Matrix2d& x, double span, int outward,
                         const Eigen::Vector2d& pressure, const Eigen::Vector2d& shear,
                         Eigen::Vector4d& force, Eigen::Matrix4d* stiffness);

/// The same element with its front (nodes 0-3) and back (nodes 4-7) nodes tied in x and y, and
/// z displacements prescribed linear in z (generalised plane strain, as in the membrane
/// model): returns the tied force (8 = 4 corners x (x, y), N) and tied tangent (8x8, N/m),
/// which equal the sums of the general element's entries over the tied pairs (tested), at a
/// fraction of the cost. `u` must satisfy the tie; the reference must be an extrusion along z.
struct Hex8PlaneResult {
  Eigen::Matrix<double, 8, 1> force;
  Eigen::Matrix<double, 8, 8> stiffness;
  double energy = 0.0;
  double volume_ratio = 1.0;
  double pressure = 0.0;
};
bool hex8_mixed_plane(const GentMaterial& material, const Hex8Reference& ref, const Coords8& u,
                      const Vec3& E0, bool with_tangent, Hex8PlaneResult& out);

/// Consistent mass matrix (kg) of the element for reference density rho0.
Mat24 hex8_mass(const Hex8Reference& ref, double density);

/// Follower surface load on a bilinear quadrilateral face with current nodal positions x (3x4).
/// Node order: (xi, zeta) = (-1,-1), (+1,-1), (+1,+1), (-1,+1), with the outward normal along
/// dx/dxi x dx/dzeta. `pressure` (Pa) acts against the outward normal; `shear` (Pa) acts along
/// the unit tangent dx/dxi / |dx/dxi|. Both are given at the four nodes and interpolated
/// bilinearly. Returns the external nodal force (N) and, when `stiffness` is not null, its
/// derivative d f_ext / dx (N/m), which is not symmetric. 2x2 Gauss points by default;
/// `points_zeta = 1` uses one point (weight 2) along zeta, exact when nothing varies along it
/// (the membrane's tied faces).
void quad4_follower_load(const Coords4& x, const Eigen::Vector4d& pressure,
                         const Eigen::Vector4d& shear, Vec12& force, Mat12* stiffness,
                         int points_zeta = 2);

}  // namespace dewing::fe
