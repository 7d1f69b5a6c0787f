#include "dewing/fv/flow_solver.h"

#include <chrono>
#include <cmath>
#include <sstream>

#include "dewing/common/error.h"

namespace dewing::fv {
namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
}  // namespace

VecX swept_areas(const Mesh& mesh, const Eigen::MatrixX2d& x0, const Eigen::MatrixX2d& x1) {
  VecX s(mesh.n_faces());
  for (int i = 0; i < mesh.n_faces(); ++i) {
    const Face& f = mesh.faces()[i];
    const Eigen::RowVector2d p[4] = {x0.row(f.n0), x0.row(f.n1), x1.row(f.n1), x1.row(f.n0)};
    double a = 0;
    for (int k = 0; k < 4; ++k) {
      const auto& u = p[k];
      const auto& v = p[(k + 1) % 4];
      a += u(0) * v(1) - v(0) * u(1);
    }
    // (a, b, b', a') is clockwise when the face moves along its normal (right of a -> b).
    s(i) = -0.5 * a;
  }
  return s;
}

FlowSolver::FlowSolver(FlowModel& model, const State& initial, double temperature_ref)
    : model_(model), temperature_ref_(temperature_ref) {
  set_state(initial);
  jac_ = model_.jacobian_pattern();
  swept_prev_ = VecX::Zero(model_.mesh().n_faces());
}

void FlowSolver::set_state(const State& w) {
  if (w.rows() != model_.n_cells())
    throw InvalidArgument("flow solver: the state needs one row per cell (" +
                          std::to_string(model_.n_cells()) + ")");
  if (!w.allFinite()) throw InvalidArgument("flow solver: the state contains NaN or inf");
  for (int c = 0; c < w.rows(); ++c)
    if (!(w(c, 3) > 0) || !(model_.gas().pressure(w.row(c).transpose()) > 0))
      throw InvalidArgument("flow solver: non-positive temperature or pressure in cell " +
                            std::to_string(c));
  w_ = w;
}

TimeLevels FlowSolver::time_levels() const {
  TimeLevels t;
  t.time = time_;
  t.step = step_;
  t.dt_prev = dt_prev_;
  t.w = w_;
  t.w_prev = w_prev_;
  t.q_prev = q_prev_;
  t.swept_prev = swept_prev_;
  t.nodes = model_.mesh().nodes();
  return t;
}

void FlowSolver::set_time_levels(const TimeLevels& t) {
  const int nc = model_.n_cells();
  if (t.nodes.rows() != model_.mesh().n_nodes())
    throw InvalidArgument("flow solver: time levels have the wrong number of mesh nodes");
  if (t.swept_prev.size() != model_.mesh().n_faces())
    throw InvalidArgument("flow solver: time levels have the wrong number of faces");
  if (t.step > 0 && (t.w_prev.rows() != nc || t.q_prev.rows() != nc || !(t.dt_prev > 0)))
    throw InvalidArgument("flow solver: time levels lack the previous step (w_prev, q_prev, dt_prev)");
  if (t.step < 0 || !std::isfinite(t.time))
    throw InvalidArgument("flow solver: time levels have a negative step or a non-finite time");
  model_.set_nodes(t.nodes);
  set_state(t.w);
  time_ = t.time;
  step_ = t.step;
  dt_prev_ = t.dt_prev;
  w_prev_ = t.w_prev;
  q_prev_ = t.q_prev;
  swept_prev_ = t.swept_prev;
  preconditioner_valid_ = false;
}

State FlowSolver::conservative_times_volume(const State& w) const {
  State q(w.rows(), 4);
  const auto& vol = model_.mesh().volumes();
  const int n = int(w.rows());
#pragma omp parallel for schedule(static) if (n > 5000)
  for (int c = 0; c < n; ++c)
    q.row(c) = (vol[c] * model_.gas().conservative(w.row(c).transpose())).transpose();
  return q;
}

void FlowSolver::unsteady_residual(const State& w, const Physical& phys, State& r) const {
  model_.residual(w, r);
  if (!phys.active) return;
  const auto& vol = model_.mesh().volumes();
  const int n = int(w.rows());
#pragma omp parallel for schedule(static) if (n > 5000)
  for (int c = 0; c < n; ++c)
    r.row(c) += (phys.coef0 * vol[c] * model_.gas().conservative(w.row(c).transpose())).transpose() +
                phys.history.row(c);
}

double FlowSolver::norm(const State& r) const {
  return model_.residual_norms(r, temperature_ref_).maxCoeff();
}

