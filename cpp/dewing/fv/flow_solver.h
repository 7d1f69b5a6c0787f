#pragma once
/// \file flow_solver.h
/// Time integration of a FlowModel: implicit pseudo-time iterations (backward Euler in pseudo
/// time with the Weiss-Smith preconditioner; Newton-Krylov with a multigrid-preconditioned
/// GMRES, or a sparse LU on small meshes; CFL ramped on residual decrease), used alone for
/// steady flows and inside each BDF2 physical step (dual time stepping). Moving meshes enter
/// through face grid fluxes built from swept areas, which satisfy the discrete geometric
/// conservation law of BDF2.
#include <memory>
#include <vector>

#include <Eigen/SparseLU>

#include "dewing/fv/flow_model.h"
#include "dewing/fv/linear_solver.h"
#include "dewing/time/stepper.h"

namespace dewing::fv {

/// Pseudo-time iteration controls with their defaults.
struct PseudoTimeOptions {
  double cfl_initial = 5.0;  ///< starting CFL number
  double cfl_max = 1e8;      ///< CFL cap (1e8 is in effect Newton's method)
  double cfl_growth = 2.0;   ///< CFL multiplier after an iteration that reduced the residual
  int max_iterations = 300;  ///< pseudo-iterations allowed per solve
  double relative_tolerance = 1e-8;   ///< converged when the residual norm fell by this factor
  double absolute_tolerance = 1e-12;  ///< ... or is below this (normalised, see residual_norms)
  /// Also converged when the last Newton update is below this in every cell, each variable
  /// scaled by (rho U^2, U, U, U^2 / c_p) of the references: the error measure that stays
  /// meaningful at low Mach, where a small mass residual can hide a large pressure error.
  /// 0 switches it off.
  double update_tolerance = 0.0;
  /// How the scaled update is measured across cells: the largest value (true) or the RMS
  /// over cells and variables (false, the default: a few tiny cells at a sharp edge would
  /// otherwise set the cost of every step).
  bool update_max_norm = false;
  bool direct_solver = false;  ///< sparse LU instead of block-ILU(0) GMRES (small meshes)
  bool jacobian_free = true;   ///< Newton-Krylov: GMRES on finite differences of the full
                               ///< residual, preconditioned by ILU(0) of the approximate
                               ///< Jacobian (false: GMRES on the approximate Jacobian)
  /// With jacobian_free: the product (dR/dW) v from the residual linearised once per Newton
  /// iteration (FlowModel::linearize: AUSM+-up's exact face Jacobians, the viscous flux's
  /// linear part, the gradients and face states of v; boundary faces by differences) instead
  /// of a finite difference of the whole residual per Krylov iteration.
  bool linearized_product = true;
  bool reuse_preconditioner = false;  ///< keep the ILU(0) of the first iteration for the
                                      ///< whole solve (a physical step), rebuilt on rejection
  int preconditioner_steps = 1;       ///< with reuse: keep it for up to this many physical
                                      ///< steps (sooner rebuilt once its Krylov iterations per
                                      ///< Newton iteration exceed 1.5x those of its first step)
  bool extrapolate = true;            ///< start each physical step from the linear extrapolation
                                      ///< of the last two states (fewer pseudo-iterations)
  /// GMRES measures its residual as the block-Jacobi update it would cause, scaled like the
  /// update tolerance (BlockIluGmres::set_unknown_scales); false: the raw 2-norm.
  bool scaled_linear_residual = true;
  GmresOptions gmres;          ///< Krylov solver of each pseudo-iteration
  MultigridOptions multigrid;  ///< the V-cycle that preconditions it
};

/// What one solve (steady, or one physical step) did.
struct SolveReport {
  int iterations = 0;
  int factorizations = 0;       ///< preconditioner (re)builds
  int linear_iterations = 0;    ///< GMRES iterations summed over the pseudo-iterations
  double initial_residual = 0;  ///< the residual the relative tolerance refers to
  double final_residual = 0;
  double final_update = 0;         ///< scaled size of the last Newton update (see update_tolerance)
  int final_update_cell = -1;      ///< the cell where it is largest
  int final_update_variable = -1;  ///< and the variable (0 p, 1 u, 2 v, 3 T)
  bool converged = false;
  std::vector<double> history;                  ///< normalised residual after each iteration
  std::vector<double> update_history;           ///< scaled Newton update of each iteration
  std::vector<double> cfl_history;              ///< pseudo-time CFL number of each iteration
  std::vector<int> linear_history;              ///< GMRES iterations of each iteration
  std::vector<double> linear_residual_history;  ///< GMRES's final relative residual of each
  int rejected = 0;                             ///< updates rejected (the CFL cut tenfold)
  /// Wall time (s) spent in: residual evaluations outside the Krylov solver, Jacobian
  /// assembly, preconditioner factorisation, and the Krylov solves (operator included).
  double seconds_residual = 0, seconds_jacobian = 0, seconds_factorization = 0, seconds_krylov = 0;
};

/// The free stream that inlets, far fields and free-stream boundaries impose, and that the
/// input channel "alpha_deg" turns (a gust, or an angle-of-attack change).
struct FreeStream {
  double speed = 1.0;           ///< V (m/s)
  double alpha_deg = 0.0;       ///< flow angle to the x axis (degrees)
  double temperature = 288.15;  ///< K
};

/// The convected gust (field-velocity method, as SU2's gust option): a vertical gust that enters
/// at a line across the free stream and convects with it. The gust's velocity relative to the
/// free stream is v_g = V tan(a(t - (xi - entry) / V)) e_perp downstream of the entry line
/// (xi = x . e_inf > entry) and zero upstream, with e_inf = (cos alpha, sin alpha) the free
/// stream's direction, e_perp = (-sin alpha, cos alpha), and a(t) the input "gust_deg" (the
/// gust's angle at the entry line, linear in tan a between step ends, its first value before
/// them). It enters the flow as the grid velocity -v_g on every face (the mesh does not move):
/// face fluxes from a stream function at the nodes, so each cell's sum is exactly zero and the
/// discrete GCL is kept, and on every wall that follows the mesh as the no-slip velocity.
struct GustField {
  bool enabled = false;
  double entry = 0.0;  ///< the entry line's position along e_inf, xi = x . e_inf (m)
};

/// What the coefficient outputs refer to.
struct LoadReference {
  std::vector<int> groups;          ///< wall groups whose loads count
  Eigen::Vector2d point{0.0, 0.0};  ///< moment reference (m)
  double dynamic_pressure = 1.0;    ///< q (Pa)
  double chord = 1.0;               ///< c (m)
};

/// Force and moment coefficients in the wind axes of the current flow angle; cm positive
/// nose up.
struct Coefficients {
  double cl = 0, cd = 0, cm = 0, cd_pressure = 0;
};

/// The preconditioner and its reuse state. A snapshot shares the factorised preconditioner;
/// one rebuilt while a snapshot holds it goes into a new object (copy on write).
struct PreconditionerState {
  std::shared_ptr<BlockIluGmres> gmres;
  MultigridOptions multigrid;  ///< what gmres was built with
  bool valid = false;          ///< may be reused (see reuse_preconditioner)
  int age = 0;                 ///< physical steps since it was built
  double krylov = 0;           ///< Krylov per Newton iteration in its first step
  double coef0 = -1;           ///< BDF coefficient it was built with (-1: steady)
};

/// Everything a redo of a step needs (FlowSolver::save).
struct FlowSnapshot : time::Snapshot {
  double time = 0, dt_prev = 0;
  int step = 0;
  State w, w_prev, q_prev;      ///< W^n, W^{n-1}, V^{n-1} Q^{n-1}
  VecX swept_prev;              ///< swept area per face over the previous step
  Eigen::MatrixX2d shift_prev;  ///< face midpoint displacement over the previous step
  VecX grid_flux;
  std::vector<State> boundary_data;
  FreeStream free_stream;
  GustField gust;
  double gust_deg = 0;
  std::vector<double> gust_times, gust_tan, gust_integral;
  std::shared_ptr<const FlowModel::Geometry> geometry;
  Eigen::MatrixX2d next_nodes;
  PreconditionerState preconditioner;
  std::string fingerprint;
};

/// Dual-time BDF2 integration of a FlowModel behind the stepping protocol (time/stepper.h).
/// Inputs: "alpha_deg" (the free stream's angle), "gust_deg" (the convected gust's angle at its
/// entry line, see GustField; refused unless set_gust_field enabled it). Outputs: "cl", "cd", "cm"
/// on the load reference's walls. The step's options (set_step_options) and the mesh at the end of
/// the next step (set_next_nodes, ALE; consumed by the step) are set before step().
class FlowSolver : public time::Stepper {
public:
  /// \param model  lent: must outlive the solver, which moves its mesh and sets its grid flux
  FlowSolver(FlowModel& model, const State& initial, double temperature_ref);
  FlowSolver(const FlowSolver&) = delete;
  FlowSolver& operator=(const FlowSolver&) = delete;

