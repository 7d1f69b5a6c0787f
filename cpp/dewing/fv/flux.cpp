#include "dewing/fv/flux.h"

#include <algorithm>
#include <array>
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

// AUSM+-up's interface mass flux and gauge pressure from the two sides' gauge pressures,
// normal velocities relative to the face and temperatures (GasModel's density and sound speed
// written out on them).
void ausm_up_mass_pressure(const GasModel& gas, const AusmParams& ap, double pl, double unl,
                           double tl, double pr, double unr, double tr, double& mdot, double& pg) {
  const double rgas = gas.gas_constant, pref = gas.reference_pressure;
  const double rl = (pref + pl) / (rgas * tl), rr = (pref + pr) / (rgas * tr);
  const double c = 0.5 * (std::sqrt(gas.gamma * rgas * tl) + std::sqrt(gas.gamma * rgas * tr));
  const double ml = unl / c, mr = unr / c;
  const double mbar2 = 0.5 * (unl * unl + unr * unr) / (c * c);
  const double m0 = std::sqrt(std::min(1.0, std::max(mbar2, ap.cutoff_mach * ap.cutoff_mach)));
  const double fa = m0 * (2 - m0);
  const double alpha = 3.0 / 16.0 * (-4 + 5 * fa * fa);
  const double rmid = 0.5 * (rl + rr);
  const double mp = -ap.kp / fa * std::max(1 - ap.sigma * mbar2, 0.0) * (pr - pl) / (rmid * c * c);
  const double mhalf = m4p(ml) + m4m(mr) + mp;
  mdot = c * mhalf * (mhalf > 0 ? rl : rr);
  const double ppl = p5p(ml, alpha), pmr = p5m(mr, alpha);
  const double pu = -ap.ku * ppl * pmr * (rl + rr) * fa * c * (unr - unl);
  // Gauge part of the interface pressure (the full one, pg + p_ref, for the energy equation).
  const double psum_minus_one = p5p_minus_half(ml, alpha) - p5p_minus_half(mr, alpha);
  pg = ppl * pl + pmr * pr + psum_minus_one * pref + pu;
}

}  // namespace

Vec4 ausm_up_flux(const GasModel& gas, const AusmParams& ap, const Vec4& wl, const Vec4& wr,
                  double nx, double ny, double grid_speed) {
  const double unl = wl(1) * nx + wl(2) * ny - grid_speed;
  const double unr = wr(1) * nx + wr(2) * ny - grid_speed;
  double mdot, pg;
  ausm_up_mass_pressure(gas, ap, wl(0), unl, wl(3), wr(0), unr, wr(3), mdot, pg);
  const double pabs = pg + gas.reference_pressure;
  const Vec4& wu = mdot > 0 ? wl : wr;
  const double hu = gas.cp() * wu(3) + 0.5 * (wu(1) * wu(1) + wu(2) * wu(2));
  return {mdot, mdot * wu(1) + pg * nx, mdot * wu(2) + pg * ny, mdot * hu + pabs * grid_speed};
}

