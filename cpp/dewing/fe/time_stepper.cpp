#include "dewing/fe/time_stepper.h"

#include "dewing/common/error.h"

namespace dewing::fe {

class TimeStepper::System : public time::SecondOrderSystem {
public:
  System(const StructuralModel& model, const Actuation& old_act, const Actuation& new_act)
      : model_(model), old_(old_act), new_(new_act), current_(new_act) {}
  int size() const override { return model_.n_free(); }
  const SpMat& mass() const override { return model_.mass(); }
  double force_scale() const override { return model_.force_scale(); }
  void set_load_weight(double w) override { current_ = blend_actuation(old_, new_, w); }
  bool residual(const VecX& u_free, VecX& r, SpMat* K) override {
    return model_.residual(model_.expand(u_free), current_, r, K);
  }

private:
  const StructuralModel& model_;
  const Actuation& old_;
  const Actuation& new_;
  Actuation current_;
};

TimeStepper::TimeStepper(const StructuralModel& model, const VecX& u_full, const VecX& v_free,
                         const Actuation& actuation, time::GeneralizedAlphaOptions options)
    : model_(model), integrator_(options), actuation_(actuation) {
  if (u_full.size() != model.n_dofs())
    throw InvalidArgument("u must have " + std::to_string(model.n_dofs()) + " entries");
  actuation.loads.validate(model.n_elements());
  state_.u = model.restrict_free(u_full);
  state_.v = v_free.size() ? v_free : VecX::Zero(model.n_free());
  if (state_.v.size() != model.n_free())
    throw InvalidArgument("velocity must have " + std::to_string(model.n_free()) + " entries");
  System sys(model_, actuation_, actuation_);
  integrator_.initialize(sys, state_);
}

time::StepReport TimeStepper::step(double dt, const Actuation& actuation) {
  actuation.loads.validate(model_.n_elements());
  if (!std::isfinite(actuation.voltage)) throw InvalidArgument("voltage must be finite");
  System sys(model_, actuation_, actuation);
  time::DynamicState s = state_;
  const time::StepReport rep = integrator_.step(sys, s, dt);
  state_ = std::move(s);
  actuation_ = actuation;
  return rep;
}

void TimeStepper::restore(const TimeStepperSnapshot& snap) {
  const int n = model_.n_free();
  if (snap.state.u.size() != n || snap.state.v.size() != n || snap.state.a.size() != n)
    throw InvalidArgument("snapshot does not belong to this model (wrong size)");
  if (!snap.state.u.allFinite() || !snap.state.v.allFinite() || !snap.state.a.allFinite())
    throw InvalidArgument("snapshot contains NaN or inf");
  snap.actuation.loads.validate(model_.n_elements());
  state_ = snap.state;
  actuation_ = snap.actuation;
}

}  // namespace dewing::fe