  /// Pseudo-time iterations to the steady state (on the current mesh, at rest). Throws
  /// ConvergenceError on divergence or when max_iterations pass without meeting the tolerance
  /// and `require_convergence`; the state is then the last iterate.
  SolveReport solve_steady(const PseudoTimeOptions& opt, bool require_convergence = true);

  // -- the stepping protocol ------------------------------------------------------------------
  double time() const override { return time_; }
  /// One physical step of length dt (BDF1 for the first step, variable-step BDF2 after), with
  /// the step options and the next nodes set. On failure the solver is left as before.
  time::StepReport step(double dt) override;
  std::unique_ptr<time::Snapshot> save() const override;
  void restore(const time::Snapshot& snapshot) override;
  time::Checkpoint checkpoint() override;
  void load_checkpoint(const time::Checkpoint& checkpoint) override;
  std::string fingerprint() const override;
  std::vector<std::string> input_names() const override { return {"alpha_deg", "gust_deg"}; }
  void set_input(int channel, double value) override;
  double input(int channel) const override;
  std::vector<time::OutputField> output_fields() const override {
    return {{"cl", 1}, {"cd", 1}, {"cm", 1}};
  }
  void outputs(VecX& y) const override;

  void set_step_options(const PseudoTimeOptions& opt) { step_options_ = opt; }
  const PseudoTimeOptions& step_options() const { return step_options_; }
  /// The mesh at the end of the next step (ALE); empty: the mesh stays.
  void set_next_nodes(const Eigen::MatrixX2d& nodes);
  /// A wall group whose no-slip velocity is, at every step, its faces' grid velocity (the
  /// BDF difference of the face midpoints, its normal part the grid flux per length): the
  /// wetted surface of a moving body.
  void set_wall_follows_mesh(int group, bool follows = true);
  /// The pseudo-time report of the last step (Newton residual and update histories).
  const SolveReport& last_solve() const { return last_solve_; }

