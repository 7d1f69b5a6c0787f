#include "dewing/fv/flow_solver.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>

#include "dewing/common/error.h"
#include "dewing/common/fingerprint.h"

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
  shift_prev_ = Eigen::MatrixX2d::Zero(model_.mesh().n_faces(), 2);
  next_nodes_.resize(0, 2);
  fingerprint_ = compute_fingerprint();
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

State FlowSolver::conservative_times_volume(const State& w) const {
  State q(w.rows(), 4);
  const auto& vol = model_.mesh().volumes();
  const int n = int(w.rows());
#pragma omp parallel for schedule(static) if (n > 5000)
  for (int c = 0; c < n; ++c)
    q.row(c) = (vol[c] * model_.gas().conservative(w.row(c).transpose())).transpose();
  return q;
}

void FlowSolver::unsteady_residual(const State& w, const Physical& phys, State& r,
                                   FlowModel::Linearization* lin) const {
  model_.residual(w, r, lin);
  if (!phys.active) return;
  const auto& vol = model_.mesh().volumes();
  const int n = int(w.rows());
#pragma omp parallel for schedule(static) if (n > 5000)
  for (int c = 0; c < n; ++c)
    r.row(c) +=
        (phys.coef0 * vol[c] * model_.gas().conservative(w.row(c).transpose())).transpose() +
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
  // The CFL number at which GMRES last failed (see the update below), halved: not exceeded again.
  double cfl_ceiling = opt.cfl_max;
  VecX dtau;
  VecX rhs(4 * nc);
  int failures = 0;
  // Reuse across solves only for physical steps with the same BDF coefficient (a steady
  // solve's or a BDF1 step's factorisation is of a different operator).
  // The linearised product's linearisation (lin_) is about w_ (computed with its residual).
  const bool linearized = opt.jacobian_free && opt.linearized_product && !opt.direct_solver;
  bool linearized_at_w = false;
  bool preconditioner_ready = opt.reuse_preconditioner && pc_.valid && phys.active &&
                              phys.coef0 == pc_.coef0 && pc_.age < opt.preconditioner_steps;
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
    int linear_its = 0;
    double lin_res = 0;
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
      // A preconditioner that a snapshot still holds is not refactorised in place (copy on
      // write): restoring the snapshot must bring back the one it had.
      if (!pc_.gmres || pc_.multigrid.levels != mg.levels ||
          pc_.multigrid.coarsest_rows != mg.coarsest_rows ||
          pc_.multigrid.pre_smoothing != mg.pre_smoothing ||
          pc_.multigrid.smoother_partitions != mg.smoother_partitions ||
          pc_.multigrid.partition_window != mg.partition_window ||
          pc_.multigrid.cycle != mg.cycle || pc_.multigrid.strength != mg.strength ||
          pc_.multigrid.coarse_strength != mg.coarse_strength ||
          pc_.multigrid.fused_smoothing != mg.fused_smoothing ||
          (rebuild && (pc_.gmres.use_count() > 1 ||
                       ((mg.strength > 0 || mg.coarse_strength > 0) && mg.levels > 1)))) {
        // With a strength threshold the aggregates depend on the matrix: rebuilt from the
        // current one, so that a run resumed from a checkpoint (which rebuilds) stays the same.
        pc_.gmres = std::make_shared<BlockIluGmres>(jac_, mg, pc_.gmres.get());
        pc_.multigrid = mg;
        fresh = true;
      }
      BlockIluGmres* gmres = pc_.gmres.get();
      if (opt.scaled_linear_residual) {
        const auto& o = model_.options();
        const double u = o.reference_velocity;
        gmres->set_unknown_scales({o.reference_density * u * u, u, u, u * u / model_.gas().cp()});
      } else {
        gmres->clear_unknown_scales();
      }
      t0 = std::chrono::steady_clock::now();
      // jac_ holds the last assembled matrix when this iteration reuses the preconditioner.
      ok = rebuild || fresh ? gmres->factorize(jac_) : true;
      rep.seconds_factorization += seconds_since(t0);
      if (rebuild || fresh) ++rep.factorizations;
      preconditioner_ready = ok;
      pc_.valid = ok;
      if (rebuild) {
        pc_.age = 0;
        pc_.coef0 = phys.active ? phys.coef0 : -1.0;
      }
      BlockIluGmres::Operator op = nullptr;
      State wp, rp;
      // (V Gamma / dtau) v + (R_u(W + h v) - R_u(W)) / h, with h making the largest
      // perturbation `relative_step` of its variable's scale (p_abs, U_ref, U_ref, T_ref). The
      // operator captures by reference: everything it uses lives until the solve below returns.
      const double scale[4] = {model_.gas().reference_pressure, model_.options().reference_velocity,
                               model_.options().reference_velocity, temperature_ref_};
      // The residual's rounding error is eps times its flux terms, which carry p_abs, while the
      // flow's changes scale with rho U^2: at low Mach 1e-7 of the scales drowns the difference
      // in rounding (membrane C-grid, M 0.004: GMRES stalls at ~1e-2 from CFL 80 on), so the
      // step grows by sqrt(p_abs / (rho U^2)) ~ 1 / (sqrt(gamma) M) (the balance of rounding,
      // ~1 / h, and truncation, ~h; 1e-7 again at M ~ 1).
      const double q_ref = model_.options().reference_density *
                           model_.options().reference_velocity *
                           model_.options().reference_velocity;
      const double relative_step =
          1e-7 * (q_ref > 0 ? std::max(1.0, std::sqrt(scale[0] / q_ref)) : 1.0);
      // The difference step along v: its largest entry relative_step of its variable's scale
      // (0 for v = 0). Per cell loops (the max is order-independent): thread-count independent.
      const auto difference_step = [&](const VecX& v) {
        double vmax = 0;
#pragma omp parallel for schedule(static) reduction(max : vmax) if (nc > 5000)
        for (int c = 0; c < nc; ++c)
          for (int k = 0; k < 4; ++k) vmax = std::max(vmax, std::abs(v(4 * c + k)) / scale[k]);
        return vmax == 0 ? 0.0 : relative_step / vmax;
      };
      std::vector<Mat4> diag;  // the linearised product's per-cell term
      State dv, dr;
      if (linearized) {
        const auto t1 = std::chrono::steady_clock::now();
        if (!linearized_at_w) model_.linearize(w_, lin_);
        diag.resize(nc);
#pragma omp parallel for schedule(static) if (nc > 5000)
        for (int c = 0; c < nc; ++c) {
          diag[c] = pseudo[c];
          if (phys.active)
            diag[c] += phys.coef0 * vol[c] * model_.gas().dq_dw(w_.row(c).transpose());
        }
        rep.seconds_jacobian += seconds_since(t1);
      }
      // With the linearised product: diag v + (dR/dW) v, h its boundary faces' difference step
      // (as the finite-difference product's); otherwise the difference above.
      const std::vector<Mat4>& cell_term = linearized ? diag : pseudo;
      if (opt.jacobian_free) {
        op = [&](const VecX& v, VecX& y) {
          const double h = difference_step(v);
          y.resize(4 * nc);
          if (h == 0) {
            y.setZero();
            return;
          }
          if (linearized) {
            dv = Eigen::Map<const State>(v.data(), nc, 4);
            model_.linearized_residual(lin_, dv, h, dr);
          } else {
            wp.resize(nc, 4);
#pragma omp parallel for schedule(static) if (nc > 5000)
            for (int c = 0; c < nc; ++c)
              for (int k = 0; k < 4; ++k) wp(c, k) = w_(c, k) + h * v(4 * c + k);
            unsteady_residual(wp, phys, rp);
            dr.resize(nc, 4);
#pragma omp parallel for schedule(static) if (nc > 5000)
            for (int c = 0; c < nc; ++c)
              for (int k = 0; k < 4; ++k) dr(c, k) = (rp(c, k) - r(c, k)) / h;
          }
#pragma omp parallel for schedule(static) if (nc > 5000)
          for (int c = 0; c < nc; ++c) {
            const Vec4 d = cell_term[c] * v.segment<4>(4 * c);
            for (int k = 0; k < 4; ++k) y(4 * c + k) = d(k) + dr(c, k);
          }
        };
      }
      t0 = std::chrono::steady_clock::now();
      if (ok) linear_its = gmres->solve(rhs, dw, opt.gmres, lin_res, op);
      rep.linear_iterations += linear_its;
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
    double update = 0;
    int update_cell = -1, update_variable = -1;
    bool fuse = false;
    if (ok) {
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
            update_cell = c;
            update_variable = k;
          }
        }
      update = opt.update_max_norm ? du : std::sqrt(sum2 / (4.0 * nc));
      // With the linearised product, the new state's residual also linearises about it for the
      // next iteration (one pass), unless this update will end the solve.
      const bool last =
          opt.update_tolerance > 0 && rep.iterations + 1 >= 2 && update <= opt.update_tolerance;
      fuse = linearized && !last;
      t0 = std::chrono::steady_clock::now();
      unsteady_residual(w_new, phys, r_new, fuse ? &lin_ : nullptr);
      rep.seconds_residual += seconds_since(t0);
      res_new = norm(r_new);
      ok = std::isfinite(res_new) && res_new < 1e3 * res;
    }
    linearized_at_w = false;
    if (!ok) {
      // Reject the update and retry with a smaller pseudo-time step.
      cfl = std::max(cfl / 10.0, 1e-3);
      ++rep.rejected;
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
    linearized_at_w = fuse;
    rep.final_update = update;
    rep.final_update_cell = update_cell;
    rep.final_update_variable = update_variable;
    rep.update_history.push_back(update);
    rep.cfl_history.push_back(cfl);
    rep.linear_history.push_back(linear_its);
    rep.linear_residual_history.push_back(lin_res);
    // The CFL continuation follows the nonlinear residual and the linear solve: it grows after
    // an iteration that lowered the residual while GMRES reached 10x its tolerance, and is
    // halved after one that raised it. Where GMRES fails (did not halve its residual; the
    // quasi-Newton system at large CFL is beyond the preconditioner: ILU(0) on the membrane
    // C-grid's long wake cells stagnates at 0.998 from CFL ~1e4 on), the CFL is halved and
    // that half becomes its ceiling for the rest of the solve: the iteration then converges at
    // the largest CFL the linear solver can follow instead of alternating across it.
    const bool linear_failed = !opt.direct_solver && lin_res > 0.5;
    const bool linear_good = opt.direct_solver || lin_res <= 10 * opt.gmres.relative_tolerance;
    if (linear_failed) {
      cfl_ceiling = std::max(cfl * 0.5, 1e-3);
      cfl = cfl_ceiling;
    } else if (res_new < res) {
      if (linear_good) cfl = std::min({cfl * opt.cfl_growth, opt.cfl_max, cfl_ceiling});
    } else {
      cfl = std::max(cfl * 0.5, 1e-3);
    }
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
  // A steady solve is of the mesh at rest: no grid speeds from an earlier moving step.
  model_.set_grid_flux(VecX::Zero(model_.mesh().n_faces()));
  return pseudo_iterate(opt, Physical{}, require_convergence, "steady solve");
}

