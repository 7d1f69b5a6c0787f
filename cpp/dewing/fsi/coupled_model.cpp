#include "dewing/fsi/coupled_model.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include <Eigen/QR>

#include "dewing/common/error.h"
#include "dewing/common/fingerprint.h"

namespace dewing::fsi {

CoupledModel::CoupledModel(const fe::StructuralModel& model, fe::TimeStepper& structure,
                           fv::FlowModel& flow_model, fv::FlowSolver& flow,
                           std::vector<CouplingSide> sides, std::vector<int> fixed_groups,
                           CouplingOptions options)
    : model_(model),
      structure_(structure),
      flow_model_(flow_model),
      flow_(flow),
      sides_(std::move(sides)),
      opt_(options),
      aitken_omega_(options.relaxation) {
  if (sides_.empty()) throw InvalidArgument("coupled model: no wetted side");
  if (!(opt_.tolerance > 0) || opt_.max_sub_iterations < 1 || !(opt_.relaxation > 0) ||
      opt_.relaxation > 1 || opt_.reuse_steps < 0)
    throw InvalidArgument("coupled model: bad coupling options");
  const fv::Mesh& mesh = flow_model_.mesh();
  x0_ = mesh.nodes();
  const auto& p = model_.params();
  const int n = p.n_chord;
  const double h = p.chord / n;
  thickness_ = p.thickness;
  std::vector<std::array<int, 2>> moving;
  for (const auto& side : sides_) {
    const int ng = int(mesh.group_names().size());
    if (side.fluid_group < 0 || side.fluid_group >= ng ||
        flow_model_.boundary(side.fluid_group).kind != fv::BoundaryKind::Wall)
      throw InvalidArgument("coupled model: a wetted side must be a wall group of the fluid mesh");
    if (side.structural_face != 0 && side.structural_face != 1)
      throw InvalidArgument("coupled model: structural_face is 0 (lower) or 1 (upper)");
    std::vector<int> nodes;
    std::vector<std::array<int, 2>> faces;
    auto local = [&](int id) {
      auto it = std::find(nodes.begin(), nodes.end(), id);
      if (it != nodes.end()) return int(it - nodes.begin());
      nodes.push_back(id);
      return int(nodes.size()) - 1;
    };
    for (int f : mesh.group_faces(side.fluid_group)) {
      const fv::Face& fc = mesh.faces()[f];
      faces.push_back({local(fc.n0), local(fc.n1)});
      moving.push_back({fc.n0, fc.n1});
    }
    VecX x(long(nodes.size()));
    for (size_t k = 0; k < nodes.size(); ++k) x(long(k)) = x0_(nodes[k], 0);
    maps_.emplace_back(n, h, x, faces);
    side_nodes_.push_back(nodes);
    flow_.set_wall_follows_mesh(side.fluid_group, true);
  }
  std::vector<int> fixed;
  for (int g : fixed_groups) {
    if (g < 0 || g >= int(mesh.group_names().size()))
      throw InvalidArgument("coupled model: a fixed group index is out of range");
    for (int f : mesh.group_faces(g)) {
      fixed.push_back(mesh.faces()[f].n0);
      fixed.push_back(mesh.faces()[f].n1);
    }
  }
  motion_ = std::make_unique<MeshMotion>(x0_, moving, fixed);
  d_ = structural_interface();
  d_prev_ = d_;
}

VecX CoupledModel::structural_interface() const {
  const VecX u = structure_.displacement();
  const VecX& X = model_.reference_coordinates();
  const int ns = model_.n_elements() + 1;
  VecX d(long(sides_.size()) * 2 * ns);
  for (size_t s = 0; s < sides_.size(); ++s)
    for (int i = 0; i < ns; ++i)
      for (int c = 0; c < 2; ++c) {
        const int dof = 2 * (2 * i + sides_[s].structural_face) + c;
        d(long(s) * 2 * ns + 2 * i + c) = X(dof) + u(dof);
      }
  return d;
}

Eigen::MatrixX2d CoupledModel::fluid_nodes(const VecX& d) const {
  const int ns = model_.n_elements() + 1;
  Eigen::MatrixX2d wall = Eigen::MatrixX2d::Zero(x0_.rows(), 2);
  for (size_t s = 0; s < sides_.size(); ++s) {
    Eigen::MatrixX2d st(ns, 2);
    for (int i = 0; i < ns; ++i) st.row(i) = d.segment<2>(long(s) * 2 * ns + 2 * i).transpose();
    const Eigen::MatrixX2d pos = maps_[s].interpolate(st);
    for (size_t k = 0; k < side_nodes_[s].size(); ++k)
      wall.row(side_nodes_[s][k]) = pos.row(long(k)) - x0_.row(side_nodes_[s][k]);
  }
  return motion_->displaced(wall);
}

VecX CoupledModel::nodal_forces() const {
  const int ns = model_.n_elements() + 1;
  VecX out = VecX::Zero(model_.n_dofs());
  const fv::Mesh& mesh = flow_model_.mesh();
  for (size_t s = 0; s < sides_.size(); ++s) {
    VecX p;
    Eigen::MatrixX2d t;
    flow_model_.wall_distribution(flow_.state(), sides_[s].fluid_group, 0.0, p, t);
    const auto& fs = mesh.group_faces(sides_[s].fluid_group);
    Eigen::MatrixX2d F(long(fs.size()), 2);
    for (size_t k = 0; k < fs.size(); ++k) {
      const fv::Face& f = mesh.faces()[fs[k]];
      // On the body: the pressure along the fluid face's normal (into the body), the traction.
      F.row(long(k)) = (p(long(k)) * f.normal + t.row(long(k)).transpose()).transpose() * f.area;
    }
    Eigen::MatrixX2d nodes(long(side_nodes_[s].size()), 2);
    for (size_t k = 0; k < side_nodes_[s].size(); ++k)
      nodes.row(long(k)) = mesh.nodes().row(side_nodes_[s][k]);
    Eigen::MatrixX2d st(ns, 2);
    for (int i = 0; i < ns; ++i) st.row(i) = d_.segment<2>(long(s) * 2 * ns + 2 * i).transpose();
    const Eigen::MatrixX2d Fs = maps_[s].distribute(F, nodes, st);
    for (int i = 0; i < ns; ++i)
      for (int c = 0; c < 2; ++c) out(2 * (2 * i + sides_[s].structural_face) + c) += Fs(i, c);
  }
  return out;
}

void CoupledModel::place_mesh() {
  d_ = structural_interface();
  d_prev_ = d_;
  flow_model_.set_nodes(fluid_nodes(d_));
}

time::StepReport CoupledModel::step(double dt) {
  if (!(dt > 0) || !std::isfinite(dt)) throw InvalidArgument("dt must be positive and finite");
  // The structure's sub-step floor lives for this step only, whatever its outcome.
  struct SubstepFloor {
    fe::TimeStepper& s;
    ~SubstepFloor() { s.set_min_substeps(1); }
  } floor_guard{structure_};
  structure_.set_min_substeps(1);
  const auto s0 = structure_.save();
  const auto f0 = flow_.save();
  const VecX d0 = d_;
  VecX d = opt_.warm_start ? VecX(d_ + (d_ - d_prev_)) : d_;
  history_.clear();
  std::vector<VecX> rs, outs;  // this step's residuals and structural outputs
  time::StepReport rep;
  bool converged = false;
  VecX out, r;
  double omega = aitken_omega_;
  // The last interface both solvers accepted in this step (the step's start until one has).
  VecX d_good = d0;
  int backtracks = 0;
  try {
    for (int k = 0; k < opt_.max_sub_iterations; ++k) {
      if (k > 0) {
        flow_.restore(*f0);
        structure_.restore(*s0);
      }
      try {
        flow_.set_next_nodes(fluid_nodes(d));
        const time::StepReport fr = flow_.step(dt);
        rep.linear_iterations += fr.linear_iterations;
        rep.factorizations += fr.factorizations;
        d_ = d;  // the interface the flow saw: the loads are distributed over it
        fe::Actuation a = structure_.target();
        a.loads.nodal = nodal_forces();
        structure_.set_actuation(a);
        const time::StepReport sr = structure_.step(dt);
        rep.iterations += fr.iterations + sr.iterations;
        // Once the structure has needed sub-steps, every later sub-iteration of this step takes
        // as many: the interface map must be one function for the quasi-Newton to converge.
        if (sr.substeps > structure_.min_substeps()) structure_.set_min_substeps(sr.substeps);
        rep.substeps = std::max(rep.substeps, sr.substeps);
      } catch (const Error&) {
        // A guess one of the solvers cannot take (an inverted fluid cell or structural element,
        // a flow step that does not converge): back off halfway to the last interface they
        // took, and forget the secant pairs of earlier steps (they predicted it). Beyond
        // max_backtracks in a step, the step fails and changes nothing.
        if (++backtracks > opt_.max_backtracks) throw;
        past_.clear();
        rs.clear();
        outs.clear();
        history_.push_back(std::numeric_limits<double>::infinity());
        d = d_good + 0.5 * (d - d_good);
        continue;
      }
      d_good = d;
      out = structural_interface();
      r = out - d;
      const double res = r.lpNorm<Eigen::Infinity>() / thickness_;
      history_.push_back(res);
      rs.push_back(r);
      outs.push_back(out);
      if (res <= opt_.tolerance) {
        converged = true;
        sub_iterations_ = k + 1;
        residual_ = res;
        break;
      }
      // The next interface.
      if (opt_.method == CouplingMethod::FixedPoint) {
        d = d + opt_.relaxation * r;
      } else if (opt_.method == CouplingMethod::Aitken) {
        if (rs.size() >= 2) {
          const VecX& r_prev = rs[rs.size() - 2];
          const VecX dr = r - r_prev;
          const double den = dr.squaredNorm();
          if (den > 0) omega = -omega * r_prev.dot(dr) / den;
          omega = std::clamp(omega, -2.0, 2.0);
        } else {
          omega = opt_.relaxation;
        }
        d = d + omega * r;
      } else {  // IQN-ILS: x^{k+1} = xt^k + W c, c = argmin |V c + r^k|
        const int cols_now = int(rs.size()) - 1;
        int cols = cols_now;
        for (const auto& p : past_) cols += int(p.first.cols());
        if (cols == 0) {
          d = d + opt_.relaxation * r;
        } else {
          MatX V(r.size(), cols), W(r.size(), cols);
          int c = 0;
          for (int j = cols_now; j >= 1; --j, ++c) {  // newest first
            V.col(c) = rs[j] - rs[j - 1];
            W.col(c) = outs[j] - outs[j - 1];
          }
          for (const auto& p : past_) {
            V.middleCols(c, p.first.cols()) = p.first;
            W.middleCols(c, p.second.cols()) = p.second;
            c += int(p.first.cols());
          }
          // Dependent secant columns (old steps, or noise once the residual reaches the
          // solvers' own tolerances) are dropped by the rank-revealing decomposition; its
          // threshold is set before it is computed (it decides the rank there).
          Eigen::CompleteOrthogonalDecomposition<MatX> cod;
          cod.setThreshold(1e-10);
          cod.compute(V);
          d = out + W * cod.solve(-r);
        }
      }
    }
  } catch (...) {
    flow_.restore(*f0);
    structure_.restore(*s0);
    d_ = d0;
    throw;
  }
  if (!converged) {
    flow_.restore(*f0);
    structure_.restore(*s0);
    d_ = d0;
    std::ostringstream os;
    os << "coupled model: the interface did not converge at t = " << time() + dt << " s in "
       << opt_.max_sub_iterations << " sub-iterations (residual " << history_.back()
       << " thicknesses, tolerance " << opt_.tolerance << "); try a smaller dt or IQN-ILS";
    throw ConvergenceError(os.str());
  }
  if (opt_.method == CouplingMethod::IqnIls && opt_.reuse_steps > 0 && rs.size() >= 2) {
    const int m = int(rs.size()) - 1;
    MatX V(rs[0].size(), m), W(rs[0].size(), m);
    for (int j = m, c = 0; j >= 1; --j, ++c) {
      V.col(c) = rs[j] - rs[j - 1];
      W.col(c) = outs[j] - outs[j - 1];
    }
    past_.emplace_front(std::move(V), std::move(W));
    while (int(past_.size()) > opt_.reuse_steps) past_.pop_back();
  }
  if (opt_.method == CouplingMethod::Aitken) aitken_omega_ = std::clamp(omega, 0.05, 1.0);
  d_prev_ = d0;
  d_ = out;
  rep.residual_norm = residual_;
  rep.history = history_;
  rep.converged = true;
  return rep;
}

std::unique_ptr<time::Snapshot> CoupledModel::save() const {
  auto s = std::make_unique<CoupledSnapshot>();
  s->structure = structure_.save();
  s->flow = flow_.save();
  s->interface = d_;
  s->interface_prev = d_prev_;
  s->residual = residual_;
  s->sub_iterations = sub_iterations_;
  s->secants = past_;
  s->aitken_omega = aitken_omega_;
  return s;
}

void CoupledModel::restore(const time::Snapshot& base) {
  const auto* s = dynamic_cast<const CoupledSnapshot*>(&base);
  if (!s) throw InvalidArgument("restore: the snapshot is not a coupled model's");
  if (s->interface.size() != d_.size())
    throw InvalidArgument("restore: the snapshot belongs to another coupled model");
  structure_.restore(*s->structure);
  flow_.restore(*s->flow);
  d_ = s->interface;
  d_prev_ = s->interface_prev;
  residual_ = s->residual;
  sub_iterations_ = s->sub_iterations;
  past_ = s->secants;
  aitken_omega_ = s->aitken_omega;
}

std::string CoupledModel::fingerprint() const {
  FingerprintBuilder f;
  f.add(kind()).add(structure_.fingerprint()).add(flow_.fingerprint());
  f.add(double(int(opt_.method)))
      .add(opt_.tolerance)
      .add(opt_.relaxation)
      .add(double(opt_.reuse_steps));
  for (const auto& s : sides_) f.add(double(s.fluid_group)).add(double(s.structural_face));
  return f.hash();
}

time::Checkpoint CoupledModel::checkpoint() {
  // The secant pairs are not written: dropped here too, like the factorisations.
  past_.clear();
  aitken_omega_ = opt_.relaxation;
  time::Checkpoint c;
  c.set_string("kind", kind());
  c.set_string("fingerprint", fingerprint());
  c.merge(structure_.checkpoint(), "structure/");
  c.merge(flow_.checkpoint(), "flow/");
  c.set_vector("interface", d_);
  c.set_vector("interface_prev", d_prev_);
  return c;
}

void CoupledModel::load_checkpoint(const time::Checkpoint& c) {
  c.check_identity(kind(), fingerprint());
  const VecX d = c.vector("interface", int(d_.size()));
  const VecX dp = c.vector("interface_prev", int(d_.size()));
  const auto s0 = structure_.save();
  structure_.load_checkpoint(c.extract("structure/"));
  try {
    flow_.load_checkpoint(c.extract("flow/"));
  } catch (...) {
    structure_.restore(*s0);
    throw;
  }
  d_ = d;
  d_prev_ = dp;
  past_.clear();
  aitken_omega_ = opt_.relaxation;
}

void CoupledModel::set_input(int channel, double value) {
  if (channel == 0) return structure_.set_input(0, value);
  if (channel == 1) return flow_.set_input(0, value);
  if (channel == 2) return flow_.set_input(1, value);
  Stepper::set_input(channel, value);
}

double CoupledModel::input(int channel) const {
  if (channel == 0) return structure_.input(0);
  if (channel == 1) return flow_.input(0);
  if (channel == 2) return flow_.input(1);
  return Stepper::input(channel);
}

std::vector<time::OutputField> CoupledModel::output_fields() const {
  std::vector<time::OutputField> f = flow_.output_fields();
  for (const auto& s : structure_.output_fields()) f.push_back(s);
  f.push_back({"sub_iterations", 1});
  f.push_back({"interface_residual", 1});
  const int ns = model_.n_elements() + 1;
  f.push_back({"pressure_upper", ns});
  f.push_back({"pressure_lower", ns});
  f.push_back({"pressure_jump", ns});
  f.push_back({"station_force", ns});
  return f;
}

VecX CoupledModel::station_pressures(int face) const {
  // The wetted faces' gauge pressures (Pa, against the flow's reference pressure) on the sides
  // of this structural face, interpolated linearly in x from the face centres to the face's
  // stations (their current x), the end values held beyond the outermost centres.
  const int ns = model_.n_elements() + 1;
  std::vector<std::pair<double, double>> xp;
  for (size_t k = 0; k < sides_.size(); ++k) {
    if (sides_[k].structural_face != face) continue;
    VecX p;
    Eigen::MatrixX2d t;
    flow_model_.wall_distribution(flow_.state(), sides_[k].fluid_group, 0.0, p, t);
    const auto& fs = flow_model_.mesh().group_faces(sides_[k].fluid_group);
    for (size_t j = 0; j < fs.size(); ++j)
      xp.emplace_back(flow_model_.mesh().faces()[fs[j]].centre(0), p(long(j)));
  }
  VecX out = VecX::Zero(ns);
  if (xp.empty()) return out;
  std::sort(xp.begin(), xp.end());
  for (size_t k = 0; k < sides_.size(); ++k) {
    if (sides_[k].structural_face != face) continue;
    for (int i = 0; i < ns; ++i) {
      const double x = d_(2 * (long(k) * ns + i));
      const auto it = std::lower_bound(xp.begin(), xp.end(), std::make_pair(x, -1e300));
      if (it == xp.begin())
        out(i) = xp.front().second;
      else if (it == xp.end())
        out(i) = xp.back().second;
      else {
        const auto& a = *(it - 1);
        const auto& b = *it;
        const double w = b.first > a.first ? (x - a.first) / (b.first - a.first) : 0.0;
        out(i) = a.second + w * (b.second - a.second);
      }
    }
    break;
  }
  return out;
}

void CoupledModel::outputs(VecX& y) const {
  VecX a, b;
  flow_.outputs(a);
  structure_.outputs(b);
  const VecX pu = station_pressures(1), pl = station_pressures(0);
  // The fluid's vertical load at each station (both faces' nodes), N per metre of span: the
  // consistent load F dp of the pressure jump, the ROMs' pressure data (docs/rom.md).
  const VecX f = nodal_forces();
  VecX fy(pu.size());
  for (Eigen::Index i = 0; i < fy.size(); ++i) fy(i) = f(4 * i + 1) + f(4 * i + 3);
  y.resize(a.size() + b.size() + 2 + 4 * pu.size());
  y << a, b, double(sub_iterations_), residual_, pu, pl, pl - pu, fy;
}

}  // namespace dewing::fsi
