#include "dewing/time/run.h"

#include <algorithm>
#include <cmath>
#include <fstream>

#include "dewing/common/error.h"

namespace dewing::time {

// -- Stepper's channel helpers ----------------------------------------------------------------
void Stepper::set_input(int channel, double) {
  throw InvalidArgument("this model has no input channel " + std::to_string(channel));
}

double Stepper::input(int channel) const {
  throw InvalidArgument("this model has no input channel " + std::to_string(channel));
}

namespace {
std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + v[i];
  return s.empty() ? "none" : s;
}
}  // namespace

int Stepper::input_index(const std::string& name) const {
  const auto names = input_names();
  const auto it = std::find(names.begin(), names.end(), name);
  if (it == names.end())
    throw InvalidArgument("unknown input '" + name + "'; this model has: " + join(names));
  return int(it - names.begin());
}

int Stepper::output_size() const {
  int n = 0;
  for (const auto& f : output_fields()) n += f.size;
  return n;
}

int Stepper::output_index(const std::string& name) const {
  std::string field = name;
  int entry = -1;
  const auto br = name.find('[');
  if (br != std::string::npos && name.back() == ']') {
    field = name.substr(0, br);
    try {
      entry = std::stoi(name.substr(br + 1, name.size() - br - 2));
    } catch (...) {
      throw InvalidArgument("output '" + name + "': the index in brackets is not an integer");
    }
  }
  int offset = 0;
  std::vector<std::string> names;
  for (const auto& f : output_fields()) {
    names.push_back(f.size == 1 ? f.name : f.name + "[0.." + std::to_string(f.size - 1) + "]");
    if (f.name == field) {
      if (entry < 0 && f.size == 1) return offset;
      if (entry >= 0 && entry < f.size) return offset + entry;
      throw InvalidArgument("output '" + name + "': field '" + f.name + "' has " +
                            std::to_string(f.size) + " entries; name one as " + f.name + "[i]");
    }
    offset += f.size;
  }
  throw InvalidArgument("unknown output '" + name + "'; this model has: " + join(names));
}

// -- Signal -------------------------------------------------------------------------------------
Signal::Signal(VecX times, VecX values) : t_(std::move(times)), v_(std::move(values)) {
  if (t_.size() == 0 || t_.size() != v_.size())
    throw InvalidArgument("signal: times and values must be non-empty and of equal length");
  if (!t_.allFinite() || !v_.allFinite())
    throw InvalidArgument("signal: times and values must be finite");
  for (Eigen::Index i = 1; i < t_.size(); ++i)
    if (!(t_(i) > t_(i - 1))) throw InvalidArgument("signal: times must be strictly increasing");
}

double Signal::operator()(double t) const {
  const Eigen::Index n = t_.size();
  if (n == 0) return 0.0;
  if (t <= t_(0)) return v_(0);
  if (t >= t_(n - 1)) return v_(n - 1);
  const double* b = t_.data();
  const Eigen::Index i =
      Eigen::Index(std::upper_bound(b, b + n, t) - b) - 1;  // t_(i) <= t < t_(i+1)
  if (t == t_(i)) return v_(i);
  const double s = (t - t_(i)) / (t_(i + 1) - t_(i));
  return v_(i) + s * (v_(i + 1) - v_(i));
}

void SignalInput::start(Stepper& s) {
  if (channel_ < 0 || channel_ >= int(s.input_names().size()))
    throw InvalidArgument("signal input: channel " + std::to_string(channel_) +
                          " out of range for this model (inputs: " + join(s.input_names()) + ")");
}

void SignalInput::before_step(Stepper& s, long, double t_next) {
  s.set_input(channel_, signal_(t_next));
}

// -- ControllerHook -----------------------------------------------------------------------------
ControllerHook::ControllerHook(Controller& controller, std::vector<int> measured,
                               std::vector<int> commanded)
    : controller_(controller), measured_(std::move(measured)), commanded_(std::move(commanded)) {
  if (int(measured_.size()) != controller_.n_measurements())
    throw InvalidArgument("controller hook: the controller takes " +
                          std::to_string(controller_.n_measurements()) + " measurements, " +
                          std::to_string(measured_.size()) + " outputs given");
  if (int(commanded_.size()) != controller_.n_commands())
    throw InvalidArgument("controller hook: the controller gives " +
                          std::to_string(controller_.n_commands()) + " commands, " +
                          std::to_string(commanded_.size()) + " inputs given");
}