void FlowSolver::set_wall_follows_mesh(int group, bool follows) {
  if (group < 0 || group >= int(model_.mesh().group_names().size()) ||
      model_.boundary(group).kind != BoundaryKind::Wall)
    throw InvalidArgument("flow solver: group " + std::to_string(group) + " is not a wall");
  if (!follows && gust_.enabled)
    throw InvalidArgument("flow solver: wall '" + model_.mesh().group_names()[group] +
                          "' must follow the mesh while the convected gust is enabled");
  grid_walls_.erase(std::remove(grid_walls_.begin(), grid_walls_.end(), group), grid_walls_.end());
  if (follows) grid_walls_.push_back(group);
}

void FlowSolver::set_gust_field(const GustField& gust) {
  if (!std::isfinite(gust.entry))
    throw InvalidArgument("flow solver: the gust's entry position must be finite");
  if (gust.enabled)
    for (int g = 0; g < int(model_.mesh().group_names().size()); ++g)
      if (model_.boundary(g).kind == BoundaryKind::Wall &&
          std::find(grid_walls_.begin(), grid_walls_.end(), g) == grid_walls_.end())
        throw InvalidArgument(
            "flow solver: the convected gust needs every wall to follow the "
            "mesh; wall '" +
            model_.mesh().group_names()[g] + "' does not");
  gust_ = gust;
  // The history starts now, with the angle in force.
  gust_times_.assign(1, time_);
  gust_tan_.assign(1, std::tan(gust_deg_ * (M_PI / 180.0)));
  gust_integral_.assign(1, 0.0);
  if (!gust.enabled) {
    gust_deg_ = 0;
    gust_times_.clear();
    gust_tan_.clear();
    gust_integral_.clear();
  }
}

