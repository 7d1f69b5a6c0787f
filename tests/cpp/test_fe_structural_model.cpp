// The assembled membrane model, its static solver and the generalized-alpha integrator.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <Eigen/SparseLU>

#include "dewing/common/error.h"
#include "dewing/fe/static_solver.h"
#include "dewing/fe/structural_model.h"
#include "dewing/fe/time_stepper.h"
#include "dewing/time/generalized_alpha.h"

using namespace dewing;
using namespace dewing::fe;

namespace {
MembraneParams small_membrane(int n) {
  MembraneParams p;
  p.n_chord = n;
  return p;
}

// Plane-stress Gent strip under held stretches lp (chord) and ls (span): thickness stretch from
// sigma_yy = 0 and the chordwise Cauchy stress, by bisection on the closed-form stresses.
void analytic_strip(const GentMaterial& m, double lp, double ls, double* lh, double* sxx) {
  auto stress = [&](double l2, int comp) {
    const double J = lp * l2 * ls;
    const double l[3] = {lp, l2, ls};
    const double I1 = lp * lp + l2 * l2 + ls * ls;
    const double g = 1.0 - (std::pow(J, -2.0 / 3.0) * I1 - 3.0) / m.jm;
    return (m.mu / g) * std::pow(J, -5.0 / 3.0) * (l[comp] * l[comp] - I1 / 3.0) +
           2.0 * m.bulk * (J - 1.0);
  };
  double lo = 0.5 / (lp * ls), hi = 1.5 / (lp * ls);
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    (stress(mid, 1) > 0 ? hi : lo) = mid;
  }
  *lh = 0.5 * (lo + hi);
  *sxx = stress(*lh, 0);
}

VecX prestressed(const StructuralModel& model) {
  StaticSolver solver(model);
  Actuation none;
  return solver.solve(model.prestretched_guess(), none, none);
}
}  // namespace

TEST(StructuralModel, AssembledTangentMatchesFiniteDifferences) {
  StructuralModel model(small_membrane(6));
  const VecX u0 = model.prestretched_guess();
  for (int loaded = 0; loaded < 2; ++loaded) {
    Actuation act;
    if (loaded) {
      act.voltage = 300.0;
      act.loads.lower_pressure = SurfaceLoads::from_stations(VecX::LinSpaced(7, 0.2, 0.6));
      act.loads.upper_pressure = SurfaceLoads::from_elements(VecX::Constant(6, -0.1));
      act.loads.upper_shear = SurfaceLoads::from_stations(VecX::Constant(7, 0.05));
      act.loads.lower_shear = SurfaceLoads::from_elements(VecX::LinSpaced(6, 0.0, 0.02));
    }
    VecX u = u0;
    // A smooth out-of-plane perturbation so that the follower loads are not on a flat state.
    for (int s = 0; s < model.n_dofs() / 2; ++s)
      if (model.free_dofs().end() !=
          std::find(model.free_dofs().begin(), model.free_dofs().end(), 2 * s + 1))
        u(2 * s + 1) += 2e-4 * std::sin(M_PI * (s / 2) / 6.0);
    VecX r;
    SpMat K;
    ASSERT_TRUE(model.residual(u, act, r, &K));
    const MatX Kd = MatX(K);
    MatX Kfd(model.n_free(), model.n_free());
    const double h = 1e-10;
    for (int f = 0; f < model.n_free(); ++f) {
      VecX up = u, um = u, rp, rm;
      up(model.free_dofs()[f]) += h;
      um(model.free_dofs()[f]) -= h;
      ASSERT_TRUE(model.residual(up, act, rp, nullptr));
      ASSERT_TRUE(model.residual(um, act, rm, nullptr));
      Kfd.col(f) = (rp - rm) / (2 * h);
    }
    EXPECT_LT((Kd - Kfd).norm() / Kfd.norm(), 1e-6) << (loaded ? "loaded, 300 V" : "no load");
  }
}

