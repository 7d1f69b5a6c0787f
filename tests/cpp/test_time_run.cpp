// The stepping protocol's run loop, observers and checkpoint files, with a scalar model whose
// steps are exact, and with the structural time stepper in a Python-free closed loop.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "dewing/common/error.h"
#include "dewing/fe/static_solver.h"
#include "dewing/fe/time_stepper.h"
#include "dewing/time/run.h"

using namespace dewing;
using namespace dewing::time;

namespace {
// x' = -x / tau + u, stepped exactly for a piecewise-constant u: x1 = e x0 + tau (1 - e) u.
class Decay : public Stepper {
public:
  explicit Decay(double tau) : tau_(tau) {}
  double time() const override { return t_; }
  StepReport step(double dt) override {
    const double e = std::exp(-dt / tau_);
    x_ = e * x_ + tau_ * (1 - e) * u_;
    t_ += dt;
    StepReport r;
    r.iterations = 1;
    return r;
  }
  struct Snap : Snapshot {
    double t, x, u;
  };
  std::unique_ptr<Snapshot> save() const override {
    auto s = std::make_unique<Snap>();
    s->t = t_, s->x = x_, s->u = u_;
    return s;
  }
  void restore(const Snapshot& b) override {
    const auto& s = dynamic_cast<const Snap&>(b);
    t_ = s.t, x_ = s.x, u_ = s.u;
  }
  Checkpoint checkpoint() override {
    Checkpoint c;
    c.set_string("kind", "Decay");
    c.set_string("fingerprint", fingerprint());
    c.set_scalar("t", t_);
    c.set_scalar("x", x_);
    return c;
  }
  void load_checkpoint(const Checkpoint& c) override {
    c.check_identity("Decay", fingerprint());
    t_ = c.scalar("t");
    x_ = c.scalar("x");
  }
  std::string fingerprint() const override { return std::to_string(tau_); }
  std::vector<std::string> input_names() const override { return {"u"}; }
  void set_input(int, double v) override { u_ = v; }
  double input(int) const override { return u_; }
  std::vector<OutputField> output_fields() const override { return {{"x", 1}}; }
  void outputs(VecX& y) const override { y = VecX::Constant(1, x_); }

private:
  double tau_, t_ = 0, x_ = 0, u_ = 0;
};

// u = k (r - y), with an integral state so that checkpoints carry controller state.
class PI : public Controller {
public:
  PI(double kp, double ki, double r, double dt) : kp_(kp), ki_(ki), r_(r), dt_(dt) {}
  int n_measurements() const override { return 1; }
  int n_commands() const override { return 1; }
  void update(double, const VecX& y, VecX& u) override {
    const double e = r_ - y(0);
    integral_ += dt_ * e;
    u = VecX::Constant(1, kp_ * e + ki_ * integral_);
  }
  void save_state(Checkpoint& c) const override { c.set_scalar("integral", integral_); }
  void load_state(const Checkpoint& c) override { integral_ = c.scalar("integral"); }
  double integral_ = 0;

private:
  double kp_, ki_, r_, dt_;
};

std::string temp_path(const std::string& name) {
  return std::string(::testing::TempDir()) + "/" + name;
}
}  // namespace