void FlowSolver::add_gust_field(double t, const std::vector<double>& times,
                                const std::vector<double>& tans,
                                const std::vector<double>& integral, VecX& grid_flux,
                                Eigen::MatrixX2d& face_velocity) const {
  const Mesh& mesh = model_.mesh();
  const double speed = free_stream_.speed, a = free_stream_.alpha_deg * (M_PI / 180.0);
  const Eigen::Vector2d e_inf(std::cos(a), std::sin(a)), e_perp(-std::sin(a), std::cos(a));
  // tan of the gust angle at the entry line at time tau (linear between samples, the first
  // sample's before them), and its integral from times[0].
  const auto sample = [&](double tau) -> size_t {
    if (tau <= times.front()) return 0;
    const auto it = std::upper_bound(times.begin(), times.end(), tau);
    return size_t(it - times.begin()) - 1;
  };
  const auto tan_at = [&](double tau) {
    if (tau <= times.front()) return tans.front();
    const size_t k = sample(tau);
    if (k + 1 >= times.size()) return tans.back();
    const double s = (tau - times[k]) / (times[k + 1] - times[k]);
    return tans[k] + s * (tans[k + 1] - tans[k]);
  };
  const auto integral_at = [&](double tau) {
    if (tau <= times.front()) return tans.front() * (tau - times.front());
    const size_t k = sample(tau);
    if (k + 1 >= times.size()) return integral.back() + tans.back() * (tau - times.back());
    const double h = times[k + 1] - times[k], s = tau - times[k];
    return integral[k] + tans[k] * s + 0.5 * (tans[k + 1] - tans[k]) / h * s * s;
  };
  // The gust's stream function is -W, W(xi) = int_entry^xi w ds = V^2 (I(t) - I(t - d / V))
  // with d = xi - entry > 0 (zero upstream); a face's grid flux -int v_g . n ds is W1 - W0
  // along the face's orientation (n to the right of n0 -> n1).
  const double it = integral_at(t);
  const auto& x = mesh.nodes();
  VecX w(mesh.n_nodes());
  for (int i = 0; i < mesh.n_nodes(); ++i) {
    const double d = x.row(i).dot(e_inf) - gust_.entry;
    w(i) = d > 0 ? speed * speed * (it - integral_at(t - d / speed)) : 0.0;
  }
  for (int i = 0; i < mesh.n_faces(); ++i) {
    const Face& f = mesh.faces()[i];
    const Eigen::Vector2d along = x.row(f.n1) - x.row(f.n0);
    const double sign = f.normal.dot(Eigen::Vector2d(along(1), -along(0))) >= 0 ? 1.0 : -1.0;
    grid_flux(i) += sign * (w(f.n1) - w(f.n0));
    const double d = f.centre.dot(e_inf) - gust_.entry;
    if (d > 0) face_velocity.row(i) -= speed * tan_at(t - d / speed) * e_perp.transpose();
  }
}

