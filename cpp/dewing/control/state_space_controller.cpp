#include "dewing/control/state_space_controller.h"

#include <cmath>
#include <cstdio>
#include <cstring>

#include "dewing/common/error.h"
#include "dewing/common/fingerprint.h"

namespace dewing::control {
namespace {
void check_shape(const MatX& m, Eigen::Index rows, Eigen::Index cols, const char* name) {
  if (m.rows() != rows || m.cols() != cols)
    throw InvalidArgument(std::string("controller law: ") + name + " has shape (" +
                          std::to_string(m.rows()) + ", " + std::to_string(m.cols()) +
                          "), expected (" + std::to_string(rows) + ", " + std::to_string(cols) +
                          ")");
  if (!m.allFinite())
    throw InvalidArgument(std::string("controller law: ") + name + " contains NaN or inf");
}

}  // namespace

StateSpaceController::StateSpaceController(StateSpaceLaw law, int n_measurements,
                                           std::vector<time::Signal> references)
    : law_(std::move(law)), n_measurements_(n_measurements), references_(std::move(references)) {
  const Eigen::Index n = law_.A.rows(), p = law_.C.rows();
  const Eigen::Index m = Eigen::Index(n_measurements_) + Eigen::Index(references_.size());
  if (n_measurements_ < 0) throw InvalidArgument("controller law: n_measurements must be >= 0");
  if (p < 1) throw InvalidArgument("controller law: C must have at least one row (one command)");
  check_shape(law_.A, n, n, "A");
  check_shape(law_.B, n, m, "B");
  check_shape(law_.C, p, n, "C");
  check_shape(law_.D, p, m, "D");
  check_shape(law_.B_aw, n, p, "B_aw");
  check_shape(law_.w_op, m, 1, "w_op");
  check_shape(law_.u_op, p, 1, "u_op");
  check_shape(law_.x0, n, 1, "x0");
  if (law_.u_min.size() != p || law_.u_max.size() != p)
    throw InvalidArgument("controller law: u_min and u_max need one value per command");
  for (Eigen::Index i = 0; i < p; ++i)
    if (std::isnan(law_.u_min(i)) || std::isnan(law_.u_max(i)) || law_.u_min(i) > law_.u_max(i))
      throw InvalidArgument("controller law: command " + std::to_string(i) +
                            " has u_min > u_max or NaN");
  if (law_.square_root_commands && (law_.u_min.array() < 0).any())
    throw InvalidArgument("controller law: square_root_commands needs u_min >= 0");
  if (!(law_.sample_time >= 0) || !std::isfinite(law_.sample_time))
    throw InvalidArgument("controller law: sample_time must be >= 0 and finite");
  reset();
}

void StateSpaceController::reset() {
  x_ = law_.x0;
  w_ = VecX::Zero(law_.B.cols());
  v_ = law_.u_op;
  updates_ = saturated_updates_ = 0;
  last_time_ = 0.0;
}

void StateSpaceController::update(double t, const VecX& y, VecX& u) {
  if (y.size() != n_measurements_)
    throw InvalidArgument("controller: " + std::to_string(y.size()) +
                          " measurements given, it takes " + std::to_string(n_measurements_));
  const double h = law_.sample_time;
  // The law is exact only at its design rate; round-off in the run loop's time is far below
  // 1e-6 h.
  if (h > 0 && updates_ > 0 && std::abs((t - last_time_) - h) > 1e-6 * h) {
    char msg[200];
    std::snprintf(msg, sizeof msg,
                  "controller: updated %.9g s after its last update, it was discretised with "
                  "sample time %.9g s (run it with dt equal to its sample time)",
                  t - last_time_, h);
    throw InvalidArgument(msg);
  }
  const Eigen::Index nm = n_measurements_;
  w_.head(nm) = y;
  for (size_t i = 0; i < references_.size(); ++i) w_(nm + Eigen::Index(i)) = references_[i](t);
  w_ -= law_.w_op;
  v_.noalias() = law_.C * x_;
  v_.noalias() += law_.D * w_;
  v_ += law_.u_op;
  u = v_.cwiseMax(law_.u_min).cwiseMin(law_.u_max);
  if ((u.array() != v_.array()).any()) ++saturated_updates_;
  VecX x_next = law_.A * x_;
  x_next.noalias() += law_.B * w_;
  x_next.noalias() += law_.B_aw * (u - v_);
  x_ = std::move(x_next);
  ++updates_;
  last_time_ = t;
  if (law_.square_root_commands) u = u.cwiseSqrt();
}

std::string StateSpaceController::fingerprint() const {
  FingerprintBuilder f;
  for (const MatX* m : {&law_.A, &law_.B, &law_.C, &law_.D, &law_.B_aw})
    f.add(double(m->rows())).add(VecX(Eigen::Map<const VecX>(m->data(), m->size())));
  for (const VecX* v : {&law_.w_op, &law_.u_op, &law_.u_min, &law_.u_max, &law_.x0}) f.add(*v);
  f.add(law_.sample_time).add(double(n_measurements_)).add(law_.square_root_commands ? 1.0 : 0.0);
  char s[160];
  std::snprintf(s, sizeof s, "n=%d measurements=%d references=%d commands=%d h=%.17g law=%s",
                n_states(), n_measurements_, n_references(), n_commands(), law_.sample_time,
                f.hash().c_str());
  return s;
}

void StateSpaceController::save_state(time::Checkpoint& c) const {
  c.set_string("kind", "StateSpaceController");
  c.set_string("fingerprint", fingerprint());
  c.set_vector("x", x_);
  c.set_vector("w", w_);
  c.set_vector("v", v_);
  c.set_scalar("updates", double(updates_));
  c.set_scalar("saturated_updates", double(saturated_updates_));
  c.set_scalar("last_time", last_time_);
}

void StateSpaceController::load_state(const time::Checkpoint& c) {
  c.check_identity("StateSpaceController", fingerprint());
  // Read everything before changing anything.
  VecX x = c.vector("x", n_states());
  VecX w = c.vector("w", int(law_.B.cols()));
  VecX v = c.vector("v", n_commands());
  const double updates = c.scalar("updates"), saturated = c.scalar("saturated_updates");
  const double last = c.scalar("last_time");
  x_ = std::move(x);
  w_ = std::move(w);
  v_ = std::move(v);
  updates_ = long(updates);
  saturated_updates_ = long(saturated);
  last_time_ = last;
}

}  // namespace dewing::control
