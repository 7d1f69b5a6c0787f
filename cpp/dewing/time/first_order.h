#pragma once
/// \file first_order.h
/// First-order systems dx/dt = f(t, x, u), their inputs held constant over each step (zero-order
/// hold), integrated by SUNDIALS' CVODE behind the stepping protocol: the interface the
/// reduced-order models and any other ODE model implement (STYLE.md point 2: the physics apart
/// from the integrator).
#include <memory>
#include <string>
#include <vector>

#include "dewing/common/types.h"
#include "dewing/time/stepper.h"

namespace dewing::time {

class FirstOrderSystem {
public:
  virtual ~FirstOrderSystem() = default;
  virtual int size() const = 0;
  virtual std::vector<std::string> input_names() const { return {}; }
  /// dx/dt at (t, x) with inputs u (one per input name).
  virtual void rhs(double t, const VecX& x, const VecX& u, VecX& dxdt) const = 0;
  /// The dense Jacobian df/dx; false when the system does not give one (CVODE then takes
  /// difference quotients).
  virtual bool jacobian(double /*t*/, const VecX& /*x*/, const VecX& /*u*/, MatX& /*J*/) const {
    return false;
  }
  virtual std::vector<OutputField> output_fields() const { return {{"state", size()}}; }
  /// Outputs at (t, x) with inputs u (default: the state).
  virtual void outputs(double /*t*/, const VecX& x, const VecX& /*u*/, VecX& y) const { y = x; }
  /// What identifies the system (its parameters), see common/fingerprint.h.
  virtual std::string fingerprint() const = 0;
};

/// Controls of CVODE (the defaults serve C++ callers; Python's are the user's).
struct CvodeOptions {
  bool stiff = true;                 ///< BDF with a dense Newton solve (false: Adams, functional)
  double relative_tolerance = 1e-8;  ///< CVODE's local error control
  double absolute_tolerance = 1e-12;
  long max_internal_steps = 100000;  ///< per protocol step
};

struct CvodeSnapshot : Snapshot {
  double time = 0;
  VecX x, u;
  std::string fingerprint;
};

/// A FirstOrderSystem stepped by CVODE. Each protocol step integrates from t to t + dt with the
/// inputs held; CVODE is reinitialised at every step start (the inputs may jump there), so a step
/// depends only on (t, x, u, dt): snapshots and checkpoints are exact. Inputs may be clamped to
/// limits (an actuator's range), counted as saturated steps.
class CvodeStepper : public Stepper {
public:
  /// \param system lent: must outlive the stepper
  CvodeStepper(const FirstOrderSystem& system, const VecX& x0, double t0 = 0.0,
               CvodeOptions options = {});
  ~CvodeStepper() override;
  CvodeStepper(const CvodeStepper&) = delete;
  CvodeStepper& operator=(const CvodeStepper&) = delete;

  double time() const override { return t_; }
  StepReport step(double dt) override;
  std::unique_ptr<Snapshot> save() const override;
  void restore(const Snapshot& snapshot) override;
  Checkpoint checkpoint() override;
  void load_checkpoint(const Checkpoint& checkpoint) override;
  std::string fingerprint() const override;
  std::vector<std::string> input_names() const override { return system_.input_names(); }
  void set_input(int channel, double value) override;
  double input(int channel) const override;
  std::vector<OutputField> output_fields() const override { return system_.output_fields(); }
  void outputs(VecX& y) const override { system_.outputs(t_, x_, u_, y); }

  /// Clamp input `channel` to [lower, upper] when it is set.
  void set_input_limits(int channel, double lower, double upper);
  const VecX& state() const { return x_; }
  void set_state(const VecX& x);
  /// Steps whose inputs were clamped by the limits, since the start.
  long saturated_steps() const { return saturated_steps_; }
  static constexpr const char* kind() { return "time.CvodeStepper"; }

private:
  struct Cvode;
  const FirstOrderSystem& system_;
  CvodeOptions opt_;
  std::unique_ptr<Cvode> cv_;
  double t_ = 0;
  VecX x_, u_, lower_, upper_;
  bool clamped_ = false;
  long saturated_steps_ = 0;
};

}  // namespace dewing::time
