#include "dewing/rom/linear_system.h"

#include <algorithm>
#include <cmath>
#include <set>
#include <sstream>

#include <unsupported/Eigen/MatrixFunctions>

#include "dewing/common/error.h"
#include "dewing/common/fingerprint.h"

namespace dewing::rom {

namespace {
constexpr const char* kKind = "rom.LinearSystem";

class LinearSystemSnapshot : public time::Snapshot {
public:
  std::string fingerprint;
  double t;
  VecX x, u, requested, saturated;
};

void check_finite(const MatX& m, const char* name) {
  if (!m.allFinite())
    throw InvalidArgument(std::string("LinearSystem: ") + name + " holds NaN or inf");
}
}  // namespace

LinearSystem::LinearSystem(MatX A, MatX B, MatX C, MatX D, std::vector<std::string> input_names,
                           std::vector<std::string> output_names, std::vector<int> output_sizes,
                           VecX input_min, VecX input_max, double dt)
    : A_(std::move(A)),
      B_(std::move(B)),
      C_(std::move(C)),
      D_(std::move(D)),
      umin_(std::move(input_min)),
      umax_(std::move(input_max)),
      dt_(dt),
      input_names_(std::move(input_names)) {
  const Eigen::Index n = A_.rows(), m = B_.cols(), p = C_.rows();
  auto dims = [](const MatX& M) {
    return std::to_string(M.rows()) + " x " + std::to_string(M.cols());
  };
  if (A_.cols() != n) throw InvalidArgument("LinearSystem: A must be square, got " + dims(A_));
  if (B_.rows() != n)
    throw InvalidArgument("LinearSystem: B must have " + std::to_string(n) + " rows (A is " +
                          dims(A_) + "), got " + dims(B_));
  if (C_.cols() != n)
    throw InvalidArgument("LinearSystem: C must have " + std::to_string(n) + " columns (A is " +
                          dims(A_) + "), got " + dims(C_));
  if (D_.rows() != p || D_.cols() != m)
    throw InvalidArgument("LinearSystem: D must be " + std::to_string(p) + " x " +
                          std::to_string(m) + ", got " + dims(D_));
  check_finite(A_, "A");
  check_finite(B_, "B");
  check_finite(C_, "C");
  check_finite(D_, "D");
  if (!std::isfinite(dt_) || dt_ < 0)
    throw InvalidArgument("LinearSystem: dt must be 0 (continuous) or positive and finite, got " +
                          std::to_string(dt_));
  if (Eigen::Index(input_names_.size()) != m)
    throw InvalidArgument("LinearSystem: input_names must name the " + std::to_string(m) +
                          " columns of B, got " + std::to_string(input_names_.size()) + " names");
  if (umin_.size() != m || umax_.size() != m)
    throw InvalidArgument("LinearSystem: input_min and input_max must have " + std::to_string(m) +
                          " entries");
  for (Eigen::Index i = 0; i < m; ++i)
    if (std::isnan(umin_(i)) || std::isnan(umax_(i)) || umin_(i) > umax_(i))
      throw InvalidArgument("LinearSystem: input_min <= input_max is required for input '" +
                            input_names_[size_t(i)] + "'");
  if (std::set<std::string>(input_names_.begin(), input_names_.end()).size() != input_names_.size())
    throw InvalidArgument("LinearSystem: input_names are not distinct");
  if (output_names.size() != output_sizes.size())
    throw InvalidArgument("LinearSystem: output_names and output_sizes differ in length");
  long total = 0;
  std::set<std::string> seen{"state", "saturated"};
  for (size_t i = 0; i < output_names.size(); ++i) {
    if (output_sizes[i] < 1) throw InvalidArgument("LinearSystem: output_sizes must be >= 1");
    if (!seen.insert(output_names[i]).second)
      throw InvalidArgument("LinearSystem: output name '" + output_names[i] +
                            "' is repeated or reserved ('state' and 'saturated' are added)");
    fields_.push_back({output_names[i], output_sizes[i]});
    total += output_sizes[i];
  }
  if (total != p)
    throw InvalidArgument("LinearSystem: output_sizes sum to " + std::to_string(total) +
                          ", C has " + std::to_string(p) + " rows");
  fields_.push_back({"state", int(n)});
  fields_.push_back({"saturated", int(m)});

  // Two systems share a fingerprint only if their matrices, limits, names and dt are equal.
  FingerprintBuilder f;
  for (const MatX* M : {&A_, &B_, &C_, &D_})
    f.add(double(M->rows())).add(Eigen::Map<const VecX>(M->data(), M->size()));
  f.add(umin_).add(umax_).add(dt_);
  for (const auto& s : input_names_) f.add(s);
  for (const auto& o : fields_) f.add(o.name).add(double(o.size));
  std::ostringstream os;
  os << "n=" << n << ",m=" << m << ",p=" << p << (dt_ > 0 ? ",discrete" : ",continuous")
     << ",h=" << f.hash();
  fingerprint_ = os.str();

  x_ = VecX::Zero(n);
  x_next_ = VecX::Zero(n);
  // The inputs start at zero, clipped into their limits.
  requested_ = VecX::Zero(m);
  u_ = requested_.cwiseMax(umin_).cwiseMin(umax_);
  saturated_ = (u_.array() != requested_.array()).cast<double>();
}

void LinearSystem::set_state(const VecX& x) {
  if (x.size() != x_.size())
    throw InvalidArgument("LinearSystem: the state must have " + std::to_string(x_.size()) +
                          " entries, got " + std::to_string(x.size()));
  if (!x.allFinite()) throw InvalidArgument("LinearSystem: the state holds NaN or inf");
  x_ = x;
}

void LinearSystem::set_time(double t) {
  if (!std::isfinite(t)) throw InvalidArgument("LinearSystem: the time must be finite");
  t_ = t;
}

void LinearSystem::check_channel(int channel) const {
  if (channel < 0 || channel >= n_inputs())
    throw InvalidArgument("LinearSystem: no input channel " + std::to_string(channel) +
                          " (it has " + std::to_string(n_inputs()) + ")");
}

void LinearSystem::set_input(int channel, double value) {
  check_channel(channel);
  if (!std::isfinite(value))
    throw InvalidArgument("LinearSystem: input '" + input_names_[size_t(channel)] +
                          "' set to a non-finite value");
  requested_(channel) = value;
  const double applied = std::min(std::max(value, umin_(channel)), umax_(channel));
  u_(channel) = applied;
  saturated_(channel) = applied != value ? 1.0 : 0.0;
}

double LinearSystem::input(int channel) const {
  check_channel(channel);
  return u_(channel);
}

bool LinearSystem::saturated(int channel) const {
  check_channel(channel);
  return saturated_(channel) != 0.0;
}

void LinearSystem::outputs(VecX& y) const {
  const Eigen::Index p = C_.rows(), n = A_.rows(), m = B_.cols();
  y.resize(p + n + m);
  y.head(p).noalias() = C_ * x_;
  y.head(p).noalias() += D_ * u_;
  y.segment(p, n) = x_;
  y.tail(m) = saturated_;
}

void LinearSystem::check_dt(double dt) const {
  if (!(dt > 0) || !std::isfinite(dt))
    throw InvalidArgument("LinearSystem: dt must be positive and finite, got " +
                          std::to_string(dt));
  // A discrete system has one sample time; the run loop's dt is the same double, so the
  // relative tolerance only absorbs a caller's round-off.
  if (dt_ > 0 && std::abs(dt - dt_) > 1e-12 * dt_)
    throw InvalidArgument("LinearSystem: a discrete system of sample time " + std::to_string(dt_) +
                          " s cannot take a step of " + std::to_string(dt) + " s");
}

bool LinearSystem::cache_valid(double dt) const {
  return dt == cached_dt_ && (!dynamics_depend_on_inputs() || u_ == cached_u_);
}

std::pair<MatX, MatX> LinearSystem::transition(double dt) const {
  check_dt(dt);
  if (dt_ > 0) return {dynamics(), B_};
  if (cache_valid(dt)) return cached_;
  // Zero-order hold: exp([A B; 0 0] dt) = [Ad Bd; 0 I].
  const Eigen::Index n = A_.rows(), m = B_.cols();
  MatX aug = MatX::Zero(n + m, n + m);
  aug.topLeftCorner(n, n) = dynamics() * dt;
  aug.topRightCorner(n, m) = B_ * dt;
  const MatX e = aug.exp();
  return {e.topLeftCorner(n, n), e.topRightCorner(n, m)};
}

const std::pair<MatX, MatX>& LinearSystem::cached_transition(double dt) {
  if (!cache_valid(dt)) {
    cached_ = transition(dt);
    cached_dt_ = dt;
    cached_u_ = u_;
  }
  return cached_;
}

time::StepReport LinearSystem::step(double dt) {
  check_dt(dt);
  if (dt_ > 0 && !dynamics_depend_on_inputs()) {
    x_next_.noalias() = A_ * x_;
    x_next_.noalias() += B_ * u_;
  } else {
    const auto& T = dt_ > 0 ? (cached_ = {dynamics(), B_}) : cached_transition(dt);
    x_next_.noalias() = T.first * x_;
    x_next_.noalias() += T.second * u_;
  }
  x_.swap(x_next_);
  t_ += dt;
  return {};
}

std::unique_ptr<time::Snapshot> LinearSystem::save() const {
  auto s = std::make_unique<LinearSystemSnapshot>();
  s->fingerprint = fingerprint_;
  s->t = t_;
  s->x = x_;
  s->u = u_;
  s->requested = requested_;
  s->saturated = saturated_;
  return s;
}

void LinearSystem::restore(const time::Snapshot& snapshot) {
  const auto* s = dynamic_cast<const LinearSystemSnapshot*>(&snapshot);
  if (!s) throw InvalidArgument("LinearSystem: the snapshot belongs to another kind of model");
  if (s->fingerprint != fingerprint_)
    throw InvalidArgument("LinearSystem: the snapshot belongs to another system (fingerprint " +
                          s->fingerprint + ", this one's " + fingerprint_ + ")");
  t_ = s->t;
  x_ = s->x;
  u_ = s->u;
  requested_ = s->requested;
  saturated_ = s->saturated;
}

time::Checkpoint LinearSystem::checkpoint() {
  time::Checkpoint c;
  c.set_string("kind", kKind);
  c.set_string("fingerprint", fingerprint_);
  c.set_scalar("time", t_);
  c.set_vector("state", x_);
  c.set_vector("requested_inputs", requested_);
  cached_dt_ = -1;  // the resumed run recomputes the same maps; so does this one
  return c;
}

void LinearSystem::load_checkpoint(const time::Checkpoint& c) {
  c.check_identity(kKind, fingerprint_);
  const double t = c.scalar("time");
  const VecX x = c.vector("state", n_states());
  const VecX r = c.vector("requested_inputs", n_inputs());
  t_ = t;
  x_ = x;
  for (int i = 0; i < n_inputs(); ++i) set_input(i, r(i));
}

// -- BilinearSystem ---------------------------------------------------------------------------
BilinearSystem::BilinearSystem(MatX A, MatX B, MatX C, MatX D, std::vector<std::string> input_names,
                               std::vector<std::string> output_names, std::vector<int> output_sizes,
                               VecX input_min, VecX input_max, double dt, std::vector<MatX> N)
    : LinearSystem(std::move(A), std::move(B), std::move(C), std::move(D), std::move(input_names),
                   std::move(output_names), std::move(output_sizes), std::move(input_min),
                   std::move(input_max), dt),
      N_(std::move(N)) {
  if (int(N_.size()) != n_inputs())
    throw InvalidArgument("BilinearSystem: N must hold one matrix per input (" +
                          std::to_string(n_inputs()) + "), got " + std::to_string(N_.size()));
  FingerprintBuilder f;
  for (const MatX& Nj : N_) {
    if (Nj.rows() != n_states() || Nj.cols() != n_states())
      throw InvalidArgument("BilinearSystem: each N must be " + std::to_string(n_states()) + " x " +
                            std::to_string(n_states()));
    if (!Nj.allFinite()) throw InvalidArgument("BilinearSystem: N holds NaN or inf");
    f.add(Eigen::Map<const VecX>(Nj.data(), Nj.size()));
  }
  fingerprint_ += ",bilinear=" + f.hash();
}

MatX BilinearSystem::dynamics() const {
  MatX a = A();
  for (int j = 0; j < n_inputs(); ++j) a += applied_inputs()(j) * N_[size_t(j)];
  return a;
}

// -- LinearDynamics ---------------------------------------------------------------------------
LinearDynamics::LinearDynamics(const LinearSystem& s)
    : A_(s.A()),
      B_(s.B()),
      C_(s.C()),
      D_(s.D()),
      input_names_(s.input_names()),
      fingerprint_("rom.LinearDynamics/" + s.fingerprint()) {
  if (s.is_discrete())
    throw InvalidArgument(
        "LinearDynamics: the system is discrete; CVODE integrates continuous ones");
  if (const auto* b = dynamic_cast<const BilinearSystem*>(&s)) N_ = b->N();
  for (const auto& f : s.output_fields())
    if (f.name != "saturated") fields_.push_back(f);
}

void LinearDynamics::rhs(double, const VecX& x, const VecX& u, VecX& f) const {
  f.noalias() = A_ * x;
  f.noalias() += B_ * u;
  for (size_t j = 0; j < N_.size(); ++j) f.noalias() += u(Eigen::Index(j)) * (N_[j] * x);
}

bool LinearDynamics::jacobian(double, const VecX&, const VecX& u, MatX& J) const {
  J = A_;
  for (size_t j = 0; j < N_.size(); ++j) J += u(Eigen::Index(j)) * N_[j];
  return true;
}

void LinearDynamics::outputs(double, const VecX& x, const VecX& u, VecX& y) const {
  const Eigen::Index p = C_.rows(), n = A_.rows();
  y.resize(p + n);
  y.head(p).noalias() = C_ * x;
  y.head(p).noalias() += D_ * u;
  y.tail(n) = x;
}

}  // namespace dewing::rom