TEST(StructuralModel, PrestressedStripHasAnalyticTension) {
  for (auto mode : {PrestretchMode::Equibiaxial, PrestretchMode::Chordwise}) {
    MembraneParams p = small_membrane(60);
    p.prestretch_mode = mode;
    StructuralModel model(p);
    const VecX u = prestressed(model);
    const StructuralOutput out = model.output(u, 0.0);
    // Away from the pinned ends the strip is homogeneous, at a chordwise stretch that the end
    // rotations shift from lambda_p by O(h/c): measure it, then compare with the closed form to
    // the solver tolerance.
    const double L0 = p.chord / p.prestretch / p.n_chord;
    const double lx = (out.position(31, 0) - out.position(29, 0)) / (2 * L0);
    EXPECT_NEAR(lx, p.prestretch, 2.0 * p.thickness / p.chord);
    double lh, sxx;
    analytic_strip(p.material, lx, p.spanwise_stretch(), &lh, &sxx);
    const double T = sxx * lh * p.thickness;
    EXPECT_NEAR(out.tension(30), T, 1e-6 * T);
    EXPECT_NEAR(out.thickness_element(30), lh * p.thickness, 1e-6 * lh * p.thickness);
  }
}

TEST(StructuralModel, BadParametersAreRejectedByName) {
  MembraneParams p = small_membrane(4);
  p.thickness = 0.0;
  try {
    StructuralModel m(p);
    FAIL();
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find("thickness"), std::string::npos);
  }
  p = small_membrane(4);
  p.electrode = {1.0, 0.0};
  EXPECT_THROW(StructuralModel m(p), InvalidArgument);
  StructuralModel model(small_membrane(4));
  Actuation act;
  act.loads.lower_pressure = SurfaceLoads::from_elements(VecX::Constant(3, 1.0));
  StaticSolver solver(model);
  EXPECT_THROW(solver.solve(model.prestretched_guess(), Actuation{}, act), InvalidArgument);
  act.loads.lower_pressure = SurfaceLoads::from_stations(VecX::Constant(5, std::nan("")));
  EXPECT_THROW(solver.solve(model.prestretched_guess(), Actuation{}, act), InvalidArgument);
  EXPECT_THROW(solver.solve(VecX::Zero(7), Actuation{}, Actuation{}), InvalidArgument);
  EXPECT_THROW(model.output(VecX::Zero(7), 0.0), InvalidArgument);
  p = small_membrane(4);
  p.prestretch = 1.0;  // no prestress: slack from the start
  EXPECT_THROW(StructuralModel m(p), InvalidArgument);
}

// With the chord and span held, the in-plane tension falls as sigma0 - eps (V/h)^2 (Eq. 6) and
// the flat membrane goes slack at V = h sqrt(sigma0 / eps).
TEST(StructuralModel, SlackVoltageIsDetectedAndNamed) {
  StructuralModel model(small_membrane(40));
  const VecX u0 = prestressed(model);
  const StructuralOutput out = model.output(u0, 0.0);
  const double h = out.thickness_element(20), sigma0 = out.tension(20) / h;
  const double v_slack = h * std::sqrt(sigma0 / model.params().material.permittivity());
  Actuation none, target;
  target.voltage = 1.2 * v_slack;
  NewtonOptions opt;
  opt.slack_tension = 0.01 * out.tension(20);  // slack below 1 % of the prestress tension
  StaticSolver solver(model, opt);
  try {
    solver.solve(u0, none, target);
    FAIL() << "no instability reported";
  } catch (const InstabilityError& e) {
    // 1 % of the tension is left at V = sqrt(0.99) v_slack = 0.995 v_slack; 1 % tolerance.
    EXPECT_NEAR(e.voltage(), v_slack, 0.01 * v_slack);
  }
  // Below it the solve succeeds and the tension follows Eq. (6).
  target.voltage = 0.7 * v_slack;
  const VecX u = solver.solve(u0, none, target);
  const StructuralOutput o = model.output(u, target.voltage);
  const double E = target.voltage / o.thickness_element(20);
  const double sigma_expected = sigma0 - model.params().material.permittivity() * E * E;
  EXPECT_NEAR(o.tension(20) / o.thickness_element(20), sigma_expected, 2e-3 * sigma0);
}