void FlowSolver::set_next_nodes(const Eigen::MatrixX2d& nodes) {
  if (nodes.rows() != 0 && nodes.rows() != model_.mesh().n_nodes())
    throw InvalidArgument("flow solver: the next nodes need one row per mesh node (" +
                          std::to_string(model_.mesh().n_nodes()) + ")");
  if (!nodes.allFinite()) throw InvalidArgument("flow solver: the next nodes contain NaN or inf");
  next_nodes_ = nodes;
}

time::StepReport FlowSolver::step(double dt) {
  if (!(dt > 0) || !std::isfinite(dt))
    throw InvalidArgument("flow solver: dt must be positive and finite");
  if (gust_.enabled && !(free_stream_.speed > 0))
    throw InvalidArgument("flow solver: the convected gust needs a free stream speed > 0");
  const PseudoTimeOptions& opt = step_options_;
  const Mesh& mesh = model_.mesh();
  const State q_now = conservative_times_volume(w_);
  VecX swept = VecX::Zero(mesh.n_faces());
  const bool moving = next_nodes_.rows() > 0;
  const FlowModel::Geometry old_geometry = moving ? model_.geometry() : FlowModel::Geometry{};
  const VecX old_grid_flux = model_.grid_flux();
  const std::vector<State> old_boundary_data = model_.boundary_data();
  Eigen::MatrixX2d shift = Eigen::MatrixX2d::Zero(mesh.n_faces(), 2);
  if (moving) {
    swept = swept_areas(mesh, mesh.nodes(), next_nodes_);
    for (int i = 0; i < mesh.n_faces(); ++i) {
      const Face& f = mesh.faces()[i];
      shift.row(i) = 0.5 * (next_nodes_.row(f.n0) + next_nodes_.row(f.n1) - mesh.nodes().row(f.n0) -
                            mesh.nodes().row(f.n1));
    }
    model_.set_nodes(next_nodes_);  // throws on an inverted cell, changing nothing
  }
  Physical phys;
  phys.active = true;
  VecX grid_flux;
  Eigen::MatrixX2d wall_velocity;
  if (step_ == 0) {  // BDF1
    phys.coef0 = 1.0 / dt;
    phys.history = -q_now / dt;
    grid_flux = swept / dt;
    wall_velocity = shift / dt;
  } else {  // variable-step BDF2, omega = dt_n / dt_{n-1}
    const double om = dt / dt_prev_;
    const double a0 = (1 + 2 * om) / ((1 + om) * dt), a1 = -(1 + om) / dt,
                 a2 = om * om / ((1 + om) * dt);
    phys.coef0 = a0;
    phys.history = a1 * q_now + a2 * q_prev_;
    // a0 V^{n+1} + a1 V^n + a2 V^{n-1} = a0 dV^{n+1} - a2 dV^n: the discrete GCL.
    grid_flux = a0 * swept - a2 * swept_prev_;
    wall_velocity = a0 * shift - a2 * shift_prev_;
  }
  // The convected gust: the history with this step's end sample (committed on success).
  std::vector<double> gust_times = gust_times_, gust_tan = gust_tan_,
                      gust_integral = gust_integral_;
  if (gust_.enabled) {
    const double t1 = time_ + dt, tn = std::tan(gust_deg_ * (M_PI / 180.0));
    gust_integral.push_back(gust_integral.back() +
                            0.5 * (gust_tan.back() + tn) * (t1 - gust_times.back()));
    gust_times.push_back(t1);
    gust_tan.push_back(tn);
    add_gust_field(t1, gust_times, gust_tan, gust_integral, grid_flux, wall_velocity);
  }
  model_.set_grid_flux(grid_flux);
  // Walls that follow the mesh: the no-slip velocity is the face's own grid velocity, its
  // normal part exactly the grid flux per length (an impermeable moving wall: no mass crosses
  // it, and a rigid translation of the mesh leaves the flow unchanged).
  for (int g : grid_walls_) {
    State d = model_.boundary_data(g);
    const auto& fs = mesh.group_faces(g);
    for (size_t k = 0; k < fs.size(); ++k) {
      const Face& f = mesh.faces()[fs[k]];
      const Eigen::Vector2d v = wall_velocity.row(fs[k]).transpose();
      const double vn = grid_flux(fs[k]) / f.area;
      const Eigen::Vector2d vw = v + (vn - v.dot(f.normal)) * f.normal;
      d(long(k), 1) = vw(0);
      d(long(k), 2) = vw(1);
    }
    model_.set_boundary_data(g, d);
  }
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
    pc_.valid = false;
    if (moving) model_.set_geometry(old_geometry);
    model_.set_grid_flux(old_grid_flux);
    model_.set_boundary_data(old_boundary_data);
    throw;
  }
  ++pc_.age;
  // A kept preconditioner is rebuilt early once it costs clearly more Krylov iterations per
  // Newton iteration than it did when it was new (the flow or the mesh has moved on).
  const double krylov = double(rep.linear_iterations) / std::max(1, rep.iterations);
  if (pc_.age == 1)
    pc_.krylov = krylov;
  else if (krylov > 1.5 * pc_.krylov + 1.0)
    pc_.valid = false;
  q_prev_ = q_now;
  w_prev_ = w_save;
  swept_prev_ = swept;
  shift_prev_ = shift;
  dt_prev_ = dt;
  time_ += dt;
  if (gust_.enabled) {
    // Keep the history back to the oldest time a node can see (with one chord-length of the
    // mesh's extent as margin for its motion), plus the sample before it.
    const double a = free_stream_.alpha_deg * (M_PI / 180.0);
    const Eigen::Vector2d e(std::cos(a), std::sin(a));
    const auto& x = mesh.nodes();
    const double xi_max = (x * e).maxCoeff(), xi_min = (x * e).minCoeff();
    const double oldest =
        time_ - (xi_max - gust_.entry + 0.1 * (xi_max - xi_min)) / free_stream_.speed;
    size_t k = 0;
    while (k + 1 < gust_times.size() && gust_times[k + 1] <= oldest) ++k;
    gust_times_.assign(gust_times.begin() + long(k), gust_times.end());
    gust_tan_.assign(gust_tan.begin() + long(k), gust_tan.end());
    gust_integral_.assign(gust_integral.begin() + long(k), gust_integral.end());
  }
  ++step_;
  next_nodes_.resize(0, 2);
  last_solve_ = rep;
  time::StepReport out;
  out.iterations = rep.iterations;
  out.linear_iterations = rep.linear_iterations;
  out.factorizations = rep.factorizations;
  out.initial_residual = rep.initial_residual;
  out.residual_norm = rep.final_residual;
  out.update_norm = rep.final_update;
  out.converged = rep.converged;
  out.history = rep.history;
  out.update_history = rep.update_history;
  out.seconds_residual = rep.seconds_residual;
  out.seconds_jacobian = rep.seconds_jacobian;
  out.seconds_factorization = rep.seconds_factorization;
  out.seconds_krylov = rep.seconds_krylov;
  return out;
}

