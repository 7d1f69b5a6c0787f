#include "dewing/fe/static_solver.h"

#include <cmath>
#include <sstream>

#include <Eigen/SparseCholesky>
#include <Eigen/SparseLU>

#include "dewing/common/direct_solver.h"
#include "dewing/common/error.h"

namespace dewing::fe {

int negative_eigenvalue_count(const SpMat& K) {
  const SpMat Ks = 0.5 * (SpMat(K.transpose()) + K);
  Eigen::SimplicialLDLT<SpMat> ldlt(Ks);
  if (ldlt.info() != Eigen::Success) return 1;  // a zero pivot: singular, not positive definite
  const VecX D = ldlt.vectorD();
  int neg = 0;
  for (int i = 0; i < D.size(); ++i)
    if (!(D(i) > 0.0)) ++neg;
  return neg;
}

StaticSolver::StaticSolver(const StructuralModel& model, NewtonOptions options)
    : model_(model), opt_(options) {}

bool StaticSolver::newton(VecX& u_full, const Actuation& act, int* iterations,
                          double* residual) const {
  int its = 0;
  VecX u = u_full;
  const double soft =
      opt_.soft_bulk_ratio * model_.params().material.mu / model_.params().material.bulk;
  const bool continuation = opt_.soft_bulk_ratio > 0.0 && soft < 1.0;
  bool ok = trust_region_newton(u, act, continuation ? opt_.quick_iterations : opt_.max_iterations,
                                &its, residual);
  if (!ok && continuation) {
    u = u_full;
    Actuation softened = act;
    softened.bulk_fraction = soft;
    ok = trust_region_newton(u, softened, opt_.max_iterations, &its, nullptr) &&
         trust_region_newton(u, act, opt_.max_iterations, &its, residual);
  }
  if (iterations) *iterations += its;
  if (ok) u_full = u;
  return ok;
}

bool StaticSolver::trust_region_newton(VecX& u_full, const Actuation& act, int max_iterations,
                                       int* iterations, double* residual) const {
  const double tol = opt_.relative_tolerance * model_.force_scale();
  const auto& free = model_.free_dofs();
  VecX u = u_full;
  model_.apply_supports(u, act.prestretch_fraction);
  VecX r, r_t, fe, fe_t;
  SpMat K, K_t;
  double E = 0.0, E_t = 0.0;
  if (!model_.residual(u, act, r, &K, &E, &fe)) return false;
  double rn = r.norm();
  const SpMat& M = model_.mass();
  // lambda is relative to the ratio of the diagonals of K and M.
  const double km = K.diagonal().sum() / M.diagonal().sum();
  double theta = 0.0;  // try plain Newton first
  DirectSolver solver;
  int it = 0;
  bool stagnated = false;
  for (; it < max_iterations; ++it) {
    if (rn <= tol) break;
    const SpMat A = theta > 0.0 ? SpMat(K + (theta * km) * M) : K;
    bool ok = true;
    VecX du;
    try {
      solver.factorize(A);
      du = solver.solve(-r);
      ok = du.allFinite();
    } catch (const Error&) {
      ok = false;  // singular: grow the regularisation
    }
    VecX u_t = u;
    if (ok) {
      for (std::size_t f = 0; f < free.size(); ++f) u_t(free[f]) += du(f);
      ok = model_.residual(u_t, act, r_t, &K_t, &E_t, &fe_t);
    }
    bool accept = false;
    if (ok) {
      const double rn_t = r_t.norm();
      if (!opt_.line_search) {
        accept = true;
      } else {
        const double dPi = (E_t - E) - 0.5 * (fe + fe_t).dot(du);
        const double scale = std::abs(E) + 1e-300;
        accept = dPi < 0.0 || (rn_t < rn && dPi <= 1e-12 * scale) || rn_t <= tol;
      }
    }
    if (accept) {
      // Converged to round-off: a full Newton update at the last digits of u cannot lower the
      // residual further. The floor, eps times the stiffness times the coordinates, grows as
      // (bulk / mu) (c / h0)^2 relative to mu h0 and exceeds the tolerance on thin membranes
      // (h0 = 10 um under a few Pa: docs/robustness.md); the same test as generalized-alpha's.
      const bool at_round_off =
          theta == 0.0 && it >= 1 && opt_.round_off_update > 0.0 && r_t.norm() <= 100.0 * tol &&
          du.lpNorm<Eigen::Infinity>() <= opt_.round_off_update * u_t.lpNorm<Eigen::Infinity>();
      u.swap(u_t);
      r.swap(r_t);
      K.swap(K_t);
      fe.swap(fe_t);
      E = E_t;
      rn = r.norm();
      if (at_round_off) {
        ++it;
        stagnated = true;
        break;
      }
      theta = theta / 3.0;
      if (theta < 1e-12) theta = 0.0;
    } else {
      if (!opt_.line_search) return false;
      theta = theta == 0.0 ? 1e-6 : 4.0 * theta;
      if (theta > 1e12) return false;
    }
  }
  if (iterations) *iterations += it;
  if (rn > tol && !stagnated) return false;
  u_full = u;
  if (residual) *residual = rn;
  return true;
}

bool StaticSolver::is_stable(const VecX& u, const Actuation& act) const {
  VecX r;
  SpMat K;
  if (!model_.residual(u, act, r, &K)) return false;
  if (negative_eigenvalue_count(K) != 0) return false;
  if (act.prestretch_fraction < 1.0) return true;
  return model_.output(u, act.voltage).tension_element.minCoeff() > opt_.slack_tension;
}

VecX StaticSolver::solve(const VecX& u_start, const Actuation& start, const Actuation& target,
                         StaticReport* report) const {
  if (u_start.size() != model_.n_dofs())
    throw InvalidArgument("u must have " + std::to_string(model_.n_dofs()) + " entries, got " +
                          std::to_string(u_start.size()));
  start.loads.validate(model_.n_elements());
  target.loads.validate(model_.n_elements());
  if (!std::isfinite(target.voltage) || !std::isfinite(start.voltage))
    throw InvalidArgument("voltage must be finite");
  StaticReport rep;
  VecX u = u_start;
  const VecX homogeneous = model_.prestretched_guess();
  double s = 0.0, ds = std::min(1.0, opt_.initial_increment);
  int steps = 0;
  bool done = false;
  while (!done) {
    if (++steps > opt_.max_load_steps) {
      std::ostringstream msg;
      msg << "static solve: no convergence within " << opt_.max_load_steps
          << " load steps (reached " << 100.0 * s << " % of the path, voltage "
          << blend_actuation(start, target, s).voltage << " V)";
      throw ConvergenceError(msg.str());
    }
    const double s_new = std::min(1.0, s + ds);
    const Actuation act = blend_actuation(start, target, s_new);
    // Predictor: the homogeneous part of any change of prestretch.
    VecX u_trial =
        u + (act.prestretch_fraction - blend_actuation(start, target, s).prestretch_fraction) *
                homogeneous;
    int its = 0;
    double rn = 0.0;
    if (!newton(u_trial, act, &its, &rn)) {
      ds *= 0.5;
      if (ds < opt_.min_increment) {
        std::ostringstream msg;
        msg << "static solve: Newton failed at voltage " << act.voltage << " V (" << 100.0 * s_new
            << " % of the path); the membrane may be slack or unstable there";
        throw ConvergenceError(msg.str());
      }
      continue;
    }
    rep.newton_iterations += its;
    if (opt_.check_stability && !is_stable(u_trial, act)) {
      // Bisect between the last stable state (s) and s_new for the critical voltage. Each trial
      // is reached from the last stable state in sub-steps, so that only a failed stability test
      // (not a Newton failure on a long step) moves the upper bound.
      double lo = s, hi = s_new;
      VecX u_lo = u;
      bool newton_failed = false;
      while (blend_actuation(start, target, hi).voltage -
                     blend_actuation(start, target, lo).voltage >
                 opt_.voltage_tolerance &&
             hi - lo > 1e-9) {
        const double mid = 0.5 * (lo + hi);
        VecX um = u_lo;
        bool reached = true;
        for (int k = 1; k <= 4 && reached; ++k)
          reached = newton(um, blend_actuation(start, target, lo + 0.25 * k * (mid - lo)), nullptr,
                           nullptr);
        if (reached && is_stable(um, blend_actuation(start, target, mid))) {
          lo = mid;
          u_lo = um;
        } else {
          newton_failed = newton_failed || !reached;
          hi = mid;
        }
      }
      const double v_crit = 0.5 * (blend_actuation(start, target, lo).voltage +
                                   blend_actuation(start, target, hi).voltage);
      std::ostringstream msg;
      msg << "static solve: the membrane goes slack or unstable (its tension vanishes or its "
             "tangent becomes indefinite"
          << (newton_failed ? ", or Newton fails" : "") << ") at about " << v_crit << " V, between "
          << blend_actuation(start, target, lo).voltage << " V and "
          << blend_actuation(start, target, hi).voltage << " V";
      throw InstabilityError(msg.str(), v_crit);
    }
    u = u_trial;
    s = s_new;
    rep.load_steps += 1;
    rep.path.push_back(s);
    rep.residual_norm = rn;
    if (s >= 1.0) done = true;
    ds = std::min(2.0 * ds, 1.0);
  }
  if (report) *report = rep;
  return u;
}

}  // namespace dewing::fe