// The dynamic stepper applies the static solver's slack limit to every converged step: a step to
// 1.5 v_slack (Eq. 6) throws InstabilityError with its voltage and leaves the stepper unchanged,
// so the step redone at a lower voltage is bitwise that of a stepper that never failed.
TEST(TimeStepper, SlackStepIsRefusedAndChangesNothing) {
  StructuralModel model(small_membrane(40));
  const VecX u0 = prestressed(model);
  const StructuralOutput out = model.output(u0, 0.0);
  const double h = out.thickness_element(20), sigma0 = out.tension(20) / h;
  const double v_slack = h * std::sqrt(sigma0 / model.params().material.permittivity());
  Actuation none, high, low;
  high.voltage = 1.5 * v_slack;
  low.voltage = 0.5 * v_slack;
  TimeStepper stepper(model, u0, VecX(), none), reference(model, u0, VecX(), none);
  stepper.set_slack_tension(0.01 * out.tension(20));
  reference.set_slack_tension(0.01 * out.tension(20));
  const VecX u_before = stepper.state().u;
  try {
    stepper.step(1e-4, high);
    FAIL() << "no slack reported";
  } catch (const InstabilityError& e) {
    EXPECT_EQ(e.voltage(), high.voltage);
  }
  EXPECT_EQ(stepper.time(), 0.0);
  EXPECT_EQ((stepper.state().u - u_before).cwiseAbs().maxCoeff(), 0.0);
  stepper.step(1e-4, low);
  reference.step(1e-4, low);
  EXPECT_EQ((stepper.state().u - reference.state().u).cwiseAbs().maxCoeff(), 0.0);
  // Without a limit (the default) the same step is accepted, in compression.
  TimeStepper unchecked(model, u0, VecX(), none);
  unchecked.step(1e-4, high);
  EXPECT_LT(model.output(unchecked.displacement(), high.voltage).tension_element.minCoeff(), 0.0);
  EXPECT_THROW(stepper.set_slack_tension(std::nan("")), InvalidArgument);
}

namespace {
// x'' + w^2 x = sin(W t) as a SecondOrderSystem, to check the integrator on its own; the forcing
// goes through the integrator's load weighting between the ends of the step.
class Oscillator : public time::SecondOrderSystem {
public:
  explicit Oscillator(double w, double W = 0.0) : w2_(w * w), W_(W) {
    M_.resize(1, 1);
    M_.insert(0, 0) = 1.0;
    M_.makeCompressed();
  }
  int size() const override { return 1; }
  const SpMat& mass() const override { return M_; }
  // the larger of the forces of a unit displacement and a unit acceleration
  double force_scale() const override { return std::max(w2_, 1.0); }
  void set_interval(double t0, double t1) {
    t0_ = t0;
    t1_ = t1;
  }
  void set_load_weight(double w) override {
    f_ = (1 - w) * std::sin(W_ * t0_) + w * std::sin(W_ * t1_);
  }
  bool residual(const VecX& u, VecX& r, SpMat* K) override {
    r = VecX::Constant(1, w2_ * u(0) - f_);
    if (K) {
      K->resize(1, 1);
      K->setZero();
      K->insert(0, 0) = w2_;
      K->makeCompressed();
    }
    return true;
  }

private:
  double w2_, W_, t0_ = 0, t1_ = 0, f_ = 0;
  SpMat M_;
};

double oscillator_error(double rho_inf, int steps) {
  // t_end away from a full period, where the phase error would enter only quadratically.
  const double w = 2 * M_PI, t_end = 0.3;
  Oscillator sys(w);
  time::GeneralizedAlphaOptions opt;
  opt.rho_inf = rho_inf;
  opt.relative_tolerance = 1e-10;  // the acceleration update divides by beta dt^2: round-off ~1e-12
  time::GeneralizedAlpha ga(opt);
  time::DynamicState s;
  s.u = VecX::Constant(1, 1.0);
  s.v = VecX::Zero(1);
  ga.initialize(sys, s);
  for (int i = 0; i < steps; ++i) ga.step(sys, s, t_end / steps);
  return std::hypot(s.u(0) - std::cos(w * t_end), s.v(0) / w + std::sin(w * t_end));
}
}  // namespace

TEST(GeneralizedAlpha, SecondOrderAccurateForAnyRhoInf) {
  for (double rho : {1.0, 0.8, 0.5, 0.0}) {
    const double e1 = oscillator_error(rho, 100), e2 = oscillator_error(rho, 200);
    const double order = std::log2(e1 / e2);
    EXPECT_GT(order, 1.9) << "rho_inf = " << rho;
    EXPECT_LT(order, 2.1) << "rho_inf = " << rho;
  }
}

namespace {
double forced_error(double rho_inf, int steps) {
  const double w = 2 * M_PI, W = 0.7 * w, t_end = 0.9;
  Oscillator sys(w, W);
  time::GeneralizedAlphaOptions opt;
  opt.rho_inf = rho_inf;
  opt.relative_tolerance = 1e-10;
  time::GeneralizedAlpha ga(opt);
  time::DynamicState s;
  s.u = VecX::Zero(1);
  s.v = VecX::Zero(1);
  ga.initialize(sys, s);
  const double dt = t_end / steps;
  for (int i = 0; i < steps; ++i) {
    sys.set_interval(s.time, s.time + dt);
    ga.step(sys, s, dt);
  }
  const double exact = (std::sin(W * t_end) - W / w * std::sin(w * t_end)) / (w * w - W * W);
  return std::abs(s.u(0) - exact);
}
}  // namespace

