#pragma once
/// \file linear_system.h
/// A linear time-invariant model as a time::Stepper: the reduced-order models of the paper's
/// section III (Eqs. 4 and 11) once identified, and any state space a user brings.
///
///   continuous (dt = 0)   x' = A x + B u,        y = C x + D u
///   discrete   (dt > 0)   x_{k+1} = A x_k + B u_k, y_k = C x_k + D u_k, steps of dt only
///
/// A continuous system is stepped exactly for inputs held over the step (zero-order hold): Ad
/// and Bd are the blocks of exp([A B; 0 0] dt), computed once per step size and cached. Inputs
/// are named channels with optional limits [min, max] (the actuator's 0 <= V^2 <= V_max^2),
/// applied when an input is set; whether the last value set was clipped is an output.
#include <memory>
#include <string>
#include <vector>

#include "dewing/common/types.h"
#include "dewing/time/first_order.h"
#include "dewing/time/stepper.h"

namespace dewing::rom {

class LinearSystem : public time::Stepper {
public:
  /// \param A, B, C, D   the state space (n x n, n x m, p x n, p x m); all finite.
  /// \param input_names  the m input channels, in the order of B's columns (distinct).
  /// \param output_names, output_sizes  the rows of C grouped into named fields (sizes sum to
  ///                     p); the fields "state" (n) and "saturated" (m) follow them.
  /// \param input_min, input_max  limits per input (m each; -inf / +inf for none).
  /// \param dt           0 for a continuous system; > 0: a discrete one with this sample
  ///                     time (s), which step() must be given.
  /// InvalidArgument naming the argument on inconsistent sizes, non-finite matrices, repeated
  /// or reserved names, or min > max.
  LinearSystem(MatX A, MatX B, MatX C, MatX D, std::vector<std::string> input_names,
               std::vector<std::string> output_names, std::vector<int> output_sizes, VecX input_min,
               VecX input_max, double dt = 0.0);

  int n_states() const { return int(A_.rows()); }
  int n_inputs() const { return int(B_.cols()); }
  int n_outputs() const { return int(C_.rows()); }
  bool is_discrete() const { return dt_ > 0; }
  /// Sample time (s) of a discrete system, 0 for a continuous one.
  double dt() const { return dt_; }
  const MatX& A() const { return A_; }
  const MatX& B() const { return B_; }
  const MatX& C() const { return C_; }
  const MatX& D() const { return D_; }
  const VecX& input_min() const { return umin_; }
  const VecX& input_max() const { return umax_; }

  /// The state x (n) and setting it (and the time, s) for a new run.
  const VecX& state() const { return x_; }
  void set_state(const VecX& x);
  void set_time(double t);
  /// The inputs as applied (after the limits), as last requested, and whether each was clipped.
  const VecX& applied_inputs() const { return u_; }
  const VecX& requested_inputs() const { return requested_; }
  bool saturated(int channel) const;

  /// The exact one-step maps (Ad, Bd) for a step of dt with the inputs now set: the ZOH of a
  /// continuous system (the cached pair when it is valid), (A, B) of a discrete one (dt must
  /// be its dt).
  std::pair<MatX, MatX> transition(double dt) const;

  // time::Stepper
  double time() const override { return t_; }
  time::StepReport step(double dt) override;
  std::unique_ptr<time::Snapshot> save() const override;
  void restore(const time::Snapshot& snapshot) override;
  time::Checkpoint checkpoint() override;
  void load_checkpoint(const time::Checkpoint& checkpoint) override;
  std::string fingerprint() const override { return fingerprint_; }
  std::vector<std::string> input_names() const override { return input_names_; }
  void set_input(int channel, double value) override;
  double input(int channel) const override;
  std::vector<time::OutputField> output_fields() const override { return fields_; }
  void outputs(VecX& y) const override;

protected:
  /// The state matrix of the step about to be taken (A here; A + sum_j u_j N_j for a
  /// bilinear system), and whether it changes with the inputs.
  virtual MatX dynamics() const { return A_; }
  virtual bool dynamics_depend_on_inputs() const { return false; }
  std::string fingerprint_;

private:
  void check_channel(int channel) const;
  void check_dt(double dt) const;
  bool cache_valid(double dt) const;
  const std::pair<MatX, MatX>& cached_transition(double dt);

  MatX A_, B_, C_, D_;
  VecX umin_, umax_;
  double dt_;
  std::vector<std::string> input_names_;
  std::vector<time::OutputField> fields_;

  double t_ = 0;
  VecX x_, u_, requested_, saturated_;
  VecX x_next_;  // work vector of step()

  // The ZOH maps of the last continuous step size (and inputs, for a bilinear system),
  // dropped by checkpoint().
  double cached_dt_ = -1;
  VecX cached_u_;
  std::pair<MatX, MatX> cached_;
};

/// The bilinear system x' = A x + B u + sum_j u_j N_j x (or its discrete form), e.g. the
/// nonlinear aeroelastic ROM, whose stiffness of Eq. (6) changes with u = V^2. A step holds
/// the inputs, so it is the exact ZOH of the linear system with A + sum_j u_j N_j (recomputed
/// when the inputs change; the limits apply to u before it enters N).
class BilinearSystem : public LinearSystem {
public:
  /// The arguments of LinearSystem, and one n x n matrix N_j per input.
  BilinearSystem(MatX A, MatX B, MatX C, MatX D, std::vector<std::string> input_names,
                 std::vector<std::string> output_names, std::vector<int> output_sizes,
                 VecX input_min, VecX input_max, double dt, std::vector<MatX> N);
  const std::vector<MatX>& N() const { return N_; }

protected:
  MatX dynamics() const override;
  bool dynamics_depend_on_inputs() const override { return true; }

private:
  std::vector<MatX> N_;
};

/// The right-hand side x' = A x + B u (+ sum_j u_j N_j x) of a LinearSystem (or
/// BilinearSystem) as a time::FirstOrderSystem, for SUNDIALS' CVODE (time::CvodeStepper): the
/// same model integrated to a tolerance instead of exactly, e.g. to check the ZOH or for
/// systems whose inputs the user wants CVODE to see. Outputs: the LinearSystem's fields
/// without "saturated" (the CvodeStepper clamps and counts saturated steps itself); the input
/// limits are set on the CvodeStepper (set_input_limits).
class LinearDynamics : public time::FirstOrderSystem {
public:
  /// Copies the matrices (and N of a BilinearSystem) of `system`.
  explicit LinearDynamics(const LinearSystem& system);
  int size() const override { return int(A_.rows()); }
  std::vector<std::string> input_names() const override { return input_names_; }
  void rhs(double t, const VecX& x, const VecX& u, VecX& dxdt) const override;
  bool jacobian(double t, const VecX& x, const VecX& u, MatX& J) const override;
  std::vector<time::OutputField> output_fields() const override { return fields_; }
  void outputs(double t, const VecX& x, const VecX& u, VecX& y) const override;
  std::string fingerprint() const override { return fingerprint_; }

private:
  MatX A_, B_, C_, D_;
  std::vector<MatX> N_;
  std::vector<std::string> input_names_;
  std::vector<time::OutputField> fields_;
  std::string fingerprint_;
};

}  // namespace dewing::rom
