#include "dewing/fv/flux.h"

#include <algorithm>
#include <cmath>

namespace dewing::fv {
namespace {

// Split Mach-number and pressure polynomials of AUSM+-up (Liou 2006, Eqs. 19-24).
inline double m1p(double m) { return 0.5 * (m + std::abs(m)); }
inline double m1m(double m) { return 0.5 * (m - std::abs(m)); }
inline double m2p(double m) { return 0.25 * (m + 1) * (m + 1); }
inline double m2m(double m) { return -0.25 * (m - 1) * (m - 1); }
constexpr double kBeta = 1.0 / 8.0;
inline double m4p(double m) {
  return std::abs(m) >= 1 ? m1p(m) : m2p(m) * (1 - 16 * kBeta * m2m(m));
}
inline double m4m(double m) {
  return std::abs(m) >= 1 ? m1m(m) : m2m(m) * (1 + 16 * kBeta * m2p(m));
}
inline double p5p(double m, double alpha) {
  return std::abs(m) >= 1 ? m1p(m) / m : m2p(m) * ((2 - m) - 16 * alpha * m * m2m(m));
}
inline double p5m(double m, double alpha) {
  return std::abs(m) >= 1 ? m1m(m) / m : m2m(m) * ((-2 - m) + 16 * alpha * m * m2p(m));
}

// P5+(M) - 1/2, an odd function of M (P5-(M) - 1/2 = -(P5+(M) - 1/2)), written without the
// cancellation of P5+(ML) + P5-(MR) - 1, which multiplies p_ref and must stay O(M^2 p_ref)
// accurate down to M = 1e-3.
inline double p5p_minus_half(double m, double alpha) {
  if (std::abs(m) >= 1) return m > 0 ? 0.5 : -0.5;
  return 0.25 * m * (3 - m * m) + alpha * m * (m * m - 1) * (m * m - 1);
}

}  // namespace

Vec4 ausm_up_flux(const GasModel& gas, const AusmParams& ap, const Vec4& wl, const Vec4& wr,
                  double nx, double ny, double grid_speed) {
  const double rl = gas.density(wl), rr = gas.density(wr);
  const double unl = wl(1) * nx + wl(2) * ny - grid_speed;
  const double unr = wr(1) * nx + wr(2) * ny - grid_speed;
  const double c = 0.5 * (gas.sound_speed(wl(3)) + gas.sound_speed(wr(3)));
  const double ml = unl / c, mr = unr / c;
  const double mbar2 = 0.5 * (unl * unl + unr * unr) / (c * c);
  const double m0 = std::sqrt(std::min(1.0, std::max(mbar2, ap.cutoff_mach * ap.cutoff_mach)));
  const double fa = m0 * (2 - m0);
  const double alpha = 3.0 / 16.0 * (-4 + 5 * fa * fa);
  const double rmid = 0.5 * (rl + rr);
  const double mp =
      -ap.kp / fa * std::max(1 - ap.sigma * mbar2, 0.0) * (wr(0) - wl(0)) / (rmid * c * c);
  const double mhalf = m4p(ml) + m4m(mr) + mp;
  const double mdot = c * mhalf * (mhalf > 0 ? rl : rr);
  const double ppl = p5p(ml, alpha), pmr = p5m(mr, alpha);
  const double pu = -ap.ku * ppl * pmr * (rl + rr) * fa * c * (unr - unl);
  // Gauge part of the interface pressure, and the full one for the energy equation.
  const double psum_minus_one = p5p_minus_half(ml, alpha) - p5p_minus_half(mr, alpha);
  const double pg = ppl * wl(0) + pmr * wr(0) + psum_minus_one * gas.reference_pressure + pu;
  const double pabs = pg + gas.reference_pressure;
  const Vec4& wu = mdot > 0 ? wl : wr;
  const double hu = gas.cp() * wu(3) + 0.5 * (wu(1) * wu(1) + wu(2) * wu(2));
  return {mdot, mdot * wu(1) + pg * nx, mdot * wu(2) + pg * ny, mdot * hu + pabs * grid_speed};
}

Vec4 wall_flux(const GasModel& gas, const Vec4& wb, double nx, double ny, double grid_speed) {
  const double rho = gas.density(wb);
  const double un = wb(1) * nx + wb(2) * ny;
  const double mdot = rho * (un - grid_speed);
  const double h = gas.cp() * wb(3) + 0.5 * (wb(1) * wb(1) + wb(2) * wb(2));
  // rho E (u_n - v_g) + p u_n = rho H (u_n - v_g) + p v_g.
  return {mdot, mdot * wb(1) + wb(0) * nx, mdot * wb(2) + wb(0) * ny,
          mdot * h + gas.pressure(wb) * grid_speed};
}

Vec4 physical_inviscid_flux(const GasModel& gas, const Vec4& w, double nx, double ny,
                            double grid_speed) {
  return wall_flux(gas, w, nx, ny, grid_speed);
}

Vec4 viscous_flux(const GasModel& gas, double u, double v, const Eigen::Vector2d& gu,
                  const Eigen::Vector2d& gv, const Eigen::Vector2d& gt, double nx, double ny,
                  bool heat) {
  const double mu = gas.viscosity;
  const double div = gu(0) + gv(1);
  const double txx = mu * (2 * gu(0) - 2.0 / 3.0 * div);
  const double tyy = mu * (2 * gv(1) - 2.0 / 3.0 * div);
  const double txy = mu * (gu(1) + gv(0));
  const double fx = txx * nx + txy * ny, fy = txy * nx + tyy * ny;
  const double q = heat ? gas.conductivity() * (gt(0) * nx + gt(1) * ny) : 0.0;
  return {0.0, fx, fy, u * fx + v * fy + q};
}

}  // namespace dewing::fv
