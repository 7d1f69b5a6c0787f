#pragma once
/// \file flux.h
/// Numerical fluxes across one face: the all-speed AUSM+-up inviscid flux (Liou, J. Comput.
/// Phys. 214, 2006) in a moving (ALE) frame, and the laminar viscous flux.
#include "dewing/fv/gas.h"

namespace dewing::fv {

/// Parameters of AUSM+-up. The cut-off Mach number sets the low-Mach scaling of the
/// dissipation (f_a); it is set to the free-stream Mach number, which makes the scheme's
/// dissipation scale with the flow speed rather than the sound speed as M -> 0.
struct AusmParams {
  double cutoff_mach = 0.1;  ///< M_co (-)
  double kp = 0.25;          ///< pressure diffusion coefficient K_p
  double ku = 0.75;          ///< velocity diffusion coefficient K_u
  double sigma = 1.0;        ///< sigma of the pressure diffusion term
};

/// Inviscid flux per unit face length through a face of unit normal n moving with normal
/// speed `grid_speed`, between the left (owner) state wl and the right state wr.
/// Momentum uses the gauge pressure (the constant p_ref cancels around every closed cell);
/// energy uses the absolute pressure, as its p v_g term does not cancel on a moving mesh.
Vec4 ausm_up_flux(const GasModel& gas, const AusmParams& ap, const Vec4& wl, const Vec4& wr,
                  double nx, double ny, double grid_speed);

/// ausm_up_flux and its exact Jacobians with respect to the two face states, jl = dF/dwl and
/// jr = dF/dwr (forward-mode derivatives of the same arithmetic, so the flux returned is
/// bitwise ausm_up_flux's; at a switch of a branch, the derivative of the branch taken).
Vec4 ausm_up_jacobian(const GasModel& gas, const AusmParams& ap, const Vec4& wl, const Vec4& wr,
                      double nx, double ny, double grid_speed, Mat4& jl, Mat4& jr);

/// Flux through a wall or symmetry face carrying the boundary state wb, whose velocity is the
/// wall velocity: mass moves with (u_b.n - grid_speed), the rest is the pressure force.
Vec4 wall_flux(const GasModel& gas, const Vec4& wb, double nx, double ny, double grid_speed);

/// Viscous flux per unit length (the part subtracted from the inviscid one): face velocity
/// (u, v), gradients of u, v and T as rows (d/dx, d/dy). `heat` false drops the heat flux
/// (adiabatic wall). Inline: it is called per face in the residual and in every Krylov
/// iteration's linearised product, where the call and its arguments cost about what it does.
inline Vec4 viscous_flux(const GasModel& gas, double u, double v, const Eigen::Vector2d& grad_u,
                         const Eigen::Vector2d& grad_v, const Eigen::Vector2d& grad_t, double nx,
                         double ny, bool heat = true) {
  const double mu = gas.viscosity;
  const double div = grad_u(0) + grad_v(1);
  const double txx = mu * (2 * grad_u(0) - 2.0 / 3.0 * div);
  const double tyy = mu * (2 * grad_v(1) - 2.0 / 3.0 * div);
  const double txy = mu * (grad_u(1) + grad_v(0));
  const double fx = txx * nx + txy * ny, fy = txy * nx + tyy * ny;
  const double q = heat ? gas.conductivity() * (grad_t(0) * nx + grad_t(1) * ny) : 0.0;
  return {0.0, fx, fy, u * fx + v * fy + q};
}

/// Exact (physical) inviscid flux F(W).n of a state, in the same gauge convention.
Vec4 physical_inviscid_flux(const GasModel& gas, const Vec4& w, double nx, double ny,
                            double grid_speed = 0.0);

}  // namespace dewing::fv
