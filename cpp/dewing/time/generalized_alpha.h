#pragma once
/// \file generalized_alpha.h
/// Implicit second-order time integration of M a + r(u, t) = 0 by the generalized-alpha method
/// (Chung & Hulbert 1993): second-order accurate, unconditionally stable for linear problems,
/// with the high-frequency dissipation set by the spectral radius at infinity rho_inf in [0, 1]
/// (rho_inf = 1: no numerical damping, the trapezoidal rule; rho_inf = 0: asymptotic
/// annihilation). Each step is a Newton solve whose factorised tangent is reused across
/// iterations, and across steps while it keeps converging fast (modified Newton); once a step
/// has needed a new one, it is rebuilt at each predictor.
///
/// The physics lives behind SecondOrderSystem: the integrator only steps it (docs/structure.md).
#include <memory>
#include <vector>

#include "dewing/common/direct_solver.h"
#include "dewing/common/types.h"
#include "dewing/time/stepper.h"

namespace dewing::time {

/// A semi-discrete system M a + r(u) = 0. The system decides which loads act: the integrator
/// calls `set_load_weight(w)` so that loads are blended as (1 - w) * old + w * new.
class SecondOrderSystem {
public:
  virtual ~SecondOrderSystem() = default;
  virtual int size() const = 0;
  virtual const SpMat& mass() const = 0;
  /// r(u) and optionally dr/du; false if u is inadmissible.
  virtual bool residual(const VecX& u, VecX& r, SpMat* tangent) = 0;
  virtual void set_load_weight(double w) = 0;
  /// Force scale for the convergence test (N).
  virtual double force_scale() const = 0;
};

struct GeneralizedAlphaOptions {
  double rho_inf = 0.8;              ///< spectral radius at infinite frequency, in [0, 1]
  double relative_tolerance = 1e-8;  ///< converged when |R| <= this * force scale
  int max_iterations = 25;           ///< Newton iterations per step
  bool reuse_tangent = true;         ///< modified Newton: keep the factorised matrix while it works
  double reuse_contraction = 0.5;    ///< refactorise when |R_k+1| / |R_k| exceeds this
  /// Also converged, from the second iteration on, when the last Newton update is below this
  /// fraction of the displacement (largest entries) while |R| is within 100x the tolerance: the
  /// residual has reached its round-off floor (the membrane near slack, where large element
  /// forces cancel), and further iterations cannot change u. 0 switches it off.
  double round_off_update = 1e-12;
};

/// Kinematic state of the integrator.
struct DynamicState {
  VecX u, v, a;
  double time = 0.0;
};

class GeneralizedAlpha {
public:
  explicit GeneralizedAlpha(GeneralizedAlphaOptions options = {});

  double alpha_m() const { return am_; }
  double alpha_f() const { return af_; }
  double beta() const { return beta_; }
  double gamma() const { return gamma_; }

  /// Consistent initial acceleration: solves M a = -r(u) (load weight 1).
  void initialize(SecondOrderSystem& system, DynamicState& state) const;

  /// Advances `state` by dt. On failure throws ConvergenceError and leaves `state` unchanged.
  StepReport step(SecondOrderSystem& system, DynamicState& state, double dt);

  /// Drops the cached factorisation (call after the system changes structurally).
  void invalidate() { cache_.have_factor = false; }

  /// The factorisation reused across steps, and when to rebuild it. A snapshot holds a copy:
  /// the factorisation is shared, and a step that refactorises while a copy is held does so
  /// into a new solver (copy on write), so that restoring the copy redoes a step bitwise.
  struct Cache {
    std::shared_ptr<DirectSolver> solver;
    bool have_factor = false;
    bool refactored_last_step = false;  ///< then refactorise at the next predictor
    double factor_dt = 0.0;
  };
  const Cache& cache() const { return cache_; }
  void set_cache(const Cache& cache) { cache_ = cache; }
  const GeneralizedAlphaOptions& options() const { return opt_; }

private:
  GeneralizedAlphaOptions opt_;
  double am_, af_, beta_, gamma_;
  Cache cache_;
};

}  // namespace dewing::time