// The load weighting at t_{n+1-alpha_f} keeps second order for a forced response.
TEST(GeneralizedAlpha, SecondOrderForForcedResponse) {
  for (double rho : {1.0, 0.8, 0.3}) {
    const double order = std::log2(forced_error(rho, 100) / forced_error(rho, 200));
    EXPECT_GT(order, 1.9) << "rho_inf = " << rho;
    EXPECT_LT(order, 2.2) << "rho_inf = " << rho;
  }
}

// High-frequency dissipation: the spectral radius of the one-step amplification matrix of
// (u, v dt, a dt^2) at w dt -> infinity equals rho_inf, and at w dt -> 0 it tends to 1.
TEST(GeneralizedAlpha, SpectralRadiusMatchesRhoInf) {
  auto spectral_radius = [](double rho, double wdt) {
    Oscillator sys(wdt);  // dt = 1
    time::GeneralizedAlphaOptions opt;
    opt.rho_inf = rho;
    opt.relative_tolerance = 1e-13;
    time::GeneralizedAlpha ga(opt);
    Eigen::Matrix3d A;
    for (int j = 0; j < 3; ++j) {
      time::DynamicState s;
      s.u = VecX::Constant(1, j == 0 ? 1.0 : 0.0);
      s.v = VecX::Constant(1, j == 1 ? 1.0 : 0.0);
      s.a = VecX::Constant(1, j == 2 ? 1.0 : 0.0);
      ga.invalidate();
      ga.step(sys, s, 1.0);
      A.col(j) << s.u(0), s.v(0), s.a(0);
    }
    return A.eigenvalues().cwiseAbs().maxCoeff();
  };
  for (double rho : {1.0, 0.8, 0.5, 0.0}) {
    // At infinity -rho_inf is a triple (defective) root, which a perturbation eps of the matrix
    // (here 1/(w dt)^2 and round-off) splits by eps^(1/3) ~ 1e-4: tolerance 1e-3.
    EXPECT_NEAR(spectral_radius(rho, 1e6), rho, 1e-3) << "rho_inf = " << rho;
    EXPECT_NEAR(spectral_radius(rho, 1e-3), 1.0, 1e-6) << "rho_inf = " << rho;
  }
}

TEST(GeneralizedAlpha, ParametersFollowChungHulbert) {
  time::GeneralizedAlphaOptions opt;
  opt.rho_inf = 0.5;
  time::GeneralizedAlpha ga(opt);
  EXPECT_NEAR(ga.alpha_m(), 0.0, 1e-15);            // (2 rho - 1) / (rho + 1)
  EXPECT_NEAR(ga.alpha_f(), 1.0 / 3.0, 1e-15);      // rho / (rho + 1)
  EXPECT_NEAR(ga.gamma(), 0.5 + 1.0 / 3.0, 1e-15);  // 1/2 - am + af
  EXPECT_NEAR(ga.beta(), 0.25 * std::pow(4.0 / 3.0, 2), 1e-15);
  opt.rho_inf = 1.5;
  EXPECT_THROW(time::GeneralizedAlpha bad(opt), InvalidArgument);
}

TEST(TimeStepper, RestoreRepeatsAStepExactly) {
  StructuralModel model(small_membrane(20));
  const VecX u0 = prestressed(model);
  TimeStepper ts(model, u0, VecX(), Actuation{});
  Actuation act;
  act.loads.lower_pressure = SurfaceLoads::from_stations(VecX::Constant(21, 0.3));
  ts.step(1e-4, act);
  const auto snap = ts.save();
  const double t_snap = ts.time();
  ts.step(1e-4, act);
  const VecX first = ts.state().u;
  ts.restore(*snap);
  EXPECT_EQ(ts.time(), t_snap);
  ts.step(1e-4, act);
  // The snapshot holds the factorisation it had (copy on write): the redo is bitwise equal.
  EXPECT_EQ((ts.state().u - first).norm(), 0.0);
}