namespace {
// AUSM+-up's mass flux and gauge pressure with their derivatives with respect to
// x = (p_l, un_l, T_l, p_r, un_r, T_r), by the chain rule through its intermediates (each
// intermediate's value is ausm_up_mass_pressure's expression; a forward-mode dual number over
// the 6 inputs cost 5.5x the flux, this 3x). At a branch switch: the branch taken's derivative.
using D6 = std::array<double, 6>;
void ausm_up_mass_pressure_derivatives(const GasModel& gas, const AusmParams& ap, double pl,
                                       double unl, double tl, double pr, double unr, double tr,
                                       double& mdot, D6& dmdot, double& pg, D6& dpg) {
  enum { PL, UL, TL, PR, UR, TR };
  const double rgas = gas.gas_constant, pref = gas.reference_pressure;
  const double rl = (pref + pl) / (rgas * tl), rr = (pref + pr) / (rgas * tr);
  const double cl = std::sqrt(gas.gamma * rgas * tl), cr = std::sqrt(gas.gamma * rgas * tr);
  const double c = 0.5 * (cl + cr);
  D6 drl{}, drr{}, dc{};
  drl[PL] = 1.0 / (rgas * tl);
  drl[TL] = -rl / tl;
  drr[PR] = 1.0 / (rgas * tr);
  drr[TR] = -rr / tr;
  dc[TL] = 0.25 * cl / tl;
  dc[TR] = 0.25 * cr / tr;
  const double ml = unl / c, mr = unr / c;
  D6 dml{}, dmr{};
  dml[UL] = 1.0 / c;
  dmr[UR] = 1.0 / c;
  for (int k : {int(TL), int(TR)}) {
    dml[k] = -ml / c * dc[k];
    dmr[k] = -mr / c * dc[k];
  }
  const double mbar2 = 0.5 * (unl * unl + unr * unr) / (c * c);
  D6 dmbar2{};
  dmbar2[UL] = unl / (c * c);
  dmbar2[UR] = unr / (c * c);
  dmbar2[TL] = -2 * mbar2 / c * dc[TL];
  dmbar2[TR] = -2 * mbar2 / c * dc[TR];
  const double co2 = ap.cutoff_mach * ap.cutoff_mach;
  const double clamped = std::max(mbar2, co2);
  const double m0 = std::sqrt(std::min(1.0, clamped));
  const bool m0_varies = !(mbar2 < co2) && clamped < 1.0;
  const double fa = m0 * (2 - m0);
  const double alpha = 3.0 / 16.0 * (-4 + 5 * fa * fa);
  // d fa and d alpha: along d mbar2 (zero where m0 is clamped).
  const double dfa_dm2 = m0_varies ? (2 - 2 * m0) / (2 * m0) : 0.0;
  const double dalpha_dm2 = 30.0 / 16.0 * fa * dfa_dm2;
  const double rmid = 0.5 * (rl + rr);
  const double q = std::max(1 - ap.sigma * mbar2, 0.0);
  const double dq_dm2 = 1 - ap.sigma * mbar2 < 0 ? 0.0 : -ap.sigma;
  const double mp = -ap.kp / fa * q * (pr - pl) / (rmid * c * c);
  // mp = K (p_r - p_l), K = -kp q / (fa rmid c^2).
  const double kk = -ap.kp / fa / (rmid * c * c);
  D6 dmp;
  for (int i = 0; i < 6; ++i) {
    const double drmid = 0.5 * (drl[i] + drr[i]);
    const double dk =
        kk * (dq_dm2 * dmbar2[i] - q * (dfa_dm2 * dmbar2[i] / fa + drmid / rmid + 2 * dc[i] / c));
    dmp[i] = dk * (pr - pl);
  }
  dmp[PR] += kk * q;
  dmp[PL] -= kk * q;
  // The split polynomials and their derivatives in M (and alpha).
  const auto m2p = [](double m) { return 0.25 * (m + 1) * (m + 1); };
  const auto m2m = [](double m) { return -0.25 * (m - 1) * (m - 1); };
  double m4p_v, m4p_d, m4m_v, m4m_d;
  if (std::abs(ml) >= 1) {
    m4p_v = 0.5 * (ml + std::abs(ml));
    m4p_d = ml > 0 ? 1.0 : 0.0;
  } else {
    m4p_v = m2p(ml) * (1 - 16 * kBeta * m2m(ml));
    m4p_d = 0.5 * (ml + 1) * (1 - 16 * kBeta * m2m(ml)) + m2p(ml) * 16 * kBeta * 0.5 * (ml - 1);
  }
  if (std::abs(mr) >= 1) {
    m4m_v = 0.5 * (mr - std::abs(mr));
    m4m_d = mr < 0 ? 1.0 : 0.0;
  } else {
    m4m_v = m2m(mr) * (1 + 16 * kBeta * m2p(mr));
    m4m_d = -0.5 * (mr - 1) * (1 + 16 * kBeta * m2p(mr)) + m2m(mr) * 16 * kBeta * 0.5 * (mr + 1);
  }
  const double mhalf = m4p_v + m4m_v + mp;
  const bool left = mhalf > 0;
  const double ru = left ? rl : rr;
  mdot = c * mhalf * ru;
  const D6& dru = left ? drl : drr;
  for (int i = 0; i < 6; ++i) {
    const double dmh = m4p_d * dml[i] + m4m_d * dmr[i] + dmp[i];
    dmdot[i] = dc[i] * mhalf * ru + c * dmh * ru + c * mhalf * dru[i];
  }
  // P5+-(M, alpha): value, d/dM, d/dalpha.
  double pp, pp_m, pp_a, pm, pm_m, pm_a;
  if (std::abs(ml) >= 1) {
    pp = 0.5 * (ml + std::abs(ml)) / ml;
    pp_m = pp_a = 0;
  } else {
    const double a2 = m2p(ml), b2 = m2m(ml);
    pp = a2 * ((2 - ml) - 16 * alpha * ml * b2);
    pp_m = 0.5 * (ml + 1) * ((2 - ml) - 16 * alpha * ml * b2) +
           a2 * (-1 - 16 * alpha * (b2 - ml * 0.5 * (ml - 1)));
    pp_a = -a2 * 16 * ml * b2;
  }
  if (std::abs(mr) >= 1) {
    pm = 0.5 * (mr - std::abs(mr)) / mr;
    pm_m = pm_a = 0;
  } else {
    const double a2 = m2m(mr), b2 = m2p(mr);
    pm = a2 * ((-2 - mr) + 16 * alpha * mr * b2);
    pm_m = -0.5 * (mr - 1) * ((-2 - mr) + 16 * alpha * mr * b2) +
           a2 * (-1 + 16 * alpha * (b2 + mr * 0.5 * (mr + 1)));
    pm_a = a2 * 16 * mr * b2;
  }
  // P5+(M) - 1/2 and its derivatives.
  const auto half = [&](double m, double& v, double& dm, double& da) {
    if (std::abs(m) >= 1) {
      v = m > 0 ? 0.5 : -0.5;
      dm = da = 0;
      return;
    }
    const double s = m * m - 1;
    v = 0.25 * m * (3 - m * m) + alpha * m * s * s;
    dm = 0.75 * (1 - m * m) + alpha * s * (5 * m * m - 1);
    da = m * s * s;
  };
  double hl, hl_m, hl_a, hr, hr_m, hr_a;
  half(ml, hl, hl_m, hl_a);
  half(mr, hr, hr_m, hr_a);
  const double psum = hl - hr;
  // pu = -ku P Q W with P = P5+ P5-, Q = (rl + rr) fa c, W = un_r - un_l.
  const double pw = pp * pm, qw = (rl + rr) * fa * c, ww = unr - unl;
  const double pu = -ap.ku * pp * pm * (rl + rr) * fa * c * (unr - unl);
  pg = pp * pl + pm * pr + psum * pref + pu;
  for (int i = 0; i < 6; ++i) {
    const double dalpha = dalpha_dm2 * dmbar2[i];
    const double dpp = pp_m * dml[i] + pp_a * dalpha, dpm = pm_m * dmr[i] + pm_a * dalpha;
    const double dpsum = hl_m * dml[i] + hl_a * dalpha - hr_m * dmr[i] - hr_a * dalpha;
    const double dqw =
        (drl[i] + drr[i]) * fa * c + (rl + rr) * (dfa_dm2 * dmbar2[i] * c + fa * dc[i]);
    const double dww = i == UR ? 1.0 : i == UL ? -1.0 : 0.0;
    const double dpu = -ap.ku * ((dpp * pm + pp * dpm) * qw * ww + pw * (dqw * ww + qw * dww));
    dpg[i] = dpp * pl + dpm * pr + dpsum * pref + dpu;
  }
  dpg[PL] += pp;
  dpg[PR] += pm;
}
}  // namespace