void ControllerHook::start(Stepper& s) {
  const int ny = s.output_size(), nu = int(s.input_names().size());
  for (int i : measured_)
    if (i < 0 || i >= ny)
      throw InvalidArgument("controller hook: output index " + std::to_string(i) + " out of range");
  for (int i : commanded_)
    if (i < 0 || i >= nu)
      throw InvalidArgument("controller hook: input index " + std::to_string(i) + " out of range");
  // A resumed run already holds the command for the next step (restored with the stepper's
  // inputs); a fresh run measures the initial state.
  if (last_u_.size() == 0) command(s);
}

void ControllerHook::command(Stepper& s) {
  s.outputs(y_all_);
  y_.resize(Eigen::Index(measured_.size()));
  for (size_t i = 0; i < measured_.size(); ++i) y_(Eigen::Index(i)) = y_all_(measured_[i]);
  u_.resize(Eigen::Index(commanded_.size()));
  controller_.update(s.time(), y_, u_);
  if (u_.size() != Eigen::Index(commanded_.size()) || !u_.allFinite())
    throw Error("controller: its command at t = " + std::to_string(s.time()) +
                " s is not finite or of the wrong size");
  for (size_t i = 0; i < commanded_.size(); ++i) s.set_input(commanded_[i], u_(Eigen::Index(i)));
  last_u_ = u_;
}

void ControllerHook::after_step(Stepper& s, long, const StepReport&) { command(s); }

void ControllerHook::save_state(Checkpoint& c) const {
  Checkpoint own;
  controller_.save_state(own);
  own.set_vector("last_command", last_u_);
  c.merge(own, "controller/");
}

void ControllerHook::load_state(const Checkpoint& c) {
  const Checkpoint own = c.extract("controller/");
  controller_.load_state(own);
  last_u_ = own.vector("last_command", int(commanded_.size()));
}

// -- Recorder -----------------------------------------------------------------------------------
void Recorder::start(Stepper& s) {
  n_out_ = s.output_size();
  n_in_ = int(s.input_names().size());
  if (time_.empty()) {
    sample(s, nullptr);
    next_ = s.time() + interval_;
  }
}

void Recorder::reserve(long steps, double dt) {
  if (steps <= 0 || n_out_ < 0) return;
  const double per_step = interval_ > 0 ? std::min(1.0, dt / interval_) : 1.0;
  const size_t n = time_.size() + size_t(std::ceil(double(steps) * per_step)) + 2;
  time_.reserve(n);
  iterations_.reserve(n);
  linear_iterations_.reserve(n);
  outputs_.reserve(n * size_t(n_out_));
  inputs_.reserve(n * size_t(std::max(n_in_, 0)));
}

void Recorder::sample(const Stepper& s, const StepReport* r) {
  time_.push_back(s.time());
  iterations_.push_back(r ? r->iterations : 0);
  linear_iterations_.push_back(r ? r->linear_iterations : 0);
  s.outputs(y_);
  if (y_.size() != n_out_) throw Error("recorder: the model's outputs changed size");
  outputs_.insert(outputs_.end(), y_.data(), y_.data() + y_.size());
  for (int i = 0; i < n_in_; ++i) inputs_.push_back(s.input(i));
}

void Recorder::finish(Stepper& s) {
  if (stepped_ && !time_.empty() && time_.back() != s.time()) sample(s, &last_);
}

void Recorder::after_step(Stepper& s, long, const StepReport& r) {
  last_ = r;
  stepped_ = true;
  // A sampling time counts as reached within 1e-9 of the interval (steps that land on it in
  // exact arithmetic may fall short by round-off).
  if (interval_ <= 0 || s.time() >= next_ - 1e-9 * interval_) {
    sample(s, &r);
    if (interval_ > 0)
      while (next_ <= s.time() + 1e-9 * interval_) next_ += interval_;
  }
}

MatX Recorder::outputs() const {
  const Eigen::Index n = Eigen::Index(time_.size()), m = std::max(n_out_, 0);
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      outputs_.data(), n, m);
}

MatX Recorder::inputs() const {
  const Eigen::Index n = Eigen::Index(time_.size()), m = std::max(n_in_, 0);
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
      inputs_.data(), n, m);
}

void Recorder::save_state(Checkpoint& c) const {
  Checkpoint own;
  own.set_vector("time", time());
  own.set_vector("iterations", iterations());
  own.set_vector("linear_iterations", linear_iterations());
  own.set("outputs", outputs());
  own.set("inputs", inputs());
  own.set_scalar("next", next_);
  own.set_scalar("interval", interval_);
  c.merge(own, "recorder/");
}