// -- inputs and outputs ---------------------------------------------------------------------
void FlowSolver::set_free_stream(const FreeStream& fs) {
  if (!(fs.speed >= 0) || !std::isfinite(fs.speed) || !std::isfinite(fs.alpha_deg) ||
      !(fs.temperature > 0) || !std::isfinite(fs.temperature))
    throw InvalidArgument(
        "flow solver: the free stream needs a finite speed >= 0, a finite angle "
        "and a positive temperature");
  free_stream_ = fs;
  apply_free_stream();
}

void FlowSolver::apply_free_stream() {
  // The same arithmetic as the state of FlowConditions.free_stream_state (radians as
  // alpha * (pi / 180)), so both give the same bits.
  const double a = free_stream_.alpha_deg * (M_PI / 180.0);
  const double u = free_stream_.speed * std::cos(a), v = free_stream_.speed * std::sin(a);
  for (int g = 0; g < int(model_.mesh().group_names().size()); ++g) {
    BoundaryCondition& bc = model_.boundary(g);
    if (bc.kind == BoundaryKind::VelocityInlet || bc.kind == BoundaryKind::FarField ||
        bc.kind == BoundaryKind::FreeStream) {
      bc.data.col(1).setConstant(u);
      bc.data.col(2).setConstant(v);
    }
  }
}