Vec4 ausm_up_jacobian(const GasModel& gas, const AusmParams& ap, const Vec4& wl, const Vec4& wr,
                      double nx, double ny, double grid_speed, Mat4& jl, Mat4& jr) {
  const double unl = wl(1) * nx + wl(2) * ny - grid_speed;
  const double unr = wr(1) * nx + wr(2) * ny - grid_speed;
  double mdot, pg;
  D6 md, pd;
  ausm_up_mass_pressure_derivatives(gas, ap, wl(0), unl, wl(3), wr(0), unr, wr(3), mdot, md, pg,
                                    pd);
  const bool left = mdot > 0;
  const Vec4& wu = left ? wl : wr;
  const double hu = gas.cp() * wu(3) + 0.5 * (wu(1) * wu(1) + wu(2) * wu(2));
  // F = mdot (1, u, v, h)_upwind + pg (0, nx, ny, v_g) + (0, 0, 0, p_ref v_g).
  const Vec4 psi(1.0, wu(1), wu(2), hu), nv(0.0, nx, ny, grid_speed);
  for (int side = 0; side < 2; ++side) {
    Mat4& j = side == 0 ? jl : jr;
    const int o = 3 * side;
    const Vec4 dm(md[o], md[o + 1] * nx, md[o + 1] * ny, md[o + 2]);
    const Vec4 dp(pd[o], pd[o + 1] * nx, pd[o + 1] * ny, pd[o + 2]);
    j = psi * dm.transpose() + nv * dp.transpose();
    if ((side == 0) == left) {  // the upwind side's velocity and enthalpy
      j(1, 1) += mdot;
      j(2, 2) += mdot;
      j(3, 1) += mdot * wu(1);
      j(3, 2) += mdot * wu(2);
      j(3, 3) += mdot * gas.cp();
    }
  }
  const double pabs = pg + gas.reference_pressure;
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

}  // namespace dewing::fv
