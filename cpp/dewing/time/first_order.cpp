#include "dewing/time/first_order.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_config.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

#include "dewing/common/error.h"
#include "dewing/common/fingerprint.h"

namespace dewing::time {

// One CVODE instance with its SUNDIALS context, vectors and dense solver (RAII).
struct CvodeStepper::Cvode {
  SUNContext ctx = nullptr;
  void* mem = nullptr;
  N_Vector y = nullptr;
  SUNMatrix A = nullptr;
  SUNLinearSolver ls = nullptr;
  const FirstOrderSystem* system = nullptr;
  const VecX* u = nullptr;  // the inputs held over the step
  bool initialised = false;
  mutable VecX x, f;
  mutable MatX J;

  ~Cvode() {
    if (ls) SUNLinSolFree(ls);
    if (A) SUNMatDestroy(A);
    if (mem) CVodeFree(&mem);
    if (y) N_VDestroy(y);
    if (ctx) SUNContext_Free(&ctx);
  }
  static int rhs(sunrealtype t, N_Vector yv, N_Vector ydot, void* data) {
    auto* c = static_cast<Cvode*>(data);
    const int n = int(NV_LENGTH_S(yv));
    c->x = Eigen::Map<const VecX>(NV_DATA_S(yv), n);
    try {
      c->system->rhs(t, c->x, *c->u, c->f);
    } catch (...) {
      return -1;
    }
    if (c->f.size() != n || !c->f.allFinite()) return 1;  // recoverable: CVODE cuts the step
    Eigen::Map<VecX>(NV_DATA_S(ydot), n) = c->f;
    return 0;
  }
  static int jac(sunrealtype t, N_Vector yv, N_Vector, SUNMatrix Jm, void* data, N_Vector, N_Vector,
                 N_Vector) {
    auto* c = static_cast<Cvode*>(data);
    const int n = int(NV_LENGTH_S(yv));
    c->x = Eigen::Map<const VecX>(NV_DATA_S(yv), n);
    if (!c->system->jacobian(t, c->x, *c->u, c->J) || c->J.rows() != n || c->J.cols() != n)
      return -1;
    // SUNDIALS dense matrices are column-major, like Eigen's default.
    Eigen::Map<MatX>(SM_DATA_D(Jm), n, n) = c->J;
    return 0;
  }
};

namespace {
void check(int flag, const char* what) {
  if (flag < 0)
    throw Error(std::string("CVODE: ") + what + " failed (flag " + std::to_string(flag) + ")");
}
}  // namespace

CvodeStepper::CvodeStepper(const FirstOrderSystem& system, const VecX& x0, double t0,
                           CvodeOptions options)
    : system_(system), opt_(options), cv_(std::make_unique<Cvode>()), t_(t0) {
  const int n = system.size();
  if (n < 1) throw InvalidArgument("first-order system: size must be >= 1");
  if (x0.size() != n || !x0.allFinite())
    throw InvalidArgument("first-order system: the initial state needs " + std::to_string(n) +
                          " finite values");
  if (!std::isfinite(t0)) throw InvalidArgument("first-order system: t0 must be finite");
  x_ = x0;
  const int m = int(system.input_names().size());
  u_ = VecX::Zero(m);
  lower_ = VecX::Constant(m, -std::numeric_limits<double>::infinity());
  upper_ = VecX::Constant(m, std::numeric_limits<double>::infinity());
  Cvode& c = *cv_;
  c.system = &system_;
  c.u = &u_;
#if SUNDIALS_VERSION_MAJOR >= 7
  check(SUNContext_Create(SUN_COMM_NULL, &c.ctx), "SUNContext_Create");
#else
  check(SUNContext_Create(nullptr, &c.ctx), "SUNContext_Create");
#endif
  c.y = N_VNew_Serial(n, c.ctx);
  c.mem = CVodeCreate(opt_.stiff ? CV_BDF : CV_ADAMS, c.ctx);
  if (!c.y || !c.mem)
    throw Error("CVODE: could not allocate a solver of size " + std::to_string(n));
  Eigen::Map<VecX>(NV_DATA_S(c.y), n) = x_;
  check(CVodeInit(c.mem, &Cvode::rhs, t_, c.y), "CVodeInit");
  check(CVodeSetUserData(c.mem, &c), "CVodeSetUserData");
  check(CVodeSStolerances(c.mem, opt_.relative_tolerance, opt_.absolute_tolerance),
        "CVodeSStolerances");
  check(CVodeSetMaxNumSteps(c.mem, opt_.max_internal_steps), "CVodeSetMaxNumSteps");
  if (opt_.stiff) {
    c.A = SUNDenseMatrix(n, n, c.ctx);
    c.ls = SUNLinSol_Dense(c.y, c.A, c.ctx);
    if (!c.A || !c.ls) throw Error("CVODE: could not allocate the dense solver");
    check(CVodeSetLinearSolver(c.mem, c.ls, c.A), "CVodeSetLinearSolver");
    MatX probe;
    if (system_.jacobian(t_, x_, u_, probe))
      check(CVodeSetJacFn(c.mem, &Cvode::jac), "CVodeSetJacFn");
  }
  c.initialised = true;
}

CvodeStepper::~CvodeStepper() = default;

void CvodeStepper::set_input_limits(int channel, double lower, double upper) {
  if (channel < 0 || channel >= u_.size())
    throw InvalidArgument("input limits: channel " + std::to_string(channel) + " out of range");
  if (std::isnan(lower) || std::isnan(upper) || !(lower <= upper))
    throw InvalidArgument("input limits: need lower <= upper");
  lower_(channel) = lower;
  upper_(channel) = upper;
  set_input(channel, u_(channel));
}

void CvodeStepper::set_input(int channel, double value) {
  if (channel < 0 || channel >= u_.size()) return Stepper::set_input(channel, value);
  if (!std::isfinite(value))
    throw InvalidArgument("input '" + system_.input_names()[channel] + "' must be finite");
  const double v = std::clamp(value, lower_(channel), upper_(channel));
  u_(channel) = v;
  clamped_ = clamped_ || v != value;
}

double CvodeStepper::input(int channel) const {
  if (channel < 0 || channel >= u_.size()) return Stepper::input(channel);
  return u_(channel);
}

void CvodeStepper::set_state(const VecX& x) {
  if (x.size() != x_.size() || !x.allFinite())
    throw InvalidArgument("first-order system: the state needs " + std::to_string(x_.size()) +
                          " finite values");
  x_ = x;
}

StepReport CvodeStepper::step(double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) throw InvalidArgument("dt must be positive and finite");
  Cvode& c = *cv_;
  const int n = int(x_.size());
  Eigen::Map<VecX>(NV_DATA_S(c.y), n) = x_;
  check(CVodeReInit(c.mem, t_, c.y), "CVodeReInit");
  const double t1 = t_ + dt;
  check(CVodeSetStopTime(c.mem, t1), "CVodeSetStopTime");
  sunrealtype t_reached = t_;
  const int flag = CVode(c.mem, t1, c.y, &t_reached, CV_NORMAL);
  if (flag < 0)
    throw ConvergenceError("CVODE: the step from t = " + std::to_string(t_) + " s to " +
                           std::to_string(t1) + " s failed (flag " + std::to_string(flag) + ")");
  StepReport r;
  long nst = 0, nfe = 0, nli = 0;
  CVodeGetNumSteps(c.mem, &nst);
  CVodeGetNumRhsEvals(c.mem, &nfe);
  if (opt_.stiff) CVodeGetNumLinIters(c.mem, &nli);
  r.iterations = int(nst);
  r.linear_iterations = int(nli);
  x_ = Eigen::Map<const VecX>(NV_DATA_S(c.y), n);
  t_ = t1;  // exactly, not CVODE's t_reached (equal to round-off), so times add up as elsewhere
  saturated_steps_ += clamped_ ? 1 : 0;
  clamped_ = false;
  return r;
}