void FlowSolver::set_input(int channel, double value) {
  if (channel == 1) {
    if (!std::isfinite(value) || std::abs(value) >= 90)
      throw InvalidArgument("gust_deg must be finite and within (-90, 90) degrees");
    if (!gust_.enabled && value != 0)
      throw InvalidArgument("gust_deg: the convected gust is not enabled (set_gust_field)");
    gust_deg_ = value;
    return;
  }
  if (channel != 0) return Stepper::set_input(channel, value);
  if (!std::isfinite(value)) throw InvalidArgument("alpha_deg must be finite");
  free_stream_.alpha_deg = value;
  apply_free_stream();
}

double FlowSolver::input(int channel) const {
  if (channel == 1) return gust_deg_;
  if (channel != 0) return Stepper::input(channel);
  return free_stream_.alpha_deg;
}

void FlowSolver::set_load_reference(const LoadReference& ref) {
  const int ng = int(model_.mesh().group_names().size());
  for (int g : ref.groups)
    if (g < 0 || g >= ng) throw InvalidArgument("load reference: group index out of range");
  if (!ref.point.allFinite()) throw InvalidArgument("load reference: the point must be finite");
  if (!(ref.dynamic_pressure > 0) || !(ref.chord > 0) || !std::isfinite(ref.dynamic_pressure) ||
      !std::isfinite(ref.chord))
    throw InvalidArgument("load reference: dynamic pressure and chord must be positive");
  load_reference_ = ref;
}

Coefficients FlowSolver::coefficients(const std::vector<int>& groups) const {
  const auto& ref = load_reference_;
  const WallLoads loads =
      model_.wall_loads(w_, groups.empty() ? ref.groups : groups, 0.0, ref.point);
  const Eigen::Vector2d f = loads.pressure_force + loads.viscous_force;
  const double a = free_stream_.alpha_deg * (M_PI / 180.0);
  const double q = ref.dynamic_pressure, c = ref.chord;
  Coefficients out;
  out.cd = (f(0) * std::cos(a) + f(1) * std::sin(a)) / (q * c);
  out.cl = (-f(0) * std::sin(a) + f(1) * std::cos(a)) / (q * c);
  out.cm = -loads.moment / (q * c * c);
  out.cd_pressure =
      (loads.pressure_force(0) * std::cos(a) + loads.pressure_force(1) * std::sin(a)) / (q * c);
  return out;
}

void FlowSolver::outputs(VecX& y) const {
  const Coefficients c = coefficients();
  y.resize(3);
  y << c.cl, c.cd, c.cm;
}

// -- snapshots and checkpoints --------------------------------------------------------------
std::string FlowSolver::fingerprint() const { return fingerprint_; }

