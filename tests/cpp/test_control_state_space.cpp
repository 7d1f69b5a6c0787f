// The discrete state-space controller (cpp/dewing/control): PI on a first-order plant against
// the analytic closed-loop step response, the actuator limits, back-calculation anti-windup,
// exact checkpoints. The plant is a rom::LinearSystem (exact zero-order hold of b/(s + a)).
#include <gtest/gtest.h>

#include <cmath>
#include <memory>

#include "dewing/common/error.h"
#include "dewing/control/state_space_controller.h"
#include "dewing/rom/linear_system.h"
#include "dewing/time/run.h"

using namespace dewing;
using dewing::control::StateSpaceController;
using dewing::control::StateSpaceLaw;

namespace {

// The plant dy/dt = -a y + b u as the ROM layer's LinearSystem (exact zero-order hold).
rom::LinearSystem first_order_plant(double a, double b) {
  return rom::LinearSystem(MatX::Constant(1, 1, -a), MatX::Constant(1, 1, b), MatX::Identity(1, 1),
                           MatX::Zero(1, 1), {"voltage_squared"}, {"cl"}, {1},
                           VecX::Constant(1, -INFINITY), VecX::Constant(1, INFINITY));
}

// PI, Eq. (13) with K_d = 0, integral by forward Euler: z_{k+1} = z_k + h e_k,
// u_k = K_i z_k + K_p e_k, e = r - y, law inputs w = [y; r]. Back-calculation on z with
// tracking time T_t: z_{k+1} += (h / (K_i T_t)) (u_k - v_k). tracking_time 0: no anti-windup.
StateSpaceLaw pi_law(double kp, double ki, double h, double u_min, double u_max,
                     double tracking_time) {
  StateSpaceLaw law;
  law.A = MatX::Identity(1, 1);
  law.B.resize(1, 2);
  law.B << -h, h;
  law.C = MatX::Constant(1, 1, ki);
  law.D.resize(1, 2);
  law.D << -kp, kp;
  law.B_aw = MatX::Constant(1, 1, tracking_time > 0 ? h / (ki * tracking_time) : 0.0);
  law.w_op = VecX::Zero(2);
  law.u_op = VecX::Zero(1);
  law.u_min = VecX::Constant(1, u_min);
  law.u_max = VecX::Constant(1, u_max);
  law.x0 = VecX::Zero(1);
  law.sample_time = h;
  return law;
}

struct ClosedLoop {
  VecX t, y, u;
  long saturated;
};

ClosedLoop run_closed_loop(double a, double b, const StateSpaceLaw& law, time::Signal reference,
                           double t_end) {
  rom::LinearSystem plant = first_order_plant(a, b);
  StateSpaceController controller(law, 1, {std::move(reference)});
  time::ControllerHook hook(controller, {plant.output_index("cl")},
                            {plant.input_index("voltage_squared")});
  time::Recorder recorder;  // after the hook: row k holds t_k, y_k and the u_k held over step k
  time::run(plant, t_end, law.sample_time, {&hook, &recorder});
  return {recorder.time(), recorder.outputs().col(0), recorder.inputs().col(0),
          controller.saturated_updates()};
}

}  // namespace

// a = 1, b = 2, K_p = 1.5, K_i = 4: s^2 + (a + b K_p) s + b K_i = s^2 + 4 s + 8, poles -2 +- 2i.
// Unit step: y(t) = 1 - e^{-2t} [cos 2t + ((sigma - b K_p) / omega_d) sin 2t], sigma = omega_d = 2.
TEST(ControlStateSpace, PiStepResponseConvergesToTheAnalyticClosedLoopAtFirstOrder) {
  const double a = 1, b = 2, kp = 1.5, ki = 4;
  auto max_error = [&](double h) {
    const ClosedLoop r =
        run_closed_loop(a, b, pi_law(kp, ki, h, -1e9, 1e9, 0), time::Signal(1.0), 5.0);
    double err = 0;
    for (Eigen::Index k = 0; k < r.t.size(); ++k) {
      const double t = r.t(k);
      const double exact =
          1 - std::exp(-2 * t) * (std::cos(2 * t) + (2 - b * kp) / 2 * std::sin(2 * t));
      err = std::max(err, std::abs(r.y(k) - exact));
    }
    return err;
  };
  const double e1 = max_error(0.01), e2 = max_error(0.005);
  // The held command lags by h/2 and the integral is a forward rectangle: O(h) errors, with a
  // constant of order b K_p (the initial slope) times the response's curvature scale.
  EXPECT_LT(e1, 2.0 * 0.01);
  const double order = std::log2(e1 / e2);
  EXPECT_GT(order, 0.9);
  EXPECT_LT(order, 1.1);
  RecordProperty("error_h0.01", std::to_string(e1));
  RecordProperty("order", std::to_string(order));
}

