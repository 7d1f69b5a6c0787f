#pragma once
/// \file run.h
/// The one run loop: advances any Stepper to t_end in steps of dt and calls observers around
/// every step, with no Python in the loop (Python's run methods wrap this). Observers:
///   SignalInput     sets an input channel from a signal of time before each step
///   ControllerHook  sets input channels from a Controller fed with the step's outputs
///   Recorder        samples the outputs at a fixed interval
///   CheckpointWriter writes the stepper and every observer's state every n steps, atomically
///   Progress        a throttled callback (Python's tqdm bar is fed from it)
/// A run resumed from a checkpoint file restores the stepper and every observer and continues
/// at the step it stopped after: the same steps, bitwise, as an uninterrupted run.
#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "dewing/time/stepper.h"

namespace dewing::time {

/// A function of time given by samples, linear in between, constant beyond the ends.
class Signal {
public:
  Signal() = default;
  explicit Signal(double constant) : t_(VecX::Zero(1)), v_(VecX::Constant(1, constant)) {}
  /// `times` strictly increasing (s), `values` one per time. InvalidArgument otherwise.
  Signal(VecX times, VecX values);
  double operator()(double t) const;
  const VecX& times() const { return t_; }
  const VecX& values() const { return v_; }

private:
  VecX t_, v_;
};

/// A discrete controller in the loop: from the outputs measured after a step, the inputs for
/// the next one. Its state is part of every checkpoint.
class Controller {
public:
  virtual ~Controller() = default;
  /// Number of measured outputs it takes and inputs it gives.
  virtual int n_measurements() const = 0;
  virtual int n_commands() const = 0;
  /// `u` (n_commands) from `y` (n_measurements) measured at time t (s).
  virtual void update(double t, const VecX& y, VecX& u) = 0;
  virtual void save_state(Checkpoint&) const {}
  virtual void load_state(const Checkpoint&) {}
};

class Observer {
public:
  virtual ~Observer() = default;
  /// Once, before the first step of this run (after any resume).
  virtual void start(Stepper&) {}
  /// Before step k (0-based over the whole run, resumed steps included), which ends at t_next.
  virtual void before_step(Stepper&, long /*k*/, double /*t_next*/) {}
  /// After step k succeeded.
  virtual void after_step(Stepper&, long /*k*/, const StepReport&) {}
  /// After the last step.
  virtual void finish(Stepper&) {}
  /// What a checkpoint must carry to resume this observer exactly.
  virtual void save_state(Checkpoint&) const {}
  virtual void load_state(const Checkpoint&) {}
};

class SignalInput : public Observer {
public:
  SignalInput(int channel, Signal signal) : channel_(channel), signal_(std::move(signal)) {}
  void start(Stepper& s) override;
  void before_step(Stepper& s, long k, double t_next) override;

private:
  int channel_;
  Signal signal_;
};

/// Measures the outputs `measured` (indices into Stepper::outputs) at the start and after every
/// step, and sets the input channels `commanded` from the controller before the next step.
class ControllerHook : public Observer {
public:
  ControllerHook(Controller& controller, std::vector<int> measured, std::vector<int> commanded);
  void start(Stepper& s) override;
  void after_step(Stepper& s, long k, const StepReport& r) override;
  void save_state(Checkpoint& c) const override;
  void load_state(const Checkpoint& c) override;

private:
  void command(Stepper& s);
  Controller& controller_;
  std::vector<int> measured_, commanded_;
  VecX y_all_, y_, u_;
  VecX last_u_;
};

/// Records time, the outputs, the inputs and the step's iteration counts at the start, then
/// every `interval` seconds (0: after every step), at the first step ending at or after each
/// sampling time, and at the end of the run.
class Recorder : public Observer {
public:
  explicit Recorder(double interval = 0.0) : interval_(interval) {}
  void start(Stepper& s) override;
  void after_step(Stepper& s, long k, const StepReport& r) override;
  void finish(Stepper& s) override;
  void save_state(Checkpoint& c) const override;
  void load_state(const Checkpoint& c) override;