void Recorder::load_state(const Checkpoint& c) {
  const Checkpoint own = c.extract("recorder/");
  if (own.scalar("interval") != interval_)
    throw InvalidArgument("checkpoint: it was recorded every " +
                          std::to_string(own.scalar("interval")) + " s, this run records every " +
                          std::to_string(interval_) + " s");
  const VecX t = own.vector("time");
  const MatX out = own.get("outputs", int(t.size()));
  const MatX in = own.get("inputs", int(t.size()));
  const VecX it = own.vector("iterations", int(t.size()));
  const VecX lit = own.vector("linear_iterations", int(t.size()));
  time_.assign(t.data(), t.data() + t.size());
  iterations_.assign(it.data(), it.data() + it.size());
  linear_iterations_.assign(lit.data(), lit.data() + lit.size());
  const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> o = out, i = in;
  outputs_.assign(o.data(), o.data() + o.size());
  inputs_.assign(i.data(), i.data() + i.size());
  n_out_ = int(out.cols());
  n_in_ = int(in.cols());
  next_ = own.scalar("next");
}

// -- Progress -----------------------------------------------------------------------------------
void Progress::after_step(Stepper& s, long, const StepReport& r) {
  ++done_;
  last_ = r;
  const auto now = std::chrono::steady_clock::now();
  if (std::chrono::duration<double>(now - last_call_).count() >= seconds_) {
    last_call_ = now;
    callback_(done_, total_, s, r);
  }
}

void Progress::finish(Stepper& s) { callback_(done_, total_, s, last_); }

// -- run ----------------------------------------------------------------------------------------
long steps_to_reach(double t0, double t_end, double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) throw InvalidArgument("dt must be positive and finite");
  if (!std::isfinite(t_end) || !std::isfinite(t0)) throw InvalidArgument("t_end must be finite");
  if (t_end <= t0) return 0;
  const double n = std::ceil((t_end - t0) / dt - 1e-9);
  if (n > 1e10)
    throw InvalidArgument("the run would take more than 1e10 steps (t_end - t = " +
                          std::to_string(t_end - t0) + " s, dt = " + std::to_string(dt) + " s)");
  return long(n);
}

namespace {
Checkpoint run_checkpoint(Stepper& s, const std::vector<Observer*>& observers, long k, double dt,
                          double t_start, const std::map<std::string, std::string>& metadata) {
  Checkpoint c = s.checkpoint();
  for (const auto& [key, value] : metadata) c.set_string("meta/" + key, value);
  for (size_t i = 0; i < observers.size(); ++i) {
    Checkpoint o;
    observers[i]->save_state(o);
    c.merge(o, "observer" + std::to_string(i) + "/");
  }
  c.set_scalar("run/steps", double(k));
  c.set_scalar("run/dt", dt);
  c.set_scalar("run/t_start", t_start);
  VecX inputs(Eigen::Index(s.input_names().size()));
  for (Eigen::Index i = 0; i < inputs.size(); ++i) inputs(i) = s.input(int(i));
  c.set_vector("run/inputs", inputs);
  return c;
}
}  // namespace

namespace {
StepReport step_in_parts(Stepper& s, double dt, int depth);

// The interval dt as two steps of dt/2 (each split again while `depth` allows): the report of
// the second, with the counts of both summed.
StepReport step_in_halves(Stepper& s, double dt, int depth) {
  const StepReport a = step_in_parts(s, 0.5 * dt, depth - 1);
  StepReport b = step_in_parts(s, 0.5 * dt, depth - 1);
  b.iterations += a.iterations;
  b.linear_iterations += a.linear_iterations;
  b.factorizations += a.factorizations;
  b.substeps += a.substeps;
  b.halvings = 1 + std::max(a.halvings, b.halvings);
  b.converged = a.converged && b.converged;
  b.seconds_residual += a.seconds_residual;
  b.seconds_jacobian += a.seconds_jacobian;
  b.seconds_factorization += a.seconds_factorization;
  b.seconds_krylov += a.seconds_krylov;
  return b;
}

// The interval dt as one step, or after a ConvergenceError in halves while `depth` > 0. A
// part that fails leaves the stepper at the start of that part (the protocol's promise).
StepReport step_in_parts(Stepper& s, double dt, int depth) {
  try {
    return s.step(dt);
  } catch (const ConvergenceError&) {
    if (depth <= 0) throw;
  }
  return step_in_halves(s, dt, depth);
}
}  // namespace