std::string FlowSolver::compute_fingerprint() const {
  // Of the mesh as built (its nodes included: the mesh moves, the fingerprint stays).
  const Mesh& m = model_.mesh();
  FingerprintBuilder f;
  f.add(fingerprint_hash(std::string(reinterpret_cast<const char*>(m.nodes().data()),
                                     sizeof(double) * size_t(m.nodes().size()))));
  f.add("fv.FlowSolver").add(double(m.n_cells())).add(double(m.n_nodes())).add(double(m.n_faces()));
  std::string topo;
  for (const auto& cell : m.cells())
    for (int n : cell) topo += std::to_string(n) + ",";
  f.add(fingerprint_hash(topo));
  for (size_t g = 0; g < m.group_names().size(); ++g) {
    f.add(m.group_names()[g]).add(double(int(model_.boundary(int(g)).kind)));
    std::string faces;
    for (int i : m.group_faces(int(g)))
      faces += std::to_string(m.faces()[i].n0) + "," + std::to_string(m.faces()[i].n1) + ";";
    f.add(fingerprint_hash(faces));
  }
  const GasModel& gas = model_.gas();
  f.add(gas.gas_constant)
      .add(gas.gamma)
      .add(gas.prandtl)
      .add(gas.viscosity)
      .add(gas.reference_pressure);
  const FlowOptions& o = model_.options();
  f.add(double(o.second_order)).add(double(o.limiter)).add(o.limiter_k).add(o.ausm.cutoff_mach);
  f.add(o.reference_velocity)
      .add(o.reference_length)
      .add(o.reference_density)
      .add(temperature_ref_);
  return f.hash();
}

std::unique_ptr<time::Snapshot> FlowSolver::save() const {
  auto s = std::make_unique<FlowSnapshot>();
  s->time = time_;
  s->dt_prev = dt_prev_;
  s->step = step_;
  s->w = w_;
  s->w_prev = w_prev_;
  s->q_prev = q_prev_;
  s->swept_prev = swept_prev_;
  s->shift_prev = shift_prev_;
  s->grid_flux = model_.grid_flux();
  s->boundary_data = model_.boundary_data();
  s->free_stream = free_stream_;
  s->gust = gust_;
  s->gust_deg = gust_deg_;
  s->gust_times = gust_times_;
  s->gust_tan = gust_tan_;
  s->gust_integral = gust_integral_;
  s->geometry = std::make_shared<const FlowModel::Geometry>(model_.geometry());
  s->next_nodes = next_nodes_;
  s->preconditioner = pc_;
  s->fingerprint = fingerprint();
  return s;
}

void FlowSolver::restore(const time::Snapshot& base) {
  const auto* s = dynamic_cast<const FlowSnapshot*>(&base);
  if (!s) throw InvalidArgument("restore: the snapshot is not a flow solver's");
  if (s->fingerprint != fingerprint())
    throw InvalidArgument(
        "restore: the snapshot belongs to another flow solver (mesh or conditions differ)");
  // The geometry is put back only if the mesh moved since the snapshot (no recomputation).
  if (s->geometry->version != model_.geometry_version()) model_.set_geometry(*s->geometry);
  model_.set_boundary_data(s->boundary_data);
  model_.set_grid_flux(s->grid_flux);
  time_ = s->time;
  dt_prev_ = s->dt_prev;
  step_ = s->step;
  w_ = s->w;
  w_prev_ = s->w_prev;
  q_prev_ = s->q_prev;
  swept_prev_ = s->swept_prev;
  shift_prev_ = s->shift_prev;
  free_stream_ = s->free_stream;
  gust_ = s->gust;
  gust_deg_ = s->gust_deg;
  gust_times_ = s->gust_times;
  gust_tan_ = s->gust_tan;
  gust_integral_ = s->gust_integral;
  next_nodes_ = s->next_nodes;
  pc_ = s->preconditioner;
}

time::Checkpoint FlowSolver::checkpoint() {
  // The file cannot hold the preconditioner: drop it here too, so that this run and one
  // resumed from the file rebuild it at the same step.
  pc_.valid = false;
  time::Checkpoint c;
  c.set_string("kind", kind());
  c.set_string("fingerprint", fingerprint());
  c.set_scalar("time", time_);
  c.set_scalar("step", step_);
  c.set_scalar("dt_prev", dt_prev_);
  c.set("w", w_);
  c.set("w_prev", w_prev_);
  c.set("q_prev", q_prev_);
  c.set_vector("swept_prev", swept_prev_);
  c.set("shift_prev", shift_prev_);
  c.set_vector("grid_flux", model_.grid_flux());
  c.set("nodes", model_.mesh().nodes());
  c.set_scalar("alpha_deg", free_stream_.alpha_deg);
  c.set_scalar("free_stream_speed", free_stream_.speed);
  c.set_scalar("free_stream_temperature", free_stream_.temperature);
  const auto bd = model_.boundary_data();
  for (size_t g = 0; g < bd.size(); ++g) c.set("boundary/" + model_.mesh().group_names()[g], bd[g]);
  c.set("source", model_.source());
  c.set_scalar("gust_enabled", gust_.enabled ? 1.0 : 0.0);
  c.set_scalar("gust_entry", gust_.entry);
  c.set_scalar("gust_deg", gust_deg_);
  if (gust_.enabled) {
    MatX h(long(gust_times_.size()), 3);
    for (size_t k = 0; k < gust_times_.size(); ++k)
      h.row(long(k)) << gust_times_[k], gust_tan_[k], gust_integral_[k];
    c.set("gust_history", h);
  }
  return c;
}

