#pragma once
/// \file coupled_model.h
/// The full-order model (the paper's section II.C): the membrane's time stepper and the flow
/// solver coupled implicitly, behind the stepping protocol. Each step sub-iterates on the
/// interface (the positions of the wetted structural face nodes): the fluid mesh follows the
/// interface (interface.h, mesh_motion.h), the flow is stepped, its wall tractions go to the
/// structure as nodal forces, the structure is stepped, and the interface it returns is compared
/// with the one the flow saw; both solvers are restored before every new sub-iteration. The
/// update is plain fixed point, Aitken's dynamic relaxation, or IQN-ILS (the interface
/// quasi-Newton method with an inverse Jacobian from least squares, Degroote et al. 2009,
/// reusing the secant pairs of earlier steps).
///
/// Inputs: "voltage" (V), "alpha_deg" (the free stream's angle) and "gust_deg" (the convected
/// gust's angle at its entry line, fv::GustField). Outputs: "cl", "cd", "cm",
/// the structure's "deflection", "velocity", "acceleration" (stations), and the step's
/// "sub_iterations" and "interface_residual", the surface pressures at the stations
/// "pressure_upper", "pressure_lower" (Pa, gauge) and "pressure_jump" (lower minus upper: positive
/// lifts), and "station_force": the fluid's vertical nodal force at each station (both faces
/// summed, N/m).
#include <array>
#include <deque>
#include <memory>
#include <string>
#include <vector>

#include "dewing/fe/time_stepper.h"
#include "dewing/fsi/interface.h"
#include "dewing/fsi/mesh_motion.h"
#include "dewing/fv/flow_solver.h"
#include "dewing/time/stepper.h"

namespace dewing::fsi {

enum class CouplingMethod { FixedPoint, Aitken, IqnIls };

struct CouplingOptions {
  CouplingMethod method = CouplingMethod::IqnIls;
  double tolerance = 1e-3;  ///< converged when max |interface residual| <= this * thickness
  int max_sub_iterations = 30;
  double relaxation = 0.5;  ///< the first sub-iteration's (and Aitken's starting) factor
  int reuse_steps = 4;      ///< IQN-ILS: steps whose secant pairs are kept
  bool warm_start = true;   ///< start each step's interface from the extrapolated motion
  /// Sub-iterations whose interface a solver refuses (an inverted cell or element, a flow
  /// step that does not converge) back off halfway to the last accepted interface, this many
  /// times a step at most (then the step fails, changing nothing).
  int max_backtracks = 3;
};

/// One wetted side: a fluid wall group and the structural face it lies on (0 lower, 1 upper).
struct CouplingSide {
  int fluid_group = -1;
  int structural_face = 0;
};

struct CoupledSnapshot : time::Snapshot {
  std::unique_ptr<time::Snapshot> structure, flow;
  VecX interface, interface_prev;
  double residual = 0;
  int sub_iterations = 0;
  std::deque<std::pair<MatX, MatX>> secants;  ///< IQN-ILS pairs of earlier steps
  double aitken_omega = 0;
};

class CoupledModel : public time::Stepper {
public:
  /// \param structure, flow, flow_model  lent: must outlive the coupled model
  /// \param fixed_groups  fluid boundary groups that do not move (far field, supports)
  CoupledModel(const fe::StructuralModel& structural_model, fe::TimeStepper& structure,
               fv::FlowModel& flow_model, fv::FlowSolver& flow, std::vector<CouplingSide> sides,
               std::vector<int> fixed_groups, CouplingOptions options);

  double time() const override { return structure_.time(); }
  time::StepReport step(double dt) override;
  std::unique_ptr<time::Snapshot> save() const override;
  void restore(const time::Snapshot& snapshot) override;
  time::Checkpoint checkpoint() override;
  void load_checkpoint(const time::Checkpoint& checkpoint) override;
  std::string fingerprint() const override;
  std::vector<std::string> input_names() const override {
    return {"voltage", "alpha_deg", "gust_deg"};
  }
  void set_input(int channel, double value) override;
  double input(int channel) const override;
  std::vector<time::OutputField> output_fields() const override;
  void outputs(VecX& y) const override;

  /// Puts the fluid mesh on the structure's current interface (no flow step): the start of a
  /// run from a structural state.
  void place_mesh();
  /// The fluid's wall loads as structural nodal forces (full vector, N/m), now.
  VecX nodal_forces() const;
  const VecX& interface() const { return d_; }
  int last_sub_iterations() const { return sub_iterations_; }
  double last_residual() const { return residual_; }
  const std::vector<double>& last_residual_history() const { return history_; }
  static constexpr const char* kind() { return "fsi.CoupledModel"; }

private:
  VecX structural_interface() const;  // the wetted face nodes' positions now
  Eigen::MatrixX2d fluid_nodes(const VecX& d) const;
  VecX station_pressures(int structural_face) const;  // 0 lower, 1 upper

  const fe::StructuralModel& model_;
  fe::TimeStepper& structure_;
  fv::FlowModel& flow_model_;
  fv::FlowSolver& flow_;
  std::vector<CouplingSide> sides_;
  CouplingOptions opt_;
  std::vector<InterfaceMap> maps_;
  std::vector<std::vector<int>> side_nodes_;  // fluid node ids of each side's wall nodes
  std::unique_ptr<MeshMotion> motion_;
  Eigen::MatrixX2d x0_;  // the fluid mesh as built
  VecX d_, d_prev_;      // the interface now and one step before
  double thickness_ = 0;
  int sub_iterations_ = 0;
  double residual_ = 0;
  std::vector<double> history_;
  // IQN-ILS secant pairs (residual and structural-output differences), newest first, per step.
  std::deque<std::pair<MatX, MatX>> past_;
  double aitken_omega_ = 0.5;
};

}  // namespace dewing::fsi
