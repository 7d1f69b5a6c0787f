#pragma once
/// \file static_solver.h
/// Static equilibrium of the membrane: Newton-Raphson globalised by a Levenberg-Marquardt trust
/// region, driven along a path from one actuation (loads, voltage) to another with adaptive load
/// steps. The Maxwell stress is linear in V^2, so the path is linear in the loads and in V^2.
///
/// Why a trust region: with K/mu ~ 2e4 and one element through the thickness, a full Newton
/// step that rotates an element stretches it to first order, and the residual norm is a poor
/// merit function (the pinned lower corners make the ends rotate strongly as the prestress
/// builds up). Steps solve (K + lambda M) du = -r, M the mass matrix (a pseudo-transient
/// regularisation), and are accepted when they lower the potential energy, the follower-load work
/// being integrated by the trapezoidal rule along the step. lambda shrinks after a success and
/// grows after a failure, and is zero near convergence, where the iteration is plain Newton.
/// When that does not converge within `quick_iterations`, the solve restarts with a softened
/// volumetric penalty (bulk modulus `soft_bulk_ratio` mu, which converges in a few iterations
/// because a linearised rotation then costs little volumetric energy) and continues from its
/// solution with the true one: a few times fewer iterations than the trust region alone
/// (measured in docs/structure.md).
/// After each converged step the state is tested: the (symmetrised) tangent must be positive
/// definite (no negative LDL^T pivot) and the chordwise tension above NewtonOptions::slack_tension
/// everywhere. A failed test means the membrane went unstable or slack; the critical voltage is
/// located by bisection and reported in an InstabilityError.
#include <string>
#include <vector>

#include "dewing/common/types.h"
#include "dewing/fe/structural_model.h"

namespace dewing::fe {

struct NewtonOptions {
  double relative_tolerance =
      1e-8;                  ///< converged when |r| <= this * force scale (mu h0 per m span)
  int max_iterations = 200;  ///< Newton iterations per load step
  bool line_search = true;   ///< globalise with the mass-scaled trust region (else plain Newton)
  int max_load_steps = 400;  ///< total load steps, including cut ones
  double initial_increment = 1.0;  ///< first path increment, as a fraction of the path
  double min_increment = 1e-6;     ///< below this the solve fails
  int quick_iterations = 12;       ///< direct attempt before the bulk-modulus continuation
  double soft_bulk_ratio = 100.0;  ///< softened bulk modulus, in units of mu (0: no continuation)
  bool check_stability = true;     ///< tangent inertia and slack tests after each step
  /// The membrane counts as slack when the chordwise tension of some element falls below this
  /// (N/m). A slack membrane buckles into a wrinkle of arbitrary sign, which is an equilibrium
  /// of the solid model but not a meaningful state, so it is reported instead. Only tested at
  /// the full prestretch. Default 0: tension must stay positive; the Python layer sets 1 % of the
  /// prestress tension.
  double slack_tension = 0.0;
  double voltage_tolerance = 0.5;  ///< bisection width for the critical voltage (V)
  /// Converged at round-off when a full Newton update is below this times |u|_inf and the
  /// residual within 100 times the tolerance (as time::GeneralizedAlphaOptions; 0: off).
  double round_off_update = 1e-12;
};

struct StaticReport {
  int load_steps = 0;          ///< converged steps along the path
  int newton_iterations = 0;   ///< total Newton iterations (all steps)
  double residual_norm = 0.0;  ///< |r| at the final state (N)
  std::vector<double> path;    ///< path parameter of each converged step, in (0, 1]
};

/// Number of negative eigenvalues of the symmetric part of `tangent` (Sylvester's law of inertia
/// on a sparse LDL^T factorisation).
int negative_eigenvalue_count(const SpMat& tangent);

class StaticSolver {
public:
  explicit StaticSolver(const StructuralModel& model, NewtonOptions options = {});

  /// Equilibrium under `target`, starting from the converged state `u_full` under `start`.
  /// Returns the full displacement; throws ConvergenceError or InstabilityError (with the
  /// voltage) and never returns an unconverged or unstable state.
  VecX solve(const VecX& u_full, const Actuation& start, const Actuation& target,
             StaticReport* report = nullptr) const;

  /// Newton at a fixed actuation. Returns true on convergence; u_full is updated in place
  /// only on success.
  bool newton(VecX& u_full, const Actuation& act, int* iterations, double* residual) const;

private:
  bool is_stable(const VecX& u_full, const Actuation& act) const;
  bool trust_region_newton(VecX& u_full, const Actuation& act, int max_iterations, int* iterations,
                           double* residual) const;

  const StructuralModel& model_;
  NewtonOptions opt_;
};

}  // namespace dewing::fe