void FlowSolver::load_checkpoint(const time::Checkpoint& c) {
  c.check_identity(kind(), fingerprint());
  const Mesh& m = model_.mesh();
  const int nc = m.n_cells(), nf = m.n_faces();
  const double t = c.scalar("time"), dtp = c.scalar("dt_prev"), stepf = c.scalar("step");
  if (stepf < 0 || stepf != std::floor(stepf) || stepf > 2e9)
    throw InvalidArgument("checkpoint: 'step' must be a non-negative integer");
  const int step = int(stepf);
  // Time starts at 0 and only grows: a negative one is a damaged file (and would plan a run
  // of millions of steps).
  if (!(t >= 0)) throw InvalidArgument("checkpoint: 'time' must be >= 0 s");
  const State w = c.get("w", nc, 4);
  State w_prev, q_prev;
  if (step > 0) {
    if (!(dtp > 0)) throw InvalidArgument("checkpoint: 'dt_prev' must be positive after a step");
    w_prev = c.get("w_prev", nc, 4);
    q_prev = c.get("q_prev", nc, 4);
  }
  const VecX swept = c.vector("swept_prev", nf);
  const Eigen::MatrixX2d shift = c.get("shift_prev", nf, 2);
  const VecX gf = c.vector("grid_flux", nf);
  const Eigen::MatrixX2d nodes = c.get("nodes", m.n_nodes(), 2);
  FreeStream fs{c.scalar("free_stream_speed"), c.scalar("alpha_deg"),
                c.scalar("free_stream_temperature")};
  std::vector<State> bd;
  for (size_t g = 0; g < m.group_names().size(); ++g)
    bd.push_back(c.get("boundary/" + m.group_names()[g], int(m.group_faces(int(g)).size()), 4));
  const State source = c.get("source", nc, 4);
  GustField gust;
  double gust_deg = 0;
  std::vector<double> gust_times, gust_tan, gust_integral;
  if (c.has("gust_enabled")) {  // files written before the convected gust have none
    gust.enabled = c.scalar("gust_enabled") != 0;
    gust.entry = c.scalar("gust_entry");
    gust_deg = c.scalar("gust_deg");
    if (gust.enabled) {
      const MatX& h = c.get("gust_history", -1, 3);
      if (h.rows() < 1) throw InvalidArgument("checkpoint: 'gust_history' is empty");
      for (long k = 0; k < h.rows(); ++k) {
        if (k > 0 && !(h(k, 0) > h(k - 1, 0)))
          throw InvalidArgument("checkpoint: 'gust_history' times must increase");
        gust_times.push_back(h(k, 0));
        gust_tan.push_back(h(k, 1));
        gust_integral.push_back(h(k, 2));
      }
    }
    if (gust.enabled != gust_.enabled)
      throw InvalidArgument(std::string("checkpoint: the convected gust is ") +
                            (gust.enabled ? "enabled" : "disabled") + " in the file but " +
                            (gust_.enabled ? "enabled" : "disabled") + " in this solver");
  }
  for (int i = 0; i < nc; ++i)
    if (!(w(i, 3) > 0) || !(model_.gas().pressure(w.row(i).transpose()) > 0))
      throw InvalidArgument("checkpoint: non-positive temperature or pressure in cell " +
                            std::to_string(i));
  // Everything read and checked; the nodes last among the checks (set_nodes throws on an
  // inverted cell and then changes nothing).
  const FlowModel::Geometry old = model_.geometry();
  model_.set_nodes(nodes);
  try {
    model_.set_boundary_data(bd);
  } catch (...) {
    model_.set_geometry(old);
    throw;
  }
  model_.set_grid_flux(gf);
  model_.set_source(source);
  free_stream_ = fs;
  if (c.has("gust_enabled")) {
    gust_ = gust;
    gust_deg_ = gust_deg;
    gust_times_ = gust_times;
    gust_tan_ = gust_tan;
    gust_integral_ = gust_integral;
  }
  time_ = t;
  step_ = step;
  dt_prev_ = dtp;
  w_ = w;
  w_prev_ = w_prev;
  q_prev_ = q_prev;
  swept_prev_ = swept;
  shift_prev_ = shift;
  next_nodes_.resize(0, 2);
  pc_.valid = false;
}

}  // namespace dewing::fv
