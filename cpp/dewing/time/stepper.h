#pragma once
/// \file stepper.h
/// The stepping protocol every time-dependent model implements (docs/architecture.md): the
/// structural time stepper, the flow solver, and later the coupled model and the reduced-order
/// models. One run loop (run.h) advances any of them with observers; strong coupling redoes a
/// step through save() / restore().
///
///   time()                 the model's time (s)
///   step(dt)               one step from time() to time() + dt with the inputs now set
///   save() / restore(s)    an in-memory snapshot with everything a redo needs; a restored
///                          step reproduces the same step bitwise
///   checkpoint()           the state as named arrays (one file format for every model,
///   load_checkpoint(c)     checkpoint.h); load_checkpoint checks everything before it changes
///                          anything, and refuses a checkpoint of another model
///   inputs / outputs       named scalar channels for signals, recorders and controllers
#include <memory>
#include <string>
#include <vector>

#include "dewing/common/types.h"
#include "dewing/time/checkpoint.h"

namespace dewing::time {

/// What one step (or one nonlinear solve) did. Each model fills the fields that apply.
struct StepReport {
  int iterations = 0;             ///< nonlinear (Newton or pseudo-time) iterations
  int linear_iterations = 0;      ///< Krylov iterations summed over them (0 with direct solvers)
  int factorizations = 0;         ///< matrix or preconditioner factorisations
  double initial_residual = 0.0;  ///< the residual the relative tolerance refers to
  double residual_norm = 0.0;     ///< final residual (the model's own norm and units)
  double update_norm = 0.0;       ///< scaled size of the last Newton update (flow)
  bool converged = true;
  int substeps = 1;  ///< sub-steps the model split the step into (structure)
  int halvings = 0;  ///< times the run loop halved this step after a ConvergenceError (run)
  std::vector<double> history;         ///< residual at every residual evaluation
  std::vector<double> update_history;  ///< scaled Newton update of each iteration (flow)
  std::vector<int> refactored;         ///< iterations at which the tangent was refactorised
  /// Wall time (s) in residual evaluations outside the Krylov solver, Jacobian assembly,
  /// preconditioner factorisation and Krylov solves (flow).
  double seconds_residual = 0, seconds_jacobian = 0, seconds_factorization = 0, seconds_krylov = 0;
};

/// An opaque in-memory snapshot (each model derives its own).
class Snapshot {
public:
  virtual ~Snapshot() = default;
};

/// A named block of outputs: `size` consecutive entries of Stepper::outputs().
struct OutputField {
  std::string name;
  int size = 1;
};

class Stepper {
public:
  virtual ~Stepper() = default;

  /// Current time (s).
  virtual double time() const = 0;
  /// One step of dt (s) with the inputs now set; on failure it throws and leaves the model
  /// as it was before the step.
  virtual StepReport step(double dt) = 0;

  /// Everything a redo of the next step needs, in memory.
  virtual std::unique_ptr<Snapshot> save() const = 0;
  /// Back to a snapshot of this model (InvalidArgument for another model's).
  virtual void restore(const Snapshot& snapshot) = 0;

  /// The state as named arrays, tagged with `kind` and `fingerprint`. Cached factorisations
  /// are dropped, so that the run that continues and a run resumed from the file take the same
  /// steps bitwise.
  virtual Checkpoint checkpoint() = 0;
  /// Resume from a checkpoint of this kind and fingerprint; checks everything first.
  virtual void load_checkpoint(const Checkpoint& checkpoint) = 0;
  /// What identifies a compatible model (sizes, mesh, parameters): checkpoints and snapshots
  /// of another fingerprint are refused.
  virtual std::string fingerprint() const = 0;

  /// Scalar input channels (e.g. "voltage", "alpha_deg") that signals and controllers set.
  virtual std::vector<std::string> input_names() const { return {}; }
  virtual void set_input(int channel, double value);
  virtual double input(int channel) const;
  /// Output fields, and their values now (concatenated in the order of output_fields()).
  virtual std::vector<OutputField> output_fields() const { return {}; }
  virtual void outputs(VecX& y) const { y.resize(0); }

  /// Index of an input channel or output entry by name ("deflection[3]" for entry 3 of a field);
  /// InvalidArgument naming the known ones otherwise.
  int input_index(const std::string& name) const;
  int output_index(const std::string& name) const;
  int output_size() const;
};

}  // namespace dewing::time
