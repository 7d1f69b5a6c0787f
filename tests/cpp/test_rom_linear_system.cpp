// rom::LinearSystem: the zero-order hold against closed forms, the limits, save/restore and
// checkpoints, and a closed loop through time::run against the analytic discrete recursion.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "dewing/common/error.h"
#include "dewing/rom/linear_system.h"
#include "dewing/time/run.h"

using namespace dewing;
using dewing::rom::LinearSystem;

namespace {
constexpr double kInf = std::numeric_limits<double>::infinity();

LinearSystem scalar_system(double a, double b, double dt = 0.0, double umin = -kInf,
                           double umax = kInf) {
  MatX A(1, 1), B(1, 1), C(1, 1), D = MatX::Zero(1, 1);
  A << a;
  B << b;
  C << 1.0;
  return LinearSystem(A, B, C, D, {"u"}, {"y"}, {1}, VecX::Constant(1, umin),
                      VecX::Constant(1, umax), dt);
}

// The damped oscillator x'' + 2 z w x' + w^2 x = u as q = (x', x) (the ordering of Eq. 4).
LinearSystem oscillator(double w, double z, double umin = -kInf, double umax = kInf) {
  MatX A(2, 2), B(2, 1), C(1, 2), D = MatX::Zero(1, 1);
  A << -2 * z * w, -w * w, 1, 0;
  B << 1, 0;
  C << 0, 1;
  return LinearSystem(A, B, C, D, {"V2"}, {"cl"}, {1}, VecX::Constant(1, umin),
                      VecX::Constant(1, umax));
}

// u = r - k y: a test-local proportional controller.
class Proportional : public time::Controller {
public:
  Proportional(double k, double r) : k_(k), r_(r) {}
  int n_measurements() const override { return 1; }
  int n_commands() const override { return 1; }
  void update(double, const VecX& y, VecX& u) override { u(0) = r_ - k_ * y(0); }

private:
  double k_, r_;
};
}  // namespace

TEST(RomLinearSystem, ScalarZohMatchesClosedForm) {
  // x' = a x + b u: Ad = e^{a dt}, Bd = (e^{a dt} - 1) b / a.
  const double a = -3.7, b = 2.3, dt = 0.013;
  LinearSystem s = scalar_system(a, b);
  const auto [Ad, Bd] = s.transition(dt);
  EXPECT_NEAR(Ad(0, 0), std::exp(a * dt), 1e-12);
  EXPECT_NEAR(Bd(0, 0), std::expm1(a * dt) * b / a, 1e-12);

  // A held input over ten steps: x(t) = e^{a t} x0 + (e^{a t} - 1) b u / a.
  s.set_state(VecX::Constant(1, 0.4));
  s.set_input(0, 1.5);
  for (int k = 0; k < 10; ++k) s.step(dt);
  const double t = 10 * dt;
  EXPECT_NEAR(s.state()(0), std::exp(a * t) * 0.4 + std::expm1(a * t) * b * 1.5 / a, 1e-12);
  EXPECT_NEAR(s.time(), t, 1e-15);
}