TEST(Checkpoint, RoundTripAndRefusals) {
  Checkpoint c;
  c.set_string("kind", "k");
  c.set_string("fingerprint", "f");
  MatX m(2, 3);
  m << 1, 2, 3, 4, 5, 6;
  c.set("m", m);
  c.set_scalar("s", 0.1);
  const std::string p = temp_path("ckpt_roundtrip.bin");
  write_checkpoint(p, c);
  const Checkpoint r = read_checkpoint(p);
  EXPECT_EQ(r.get("m", 2, 3), m);
  EXPECT_EQ(r.scalar("s"), 0.1);
  EXPECT_NO_THROW(r.check_identity("k", "f"));
  EXPECT_THROW(r.check_identity("k", "g"), InvalidArgument);
  EXPECT_THROW(r.check_identity("other", "f"), InvalidArgument);
  EXPECT_THROW(r.get("m", 3, 2), InvalidArgument);
  EXPECT_THROW(r.get("absent"), InvalidArgument);
  // A truncated copy and a foreign file are refused by name.
  std::ifstream in(p, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (size_t cut : {bytes.size() - 1, bytes.size() / 2, size_t(12)}) {
    std::ofstream(temp_path("ckpt_cut.bin"), std::ios::binary) << bytes.substr(0, cut);
    EXPECT_THROW(read_checkpoint(temp_path("ckpt_cut.bin")), InvalidArgument) << cut;
  }
  std::ofstream(temp_path("ckpt_foreign.bin")) << "not a checkpoint at all";
  EXPECT_THROW(read_checkpoint(temp_path("ckpt_foreign.bin")), InvalidArgument);
  EXPECT_THROW(read_checkpoint(temp_path("does_not_exist.bin")), InvalidArgument);
  // A write into a folder that does not exist fails and names the path.
  EXPECT_THROW(write_checkpoint("/nonexistent-dir/x.bin", c), Error);
}

TEST(Run, StepCountRecorderAndSignals) {
  EXPECT_EQ(steps_to_reach(0.0, 1.0, 0.1), 10);  // 10 * 0.1 falls short of 1 by round-off
  EXPECT_EQ(steps_to_reach(0.0, 1.05, 0.1), 11);
  EXPECT_EQ(steps_to_reach(1.0, 1.0, 0.1), 0);
  EXPECT_THROW(steps_to_reach(0.0, 1.0, 0.0), InvalidArgument);
  EXPECT_THROW(steps_to_reach(-1e3, 0.0, 1e-8), InvalidArgument);  // 1e11 steps
  Decay d(0.5);
  SignalInput u(0, Signal(VecX::LinSpaced(2, 0.0, 1.0), VecX::LinSpaced(2, 0.0, 2.0)));  // u = 2t
  Recorder rec(0.25);
  const RunReport rep = run(d, 1.0, 0.1, {&u, &rec});
  EXPECT_EQ(rep.steps, 10);
  EXPECT_NEAR(d.time(), 1.0, 1e-14);
  // Samples at the start and at the first step ending at or after 0.25, 0.5, 0.75, 1.0.
  const VecX t = rec.time();
  ASSERT_EQ(t.size(), 5);
  const double expect[5] = {0.0, 0.3, 0.5, 0.8, 1.0};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(t(i), expect[i], 1e-12);
  EXPECT_NEAR(rec.inputs()(4, 0), 2.0, 1e-12);  // u at the last step's end
}

TEST(Run, ControllerHookClosesTheLoopAsTheDiscreteRecurrence) {
  const double tau = 0.5, dt = 0.05, kp = 2.0, ki = 3.0, r = 1.0;
  Decay d(tau);
  PI pi(kp, ki, r, dt);
  ControllerHook hook(pi, {d.output_index("x")}, {d.input_index("u")});
  Recorder rec(0.0);
  run(d, 8.0, dt, {&hook, &rec});
  // The same closed loop written out: u_k from x_k, then x_{k+1} = e x_k + tau (1 - e) u_k.
  const double e = std::exp(-dt / tau);
  double x = 0, integral = 0;
  const VecX xs = rec.outputs().col(0);
  for (int k = 0; k < 160; ++k) {
    integral += dt * (r - x);
    const double u = kp * (r - x) + ki * integral;
    x = e * x + tau * (1 - e) * u;
    EXPECT_NEAR(xs(k + 1), x, 1e-15 * std::max(1.0, std::abs(x))) << k;
  }
  // Integral action settles on the reference (1.9e-4 left at t = 8).
  EXPECT_NEAR(x, r, 1e-3);
}

TEST(Run, ResumesFromItsCheckpointExactly) {
  const double dt = 0.05;
  const std::string p = temp_path("ckpt_resume.bin");
  std::remove(p.c_str());
  // Uninterrupted, with the same checkpointing.
  Decay a(0.5);
  PI pa(2.0, 3.0, 1.0, dt);
  ControllerHook ha(pa, {0}, {0});
  Recorder ra(0.1);
  CheckpointWriter wa(temp_path("ckpt_full.bin"), 7);
  std::remove(wa.path().c_str());
  run(a, 2.0, dt, {&ha, &ra}, &wa);
  // Interrupted at t = 0.85 (a checkpoint every 7 steps and at the end), then resumed by new
  // objects that know nothing of the first run but the file.
  {
    Decay b(0.5);
    PI pb(2.0, 3.0, 1.0, dt);
    ControllerHook hb(pb, {0}, {0});
    Recorder rb(0.1);
    CheckpointWriter wb(p, 7);
    run(b, 0.85, dt, {&hb, &rb}, &wb);
  }
  Decay c(0.5);
  PI pc(2.0, 3.0, 1.0, dt);
  ControllerHook hc(pc, {0}, {0});
  Recorder rc(0.1);
  CheckpointWriter wc(p, 7);
  const RunReport rep = run(c, 2.0, dt, {&hc, &rc}, &wc);
  EXPECT_TRUE(rep.resumed);
  EXPECT_EQ(rep.first_step, 17);
  EXPECT_EQ(rc.time(), ra.time());
  EXPECT_EQ(rc.outputs(), ra.outputs());
  EXPECT_EQ(rc.inputs(), ra.inputs());
  EXPECT_EQ(pc.integral_, pa.integral_);
  // Another model's checkpoint, or another dt, is refused before anything changes.
  Decay other(0.7);
  Recorder ro(0.1);
  EXPECT_THROW(run(other, 3.0, dt, {&ro}, &wc), InvalidArgument);
  EXPECT_EQ(other.time(), 0.0);
  Decay same(0.5);
  EXPECT_THROW(run(same, 3.0, 2 * dt, {&ro}, &wc), InvalidArgument);
}

namespace {
// Voltage from the mid-chord deflection: V = clamp(k (d_ref - d), 0, 500).
class DeflectionToVoltage : public Controller {
public:
  int n_measurements() const override { return 1; }
  int n_commands() const override { return 1; }
  void update(double, const VecX& y, VecX& u) override {
    u = VecX::Constant(1, std::clamp(gain * (target - y(0)), 0.0, 500.0));
    ++calls;
  }
  double gain = 0, target = 0;
  int calls = 0;
};
}  // namespace

TEST(Run, StructuralStepperInAPythonFreeClosedLoop) {
  fe::MembraneParams p;
  p.n_chord = 20;
  fe::StructuralModel model(p);
  fe::StaticSolver solver(model);
  fe::Actuation none;
  const VecX u0 = solver.solve(model.prestretched_guess(), none, none);
  fe::TimeStepper ts(model, u0, VecX(), none);
  ts.set_reference_deflection(model.mid_surface_y(u0, true));
  fe::Actuation load;
  load.loads.lower_pressure = fe::SurfaceLoads::from_stations(VecX::Constant(21, 0.3));
  ts.set_actuation(load);
  // Relaxing the membrane (a voltage) raises its deflection: drive mid-chord towards 1.2x
  // its deflection under the load alone.
  DeflectionToVoltage ctl;
  ctl.gain = 5e8;     // V/m
  ctl.target = 2e-6;  // m at mid-chord, reached within the 4 ms run
  ControllerHook hook(ctl, {ts.output_index("deflection[10]")}, {ts.input_index("voltage")});
  Recorder rec(0.0);
  const double dt = 1e-4;
  run(ts, 40 * dt, dt, {&rec, &hook});  // the recorder first: it sees the inputs in force
  EXPECT_EQ(ctl.calls, 41);             // the start and after each step
  EXPECT_EQ(rec.samples(), 41);
  const MatX out = rec.outputs(), in = rec.inputs();
  ASSERT_EQ(out.cols(), 3 * 21);
  int saturated = 0;
  for (Eigen::Index i = 1; i < in.rows(); ++i) {
    // The voltage over each step is the command from the deflection at the step's start.
    EXPECT_EQ(in(i, 0), std::clamp(ctl.gain * (ctl.target - out(i - 1, 10)), 0.0, 500.0)) << i;
    saturated += in(i, 0) == 500.0;
  }
  EXPECT_GT(saturated, 0);                  // it starts flat: full voltage
  EXPECT_LT(saturated, in.rows() - 1);      // and backs off as the membrane deflects
  EXPECT_GT(out(out.rows() - 1, 10), 0.0);  // the pressure pushes the membrane up
  // Snapshot and redo: bitwise.
  const auto snap = ts.save();
  ts.step(dt);
  VecX y1;
  ts.outputs(y1);
  ts.restore(*snap);
  ts.step(dt);
  VecX y2;
  ts.outputs(y2);
  EXPECT_EQ(y1, y2);
}

namespace {
// Fails its step when its input is above a threshold.
class Fragile : public Decay {
public:
  using Decay::Decay;
  StepReport step(double dt) override {
    if (input(0) > 1.5) throw ConvergenceError("too much input");
    return Decay::step(dt);
  }
};
}  // namespace

TEST(Run, AFailedStepPutsTheSignalsInputsBackAndARefusedFileChangesNothing) {
  Fragile d(0.5);
  SignalInput u(0, Signal(VecX::LinSpaced(2, 0.0, 1.0), VecX::LinSpaced(2, 0.0, 4.0)));  // u = 4t
  EXPECT_THROW(run(d, 1.0, 0.1, {&u}), ConvergenceError);
  // It failed on the step to t = 0.4 (u = 1.6): the input is that of the last good step.
  EXPECT_NEAR(d.time(), 0.3, 1e-12);
  EXPECT_NEAR(d.input(0), 1.2, 1e-12);
  // A checkpoint whose observer part does not fit: refused, naming the file, the model unchanged.
  const std::string p = temp_path("ckpt_refused.bin");
  std::remove(p.c_str());
  Decay a(0.5);
  Recorder ra(0.1);
  CheckpointWriter wa(p, 2);
  run(a, 0.4, 0.1, {&ra}, &wa);
  Decay b(0.5);
  Recorder rb(0.2);  // another interval: its state is refused after the model's was loaded
  try {
    run(b, 1.0, 0.1, {&rb}, &wa);
    FAIL() << "expected InvalidArgument";
  } catch (const InvalidArgument& e) {
    EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
  }
  EXPECT_EQ(b.time(), 0.0);
}

namespace {
// Decay whose step throws ConvergenceError (changing nothing) when dt exceeds max_dt.
class FragileDecay : public Decay {
public:
  FragileDecay(double tau, double max_dt) : Decay(tau), max_dt_(max_dt) {}
  StepReport step(double dt) override {
    if (dt > max_dt_ * (1 + 1e-12)) throw ConvergenceError("step too large");
    return Decay::step(dt);
  }

private:
  double max_dt_;
};
}  // namespace

// A step that fails is taken again in halves down to dt / 2^max_halvings: the exact solution
// is reached (the decay is exact for any step), the observers see one step per interval with
// the parts' iterations summed; too few halvings leave the model as before the failed step.
TEST(TimeRun, FailedStepsAreTakenAgainInHalves) {
  const double dt = 0.1;
  FragileDecay model(0.5, dt / 4);  // every step needs two halvings
  model.set_input(0, 2.0);
  Recorder rec;
  const RunReport rep = run(model, 1.0, dt, {&rec}, nullptr, 3);
  EXPECT_EQ(rep.steps, 10);
  EXPECT_EQ(rep.halved_steps, 10);
  EXPECT_NEAR(model.time(), 1.0, 1e-12);
  VecX y;
  model.outputs(y);
  EXPECT_NEAR(y(0), 0.5 * 2.0 * (1 - std::exp(-1.0 / 0.5)), 1e-12);
  EXPECT_EQ(rec.samples(), 11);
  EXPECT_EQ(rec.iterations()(1), 4);  // four quarter steps of one iteration each

  FragileDecay stiff(0.5, dt / 8);  // needs three halvings; two allowed
  stiff.set_input(0, 2.0);
  EXPECT_THROW(run(stiff, 1.0, dt, {}, nullptr, 2), ConvergenceError);
  EXPECT_EQ(stiff.time(), 0.0);
  stiff.outputs(y);
  EXPECT_EQ(y(0), 0.0);
  EXPECT_THROW(run(stiff, 1.0, dt, {}, nullptr, 0), ConvergenceError);
  EXPECT_THROW(run(stiff, 1.0, dt, {}, nullptr, -1), InvalidArgument);
}
