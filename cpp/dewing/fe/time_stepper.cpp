#include "dewing/fe/time_stepper.h"

#include <cmath>
#include <sstream>

#include "dewing/common/error.h"
#include "dewing/common/fingerprint.h"

namespace dewing::fe {
namespace {
SurfaceLoads scaled(const SurfaceLoads& l, double s) {
  if (s == 1.0) return l;
  SurfaceLoads o;
  o.upper_pressure = s * l.upper_pressure;
  o.lower_pressure = s * l.lower_pressure;
  o.upper_shear = s * l.upper_shear;
  o.lower_shear = s * l.lower_shear;
  o.nodal = s * l.nodal;
  return o;
}

const char* kLoadNames[4] = {"upper_pressure", "lower_pressure", "upper_shear", "lower_shear"};
SurfaceLoads::FaceValues& load(SurfaceLoads& l, int k) {
  return k == 0   ? l.upper_pressure
         : k == 1 ? l.lower_pressure
         : k == 2 ? l.upper_shear
                  : l.lower_shear;
}
const SurfaceLoads::FaceValues& load(const SurfaceLoads& l, int k) {
  return load(const_cast<SurfaceLoads&>(l), k);
}

void put_actuation(time::Checkpoint& c, const std::string& prefix, const Actuation& a) {
  for (int k = 0; k < 4; ++k) c.set(prefix + kLoadNames[k], load(a.loads, k));
  c.set_vector(prefix + "nodal", a.loads.nodal);
  c.set_scalar(prefix + "voltage", a.voltage);
  c.set_scalar(prefix + "prestretch_fraction", a.prestretch_fraction);
  c.set_scalar(prefix + "bulk_fraction", a.bulk_fraction);
}

Actuation get_actuation(const time::Checkpoint& c, const std::string& prefix, int n) {
  Actuation a;
  for (int k = 0; k < 4; ++k) {
    const MatX& m = c.get(prefix + kLoadNames[k]);
    if (m.size() != 0 && (m.rows() != n || m.cols() != 2))
      throw InvalidArgument("checkpoint: '" + prefix + kLoadNames[k] + "' must be empty or (" +
                            std::to_string(n) + ", 2)");
    load(a.loads, k) = m;
  }
  a.loads.nodal = c.vector(prefix + "nodal");
  a.voltage = c.scalar(prefix + "voltage");
  a.prestretch_fraction = c.scalar(prefix + "prestretch_fraction");
  a.bulk_fraction = c.scalar(prefix + "bulk_fraction");
  if (a.voltage < 0) throw InvalidArgument("checkpoint: '" + prefix + "voltage' is negative");
  return a;
}
}  // namespace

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
    : model_(model), integrator_(options), actuation_(actuation), target_(actuation) {
  if (u_full.size() != model.n_dofs())
    throw InvalidArgument("u must have " + std::to_string(model.n_dofs()) + " entries");
  actuation.loads.validate(model.n_elements());
  state_.u = model.restrict_free(u_full);
  state_.v = v_free.size() ? v_free : VecX::Zero(model.n_free());
  if (state_.v.size() != model.n_free())
    throw InvalidArgument("velocity must have " + std::to_string(model.n_free()) + " entries");
  reference_y_ = VecX::Zero(model.n_elements() + 1);
  System sys(model_, actuation_, actuation_);
  integrator_.initialize(sys, state_);
}

void TimeStepper::set_actuation(const Actuation& a) {
  a.loads.validate(model_.n_elements());
  if (!std::isfinite(a.voltage) || a.voltage < 0)
    throw InvalidArgument("voltage must be finite and >= 0, got " + std::to_string(a.voltage));
  target_ = a;
}

void TimeStepper::reset_actuation(const Actuation& a) {
  set_actuation(a);
  actuation_ = a;
  load_factor_ = 1.0;
  System sys(model_, actuation_, actuation_);
  time::DynamicState s = state_;
  integrator_.initialize(sys, s);
  state_ = std::move(s);
  integrator_.invalidate();
}

void TimeStepper::reset_state(const VecX& u_full, const Actuation& a) {
  if (u_full.size() != model_.n_dofs() || !u_full.allFinite())
    throw InvalidArgument("u must have " + std::to_string(model_.n_dofs()) + " finite entries");
  set_actuation(a);
  time::DynamicState s = state_;
  s.u = model_.restrict_free(u_full);
  s.v = VecX::Zero(model_.n_free());
  actuation_ = a;
  load_factor_ = 1.0;
  System sys(model_, actuation_, actuation_);
  integrator_.initialize(sys, s);
  state_ = std::move(s);
  integrator_.invalidate();
}

void TimeStepper::set_reference_deflection(const VecX& y) {
  if (y.size() != model_.n_elements() + 1 || !y.allFinite())
    throw InvalidArgument("reference deflection needs n_chord + 1 finite values");
  reference_y_ = y;
}

void TimeStepper::set_input(int channel, double value) {
  if (!std::isfinite(value))
    throw InvalidArgument("input " + std::to_string(channel) + " must be finite");
  if (channel == 0) {
    if (value < 0) throw InvalidArgument("voltage must be >= 0, got " + std::to_string(value));
    target_.voltage = value;
  } else if (channel == 1) {
    load_factor_ = value;
  } else {
    Stepper::set_input(channel, value);
  }
}

double TimeStepper::input(int channel) const {
  if (channel == 0) return target_.voltage;
  if (channel == 1) return load_factor_;
  return Stepper::input(channel);
}

Actuation TimeStepper::applied_target() const {
  Actuation a = target_;
  a.loads = scaled(target_.loads, load_factor_);
  return a;
}

void TimeStepper::set_slack_tension(double tension) {
  if (std::isnan(tension)) throw InvalidArgument("slack_tension must not be NaN");
  slack_tension_ = tension;
}

void TimeStepper::set_max_substeps(int n) {
  if (n < 1) throw InvalidArgument("max_substeps must be >= 1");
  max_substeps_ = n;
}

time::StepReport TimeStepper::step(double dt) {
  const Actuation next = applied_target();
  time::DynamicState s = state_;
  const time::GeneralizedAlpha::Cache cache = integrator_.cache();
  time::StepReport rep;
  try {
    System sys(model_, actuation_, next);
    rep = integrator_.step(sys, s, dt);
  } catch (const ConvergenceError& whole) {
    // Newton's reach is too short for this step (a sudden load on a light membrane): the same
    // interval in 2, 4, ... sub-steps, each from the state the last one reached.
    bool done = false;
    std::string last = whole.what();
    for (int n = 2; n <= max_substeps_ && !done; n *= 2) {
      s = state_;
      integrator_.set_cache(cache);
      time::StepReport sum;
      try {
        for (int j = 0; j < n; ++j) {
          // System keeps references: the end actuations must outlive it.
          const Actuation a0 = blend_actuation(actuation_, next, double(j) / n);
          const Actuation a1 = blend_actuation(actuation_, next, double(j + 1) / n);
          System sub(model_, a0, a1);
          const time::StepReport r = integrator_.step(sub, s, dt / n);
          sum.iterations += r.iterations;
          sum.factorizations += r.factorizations;
          sum.residual_norm = r.residual_norm;
          sum.history.insert(sum.history.end(), r.history.begin(), r.history.end());
        }
        sum.substeps = n;
        rep = sum;
        done = true;
      } catch (const ConvergenceError& e) {
        last = e.what();
      }
    }
    if (!done) {
      integrator_.set_cache(cache);
      throw ConvergenceError(last + " (also in " + std::to_string(max_substeps_) + " sub-steps)");
    }
    s.time = state_.time + dt;  // the sub-steps' sum, without its round-off
  }
  if (std::isfinite(slack_tension_)) {
    // The static solver's slack test, on the converged step: a slack membrane wrinkles into a
    // shape of arbitrary sign, which the model cannot represent.
    const VecX tension = model_.output(model_.expand(s.u), next.voltage).tension_element;
    Eigen::Index e = 0;
    const double t_min = tension.minCoeff(&e);
    if (!(t_min > slack_tension_)) {
      integrator_.set_cache(cache);  // the step is rejected: leave everything as it was
      std::ostringstream msg;
      msg << "time step to t = " << s.time << " s at " << next.voltage
          << " V: the membrane goes slack (tension " << t_min << " N/m in element " << e
          << ", below the slack limit " << slack_tension_ << " N/m); lower the voltage";
      throw InstabilityError(msg.str(), next.voltage);
    }
  }
  state_ = std::move(s);
  actuation_ = next;
  return rep;
}

time::StepReport TimeStepper::step(double dt, const Actuation& actuation) {
  set_actuation(actuation);
  load_factor_ = 1.0;
  return step(dt);
}

std::string TimeStepper::fingerprint() const {
  const auto& o = integrator_.options();
  FingerprintBuilder f;
  f.add(model_.fingerprint())
      .add(o.rho_inf)
      .add(o.relative_tolerance)
      .add(double(o.max_iterations));
  f.add(double(o.reuse_tangent)).add(o.reuse_contraction).add(double(max_substeps_));
  return f.hash();
}

TimeStepperSnapshot TimeStepper::snapshot() const {
  TimeStepperSnapshot s;
  s.state = state_;
  s.actuation = actuation_;
  s.target = target_;
  s.load_factor = load_factor_;
  s.cache = integrator_.cache();
  s.fingerprint = model_.fingerprint();
  return s;
}

std::unique_ptr<time::Snapshot> TimeStepper::save() const {
  return std::make_unique<TimeStepperSnapshot>(snapshot());
}

void TimeStepper::restore(const time::Snapshot& base) {
  const auto* snap = dynamic_cast<const TimeStepperSnapshot*>(&base);
  if (!snap) throw InvalidArgument("restore: the snapshot is not a structural time stepper's");
  if (snap->fingerprint != model_.fingerprint())
    throw InvalidArgument("restore: the snapshot belongs to another structural model");
  const int n = model_.n_free();
  if (snap->state.u.size() != n || snap->state.v.size() != n || snap->state.a.size() != n)
    throw InvalidArgument("restore: the snapshot does not belong to this model (wrong size)");
  if (!snap->state.u.allFinite() || !snap->state.v.allFinite() || !snap->state.a.allFinite() ||
      !std::isfinite(snap->state.time))
    throw InvalidArgument("restore: the snapshot contains NaN or inf");
  snap->actuation.loads.validate(model_.n_elements());
  snap->target.loads.validate(model_.n_elements());
  state_ = snap->state;
  actuation_ = snap->actuation;
  target_ = snap->target;
  load_factor_ = snap->load_factor;
  integrator_.set_cache(snap->cache);
}

time::Checkpoint TimeStepper::checkpoint() {
  // The file cannot hold the factorisation: drop it here too, so that this run and one
  // resumed from the file refactorise at the same step.
  integrator_.invalidate();
  time::Checkpoint c;
  c.set_string("kind", kind());
  c.set_string("fingerprint", fingerprint());
  c.set_vector("u", state_.u);
  c.set_vector("v", state_.v);
  c.set_vector("a", state_.a);
  c.set_scalar("time", state_.time);
  put_actuation(c, "actuation/", actuation_);
  put_actuation(c, "target/", target_);
  c.set_scalar("load_factor", load_factor_);
  const auto& k = integrator_.cache();
  c.set_scalar("refactored_last_step", k.refactored_last_step ? 1.0 : 0.0);
  return c;
}

void TimeStepper::load_checkpoint(const time::Checkpoint& c) {
  c.check_identity(kind(), fingerprint());
  const int n = model_.n_free();
  time::DynamicState s;
  s.u = c.vector("u", n);
  s.v = c.vector("v", n);
  s.a = c.vector("a", n);
  s.time = c.scalar("time");
  // Time starts at 0 and only grows: a negative one is a damaged file (and would plan a run
  // of millions of steps).
  if (!(s.time >= 0)) throw InvalidArgument("checkpoint: 'time' must be >= 0 s");
  const Actuation act = get_actuation(c, "actuation/", model_.n_elements());
  const Actuation tgt = get_actuation(c, "target/", model_.n_elements());
  const double lf = c.scalar("load_factor");
  const bool latched = c.scalar("refactored_last_step") != 0.0;
  // Everything read and checked: now change the stepper.
  state_ = s;
  actuation_ = act;
  target_ = tgt;
  load_factor_ = lf;
  time::GeneralizedAlpha::Cache cache;
  cache.refactored_last_step = latched;
  integrator_.set_cache(cache);
}

std::vector<time::OutputField> TimeStepper::output_fields() const {
  const int ns = model_.n_elements() + 1;
  return {{"deflection", ns}, {"velocity", ns}, {"acceleration", ns}};
}

void TimeStepper::outputs(VecX& y) const {
  const int ns = model_.n_elements() + 1;
  y.resize(3 * ns);
  y.segment(0, ns) = model_.mid_surface_y(model_.expand(state_.u), true) - reference_y_;
  VecX full = VecX::Zero(model_.n_dofs());
  const auto& free = model_.free_dofs();
  for (int i = 0; i < model_.n_free(); ++i) full(free[i]) = state_.v(i);
  y.segment(ns, ns) = model_.mid_surface_y(full, false);
  for (int i = 0; i < model_.n_free(); ++i) full(free[i]) = state_.a(i);
  y.segment(2 * ns, ns) = model_.mid_surface_y(full, false);
}

}  // namespace dewing::fe