double FlowSolver::steady_residual_norm(const State& w) const {
  State r;
  model_.residual(w, r);
  return norm(r);
}

SolveReport FlowSolver::pseudo_iterate(const PseudoTimeOptions& opt, const Physical& phys,
                                       bool require_convergence, const char* what,
                                       double reference) {
  const int nc = model_.n_cells();
  const auto& vol = model_.mesh().volumes();
  SolveReport rep;
  State r;
  unsteady_residual(w_, phys, r);
  double res = norm(r);
  if (!std::isfinite(res)) {
    std::ostringstream os;
    os << what << ": the residual is not finite at the start (step " << step_ << ")";
    throw ConvergenceError(os.str());
  }
  // Each physical step's tolerance refers to the residual of the unchanged state W^n
  // (the size of the step's change), not to that of the extrapolated starting guess.
  rep.initial_residual = reference > 0 ? std::max(reference, res) : res;
  double cfl = opt.cfl_initial;
  VecX dtau;
  VecX rhs(4 * nc);
  int failures = 0;
  // Reuse across solves only for physical steps with the same BDF coefficient (a steady
  // solve's or a BDF1 step's factorisation is of a different operator).
  bool preconditioner_ready = opt.reuse_preconditioner && preconditioner_valid_ &&
                              phys.active && phys.coef0 == preconditioner_coef0_ &&
                              preconditioner_age_ < opt.preconditioner_steps;
  for (int it = 0; it < opt.max_iterations; ++it) {
    if (res <= opt.absolute_tolerance || res <= opt.relative_tolerance * rep.initial_residual) {
      rep.converged = true;
      break;
    }
    // A lagged preconditioner is only valid with the Jacobian-free operator (which always
    // sees the current state); the direct solver needs the current Jacobian.
    const bool rebuild = !opt.reuse_preconditioner || !opt.jacobian_free || opt.direct_solver ||
                         !preconditioner_ready || failures > 0;
    auto t0 = std::chrono::steady_clock::now();
    if (rebuild) model_.jacobian(w_, jac_);
    model_.local_time_step(w_, dtau);
    std::vector<Mat4> pseudo(nc);
#pragma omp parallel for schedule(static) if (nc > 5000)
    for (int c = 0; c < nc; ++c) {  // each cell writes only its own diagonal block
      const Vec4 wc = w_.row(c).transpose();
      pseudo[c] = (vol[c] / (cfl * dtau(c))) * model_.preconditioner(wc, c);
      for (int k = 0; k < 4; ++k) rhs(4 * c + k) = -r(c, k);
      if (!rebuild) continue;
      Mat4 d = pseudo[c];
      if (phys.active) d += phys.coef0 * vol[c] * model_.gas().dq_dw(wc);
      model_.add_diagonal_block(jac_, c, d);
    }
    rep.seconds_jacobian += seconds_since(t0);
    bool ok;
    VecX dw;
    if (opt.direct_solver) {
      if (!analysed_) {
        lu_.analyzePattern(jac_);
        analysed_ = true;
      }
      lu_.factorize(jac_);
      ok = lu_.info() == Eigen::Success;
      if (ok) dw = lu_.solve(rhs);
    } else {
      bool fresh = false;
      const auto& mg = opt.multigrid;
      if (!gmres_ || gmres_multigrid_.levels != mg.levels ||
          gmres_multigrid_.coarsest_rows != mg.coarsest_rows ||
          gmres_multigrid_.pre_smoothing != mg.pre_smoothing ||
          gmres_multigrid_.smoother_partitions != mg.smoother_partitions) {
        gmres_ = std::make_unique<BlockIluGmres>(jac_, mg);
        gmres_multigrid_ = mg;
        fresh = true;
      }
      if (opt.scaled_linear_residual) {
        const auto& o = model_.options();
        const double u = o.reference_velocity;
        gmres_->set_unknown_scales({o.reference_density * u * u, u, u, u * u / model_.gas().cp()});
      } else {
        gmres_->clear_unknown_scales();
      }
      t0 = std::chrono::steady_clock::now();
      // jac_ holds the last assembled matrix when this iteration reuses the preconditioner.
      ok = rebuild || fresh ? gmres_->factorize(jac_) : true;
      rep.seconds_factorization += seconds_since(t0);
      preconditioner_ready = ok;
      preconditioner_valid_ = ok;
      if (rebuild) {
        preconditioner_age_ = 0;
        preconditioner_coef0_ = phys.active ? phys.coef0 : -1.0;
      }
      double lin_res = 0;
      BlockIluGmres::Operator op = nullptr;
      State wp, rp;
      // (V Gamma / dtau) v + (R_u(W + h v) - R_u(W)) / h, with h making the largest
      // perturbation 1e-7 of its variable's scale (p_abs, U_ref, U_ref, T_ref). The operator
      // captures by reference: everything it uses lives until the solve below returns.
      const double scale[4] = {model_.gas().reference_pressure,
                               model_.options().reference_velocity,
                               model_.options().reference_velocity, temperature_ref_};
      if (opt.jacobian_free) {
        op = [&](const VecX& v, VecX& y) {
          // The loops are per cell (the max is order-independent): thread-count independent.
          double vmax = 0;
#pragma omp parallel for schedule(static) reduction(max : vmax) if (nc > 5000)
          for (int c = 0; c < nc; ++c)
            for (int k = 0; k < 4; ++k) vmax = std::max(vmax, std::abs(v(4 * c + k)) / scale[k]);
          y.resize(4 * nc);
          if (vmax == 0) {
            y.setZero();
            return;
          }
          const double h = 1e-7 / vmax;
          wp.resize(nc, 4);
#pragma omp parallel for schedule(static) if (nc > 5000)
          for (int c = 0; c < nc; ++c)
            for (int k = 0; k < 4; ++k) wp(c, k) = w_(c, k) + h * v(4 * c + k);
          unsteady_residual(wp, phys, rp);
#pragma omp parallel for schedule(static) if (nc > 5000)
          for (int c = 0; c < nc; ++c) {
            const Vec4 d = pseudo[c] * v.segment<4>(4 * c);
            for (int k = 0; k < 4; ++k) y(4 * c + k) = d(k) + (rp(c, k) - r(c, k)) / h;
          }
        };
      }
      t0 = std::chrono::steady_clock::now();
      if (ok) rep.linear_iterations += gmres_->solve(rhs, dw, opt.gmres, lin_res, op);
      rep.seconds_krylov += seconds_since(t0);
      ok = ok && std::isfinite(lin_res) && lin_res < 1.0;
    }
    State w_new = w_;
    if (ok) {
      for (int c = 0; c < nc; ++c)
        for (int k = 0; k < 4; ++k) w_new(c, k) += dw(4 * c + k);
      for (int c = 0; c < nc && ok; ++c)
        ok = w_new(c, 3) > 0 && model_.gas().pressure(w_new.row(c).transpose()) > 0 &&
             w_new.row(c).allFinite();
    }
    State r_new;
    double res_new = std::numeric_limits<double>::infinity();
    if (ok) {
      t0 = std::chrono::steady_clock::now();
      unsteady_residual(w_new, phys, r_new);
      rep.seconds_residual += seconds_since(t0);
      res_new = norm(r_new);
      ok = std::isfinite(res_new) && res_new < 1e3 * res;
    }
    if (!ok) {
      // Reject the update and retry with a smaller pseudo-time step.
      cfl = std::max(cfl / 10.0, 1e-3);
      if (++failures > 8) {
        std::ostringstream os;
        os << what << " diverged at step " << step_ << ", pseudo-iteration " << it
           << ": normalised residual " << res << " (started at " << rep.initial_residual
           << "); try a smaller time step or a lower cfl_initial";
        throw ConvergenceError(os.str());
      }
      continue;
    }
    failures = 0;
    {
      const auto& o = model_.options();
      const double u = o.reference_velocity;
      const double sc[4] = {o.reference_density * u * u, u, u, u * u / model_.gas().cp()};
      double du = 0, sum2 = 0;
      for (int c = 0; c < nc; ++c)
        for (int k = 0; k < 4; ++k) {
          const double d = std::abs(w_new(c, k) - w_(c, k)) / sc[k];
          sum2 += d * d;
          if (d > du) {
            du = d;
            rep.final_update_cell = c;
            rep.final_update_variable = k;
          }
        }
      rep.final_update = opt.update_max_norm ? du : std::sqrt(sum2 / (4.0 * nc));
      rep.update_history.push_back(rep.final_update);
    }
    cfl = res_new < res ? std::min(cfl * opt.cfl_growth, opt.cfl_max) : std::max(cfl * 0.5, 1e-3);
    w_ = std::move(w_new);
    r = std::move(r_new);
    res = res_new;
    rep.history.push_back(res);
    ++rep.iterations;
    // The first update is the step's change itself: judge convergence from the second on.
    if (opt.update_tolerance > 0 && rep.iterations >= 2 &&
        rep.final_update <= opt.update_tolerance) {
      rep.converged = true;
      break;
    }
  }
  if (!rep.converged &&
      (res <= opt.absolute_tolerance || res <= opt.relative_tolerance * rep.initial_residual))
    rep.converged = true;
  rep.final_residual = res;
  if (!rep.converged && require_convergence) {
    std::ostringstream os;
    os << what << " did not converge at step " << step_ << " in " << rep.iterations
       << " pseudo-iterations: normalised residual " << res << " (started at "
       << rep.initial_residual << ", tolerance " << opt.relative_tolerance << " relative or "
       << opt.absolute_tolerance << " absolute)";
    throw ConvergenceError(os.str());
  }
  return rep;
}

