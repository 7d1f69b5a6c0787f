#include "dewing/fe/structural_model.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "dewing/common/error.h"
#include "dewing/common/fingerprint.h"

namespace dewing::fe {

namespace {

void check_load(const SurfaceLoads::FaceValues& v, int n, const char* name) {
  if (v.size() == 0) return;
  if (v.rows() != n)
    throw InvalidArgument(std::string("loads: ") + name +
                          " must have n_chord = " + std::to_string(n) +
                          " rows (one per element face), got " + std::to_string(v.rows()));
  if (!v.allFinite()) throw InvalidArgument(std::string("loads: ") + name + " contains NaN or inf");
}

// Values at the two ends of the face of element e (zero when the load is absent).
Eigen::Vector2d face_values(const SurfaceLoads::FaceValues& v, int e) {
  if (v.size() == 0) return Eigen::Vector2d::Zero();
  return v.row(e).transpose();
}

SurfaceLoads::FaceValues blend_load(const SurfaceLoads::FaceValues& a,
                                    const SurfaceLoads::FaceValues& b, double s) {
  if (a.size() == 0 && b.size() == 0) return {};
  if (a.size() == 0) return s * b;
  if (b.size() == 0) return (1.0 - s) * a;
  if (a.rows() != b.rows()) throw InvalidArgument("loads: the two load arrays differ in size");
  return (1.0 - s) * a + s * b;
}
}  // namespace

SurfaceLoads::FaceValues SurfaceLoads::from_stations(const VecX& v) {
  if (v.size() < 2) throw InvalidArgument("loads: station values need at least 2 entries");
  FaceValues f(v.size() - 1, 2);
  f.col(0) = v.head(v.size() - 1);
  f.col(1) = v.tail(v.size() - 1);
  return f;
}

SurfaceLoads::FaceValues SurfaceLoads::from_elements(const VecX& v) {
  FaceValues f(v.size(), 2);
  f.col(0) = v;
  f.col(1) = v;
  return f;
}

Actuation blend_actuation(const Actuation& a, const Actuation& b, double s) {
  Actuation m;
  m.loads.upper_pressure = blend_load(a.loads.upper_pressure, b.loads.upper_pressure, s);
  m.loads.lower_pressure = blend_load(a.loads.lower_pressure, b.loads.lower_pressure, s);
  m.loads.upper_shear = blend_load(a.loads.upper_shear, b.loads.upper_shear, s);
  m.loads.lower_shear = blend_load(a.loads.lower_shear, b.loads.lower_shear, s);
  if (a.loads.nodal.size() || b.loads.nodal.size()) {
    const Eigen::Index n = std::max(a.loads.nodal.size(), b.loads.nodal.size());
    const VecX na = a.loads.nodal.size() ? a.loads.nodal : VecX::Zero(n);
    const VecX nb = b.loads.nodal.size() ? b.loads.nodal : VecX::Zero(n);
    m.loads.nodal = (1.0 - s) * na + s * nb;
  }
  const double v2 = (1.0 - s) * a.voltage * a.voltage + s * b.voltage * b.voltage;
  m.voltage = std::sqrt(std::max(v2, 0.0));
  m.prestretch_fraction = (1.0 - s) * a.prestretch_fraction + s * b.prestretch_fraction;
  m.bulk_fraction = (1.0 - s) * a.bulk_fraction + s * b.bulk_fraction;
  return m;
}

void MembraneParams::validate() const {
  auto positive = [](double v, const char* name) {
    if (!(v > 0.0) || !std::isfinite(v))
      throw InvalidArgument(std::string(name) + " must be positive and finite, got " +
                            std::to_string(v));
  };
  positive(chord, "chord");
  positive(thickness, "thickness");
  if (!(prestretch > 1.0) || !std::isfinite(prestretch))
    throw InvalidArgument("prestretch must be > 1 (a strip without prestress is slack), got " +
                          std::to_string(prestretch));
  if (n_chord < 1) throw InvalidArgument("n_chord must be >= 1, got " + std::to_string(n_chord));
  material.validate();
  if (!electrode.empty()) {
    if (static_cast<int>(electrode.size()) != n_chord)
      throw InvalidArgument("electrode must have n_chord = " + std::to_string(n_chord) +
                            " values, got " + std::to_string(electrode.size()));
    for (double t : electrode)
      if (!(t >= 0.0 && t <= 1.0))
        throw InvalidArgument("electrode coverage must lie in [0, 1], got " + std::to_string(t));
  }
}

void SurfaceLoads::validate(int n) const {
  if (nodal.size() != 0 && nodal.size() != 4 * (n + 1))
    throw InvalidArgument(
        "loads: nodal forces need 4 (n_chord + 1) = " + std::to_string(4 * (n + 1)) +
        " entries, got " + std::to_string(nodal.size()));
  if (!nodal.allFinite()) throw InvalidArgument("loads: nodal forces contain NaN or inf");
  check_load(upper_pressure, n, "upper_pressure");
  check_load(lower_pressure, n, "lower_pressure");
  check_load(upper_shear, n, "upper_shear");
  check_load(lower_shear, n, "lower_shear");
}

StructuralModel::StructuralModel(MembraneParams params) : params_(std::move(params)) {
  params_.validate();
  span0_ = 1.0 / params_.spanwise_stretch();
  span_ = 1.0;  // current span: every force is per metre of span
  build_mesh();
  build_pattern();
}

void StructuralModel::build_mesh() {
  const int n = params_.n_chord;
  const double L0 = params_.chord / params_.prestretch;
  const double h0 = params_.thickness;
  X_.resize(n_dofs());
  for (int i = 0; i <= n; ++i)
    for (int j = 0; j < 2; ++j) {
      const int s = 2 * i + j;
      X_(2 * s) = L0 * i / n;
      X_(2 * s + 1) = j * h0;
    }
  // Supports: lower leading-edge node at (0, 0), lower trailing-edge node at (c, 0).
  prescribed_ = VecX::Zero(n_dofs());
  full_to_free_.assign(n_dofs(), -1);
  std::vector<bool> fixed(n_dofs(), false);
  const int le = 0, te = 2 * n;
  fixed[2 * le] = fixed[2 * le + 1] = true;
  fixed[2 * te] = fixed[2 * te + 1] = true;
  prescribed_(2 * te) = params_.chord - L0;
  if (params_.supports == Supports::EndFaces) {
    // Upper end nodes: x as the lower ones; y at the homogeneous prestretched thickness (held).
    const VecX hom = homogeneous_prestretch();
    for (int s : {le + 1, te + 1}) {
      fixed[2 * s] = fixed[2 * s + 1] = true;
      prescribed_(2 * s) = prescribed_(2 * (s - 1));
      prescribed_(2 * s + 1) = hom(2 * s + 1);
    }
  }
  free_.clear();
  for (int d = 0; d < n_dofs(); ++d)
    if (!fixed[d]) {
      full_to_free_[d] = static_cast<int>(free_.size());
      free_.push_back(d);
    }

  ref_.clear();
  elem_dofs_.clear();
  for (int e = 0; e < n; ++e) {
    const int sec[4] = {2 * e, 2 * (e + 1), 2 * (e + 1) + 1, 2 * e + 1};
    Coords8 X;
    for (int k = 0; k < 2; ++k)
      for (int c = 0; c < 4; ++c) {
        X(0, 4 * k + c) = X_(2 * sec[c]);
        X(1, 4 * k + c) = X_(2 * sec[c] + 1);
        X(2, 4 * k + c) = k * span0_;
      }
    ref_.push_back(Hex8Reference::build(X, 1));  // exact: the integrand is z-independent
    ref_X_.push_back(X);
    std::array<int, 8> dofs;
    for (int c = 0; c < 4; ++c) {
      dofs[2 * c] = 2 * sec[c];
      dofs[2 * c + 1] = 2 * sec[c] + 1;
    }
    elem_dofs_.push_back(dofs);
  }
}

void StructuralModel::build_pattern() {
  const int nf = n_free();
  std::vector<Triplet> trip;
  trip.reserve(64 * params_.n_chord);
  for (const auto& dofs : elem_dofs_)
    for (int a = 0; a < 8; ++a)
      for (int b = 0; b < 8; ++b) {
        const int fa = full_to_free_[dofs[a]], fb = full_to_free_[dofs[b]];
        if (fa >= 0 && fb >= 0) trip.emplace_back(fa, fb, 1.0);
      }
  pattern_.resize(nf, nf);
  pattern_.setFromTriplets(trip.begin(), trip.end());
  pattern_.makeCompressed();
  value_index_.resize(elem_dofs_.size());
  for (std::size_t e = 0; e < elem_dofs_.size(); ++e)
    for (int a = 0; a < 8; ++a)
      for (int b = 0; b < 8; ++b) {
        const int fa = full_to_free_[elem_dofs_[e][a]], fb = full_to_free_[elem_dofs_[e][b]];
        int idx = -1;
        if (fa >= 0 && fb >= 0) {
          // Column fb, row fa in compressed storage.
          const int* begin = pattern_.innerIndexPtr() + pattern_.outerIndexPtr()[fb];
          const int* end = pattern_.innerIndexPtr() + pattern_.outerIndexPtr()[fb + 1];
          idx = static_cast<int>(std::lower_bound(begin, end, fa) - pattern_.innerIndexPtr());
        }
        value_index_[e][8 * a + b] = idx;
      }
  std::fill(pattern_.valuePtr(), pattern_.valuePtr() + pattern_.nonZeros(), 0.0);

  // Consistent mass, tied to the section dofs (x, y only: z is prescribed).
  mass_ = pattern_;
  double* mv = mass_.valuePtr();
  for (std::size_t e = 0; e < elem_dofs_.size(); ++e) {
    const Mat24 Me = hex8_mass(ref_[e], params_.material.density);
    for (int a = 0; a < 8; ++a)
      for (int b = 0; b < 8; ++b) {
        const int idx = value_index_[e][8 * a + b];
        if (idx < 0) continue;
        const int ca = a / 2, da = a % 2, cb = b / 2, db = b % 2;
        double m = 0.0;
        for (int k = 0; k < 2; ++k)
          for (int l = 0; l < 2; ++l) m += Me(3 * (ca + 4 * k) + da, 3 * (cb + 4 * l) + db);
        mv[idx] += m;
      }
  }
}

VecX StructuralModel::expand(const VecX& u_free) const {
  if (u_free.size() != n_free())
    throw InvalidArgument("u_free must have " + std::to_string(n_free()) + " entries, got " +
                          std::to_string(u_free.size()));
  VecX u = prescribed_;
  for (int f = 0; f < n_free(); ++f) u(free_[f]) = u_free(f);
  return u;
}

void StructuralModel::apply_supports(VecX& u, double f) const {
  for (int d = 0; d < n_dofs(); ++d)
    if (full_to_free_[d] < 0) u(d) = f * prescribed_(d);
}

VecX StructuralModel::restrict_free(const VecX& full) const {
  if (full.size() != n_dofs())
    throw InvalidArgument("u must have " + std::to_string(n_dofs()) + " entries, got " +
                          std::to_string(full.size()));
  VecX r(n_free());
  for (int f = 0; f < n_free(); ++f) r(f) = full(free_[f]);
  return r;
}

VecX StructuralModel::homogeneous_prestretch() const {
  const double lp = params_.prestretch, ls = params_.spanwise_stretch();
  // Thickness stretch of the homogeneous strip with a traction-free top: sigma_yy = 0.
  auto syy = [&](double lh) {
    Mat3 F = Mat3::Zero();
    F(0, 0) = lp;
    F(1, 1) = lh;
    F(2, 2) = ls;
    return params_.material.cauchy_stress(F, Vec3::Zero())(1, 1);
  };
  double lo = 0.5 / (lp * ls), hi = 1.5 / (lp * ls);
  for (int it = 0; it < 200; ++it) {
    const double mid = 0.5 * (lo + hi);
    (syy(mid) > 0.0 ? hi : lo) = mid;
  }
  const double lh = 0.5 * (lo + hi);
  VecX u(n_dofs());
  for (int s = 0; s < n_dofs() / 2; ++s) {
    u(2 * s) = (lp - 1.0) * X_(2 * s);
    u(2 * s + 1) = (lh - 1.0) * X_(2 * s + 1);
  }
  return u;
}

VecX StructuralModel::prestretched_guess() const {
  VecX u = homogeneous_prestretch();
  if (params_.supports == Supports::EndFaces) {
    for (int d = 0; d < n_dofs(); ++d)
      if (full_to_free_[d] < 0) u(d) = prescribed_(d);
    return u;
  }
  const double lh = 1.0 + u(3) / params_.thickness;  // section 1 is the upper LE node
  // The pins hold the lower corners, so the tension line runs through them: away from the two
  // end columns the strip sits half a (prestretched) thickness lower than a homogeneous stretch
  // would put it. Starting Newton there avoids a long continuation through that shift.
  const double shift = 0.5 * lh * params_.thickness;
  const int n = params_.n_chord;
  for (int s = 0; s < n_dofs() / 2; ++s) {
    const int column = s / 2;
    if (column > 0 && column < n) u(2 * s + 1) -= shift;
  }
  for (int d = 0; d < n_dofs(); ++d)
    if (full_to_free_[d] < 0) u(d) = prescribed_(d);
  return u;
}

void StructuralModel::element_displacements(int e, const VecX& u, double f, Coords8& ue) const {
  const auto& dofs = elem_dofs_[e];
  const double uz[2] = {0.0, span0_ * f * (params_.spanwise_stretch() - 1.0)};
  for (int k = 0; k < 2; ++k)
    for (int c = 0; c < 4; ++c) {
      ue(0, 4 * k + c) = u(dofs[2 * c]);
      ue(1, 4 * k + c) = u(dofs[2 * c + 1]);
      ue(2, 4 * k + c) = uz[k];
    }
}

Vec3 StructuralModel::nominal_field(int e, double voltage) const {
  // Eq. (2) with E = V/h along the current normal: nominal field (V/h0) N, N = e_y. Partial
  // coverage theta scales the electrical energy, i.e. the field by sqrt(theta).
  const double theta = params_.electrode.empty() ? 1.0 : params_.electrode[e];
  return Vec3(0.0, std::sqrt(theta) * voltage / params_.thickness, 0.0);
}

bool StructuralModel::residual(const VecX& u, const Actuation& act, VecX& r, SpMat* K,
                               double* energy, VecX* external) const {
  if (u.size() != n_dofs())
    throw InvalidArgument("u must have " + std::to_string(n_dofs()) + " entries, got " +
                          std::to_string(u.size()));
  const int n = params_.n_chord;
  VecX rf = VecX::Zero(n_dofs());
  VecX ext = external ? VecX::Zero(n_dofs()) : VecX();
  if (K) {
    if (K->rows() != n_free() || K->nonZeros() != pattern_.nonZeros()) *K = pattern_;
    std::fill(K->valuePtr(), K->valuePtr() + K->nonZeros(), 0.0);
  }
  double* kv = K ? K->valuePtr() : nullptr;
  double total_energy = 0.0;
  GentMaterial material = params_.material;
  material.bulk *= act.bulk_fraction;
  bool ok = true;
  Coords8 ue;
  Hex8PlaneResult res;
  Eigen::Matrix<double, 8, 1> fe;
  Eigen::Matrix<double, 8, 8> ke;
  for (int e = 0; e < n && ok; ++e) {
    element_displacements(e, u, act.prestretch_fraction, ue);
    // Front and back nodes of each section are tied and z is prescribed: the plane kernel.
    if (!hex8_mixed_plane(material, ref_[e], ue, nominal_field(e, act.voltage), K != nullptr,
                          res)) {
      ok = false;
      break;
    }
    total_energy += res.energy;
    fe = res.force;
    if (K) ke = res.stiffness;

    // Follower loads on the two faces, in the closed form for the tied (extruded) faces.
    const auto& L = act.loads;
    for (int face = 0; face < 2; ++face) {
      const auto& pr = face == 0 ? L.upper_pressure : L.lower_pressure;
      const auto& sh = face == 0 ? L.upper_shear : L.lower_shear;
      if (pr.size() == 0 && sh.size() == 0) continue;
      // Section corners of the face ends (xi = -1 at column e, +1 at e + 1): upper 3 -> 2,
      // lower 0 -> 1; the upper face's outward normal is its tangent turned by +90 degrees.
      const int ends[2] = {face == 0 ? 3 : 0, face == 0 ? 2 : 1};
      Eigen::Matrix2d xf;
      for (int q = 0; q < 2; ++q)
        xf.col(q) = ref_X_[e].block<2, 1>(0, ends[q]) + ue.block<2, 1>(0, ends[q]);
      Eigen::Vector4d ff;
      Eigen::Matrix4d kf;
      edge2_follower_load(xf, span_, face == 0 ? 1 : -1, face_values(pr, e), face_values(sh, e), ff,
                          K ? &kf : nullptr);
      for (int q = 0; q < 2; ++q)
        for (int d = 0; d < 2; ++d) {
          fe(2 * ends[q] + d) -= ff(2 * q + d);
          if (external) ext(elem_dofs_[e][2 * ends[q] + d]) += ff(2 * q + d);
          if (K)
            for (int q2 = 0; q2 < 2; ++q2)
              for (int d2 = 0; d2 < 2; ++d2)
                ke(2 * ends[q] + d, 2 * ends[q2] + d2) -= kf(2 * q + d, 2 * q2 + d2);
        }
    }

    const auto& dofs = elem_dofs_[e];
    for (int a = 0; a < 8; ++a) rf(dofs[a]) += fe(a);
    if (K)
      for (int a = 0; a < 8; ++a)
        for (int b = 0; b < 8; ++b) {
          const int idx = value_index_[e][8 * a + b];
          if (idx >= 0) kv[idx] += ke(a, b);
        }
  }
  if (!ok) return false;
  if (act.loads.nodal.size()) {
    rf -= act.loads.nodal;
    if (external) ext += act.loads.nodal;
  }
  r = restrict_free(rf);
  if (energy) *energy = total_energy;
  if (external) *external = restrict_free(ext);
  return r.allFinite();
}

StructuralModel::Evaluation StructuralModel::evaluate(const VecX& u, const Actuation& act,
                                                      bool tangent) const {
  if (u.size() != n_dofs())
    throw InvalidArgument("u must have " + std::to_string(n_dofs()) + " entries, got " +
                          std::to_string(u.size()));
  if (!u.allFinite()) throw InvalidArgument("u contains NaN or inf");
  act.loads.validate(n_elements());
  if (!std::isfinite(act.voltage) || act.voltage < 0)
    throw InvalidArgument("voltage must be finite and >= 0");
  Evaluation e;
  if (!residual(u, act, e.residual, tangent ? &e.tangent : nullptr, &e.energy, &e.external))
    throw Error(
        "residual: the displacement is inadmissible (an inverted or over-stretched element)");
  return e;
}

VecX StructuralModel::mid_surface_y(const VecX& v, bool positions) const {
  if (v.size() != n_dofs())
    throw InvalidArgument("mid_surface_y: the vector must have " + std::to_string(n_dofs()) +
                          " entries, got " + std::to_string(v.size()));
  const int n = params_.n_chord;
  VecX y(n + 1);
  for (int i = 0; i <= n; ++i) {
    const int lo = 2 * (2 * i) + 1, up = 2 * (2 * i + 1) + 1;
    y(i) = positions ? 0.5 * (X_(lo) + v(lo) + X_(up) + v(up)) : 0.5 * (v(lo) + v(up));
  }
  return y;
}

std::string StructuralModel::fingerprint() const {
  const auto& p = params_;
  const auto& m = p.material;
  FingerprintBuilder f;
  f.add("fe.StructuralModel")
      .add(p.chord)
      .add(p.thickness)
      .add(p.prestretch)
      .add(double(p.n_chord));
  f.add(m.mu).add(m.jm).add(m.bulk).add(m.eps_r).add(m.density);
  f.add(double(int(p.prestretch_mode))).add(double(int(p.supports)));
  f.add(Eigen::Map<const VecX>(p.electrode.data(), Eigen::Index(p.electrode.size())));
  return f.hash();
}

StructuralOutput StructuralModel::output(const VecX& u, double voltage) const {
  if (u.size() != n_dofs())
    throw InvalidArgument("u must have " + std::to_string(n_dofs()) + " entries, got " +
                          std::to_string(u.size()));
  const int n = params_.n_chord;
  StructuralOutput out;
  out.x.resize(n + 1);
  out.position.resize(n + 1, 2);
  for (int i = 0; i <= n; ++i) {
    out.x(i) = params_.chord * i / n;
    for (int d = 0; d < 2; ++d) {
      const int lo = 2 * (2 * i) + d, up = 2 * (2 * i + 1) + d;
      out.position(i, d) = 0.5 * (X_(lo) + u(lo) + X_(up) + u(up));
    }
  }
  // Height above the line joining the end stations.
  out.camber.resize(n + 1);
  const Eigen::Vector2d p0 = out.position.row(0).transpose(), p1 = out.position.row(n).transpose();
  const Eigen::Vector2d chord = (p1 - p0).normalized();
  for (int i = 0; i <= n; ++i) {
    const Eigen::Vector2d d = out.position.row(i).transpose() - p0;
    out.camber(i) = chord.x() * d.y() - chord.y() * d.x();
  }
  out.tension_element.resize(n);
  out.thickness_element.resize(n);
  out.pressure_element.resize(n);
  Coords8 ue;
  Hex8PlaneResult res;
  const Vec3 N(0.0, 1.0, 0.0);
  for (int e = 0; e < n; ++e) {
    element_displacements(e, u, 1.0, ue);
    const Vec3 E0 = nominal_field(e, voltage);
    if (!hex8_mixed_plane(params_.material, ref_[e], ue, E0, false, res))
      throw Error("output: element " + std::to_string(e) + " is inadmissible");
    Mat3 F = Mat3::Zero();
    for (int g = 0; g < ref_[e].n_gauss; ++g) F += Mat3::Identity() + ue * ref_[e].dNdX[g];
    F /= ref_[e].n_gauss;
    const double J = F.determinant();
    const Mat3 P = params_.material.deviatoric_stress(F) + params_.material.electric_stress(F, E0);
    const Mat3 sigma = P * F.transpose() / J + res.pressure * Mat3::Identity();
    Vec3 t(out.position(e + 1, 0) - out.position(e, 0), out.position(e + 1, 1) - out.position(e, 1),
           0.0);
    t.normalize();
    const double h = params_.thickness / (F.inverse().transpose() * N).norm();
    out.tension_element(e) = t.dot(sigma * t) * h;
    out.thickness_element(e) = h;
    out.pressure_element(e) = res.pressure;
  }
  out.tension.resize(n + 1);
  for (int i = 0; i <= n; ++i) {
    if (i == 0)
      out.tension(i) = out.tension_element(0);
    else if (i == n)
      out.tension(i) = out.tension_element(n - 1);
    else
      out.tension(i) = 0.5 * (out.tension_element(i - 1) + out.tension_element(i));
  }
  return out;
}

}  // namespace dewing::fe
