#pragma once
/// \file time_stepper.h
/// Implicit dynamics of the membrane: the StructuralModel seen as a SecondOrderSystem and
/// stepped by generalized-alpha. A step can be redone from a saved snapshot, as strong FSI
/// coupling does when it sub-iterates within a step.
#include "dewing/fe/structural_model.h"
#include "dewing/time/generalized_alpha.h"

namespace dewing::fe {

/// Everything needed to redo a step: the kinematic state and the actuation acting on it.
struct TimeStepperSnapshot {
  time::DynamicState state;  ///< free-dof u, v, a and time
  Actuation actuation;
};

class TimeStepper {
public:
  /// Starts at rest-or-moving state u_full (full vector), with velocity v_free (free dofs,
  /// empty for rest) and the actuation that acts at that instant. The initial acceleration is
  /// computed from the equation of motion.
  TimeStepper(const StructuralModel& model, const VecX& u_full, const VecX& v_free,
              const Actuation& actuation, time::GeneralizedAlphaOptions options = {});

  /// Advances by dt to the new actuation (loads and voltage at the end of the step; they vary
  /// linearly within it). Throws ConvergenceError and leaves the state unchanged on failure.
  time::StepReport step(double dt, const Actuation& actuation);

  TimeStepperSnapshot save() const { return {state_, actuation_}; }
  void restore(const TimeStepperSnapshot& snap);

  const time::DynamicState& state() const { return state_; }
  const Actuation& actuation() const { return actuation_; }
  VecX displacement() const { return model_.expand(state_.u); }
  const time::GeneralizedAlpha& integrator() const { return integrator_; }

private:
  class System;
  const StructuralModel& model_;
  time::GeneralizedAlpha integrator_;
  time::DynamicState state_;
  Actuation actuation_;
};

}  // namespace dewing::fe