TEST(ControlStateSpace, CommandStaysWithinTheActuatorLimits) {
  // An aggressive PI chasing a reference that swings beyond what 0 <= u <= 0.6 can reach.
  const VecX t = VecX::LinSpaced(41, 0.0, 8.0);
  VecX r(41);
  for (int i = 0; i < 41; ++i) r(i) = 1.5 * std::sin(3.0 * t(i));
  const double u_min = 0.0, u_max = 0.6;
  const ClosedLoop res =
      run_closed_loop(1, 2, pi_law(20, 60, 0.005, u_min, u_max, 0.1), time::Signal(t, r), 8.0);
  EXPECT_GT(res.saturated, 100);  // it does saturate, on both sides
  EXPECT_EQ(res.u.minCoeff(), u_min);
  EXPECT_EQ(res.u.maxCoeff(), u_max);
  for (Eigen::Index k = 0; k < res.u.size(); ++k) {
    ASSERT_GE(res.u(k), u_min);
    ASSERT_LE(res.u(k), u_max);
  }
}

// The reference asks for y = 2 (u = a y / b = 1 > u_max = 0.6) until t = 5, then for y = 0.2.
// Without anti-windup the integral keeps growing during the first phase and holds the command
// at u_max long after the reference drops; back-calculation (T_t = T_i = K_p / K_i) drains it.
TEST(ControlStateSpace, BackCalculationRecoversFromSaturationFasterThanWithout) {
  const double a = 1, b = 2, kp = 1.5, ki = 4, h = 0.01;
  VecX ts(4), rs(4);
  ts << 0, 5 - 1e-9, 5, 30;
  rs << 2, 2, 0.2, 0.2;
  auto recovery_time = [&](double tracking_time) {
    const ClosedLoop r = run_closed_loop(a, b, pi_law(kp, ki, h, 0.0, 0.6, tracking_time),
                                         time::Signal(ts, rs), 30.0);
    // The last time after t = 5 at which |y - 0.2| > 0.02 (2 % of the first reference).
    double last = 5.0;
    for (Eigen::Index k = 0; k < r.t.size(); ++k)
      if (r.t(k) > 5.0 && std::abs(r.y(k) - 0.2) > 0.02) last = r.t(k);
    return last - 5.0;
  };
  const double with = recovery_time(kp / ki), without = recovery_time(0.0);
  RecordProperty("recovery_with_s", std::to_string(with));
  RecordProperty("recovery_without_s", std::to_string(without));
  EXPECT_LT(with, 0.5 * without) << "with " << with << " s, without " << without << " s";
  EXPECT_LT(with, 3.0);
}

TEST(ControlStateSpace, CheckpointResumesBitwiseAndRefusesAnotherLaw) {
  const StateSpaceLaw law = pi_law(1.5, 4, 0.01, 0.0, 0.6, 0.375);
  StateSpaceController a(law, 1, {time::Signal(1.0)}), b(law, 1, {time::Signal(1.0)});
  VecX y(1), ua, ub;
  for (int k = 0; k < 50; ++k) {
    y(0) = 0.01 * k;
    a.update(0.01 * k, y, ua);
  }
  time::Checkpoint c;
  a.save_state(c);
  b.load_state(c);
  for (int k = 50; k < 100; ++k) {
    y(0) = std::sin(0.1 * k);
    a.update(0.01 * k, y, ua);
    b.update(0.01 * k, y, ub);
    ASSERT_EQ(ua(0), ub(0));
  }
  EXPECT_EQ(a.state(), b.state());
  EXPECT_EQ(a.saturated_updates(), b.saturated_updates());
  StateSpaceController other(pi_law(1.5, 4.1, 0.01, 0.0, 0.6, 0.375), 1, {time::Signal(1.0)});
  EXPECT_THROW(other.load_state(c), InvalidArgument);
}

TEST(ControlStateSpace, RefusesAnotherSampleRateAndInconsistentLaws) {
  StateSpaceController c(pi_law(1, 1, 0.01, 0, 1, 0), 1, {time::Signal(1.0)});
  VecX y = VecX::Zero(1), u;
  c.update(0.0, y, u);
  EXPECT_THROW(c.update(0.02, y, u), InvalidArgument);
  StateSpaceLaw bad = pi_law(1, 1, 0.01, 0, 1, 0);
  bad.u_min(0) = 2;
  EXPECT_THROW(StateSpaceController(bad, 1, {time::Signal(1.0)}), InvalidArgument);
  EXPECT_THROW(StateSpaceController(pi_law(1, 1, 0.01, 0, 1, 0), 1, {}), InvalidArgument);
}

TEST(ControlStateSpace, SquareRootCommandsGiveTheVoltageOfTheClampedVoltageSquared) {
  StateSpaceLaw law = pi_law(1e5, 0, 0.01, 0.0, 250000.0, 0);  // V^2 = 1e5 e, 0 <= V^2 <= 500^2
  law.square_root_commands = true;
  StateSpaceController c(law, 1, {time::Signal(1.0)});
  VecX y = VecX::Constant(1, 0.9), u;
  c.update(0.0, y, u);  // V^2 = 1e4: V = 100
  EXPECT_DOUBLE_EQ(u(0), 100.0);
  y(0) = -9;  // V^2 = 1e6 clamps at 500^2
  c.update(0.01, y, u);
  EXPECT_EQ(u(0), 500.0);
  law.u_min(0) = -1;
  EXPECT_THROW(StateSpaceController(law, 1, {time::Signal(1.0)}), InvalidArgument);
}
