// CVODE behind the stepping protocol: a damped oscillator against its closed-form response.
#include <gtest/gtest.h>

#include <cmath>

#include "dewing/common/error.h"
#include "dewing/time/first_order.h"
#include "dewing/time/run.h"

using namespace dewing;
using namespace dewing::time;

namespace {
// x'' + 2 zeta w x' + w^2 x = u, as q = (x, x').
class Oscillator : public FirstOrderSystem {
public:
  Oscillator(double w, double zeta, bool with_jacobian) : w_(w), z_(zeta), jac_(with_jacobian) {}
  int size() const override { return 2; }
  std::vector<std::string> input_names() const override { return {"u"}; }
  void rhs(double, const VecX& q, const VecX& u, VecX& f) const override {
    f.resize(2);
    f << q(1), u(0) - 2 * z_ * w_ * q(1) - w_ * w_ * q(0);
  }
  bool jacobian(double, const VecX&, const VecX&, MatX& J) const override {
    if (!jac_) return false;
    J.resize(2, 2);
    J << 0, 1, -w_ * w_, -2 * z_ * w_;
    return true;
  }
  std::vector<OutputField> output_fields() const override { return {{"x", 1}, {"v", 1}}; }
  std::string fingerprint() const override {
    return std::to_string(w_) + "/" + std::to_string(z_) + "/" + std::to_string(jac_);
  }
  // Step response of a unit input from rest.
  double exact(double t) const {
    const double wd = w_ * std::sqrt(1 - z_ * z_);
    return (1 - std::exp(-z_ * w_ * t) * (std::cos(wd * t) + z_ * w_ / wd * std::sin(wd * t))) /
           (w_ * w_);
  }

private:
  double w_, z_;
  bool jac_;
};
}  // namespace

TEST(CvodeStepper, StepResponseOfADampedOscillator) {
  for (bool jac : {true, false}) {
    Oscillator osc(2 * M_PI * 3.0, 0.05, jac);
    CvodeOptions opt;
    opt.relative_tolerance = 1e-10;
    opt.absolute_tolerance = 1e-14;
    CvodeStepper s(osc, VecX::Zero(2), 0.0, opt);
    SignalInput u(0, Signal(1.0));
    Recorder rec(0.0);
    run(s, 1.0, 0.01, {&u, &rec});
    const VecX t = rec.time();
    const MatX y = rec.outputs();
    double err = 0, peak = 0;
    for (Eigen::Index i = 0; i < t.size(); ++i) {
      err = std::max(err, std::abs(y(i, 0) - osc.exact(t(i))));
      peak = std::max(peak, std::abs(osc.exact(t(i))));
    }
    // Local tolerance 1e-10 over 100 steps, each restarted at order 1: global error ~1e-8.
    EXPECT_LT(err, 1e-7 * peak) << "jacobian " << jac;
  }
}

TEST(CvodeStepper, SnapshotsCheckpointsAndLimitsAreExact) {
  Oscillator osc(5.0, 0.1, true);
  CvodeStepper s(osc, VecX::Zero(2));
  s.set_input_limits(0, 0.0, 2.0);
  s.set_input(0, 5.0);
  EXPECT_EQ(s.input(0), 2.0);  // clamped
  s.step(0.1);
  EXPECT_EQ(s.saturated_steps(), 1);
  const auto snap = s.save();
  s.step(0.1);
  const VecX first = s.state();
  s.restore(*snap);
  s.step(0.1);
  EXPECT_EQ(s.state(), first);
  CvodeStepper other(osc, VecX::Zero(2));
  other.load_checkpoint(s.checkpoint());
  s.step(0.05);
  other.step(0.05);
  EXPECT_EQ(s.state(), other.state());
  Oscillator different(6.0, 0.1, true);
  CvodeStepper third(different, VecX::Zero(2));
  EXPECT_THROW(third.load_checkpoint(s.checkpoint()), InvalidArgument);
  EXPECT_THROW(third.restore(*snap), InvalidArgument);
  EXPECT_THROW(s.set_input(0, std::nan("")), InvalidArgument);
  EXPECT_THROW(s.set_input_limits(0, 1.0, 0.0), InvalidArgument);
}