std::string CvodeStepper::fingerprint() const {
  FingerprintBuilder f;
  f.add(kind()).add(system_.fingerprint()).add(double(opt_.stiff)).add(opt_.relative_tolerance);
  f.add(opt_.absolute_tolerance);
  return f.hash();
}

std::unique_ptr<Snapshot> CvodeStepper::save() const {
  auto s = std::make_unique<CvodeSnapshot>();
  s->time = t_;
  s->x = x_;
  s->u = u_;
  s->fingerprint = fingerprint();
  return s;
}

void CvodeStepper::restore(const Snapshot& base) {
  const auto* s = dynamic_cast<const CvodeSnapshot*>(&base);
  if (!s || s->fingerprint != fingerprint())
    throw InvalidArgument("restore: the snapshot belongs to another system");
  t_ = s->time;
  x_ = s->x;
  u_ = s->u;
}

Checkpoint CvodeStepper::checkpoint() {
  Checkpoint c;
  c.set_string("kind", kind());
  c.set_string("fingerprint", fingerprint());
  c.set_scalar("time", t_);
  c.set_vector("x", x_);
  c.set_vector("u", u_);
  c.set_scalar("saturated_steps", double(saturated_steps_));
  return c;
}

void CvodeStepper::load_checkpoint(const Checkpoint& c) {
  c.check_identity(kind(), fingerprint());
  const double t = c.scalar("time");
  const VecX x = c.vector("x", int(x_.size()));
  const VecX u = c.vector("u", int(u_.size()));
  const double sat = c.scalar("saturated_steps");
  t_ = t;
  x_ = x;
  u_ = u;
  saturated_steps_ = long(sat);
}

}  // namespace dewing::time
