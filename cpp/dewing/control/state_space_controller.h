#pragma once
/// \file state_space_controller.h
/// The one discrete controller of dewing: a linear state-space law with the actuator limits and
/// back-calculation anti-windup applied inside it. PID (the paper's Eq. 13) and LQG with
/// integral action (Eq. 14) are both written in this form by python/dewing/control; see
/// docs/control.md for the laws, the discretisations and the sign conventions.
///
/// At each update k, at time t_k (one update per step of the run loop, at the sample time h):
///
///   w_k     = [y_k; r(t_k)] - w_op          measurements, then the references, as deviations
///   v_k     = u_op + C x_k + D w_k          the unsaturated command
///   u_k     = min(max(v_k, u_min), u_max)   the applied command (entry by entry)
///   x_{k+1} = A x_k + B w_k + B_aw (u_k - v_k)
///
/// The references are signals of time held by the controller (the run loop's hook only passes
/// the model's outputs). B_aw is the anti-windup: with back-calculation on an integrator state
/// it drains the integral at the rate set by a tracking time, and for an estimator it feeds the
/// estimator the saturated command instead of the unsaturated one. B_aw = 0: no anti-windup.
#include <string>
#include <vector>

#include "dewing/common/types.h"
#include "dewing/time/checkpoint.h"
#include "dewing/time/run.h"

namespace dewing::control {

/// The matrices and limits of a discrete law (sizes: n states, m = n_measurements +
/// n_references law inputs, p commands).
struct StateSpaceLaw {
  MatX A;      ///< (n, n)
  MatX B;      ///< (n, m)
  MatX C;      ///< (p, n)
  MatX D;      ///< (p, m)
  MatX B_aw;   ///< (n, p) anti-windup gain on u - v (zeros: none)
  VecX w_op;   ///< (m) operating point of the law's inputs
  VecX u_op;   ///< (p) command at the operating point (e.g. a bias V_b^2, V^2)
  VecX u_min;  ///< (p) lower command limits (e.g. 0 V^2)
  VecX u_max;  ///< (p) upper command limits (e.g. V_max^2 = 2.5e5 V^2)
  VecX x0;     ///< (n) initial state
  /// Sample time h (s) the law was discretised with; > 0 makes update() refuse calls that are
  /// not h apart (a law run at another rate than its design). 0: not checked.
  double sample_time = 0.0;
  /// Give the model sqrt(u_k) instead of u_k: a law in V^2 driving a model whose input channel
  /// is the voltage V (the structural stepper's "voltage"). Needs u_min >= 0.
  bool square_root_commands = false;
};

class StateSpaceController : public time::Controller {
public:
  /// `law` with its first `n_measurements` inputs measured and one reference signal for each
  /// remaining input. InvalidArgument on inconsistent sizes or limits with u_min > u_max.
  StateSpaceController(StateSpaceLaw law, int n_measurements, std::vector<time::Signal> references);

  int n_measurements() const override { return n_measurements_; }
  int n_commands() const override { return int(law_.C.rows()); }
  int n_states() const { return int(law_.A.rows()); }
  int n_references() const { return int(references_.size()); }

  /// One sample: u (n_commands) from y (n_measurements) measured at t (s); advances the state.
  /// u is the applied command (its square root with square_root_commands).
  void update(double t, const VecX& y, VecX& u) override;

  /// Back to x0, no updates made.
  void reset();
  const VecX& state() const { return x_; }
  /// The unsaturated command v and the law's input w of the last update.
  const VecX& unsaturated_command() const { return v_; }
  const VecX& law_input() const { return w_; }
  /// Updates made, and how many of them clamped at least one command.
  long updates() const { return updates_; }
  long saturated_updates() const { return saturated_updates_; }
  const StateSpaceLaw& law() const { return law_; }
  /// Sizes, sample time and a hash of every matrix and limit: checkpoints of another law are
  /// refused.
  std::string fingerprint() const;

  void save_state(time::Checkpoint& c) const override;
  void load_state(const time::Checkpoint& c) override;

private:
  StateSpaceLaw law_;
  int n_measurements_;
  std::vector<time::Signal> references_;
  VecX x_, w_, v_;
  long updates_ = 0, saturated_updates_ = 0;
  double last_time_ = 0.0;
};

}  // namespace dewing::control
