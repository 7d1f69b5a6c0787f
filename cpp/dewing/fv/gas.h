#pragma once
/// \file gas.h
/// Ideal gas with constant viscosity, and the conversions between the primitive variables the
/// solver stores, W = (p - p_ref, u, v, T), and the conserved ones, Q = (rho, rho u, rho v, rho E).
/// Storing the gauge pressure p - p_ref keeps the O(M^2) pressure variations of low-Mach flows
/// well above round-off.
#include <cmath>

#include <Eigen/Dense>

namespace dewing::fv {

using Vec4 = Eigen::Vector4d;
using Mat4 = Eigen::Matrix4d;

/// Ideal gas, constant viscosity (laminar flow).
struct GasModel {
  double gas_constant = 287.05;          ///< R (J/(kg K)), air
  double gamma = 1.4;                    ///< ratio of specific heats
  double prandtl = 0.72;                 ///< Prandtl number
  double viscosity = 1.81e-5;            ///< dynamic viscosity mu (Pa s)
  double reference_pressure = 101325.0;  ///< p_ref (Pa): W(0) is p - p_ref

  double cp() const { return gamma * gas_constant / (gamma - 1.0); }
  double cv() const { return gas_constant / (gamma - 1.0); }
  double conductivity() const { return viscosity * cp() / prandtl; }
  double pressure(const Vec4& w) const { return reference_pressure + w(0); }
  double density(const Vec4& w) const { return pressure(w) / (gas_constant * w(3)); }
  double sound_speed(double temperature) const {
    return std::sqrt(gamma * gas_constant * temperature);
  }
  /// The temperature at which the speed of sound is `a` (K).
  double temperature_of_sound_speed(double a) const { return a * a / (gamma * gas_constant); }
  /// p = rho R T (Pa).
  double pressure_of(double rho, double temperature) const {
    return rho * gas_constant * temperature;
  }
  /// Q = (rho, rho u, rho v, rho E).
  Vec4 conservative(const Vec4& w) const {
    const double rho = density(w);
    const double e = cv() * w(3) + 0.5 * (w(1) * w(1) + w(2) * w(2));
    return {rho, rho * w(1), rho * w(2), rho * e};
  }
  /// dQ/dW; with `theta` in place of drho/dp it is the Weiss-Smith preconditioner Gamma.
  Mat4 dq_dw(const Vec4& w, double theta) const {
    const double rho = density(w), T = w(3), u = w(1), v = w(2);
    const double rho_t = -rho / T;
    const double k = 0.5 * (u * u + v * v);
    const double h = cp() * T + k;
    Mat4 m;
    m << theta, 0, 0, rho_t,           //
        theta * u, rho, 0, rho_t * u,  //
        theta * v, 0, rho, rho_t * v,  //
        theta * h - 1.0, rho * u, rho * v, rho_t * h + rho * cp();
    return m;
  }
  /// dQ/dW (theta = drho/dp = 1/(R T)).
  Mat4 dq_dw(const Vec4& w) const { return dq_dw(w, 1.0 / (gas_constant * w(3))); }
};

}  // namespace dewing::fv