  /// Enables (or with enabled = false disables) the convected gust. Every wall must follow
  /// the mesh (set_wall_follows_mesh) while it is enabled. Steady solves ignore it.
  void set_gust_field(const GustField& gust);
  const GustField& gust_field() const { return gust_; }

  /// Sets the free stream on every inlet, far-field and free-stream boundary.
  void set_free_stream(const FreeStream& fs);
  const FreeStream& free_stream() const { return free_stream_; }
  void set_load_reference(const LoadReference& ref);
  /// Coefficients on `groups` (empty: the load reference's).
  Coefficients coefficients(const std::vector<int>& groups = {}) const;

  const State& state() const { return w_; }
  void set_state(const State& w);
  int step_count() const { return step_; }
  /// Normalised residual norm (max over the equations) of the steady residual of a state.
  double steady_residual_norm(const State& w) const;
  static constexpr const char* kind() { return "fv.FlowSolver"; }

private:
  struct Physical {  // BDF terms: coef0 * V Q(W) + history (zero for steady solves)
    bool active = false;
    double coef0 = 0;
    State history;  // a1 V^n Q^n + a2 V^{n-1} Q^{n-1}
  };
  /// `reference`: the residual the relative tolerance refers to (<= 0: the initial one).
  SolveReport pseudo_iterate(const PseudoTimeOptions& opt, const Physical& phys,
                             bool require_convergence, const char* what, double reference = 0);
  void unsteady_residual(const State& w, const Physical& phys, State& r,
                         FlowModel::Linearization* lin = nullptr) const;
  double norm(const State& r) const;
  State conservative_times_volume(const State& w) const;
  void apply_free_stream();
  /// Adds the gust's grid flux and wall velocity at time t (the end of the step) to the
  /// step's face grid fluxes and face velocities; `times`, `tans`, `integral` are the gust
  /// history with the step's end sample.
  void add_gust_field(double t, const std::vector<double>& times, const std::vector<double>& tans,
                      const std::vector<double>& integral, VecX& grid_flux,
                      Eigen::MatrixX2d& face_velocity) const;
  std::string compute_fingerprint() const;

  FlowModel& model_;
  State w_;
  double temperature_ref_;
  SpMat jac_;
  FlowModel::Linearization lin_;  // the Newton iterate's, for linearized_product
  Eigen::SparseLU<SpMat, Eigen::COLAMDOrdering<int>> lu_;
  bool analysed_ = false;
  PreconditionerState pc_;
  PseudoTimeOptions step_options_;
  Eigen::MatrixX2d next_nodes_;
  SolveReport last_solve_;
  FreeStream free_stream_;
  LoadReference load_reference_;
  std::string fingerprint_;
  // Time history for BDF2.
  double time_ = 0;
  int step_ = 0;
  double dt_prev_ = 0;
  State q_prev_;                 // V^{n-1} Q^{n-1}
  State w_prev_;                 // W^{n-1}
  VecX swept_prev_;              // swept area per face over the previous step
  Eigen::MatrixX2d shift_prev_;  // face midpoint displacement over the previous step
  std::vector<int> grid_walls_;  // walls that follow the mesh
  // The convected gust: its input and its history at the step ends (time, tan of the angle,
  // the time integral of tan from the first sample).
  GustField gust_;
  double gust_deg_ = 0;
  std::vector<double> gust_times_, gust_tan_, gust_integral_;
};

/// Area swept by each face moving from `x0` to `x1` (positive along the face normal).
VecX swept_areas(const Mesh& mesh, const Eigen::MatrixX2d& x0, const Eigen::MatrixX2d& x1);

}  // namespace dewing::fv