TEST(RomLinearSystem, OscillatorZohMatchesClosedForm) {
  // Underdamped x'' + 2 z w x' + w^2 x = u from rest with a unit held input:
  // x(t) = (1 - e^{-z w t} (cos wd t + z w / wd sin wd t)) / w^2, and x' its derivative.
  const double w = 2 * M_PI * 1.3, z = 0.07, dt = 0.021;
  LinearSystem s = oscillator(w, z);
  s.set_input(0, 1.0);
  const double wd = w * std::sqrt(1 - z * z);
  for (int k = 1; k <= 40; ++k) {
    s.step(dt);
    const double t = k * dt, e = std::exp(-z * w * t);
    const double x = (1 - e * (std::cos(wd * t) + z * w / wd * std::sin(wd * t))) / (w * w);
    const double v = e * std::sin(wd * t) / wd;
    ASSERT_NEAR(s.state()(1), x, 1e-12 * (1 + std::abs(x))) << "step " << k;
    ASSERT_NEAR(s.state()(0), v, 1e-12 * (1 + std::abs(v))) << "step " << k;
  }
  // Ad is the free response over dt: a closed form of its own.
  const auto [Ad, Bd] = s.transition(dt);
  const double e = std::exp(-z * w * dt), c = std::cos(wd * dt), sn = std::sin(wd * dt);
  MatX expected(2, 2);
  expected << e * (c - z * w / wd * sn), -e * w * w / wd * sn, e * sn / wd,
      e * (c + z * w / wd * sn);
  EXPECT_LT((Ad - expected).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(RomLinearSystem, DiscreteSystemRefusesAnotherStep) {
  LinearSystem s = scalar_system(0.5, 1.0, 0.02);
  s.set_state(VecX::Constant(1, 2.0));
  s.set_input(0, 3.0);
  s.step(0.02);
  EXPECT_DOUBLE_EQ(s.state()(0), 0.5 * 2.0 + 3.0);
  EXPECT_THROW(s.step(0.03), InvalidArgument);
}

TEST(RomLinearSystem, LimitsClipAndRecordSaturation) {
  LinearSystem s = oscillator(3.0, 0.1, 0.0, 500.0 * 500.0);
  s.set_input(0, 3e5);
  EXPECT_EQ(s.input(0), 2.5e5);
  EXPECT_TRUE(s.saturated(0));
  s.set_input(0, -1.0);
  EXPECT_EQ(s.input(0), 0.0);
  EXPECT_TRUE(s.saturated(0));
  s.set_input(0, 1e4);
  EXPECT_EQ(s.input(0), 1e4);
  EXPECT_FALSE(s.saturated(0));
  VecX y;
  s.outputs(y);
  ASSERT_EQ(y.size(), 1 + 2 + 1);  // cl, state[0..1], saturated
  EXPECT_EQ(s.output_index("state[1]"), 2);
  EXPECT_EQ(s.output_index("saturated"), 3);
  EXPECT_THROW(s.set_input(0, std::nan("")), InvalidArgument);
}

TEST(RomLinearSystem, ConstructorNamesTheBadArgument) {
  const MatX A = MatX::Identity(2, 2), B = MatX::Ones(2, 1), C = MatX::Ones(1, 2),
             D = MatX::Zero(1, 1);
  const VecX lo = VecX::Constant(1, -kInf), hi = VecX::Constant(1, kInf);
  auto message = [&](auto make) {
    try {
      make();
    } catch (const InvalidArgument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_NE(message([&] {
              LinearSystem(A, MatX::Ones(3, 1), C, D, {"u"}, {"y"}, {1}, lo, hi);
            }).find("B must"),
            std::string::npos);
  EXPECT_NE(
      message([&] { LinearSystem(A, B, C, D, {"u"}, {"y"}, {2}, lo, hi); }).find("output_sizes"),
      std::string::npos);
  EXPECT_NE(
      message([&] { LinearSystem(A, B, C, D, {"u"}, {"state"}, {1}, lo, hi); }).find("reserved"),
      std::string::npos);
  EXPECT_NE(message([&] { LinearSystem(A, B, C, D, {"u"}, {"y"}, {1}, hi, lo); }).find("input_min"),
            std::string::npos);
  MatX An = A;
  An(0, 1) = std::nan("");
  EXPECT_NE(
      message([&] { LinearSystem(An, B, C, D, {"u"}, {"y"}, {1}, lo, hi); }).find("A holds NaN"),
      std::string::npos);
}

TEST(RomLinearSystem, SaveRestoreAndCheckpointAreExact) {
  LinearSystem s = oscillator(4.0, 0.05, 0.0, 2.0);
  s.set_state((VecX(2) << 0.3, -0.2).finished());
  s.set_input(0, 1.7);
  s.step(0.01);
  const auto snap = s.save();
  const time::Checkpoint c = s.checkpoint();
  s.set_input(0, 5.0);  // saturates
  for (int k = 0; k < 7; ++k) s.step(0.01);
  const VecX x_ref = s.state();
  const double t_ref = s.time();

  s.restore(*snap);
  EXPECT_EQ(s.input(0), 1.7);
  s.set_input(0, 5.0);
  for (int k = 0; k < 7; ++k) s.step(0.01);
  EXPECT_EQ(s.state(), x_ref);  // bitwise
  EXPECT_EQ(s.time(), t_ref);

  LinearSystem other = oscillator(4.0, 0.05, 0.0, 2.0);
  other.load_checkpoint(c);
  other.set_input(0, 5.0);
  for (int k = 0; k < 7; ++k) other.step(0.01);
  EXPECT_EQ(other.state(), x_ref);

  LinearSystem foreign = oscillator(4.1, 0.05, 0.0, 2.0);
  EXPECT_THROW(foreign.load_checkpoint(c), InvalidArgument);
  EXPECT_THROW(foreign.restore(*snap), InvalidArgument);
}

TEST(RomLinearSystem, ClosedLoopThroughRunMatchesDiscreteRecursion) {
  // u_k = clip(r - k y_k) with y_k = C x_k measured after each step (and at the start), so
  // x_{k+1} = Ad x_k + Bd clip(r - k C x_k): the recursion evaluated here by hand.
  const double w = 2.0, z = 0.1, dt = 0.02, gain = 3.0, r = 6.0, umax = 5.0;
  LinearSystem s = oscillator(w, z, 0.0, umax);
  s.set_state((VecX(2) << 0.0, 0.1).finished());
  const auto [Ad, Bd] = s.transition(dt);

  Proportional controller(gain, r);
  time::ControllerHook hook(controller, {s.output_index("cl")}, {s.input_index("V2")});
  time::Recorder recorder;
  const long n = 300;
  time::run(s, n * dt, dt, {&hook, &recorder});

  VecX x = (VecX(2) << 0.0, 0.1).finished();
  int saturated_steps = 0;
  const MatX out = recorder.outputs(), in = recorder.inputs();
  ASSERT_EQ(recorder.samples(), n + 1);
  for (long k = 0; k < n; ++k) {
    const double request = r - gain * x(1);
    const double u = std::min(std::max(request, 0.0), umax);
    saturated_steps += u != request;
    // The recorder samples after the hook has set the next command.
    ASSERT_NEAR(in(k, 0), u, 1e-12);
    ASSERT_NEAR(out(k, 0), x(1), 1e-12);
    x = Ad * x + Bd * u;
  }
  EXPECT_NEAR(out(n, 0), x(1), 1e-12);
  EXPECT_NEAR(out(n, 1), x(0), 1e-12);
  EXPECT_GT(saturated_steps, 0);  // the limit is active at the start (r - k y0 = 5.7 > 5)
  EXPECT_LT(saturated_steps, n);
}

TEST(RomLinearSystem, ResumedRunIsBitwiseTheUninterruptedOne) {
  const double dt = 0.02;
  auto fresh = [] {
    LinearSystem s = oscillator(2.0, 0.1, 0.0, 5.0);
    s.set_state((VecX(2) << 0.0, 0.1).finished());
    return s;
  };
  LinearSystem a = fresh();
  Proportional ca(3.0, 6.0);
  time::ControllerHook ha(ca, {0}, {0});
  time::Recorder ra;
  time::run(a, 100 * dt, dt, {&ha, &ra});

  const std::string path = ::testing::TempDir() + "rom_linear_system_resume.ckpt";
  std::remove(path.c_str());
  LinearSystem b = fresh();
  Proportional cb(3.0, 6.0);
  time::ControllerHook hb(cb, {0}, {0});
  time::Recorder rb;
  time::CheckpointWriter writer(path, 25);
  time::run(b, 40 * dt, dt, {&hb, &rb}, &writer);  // stops after step 40 (file at step 40)

  LinearSystem c = fresh();
  Proportional cc(3.0, 6.0);
  time::ControllerHook hc(cc, {0}, {0});
  time::Recorder rc;
  const auto report = time::run(c, 100 * dt, dt, {&hc, &rc}, &writer);
  EXPECT_TRUE(report.resumed);
  EXPECT_EQ(c.state(), a.state());
  EXPECT_EQ(rc.outputs(), ra.outputs());
  std::remove(path.c_str());
}

TEST(RomBilinearSystem, HeldInputStepIsTheExactExponential) {
  // x' = a x + b u + u n x with u held: x(t) = e^{c t} x0 + (e^{c t} - 1) b u / c, c = a + u n.
  const double a = -2.0, b = 0.7, nn = -0.3, dt = 0.05;
  MatX A(1, 1), B(1, 1), C = MatX::Identity(1, 1), D = MatX::Zero(1, 1), N(1, 1);
  A << a;
  B << b;
  N << nn;
  rom::BilinearSystem s(A, B, C, D, {"V2"}, {"y"}, {1}, VecX::Constant(1, 0.0),
                        VecX::Constant(1, 4.0), 0.0, {N});
  s.set_state(VecX::Constant(1, 1.0));
  double x = 1.0;
  for (double u : {1.0, 3.0, 9.0 /* clipped to 4 */, 0.5}) {
    s.set_input(0, u);
    const double ua = std::min(u, 4.0), c = a + ua * nn;
    for (int k = 0; k < 5; ++k) {
      s.step(dt);
      x = std::exp(c * dt) * x + std::expm1(c * dt) * b * ua / c;
    }
    EXPECT_NEAR(s.state()(0), x, 1e-13);
  }
  // Another N, another fingerprint; a linear system of the same A refuses its checkpoint.
  LinearSystem lin(A, B, C, D, {"V2"}, {"y"}, {1}, VecX::Constant(1, 0.0), VecX::Constant(1, 4.0));
  EXPECT_NE(lin.fingerprint(), s.fingerprint());
  EXPECT_THROW(lin.load_checkpoint(s.checkpoint()), InvalidArgument);
  EXPECT_THROW(rom::BilinearSystem(A, B, C, D, {"V2"}, {"y"}, {1}, VecX::Constant(1, 0.0),
                                   VecX::Constant(1, 4.0), 0.0, {}),
               InvalidArgument);
}

TEST(RomLinearDynamics, CvodeAgreesWithTheExactZoh) {
  // The same bilinear oscillator stepped exactly (ZOH) and by CVODE to 1e-10: inputs set by a
  // proportional controller and clipped by the same limits in both.
  const double w = 2 * M_PI * 1.3, z = 0.07, dt = 0.02;
  MatX A(2, 2), B(2, 1), C(1, 2), D = MatX::Zero(1, 1), N(2, 2);
  A << -2 * z * w, -w * w, 1, 0;
  B << 1, 0;
  C << 0, 1;
  N << 0, -0.5, 0, 0;  // stiffness grows with u
  const VecX lo = VecX::Constant(1, 0.0), hi = VecX::Constant(1, 5.0);
  rom::BilinearSystem exact(A, B, C, D, {"V2"}, {"cl"}, {1}, lo, hi, 0.0, {N});
  exact.set_state((VecX(2) << 0.0, 0.1).finished());
  rom::LinearDynamics dyn(exact);
  time::CvodeOptions opt;
  opt.relative_tolerance = 1e-11;
  opt.absolute_tolerance = 1e-14;
  time::CvodeStepper cvode(dyn, exact.state(), 0.0, opt);
  cvode.set_input_limits(0, 0.0, 5.0);

  Proportional c1(30.0, 6.0), c2(30.0, 6.0);
  time::ControllerHook h1(c1, {0}, {0}), h2(c2, {0}, {0});
  time::Recorder r1, r2;
  time::run(exact, 200 * dt, dt, {&h1, &r1});
  time::run(cvode, 200 * dt, dt, {&h2, &r2});
  const MatX y1 = r1.outputs(), y2 = r2.outputs();
  const double scale = y1.col(0).cwiseAbs().maxCoeff();
  EXPECT_LT((y1.col(0) - y2.col(0)).cwiseAbs().maxCoeff(), 1e-8 * scale);
  EXPECT_GT(cvode.saturated_steps(), 0);
  EXPECT_EQ(dyn.output_fields().size(), 2u);  // cl, state
}