SolveReport FlowSolver::solve_steady(const PseudoTimeOptions& opt, bool require_convergence) {
  return pseudo_iterate(opt, Physical{}, require_convergence, "steady solve");
}

SolveReport FlowSolver::advance(double dt, const PseudoTimeOptions& opt,
                                const Eigen::MatrixX2d& new_nodes) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw InvalidArgument("flow solver: dt must be positive and finite");
  const Mesh& mesh = model_.mesh();
  const State q_now = conservative_times_volume(w_);
  VecX swept = VecX::Zero(mesh.n_faces());
  const Eigen::MatrixX2d old_nodes = mesh.nodes();
  const VecX old_grid_flux = model_.grid_flux();
  const bool moving = new_nodes.rows() > 0;
  if (moving) {
    if (new_nodes.rows() != mesh.n_nodes())
      throw InvalidArgument("flow solver: new_nodes needs one row per mesh node");
    swept = swept_areas(mesh, old_nodes, new_nodes);
    model_.set_nodes(new_nodes);
  }
  Physical phys;
  phys.active = true;
  VecX grid_flux;
  if (step_ == 0) {  // BDF1
    phys.coef0 = 1.0 / dt;
    phys.history = -q_now / dt;
    grid_flux = swept / dt;
  } else {  // variable-step BDF2, omega = dt_n / dt_{n-1}
    const double om = dt / dt_prev_;
    const double a0 = (1 + 2 * om) / ((1 + om) * dt), a1 = -(1 + om) / dt,
                 a2 = om * om / ((1 + om) * dt);
    phys.coef0 = a0;
    phys.history = a1 * q_now + a2 * q_prev_;
    // a0 V^{n+1} + a1 V^n + a2 V^{n-1} = a0 dV^{n+1} - a2 dV^n: the discrete GCL.
    grid_flux = a0 * swept - a2 * swept_prev_;
  }
  model_.set_grid_flux(grid_flux);
  const State w_save = w_;
  State r_ref;
  unsteady_residual(w_, phys, r_ref);
  const double reference = norm(r_ref);
  if (opt.extrapolate && step_ > 0) {
    const State guess = w_ + (dt / dt_prev_) * (w_ - w_prev_);
    bool ok = guess.allFinite();
    for (int c = 0; c < guess.rows() && ok; ++c)
      ok = guess(c, 3) > 0 && model_.gas().pressure(guess.row(c).transpose()) > 0;
    if (ok) w_ = guess;
  }
  SolveReport rep;
  try {
    rep = pseudo_iterate(opt, phys, true, "time step", reference);
  } catch (...) {
    // Leave the solver as before the step, so the caller can retry (e.g. with a smaller dt).
    w_ = w_save;
    preconditioner_valid_ = false;
    if (moving) model_.set_nodes(old_nodes);
    model_.set_grid_flux(old_grid_flux);
    throw;
  }
  ++preconditioner_age_;
  // A kept preconditioner is rebuilt early once it costs clearly more Krylov iterations per
  // Newton iteration than it did when it was new (the flow or the mesh has moved on).
  const double krylov = double(rep.linear_iterations) / std::max(1, rep.iterations);
  if (preconditioner_age_ == 1)
    preconditioner_krylov_ = krylov;
  else if (krylov > 1.5 * preconditioner_krylov_ + 1.0)
    preconditioner_valid_ = false;
  q_prev_ = q_now;
  w_prev_ = w_save;
  swept_prev_ = swept;
  dt_prev_ = dt;
  time_ += dt;
  ++step_;
  return rep;
}

}  // namespace dewing::fv