TEST(TimeStepper, RefusesAnotherModelsSnapshotAndCheckpoint) {
  StructuralModel a(small_membrane(20)), b(small_membrane(20));
  MembraneParams p = small_membrane(20);
  p.thickness *= 1.5;
  StructuralModel c(p);
  TimeStepper ta(a, prestressed(a), VecX(), Actuation{});
  TimeStepper tb(b, prestressed(b), VecX(), Actuation{});
  TimeStepper tc(c, prestressed(c), VecX(), Actuation{});
  tb.restore(*ta.save());  // same parameters: the same model
  EXPECT_THROW(tc.restore(*ta.save()), InvalidArgument);
  EXPECT_THROW(tc.load_checkpoint(ta.checkpoint()), InvalidArgument);
}

namespace {
// A stiff spring whose residual carries a deterministic noise of twice the tolerance (the
// round-off of large cancelling forces): Newton's updates fall to ~1e-20 of u, the residual
// never below the tolerance.
class NoisySpring : public time::SecondOrderSystem {
public:
  NoisySpring() {
    M_.resize(1, 1);
    M_.insert(0, 0) = 1.0;
    M_.makeCompressed();
  }
  int size() const override { return 1; }
  const SpMat& mass() const override { return M_; }
  double force_scale() const override { return 1.0; }
  void set_load_weight(double) override {}
  bool residual(const VecX& u, VecX& r, SpMat* K) override {
    noise_ = -noise_;
    r = VecX::Constant(1, 1e12 * (u(0) - 1.0) + noise_);
    if (K) {
      K->resize(1, 1);
      K->setZero();
      K->insert(0, 0) = 1e12;
      K->makeCompressed();
    }
    return true;
  }

private:
  double noise_ = 2e-8;
  SpMat M_;
};
}  // namespace

// A residual at its round-off floor (2x the tolerance) is accepted once the Newton update is
// below 1e-12 of u; with the test off the step fails as before.
TEST(GeneralizedAlpha, AcceptsAResidualAtItsRoundOffFloor) {
  for (double round_off : {1e-12, 0.0}) {
    NoisySpring sys;
    time::GeneralizedAlphaOptions opt;
    opt.relative_tolerance = 1e-8;
    opt.round_off_update = round_off;
    time::GeneralizedAlpha ga(opt);
    time::DynamicState s;
    s.u = VecX::Constant(1, 1.0);
    s.v = VecX::Zero(1);
    s.a = VecX::Zero(1);
    if (round_off > 0) {
      const time::StepReport r = ga.step(sys, s, 1e-3);
      EXPECT_GE(r.iterations, 2);
      EXPECT_NEAR(s.u(0), 1.0, 1e-15);
    } else {
      EXPECT_THROW(ga.step(sys, s, 1e-3), ConvergenceError);
    }
  }
}

// A thin membrane under a few percent of camber: the residual's round-off floor (eps times the
// volumetric stiffness times the coordinates, ~ (K / mu) (c / h0)^2 relative to mu h0) lies
// above the tolerance 1e-8 mu h0 at h0 = 10 um; the static Newton stops there (as
// generalized-alpha does) instead of failing, and not without the round-off test.
TEST(StaticSolver, AThinMembraneConvergesToItsRoundOffFloor) {
  for (double round_off : {1e-12, 0.0}) {
    MembraneParams p = small_membrane(40);
    p.thickness = 1e-5;
    StructuralModel model(p);
    const VecX u0 = prestressed(model);
    Actuation none, load;
    load.loads.lower_pressure = SurfaceLoads::from_elements(VecX::Constant(40, 0.25));
    load.loads.upper_pressure = SurfaceLoads::from_elements(VecX::Constant(40, -0.25));
    NewtonOptions opt;
    opt.round_off_update = round_off;
    StaticSolver solver(model, opt);
    if (round_off > 0) {
      StaticReport rep;
      const VecX u = solver.solve(u0, none, load, &rep);
      const double tol = opt.relative_tolerance * model.force_scale();
      EXPECT_LE(rep.residual_norm, 100.0 * tol);
      // y/c 6.3 % at 0.5 Pa (the string's p c^2 / 8 T0 is 8.4 %, softened by the large camber)
      const VecX y = model.mid_surface_y(u, true) - model.mid_surface_y(u0, true);
      EXPECT_NEAR(y.maxCoeff() / p.chord, 0.0632, 1e-3);
    } else {
      EXPECT_THROW(solver.solve(u0, none, load), ConvergenceError);
    }
  }
}
