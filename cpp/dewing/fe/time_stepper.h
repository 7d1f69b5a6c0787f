#pragma once
/// \file time_stepper.h
/// Implicit dynamics of the membrane: the StructuralModel seen as a SecondOrderSystem and
/// stepped by generalized-alpha, behind the stepping protocol (time/stepper.h). A step can be
/// redone from a saved snapshot, as strong FSI coupling does when it sub-iterates within a step.
///
/// Inputs: the actuation at the end of the next step (set_actuation), whose voltage and load
/// scale are also the input channels "voltage" (V) and "load_factor" (-): the loads applied are
/// load_factor times those of the actuation set. Outputs at the stations (n_chord + 1 each):
/// "deflection" (mid-surface y minus the reference set with set_reference_deflection, m),
/// "velocity" and "acceleration" (mid-surface y, m/s and m/s^2).
#include <limits>
#include <memory>
#include <string>

#include "dewing/fe/structural_model.h"
#include "dewing/time/generalized_alpha.h"
#include "dewing/time/stepper.h"

namespace dewing::fe {

/// Everything needed to redo a step: the kinematic state, the actuation acting on it, the
/// inputs of the next step and the integrator's reusable factorisation.
struct TimeStepperSnapshot : time::Snapshot {
  time::DynamicState state;  ///< free-dof u, v, a and time
  Actuation actuation;       ///< acting at state.time
  Actuation target;          ///< set for the next step (before load_factor)
  double load_factor = 1.0;
  time::GeneralizedAlpha::Cache cache;
  std::string fingerprint;
};

class TimeStepper : public time::Stepper {
public:
  /// Starts at state u_full (full vector), with velocity v_free (free dofs, empty for rest) and
  /// the actuation that acts at that instant (also the next step's, until set_actuation). The
  /// initial acceleration is computed from the equation of motion.
  TimeStepper(const StructuralModel& model, const VecX& u_full, const VecX& v_free,
              const Actuation& actuation, time::GeneralizedAlphaOptions options = {});

  // -- the stepping protocol ------------------------------------------------------------------
  double time() const override { return state_.time; }
  /// Advances by dt to the actuation set (loads and voltage at the end of the step; they vary
  /// linearly within it). Throws ConvergenceError and leaves the state unchanged on failure.
  time::StepReport step(double dt) override;
  std::unique_ptr<time::Snapshot> save() const override;
  void restore(const time::Snapshot& snapshot) override;
  time::Checkpoint checkpoint() override;
  void load_checkpoint(const time::Checkpoint& checkpoint) override;
  std::string fingerprint() const override;
  std::vector<std::string> input_names() const override { return {"voltage", "load_factor"}; }
  void set_input(int channel, double value) override;
  double input(int channel) const override;
  std::vector<time::OutputField> output_fields() const override;
  void outputs(VecX& y) const override;

  /// The actuation at the end of the next step (InvalidArgument on a bad size or value).
  void set_actuation(const Actuation& actuation);
  const Actuation& target() const { return target_; }
  /// Replace the actuation acting now (and the next step's), the acceleration recomputed from
  /// the equation of motion: the start of a coupled run, whose fluid loads are known only once
  /// the coupling is built.
  void reset_actuation(const Actuation& actuation);
  /// Start again at rest at u_full (full vector) under `actuation` (the time is kept): the
  /// quasi-steady start of a coupled run moves the structure between static states.
  void reset_state(const VecX& u_full, const Actuation& actuation);
  /// set_actuation(actuation) then step(dt).
  time::StepReport step(double dt, const Actuation& actuation);
  /// Mid-surface heights (n_chord + 1, m) that the "deflection" output is measured from.
  void set_reference_deflection(const VecX& y);
  /// The slack limit (N/m): a converged step after which some element's chordwise tension is
  /// below it throws InstabilityError and leaves the stepper unchanged, as the static solver
  /// does. Default -inf (no check); Python sets SLACK_TENSION_RATIO times the prestress.
  void set_slack_tension(double tension);
  double slack_tension() const { return slack_tension_; }
  /// A step whose Newton iterations fail (ConvergenceError) is retried as 2, 4, ... up to this
  /// many sub-steps (the loads interpolated linearly between the step's ends, V^2 linear), the
  /// state and factorisation left as before a failure; 1: no sub-steps. Default 8.
  void set_max_substeps(int n);
  int max_substeps() const { return max_substeps_; }

  TimeStepperSnapshot snapshot() const;
  const time::DynamicState& state() const { return state_; }
  const Actuation& actuation() const { return actuation_; }
  VecX displacement() const { return model_.expand(state_.u); }
  const time::GeneralizedAlpha& integrator() const { return integrator_; }
  static constexpr const char* kind() { return "fe.TimeStepper"; }

private:
  class System;
  Actuation applied_target() const;
  const StructuralModel& model_;
  time::GeneralizedAlpha integrator_;
  time::DynamicState state_;
  Actuation actuation_;
  Actuation target_;
  double load_factor_ = 1.0;
  VecX reference_y_;
  double slack_tension_ = -std::numeric_limits<double>::infinity();
  int max_substeps_ = 8;
};

}  // namespace dewing::fe