  /// One row per sample.
  VecX time() const { return vec(time_); }
  MatX outputs() const;
  MatX inputs() const;
  /// Per sample: the Newton and Krylov iterations of the step that ended there (0 at the start).
  VecX iterations() const { return vec(iterations_); }
  VecX linear_iterations() const { return vec(linear_iterations_); }
  long samples() const { return long(time_.size()); }
  /// Reserve room for the samples of `steps` more steps of `dt` (s), so that the record does
  /// not reallocate during the run (called by run() before the loop).
  void reserve(long steps, double dt);

private:
  static VecX vec(const std::vector<double>& v) {
    return Eigen::Map<const VecX>(v.data(), Eigen::Index(v.size()));
  }
  void sample(const Stepper& s, const StepReport* r);
  double interval_;
  double next_ = 0;
  int n_out_ = -1, n_in_ = -1;
  StepReport last_;
  bool stepped_ = false;
  std::vector<double> time_, iterations_, linear_iterations_, outputs_, inputs_;
  VecX y_;
};

/// Writes `path` every `every` steps and after the last one (the stepper's checkpoint, every
/// observer's state and the run's step count and dt).
class CheckpointWriter {
public:
  /// \param metadata  strings the file records (e.g. the code version, the case) and that a
  ///                  resumed run must match: a file with other values is refused, naming them
  CheckpointWriter(std::string path, long every, std::map<std::string, std::string> metadata = {})
      : path_(std::move(path)), every_(every), metadata_(std::move(metadata)) {}
  const std::string& path() const { return path_; }
  long every() const { return every_; }
  const std::map<std::string, std::string>& metadata() const { return metadata_; }

private:
  std::string path_;
  long every_;
  std::map<std::string, std::string> metadata_;
};

/// Calls `callback(done, total, stepper, report)` after a step at most every `seconds` of wall
/// time, and after the last step.
class Progress : public Observer {
public:
  using Callback = std::function<void(long done, long total, const Stepper&, const StepReport&)>;
  Progress(Callback callback, double seconds) : callback_(std::move(callback)), seconds_(seconds) {}
  void after_step(Stepper& s, long k, const StepReport& r) override;
  void finish(Stepper& s) override;
  void set_total(long total) { total_ = total; }

private:
  Callback callback_;
  double seconds_;
  long total_ = 0, done_ = 0;
  StepReport last_;
  std::chrono::steady_clock::time_point last_call_{};
};

struct RunReport {
  long steps = 0;         ///< steps taken by this call
  long first_step = 0;    ///< step index it started at (> 0 after a resume)
  bool resumed = false;   ///< it started from a checkpoint file
  double seconds = 0;     ///< wall time
  long halved_steps = 0;  ///< steps taken again in halves after a ConvergenceError
};

/// Number of steps of dt from t0 that reach t_end: the smallest n with t0 + n dt >= t_end
/// (to 1e-9 dt); 0 when t_end <= t0.
long steps_to_reach(double t0, double t_end, double dt);

/// Advance `stepper` to `t_end` in steps of `dt`. If `checkpoint` names an existing file, the
/// stepper and the observers resume from it first (its dt must equal `dt`). Observers are
/// lent and called in the order given.
/// A step that throws ConvergenceError is taken again as two steps of dt/2, each of which may
/// be halved again, down to dt / 2^max_halvings; the observers see one step (the report of the
/// last part, with the iterations of all the parts summed and `halvings` the depth reached),
/// the inputs held over its parts. If even the smallest part fails, the stepper goes back to
/// where the step started and the error propagates. 0: no retry.
RunReport run(Stepper& stepper, double t_end, double dt, const std::vector<Observer*>& observers,
              CheckpointWriter* checkpoint = nullptr, int max_halvings = 0);

}  // namespace dewing::time
