#include "dewing/time/generalized_alpha.h"

#include <cmath>
#include <sstream>

#include "dewing/common/error.h"

namespace dewing::time {

GeneralizedAlpha::GeneralizedAlpha(GeneralizedAlphaOptions options) : opt_(options) {
  const double r = opt_.rho_inf;
  if (!(r >= 0.0 && r <= 1.0))
    throw InvalidArgument("rho_inf must lie in [0, 1], got " + std::to_string(r));
  am_ = (2.0 * r - 1.0) / (r + 1.0);
  af_ = r / (r + 1.0);
  gamma_ = 0.5 - am_ + af_;
  beta_ = 0.25 * (1.0 - am_ + af_) * (1.0 - am_ + af_);
}

void GeneralizedAlpha::initialize(SecondOrderSystem& system, DynamicState& state) const {
  system.set_load_weight(1.0);
  VecX r;
  if (!system.residual(state.u, r, nullptr))
    throw ConvergenceError("generalized-alpha: initial state is inadmissible");
  DirectSolver mass_solver;
  mass_solver.factorize(system.mass());
  state.a = mass_solver.solve(-r);
  if (state.v.size() != state.u.size()) state.v = VecX::Zero(state.u.size());
}

StepReport GeneralizedAlpha::step(SecondOrderSystem& system, DynamicState& state, double dt) {
  if (!(dt > 0.0) || !std::isfinite(dt))
    throw InvalidArgument("dt must be positive and finite, got " + std::to_string(dt));
  const VecX &un = state.u, &vn = state.v, &an = state.a;
  const SpMat& M = system.mass();
  const double tol = opt_.relative_tolerance * system.force_scale();
  const double cm = (1.0 - am_) / (beta_ * dt * dt);  // d a_m / d u_{n+1}
  const double cf = 1.0 - af_;                        // d u_f / d u_{n+1}

  // Predictor: constant acceleration.
  VecX u = un + dt * vn + 0.5 * dt * dt * an;
  auto accel = [&](const VecX& u1) {
    return ((u1 - un - dt * vn) / (beta_ * dt * dt) - (0.5 - beta_) / beta_ * an).eval();
  };
  system.set_load_weight(1.0 - af_);

  StepReport rep;
  VecX r, R, last_update;
  bool predictor_reset = false;
  int backtracks = 0;
  SpMat K;
  double prev = 0.0;
  // A tangent that had to be rebuilt during the last step is likely stale again: rebuild it at
  // the predictor, which saves the iterations a stale matrix would waste.
  bool need_factor = !cache_.have_factor || !opt_.reuse_tangent || cache_.refactored_last_step ||
                     std::abs(dt - cache_.factor_dt) > 1e-12 * dt;
  for (int it = 0; it <= opt_.max_iterations; ++it) {
    const VecX a1 = accel(u);
    const VecX uf = cf * u + af_ * un;
    const VecX am = (1.0 - am_) * a1 + am_ * an;
    const bool want_tangent = need_factor;
    if (!system.residual(uf, r, want_tangent ? &K : nullptr)) {
      // An iterate that inverts or over-stretches an element: step back along the last update
      // (halving it), or, for the predictor, restart from the last displacement.
      if (it == 0 && !predictor_reset) {
        u = un;
        predictor_reset = true;
        need_factor = true;
        --it;
        continue;
      }
      if (it > 0 && backtracks < 10) {
        last_update *= 0.5;
        u += last_update;
        ++backtracks;
        need_factor = true;
        --it;
        continue;
      }
      throw ConvergenceError(
          "generalized-alpha: inadmissible state (an inverted or "
          "over-stretched element) at t = " +
          std::to_string(state.time + dt) + " s; try a smaller dt");
    }
    backtracks = 0;
    R = M * am + r;
    const double rn = R.norm();
    rep.residual_norm = rn;
    rep.history.push_back(rn);
    if (!std::isfinite(rn)) break;
    const bool at_round_off = it >= 2 && opt_.round_off_update > 0 && rn <= 100 * tol &&
                              last_update.size() == u.size() &&
                              last_update.lpNorm<Eigen::Infinity>() <=
                                  opt_.round_off_update * u.lpNorm<Eigen::Infinity>();
    if (rn <= tol || at_round_off) {
      rep.iterations = it;
      // Once a step has needed a new tangent, rebuild it at every predictor: for the membrane
      // a tangent from an earlier step stalls Newton (the stiff volumetric directions rotate
      // with the membrane), and latching only mid-step rebuilds measured slower (3.9 against
      // 3.1 ms per step, benchmarks/README.md). A system whose tangent stays good is never
      // latched and reuses one factorisation across steps.
      cache_.refactored_last_step = rep.factorizations > 0;
      // un, vn, an alias the state: update v before a.
      state.v = vn + dt * ((1.0 - gamma_) * an + gamma_ * a1);
      state.a = a1;
      state.u = u;
      state.time += dt;
      return rep;
    }
    if (it == opt_.max_iterations) break;
    // Slow contraction with an old matrix: rebuild it at this iterate.
    if (!need_factor && it > 0 && rn > opt_.reuse_contraction * prev) {
      need_factor = true;
      prev = rn;
      --it;  // re-evaluate this iterate with a fresh tangent; does not count as an iteration
      continue;
    }
    if (need_factor) {
      const SpMat J = cm * M + cf * K;
      if (!cache_.solver || cache_.solver.use_count() > 1)
        cache_.solver = std::make_shared<DirectSolver>();
      try {
        cache_.solver->factorize(J);
      } catch (const Error&) {
        cache_.have_factor = false;
        throw ConvergenceError("generalized-alpha: singular effective matrix at t = " +
                               std::to_string(state.time + dt));
      }
      cache_.have_factor = true;
      cache_.factor_dt = dt;
      rep.factorizations += 1;
      rep.refactored.push_back(it);
      need_factor = false;
    }
    last_update = cache_.solver->solve(R);
    u -= last_update;
    prev = rn;
  }
  cache_.have_factor = false;
  std::ostringstream msg;
  msg << "generalized-alpha: Newton did not converge at t = " << state.time + dt
      << " s (dt = " << dt << " s): residual " << rep.residual_norm << " N after "
      << opt_.max_iterations << " iterations (tolerance " << tol << " N)";
  throw ConvergenceError(msg.str());
}

}  // namespace dewing::time