RunReport run(Stepper& s, double t_end, double dt, const std::vector<Observer*>& observers,
              CheckpointWriter* ckpt, int max_halvings) {
  const auto t0 = std::chrono::steady_clock::now();
  RunReport rep;
  if (ckpt && ckpt->every() < 1) throw InvalidArgument("checkpoint_every must be >= 1");
  if (max_halvings < 0 || max_halvings > 30)
    throw InvalidArgument("max_halvings must be within [0, 30]");
  double t_start = s.time();
  long k = 0;
  if (ckpt && std::ifstream(ckpt->path()).good()) {
    const Checkpoint c = read_checkpoint(ckpt->path());
    for (const auto& [key, value] : ckpt->metadata()) {
      const auto it = c.strings.find("meta/" + key);
      const std::string got = it == c.strings.end() ? std::string("(none)") : it->second;
      if (got != value)
        throw InvalidArgument("checkpoint " + ckpt->path() + " was written with " + key + " " +
                              got + ", this run has " + value);
    }
    const double dt_file = c.scalar("run/dt");
    if (dt_file != dt)
      throw InvalidArgument("checkpoint " + ckpt->path() +
                            " was written with dt = " + std::to_string(dt_file) +
                            " s, this run has dt = " + std::to_string(dt) + " s");
    // load_checkpoint checks its own part before it changes anything; if an observer's part
    // is refused after it, the stepper is put back from a snapshot: a refused file changes
    // nothing, and the message names it.
    const auto before = s.save();
    try {
      const VecX inputs = c.vector("run/inputs", int(s.input_names().size()));
      const double steps = c.scalar("run/steps");
      if (steps < 0 || steps != std::floor(steps))
        throw InvalidArgument("checkpoint: 'run/steps' must be a non-negative integer");
      s.load_checkpoint(c);
      for (Eigen::Index i = 0; i < inputs.size(); ++i) s.set_input(int(i), inputs(i));
      for (size_t i = 0; i < observers.size(); ++i)
        observers[i]->load_state(c.extract("observer" + std::to_string(i) + "/"));
      k = long(steps);
      t_start = c.scalar("run/t_start");
    } catch (const InvalidArgument& e) {
      s.restore(*before);
      throw InvalidArgument("checkpoint " + ckpt->path() + " does not fit this run: " + e.what());
    } catch (...) {
      s.restore(*before);
      throw;
    }
    rep.resumed = true;
  }
  rep.first_step = k;
  // A resumed run continues the step count of the run it resumes (t_start is kept for the
  // record), so the same steps are taken as without the interruption.
  const long total = k + steps_to_reach(s.time(), t_end, dt);
  for (Observer* o : observers)
    if (auto* p = dynamic_cast<Progress*>(o)) p->set_total(total - k);
  for (Observer* o : observers) o->start(s);
  for (Observer* o : observers)
    if (auto* r = dynamic_cast<Recorder*>(o)) r->reserve(total - k, dt);
  const int n_in = int(s.input_names().size());
  VecX inputs_before(n_in);
  for (; k < total; ++k) {
    const double t_next = s.time() + dt;
    for (int i = 0; i < n_in; ++i) inputs_before(i) = s.input(i);
    StepReport r;
    try {
      for (Observer* o : observers) o->before_step(s, k, t_next);
      try {
        r = s.step(dt);
      } catch (const ConvergenceError&) {
        if (max_halvings == 0) throw;
        // The failed step left the stepper as it was: kept, for a failure of the parts.
        const auto before = s.save();
        try {
          r = step_in_halves(s, dt, max_halvings);
        } catch (...) {
          s.restore(*before);
          throw;
        }
        ++rep.halved_steps;
      }
    } catch (...) {
      // The step left the model as it was; the inputs set for it go back too.
      for (int i = 0; i < n_in; ++i) s.set_input(i, inputs_before(i));
      throw;
    }
    for (Observer* o : observers) o->after_step(s, k, r);
    ++rep.steps;
    if (ckpt && ((k + 1) % ckpt->every() == 0 || k + 1 == total))
      write_checkpoint(ckpt->path(),
                       run_checkpoint(s, observers, k + 1, dt, t_start, ckpt->metadata()));
  }
  for (Observer* o : observers) o->finish(s);
  rep.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return rep;
}

}  // namespace dewing::time
