#include "dewing/fv/flow_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "dewing/common/error.h"

namespace dewing::fv {
namespace {
using Mat42 = Eigen::Matrix<double, 4, 2>;

inline Mat42 grad_of(const Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor>& g, int c) {
  Mat42 m;
  for (int k = 0; k < 4; ++k) {
    m(k, 0) = g(c, k);
    m(k, 1) = g(c, 4 + k);
  }
  return m;
}

// Face gradient: the given gradient with its component along t = d/|d| replaced by the
// difference quotient of the two values (second order on smooth meshes, compact stencil);
// t and len = |d| from FaceGeometry.
inline Mat42 corrected_gradient(const Mat42& gavg, const Vec4& wa, const Vec4& wb, const Vec2& t,
                                double len) {
  const Vec4 jump = (wb - wa) / len - gavg * t;
  return gavg + jump * t.transpose();
}
}  // namespace

FlowModel::FlowModel(Mesh mesh, GasModel gas, std::vector<BoundaryCondition> boundaries,
                     FlowOptions options)
    : mesh_(std::move(mesh)), gas_(gas), bcs_(std::move(boundaries)), opt_(options) {
  if (int(bcs_.size()) != int(mesh_.group_names().size()))
    throw InvalidArgument("flow model: one boundary condition per mesh group is needed (" +
                          std::to_string(mesh_.group_names().size()) + " groups, " +
                          std::to_string(bcs_.size()) + " conditions)");
  if (!(gas_.viscosity >= 0)) throw InvalidArgument("flow model: viscosity must be >= 0");
  for (size_t g = 0; g < bcs_.size(); ++g) {
    const int nf = int(mesh_.group_faces(int(g)).size());
    if (bcs_[g].data.rows() == 0) bcs_[g].data = State::Zero(nf, 4);
    if (bcs_[g].data.rows() != nf)
      throw InvalidArgument("flow model: boundary '" + mesh_.group_names()[g] + "' needs " +
                            std::to_string(nf) + " rows of data, got " +
                            std::to_string(bcs_[g].data.rows()));
  }
  source_ = State::Zero(mesh_.n_cells(), 4);
  grid_flux_ = VecX::Zero(mesh_.n_faces());
  build_boundary_map();
  build_gradient_operator();
}

void FlowModel::build_boundary_map() {
  face_bc_row_.assign(mesh_.n_faces(), -1);
  for (int g = 0; g < int(bcs_.size()); ++g) {
    const auto& fs = mesh_.group_faces(g);
    for (size_t k = 0; k < fs.size(); ++k) face_bc_row_[fs[k]] = int(k);
  }
}

void FlowModel::build_gradient_operator() {
  const int nc = mesh_.n_cells();
  lsq_inverse_.assign(nc, Eigen::Matrix2d::Zero());
  const auto& faces = mesh_.faces();
  const auto& xc = mesh_.centroids();
  for (int c = 0; c < nc; ++c) {
    Eigen::Matrix2d m = Eigen::Matrix2d::Zero();
    for (int f : mesh_.cell_faces()[c]) {
      const Face& fc = faces[f];
      const Vec2 other = fc.neighbour < 0 ? fc.centre : xc[fc.owner == c ? fc.neighbour : fc.owner];
      const Vec2 d = other - xc[c];
      const double w = 1.0 / d.squaredNorm();
      m += w * d * d.transpose();
    }
    if (std::abs(m.determinant()) < 1e-12 * m.squaredNorm())
      throw InvalidArgument("flow model: least-squares gradient is singular at cell " +
                            std::to_string(c) + " (its neighbours are collinear)");
    lsq_inverse_[c] = m.inverse();
  }
  build_kernel_geometry();
}

void FlowModel::build_kernel_geometry() {
  const int nc = mesh_.n_cells(), nf = mesh_.n_faces();
  const auto& faces = mesh_.faces();
  const auto& xc = mesh_.centroids();
  face_geometry_.resize(nf);
  for (int i = 0; i < nf; ++i) {
    const Face& f = faces[i];
    const Vec2 d =
        f.neighbour < 0 ? Vec2(f.centre - xc[f.owner]) : Vec2(xc[f.neighbour] - xc[f.owner]);
    const double len = d.norm();
    const Vec2 t = d / len;
    face_geometry_[i] = {{t(0), t(1)}, len};
  }
  cell_face_start_.assign(nc + 1, 0);
  cell_face_.clear();
  for (int c = 0; c < nc; ++c) {
    for (int i : mesh_.cell_faces()[c]) {
      const Face& f = faces[i];
      const bool owned = f.owner == c;
      CellFace e{owned ? i : -1 - i, -1, {0, 0}};
      Vec2 d;
      if (f.neighbour < 0) {
        d = f.centre - xc[c];
      } else {
        e.other = owned ? f.neighbour : f.owner;
        d = xc[e.other] - xc[c];
      }
      const Vec2 wgt = d / d.squaredNorm();
      e.weight[0] = wgt(0);
      e.weight[1] = wgt(1);
      cell_face_.push_back(e);
    }
    cell_face_start_[c + 1] = int(cell_face_.size());
  }
  // Each interior face's Jacobians in single precision unless one of its cells is long and
  // thin (aspect ratio: longest over shortest face).
  std::vector<char> thin(nc, 0);
  for (int c = 0; c < nc; ++c) {
    double lmin = std::numeric_limits<double>::infinity(), lmax = 0;
    for (int i : mesh_.cell_faces()[c]) {
      lmin = std::min(lmin, faces[i].area);
      lmax = std::max(lmax, faces[i].area);
    }
    thin[c] = !(lmax <= opt_.float_jacobian_aspect * lmin);
  }
  const int ni = mesh_.n_interior_faces();
  jacobian_slot_.resize(ni);
  float_faces_ = double_faces_ = 0;
  for (int i = 0; i < ni; ++i)
    jacobian_slot_[i] =
        thin[faces[i].owner] || thin[faces[i].neighbour] ? -1 - double_faces_++ : float_faces_++;
}

void FlowModel::set_source(const State& source) {
  if (source.rows() != mesh_.n_cells())
    throw InvalidArgument("flow model: source needs one row per cell");
  source_ = source;
}

void FlowModel::set_grid_flux(const VecX& grid_flux) {
  if (grid_flux.size() != mesh_.n_faces())
    throw InvalidArgument("flow model: grid flux needs one value per face");
  grid_flux_ = grid_flux;
}

void FlowModel::set_nodes(const Eigen::MatrixX2d& nodes) {
  const Geometry old = geometry();
  mesh_.set_nodes(nodes);
  try {
    build_gradient_operator();
  } catch (...) {
    set_geometry(old);
    throw;
  }
  geometry_version_ = ++geometry_counter_;
}

void FlowModel::set_geometry(const Geometry& g) {
  if (g.lsq_inverse.size() != lsq_inverse_.size())
    throw InvalidArgument("flow model: the geometry belongs to another mesh");
  mesh_.set_geometry(g.mesh);
  lsq_inverse_ = g.lsq_inverse;
  build_kernel_geometry();
  geometry_version_ = g.version;
}

void FlowModel::set_boundary_data(int g, const State& data) {
  if (g < 0 || g >= int(bcs_.size()))
    throw InvalidArgument("flow model: no boundary group " + std::to_string(g));
  if (data.rows() != bcs_[g].data.rows() || !data.allFinite())
    throw InvalidArgument("flow model: boundary data of group '" + mesh_.group_names()[g] +
                          "' needs " + std::to_string(bcs_[g].data.rows()) + " finite rows");
  bcs_[g].data = data;
}

std::vector<State> FlowModel::boundary_data() const {
  std::vector<State> d;
  for (const auto& b : bcs_) d.push_back(b.data);
  return d;
}

void FlowModel::set_boundary_data(const std::vector<State>& data) {
  if (data.size() != bcs_.size())
    throw InvalidArgument("flow model: boundary data for " + std::to_string(bcs_.size()) +
                          " groups is needed, got " + std::to_string(data.size()));
  for (size_t g = 0; g < bcs_.size(); ++g)
    if (data[g].rows() != bcs_[g].data.rows() || !data[g].allFinite())
      throw InvalidArgument("flow model: boundary data of group '" + mesh_.group_names()[g] +
                            "' needs " + std::to_string(bcs_[g].data.rows()) + " finite rows");
  for (size_t g = 0; g < bcs_.size(); ++g) bcs_[g].data = data[g];
}

Vec4 FlowModel::boundary_state(int face, const Vec4& wi) const {
  const Face& f = mesh_.faces()[face];
  const auto& bc = bcs_[f.group];
  const auto d = bc.data.row(face_bc_row_[face]);
  switch (bc.kind) {
    case BoundaryKind::Wall:
      return {wi(0), d(1), d(2), wi(3)};
    case BoundaryKind::Symmetry: {
      const double un = wi(1) * f.normal(0) + wi(2) * f.normal(1);
      return {wi(0), wi(1) - un * f.normal(0), wi(2) - un * f.normal(1), wi(3)};
    }
    case BoundaryKind::VelocityInlet:
      return {wi(0), d(1), d(2), d(3)};
    case BoundaryKind::PressureOutlet: {
      const bool backflow = wi(1) * f.normal(0) + wi(2) * f.normal(1) < 0;
      return {d(0), wi(1), wi(2), backflow ? d(3) : wi(3)};
    }
    case BoundaryKind::FarField:
      return characteristic_state(wi, d.transpose(), f.normal(0), f.normal(1),
                                  grid_flux_(face) / f.area);
    case BoundaryKind::FreeStream:
    case BoundaryKind::Dirichlet:
      return d.transpose();
  }
  return wi;
}

Vec4 FlowModel::characteristic_state(const Vec4& wi, const Vec4& wf, double nx, double ny,
                                     double grid_speed) const {
  return characteristic_change(wi - wf, wf, nx, ny, grid_speed, wf);
}

Vec4 FlowModel::characteristic_change(const Vec4& d, const Vec4& wf, double nx, double ny,
                                      double grid_speed, const Vec4& base) const {
  // Waves of the Weiss-Smith preconditioned system normal to the face (Darmofal, Moinier and
  // Giles, J. Comput. Phys. 160, 2000: boundary conditions from the preconditioned, not the
  // physical, characteristics keep the convergence Mach-independent). With
  // delta = U_r^2 / c^2 and alpha = (1 - delta) / 2, the system in (p, u_n, u_t, T) has
  //   lambda = u_n:                    du_t  and  dT - dp / (rho c_p)  (vorticity, entropy)
  //   lambda = u_n (1 - alpha) +- c':  dp + rho (alpha u_n +- c') du_n  (acoustic),
  //   c' = sqrt(alpha^2 u_n^2 + U_r^2);
  // U_r = c gives the physical ones (dp +- rho c du_n). Linearised about the free stream, each
  // wave's amplitude is taken from the interior if it leaves the domain and is zero (the free
  // stream) if it enters. Every difference is of gauge pressures, velocities and
  // temperatures: no p_abs difference is formed, so O(M^2) pressures keep their digits.
  const double rho = gas_.density(wf), c = gas_.sound_speed(wf(3)), cp = gas_.cp();
  const double un = wf(1) * nx + wf(2) * ny - grid_speed;
  const double ur = std::min(
      c, opt_.far_field_speed_ratio * std::max(std::hypot(wf(1), wf(2)), opt_.reference_velocity));
  const double alpha = 0.5 * (1.0 - ur * ur / (c * c));
  const double cprime = std::sqrt(alpha * alpha * un * un + ur * ur);
  const double zp = rho * (alpha * un + cprime), zm = rho * (alpha * un - cprime);
  const double dp = d(0), dun = d(1) * nx + d(2) * ny, dut = -d(1) * ny + d(2) * nx;
  const double ds = d(3) - dp / (rho * cp);
  const double lam = un * (1.0 - alpha);
  const double ap = lam + cprime > 0 ? dp + zp * dun : 0.0;
  const double am = lam - cprime > 0 ? dp + zm * dun : 0.0;
  const bool outflow = un > 0;
  const double dut_b = outflow ? dut : 0.0, ds_b = outflow ? ds : 0.0;
  const double dun_b = (ap - am) / (zp - zm);  // zp - zm = 2 rho c' > 0
  const double dp_b = ap - zp * dun_b;
  return {base(0) + dp_b, base(1) + dun_b * nx - dut_b * ny, base(2) + dun_b * ny + dut_b * nx,
          base(3) + ds_b + dp_b / (rho * cp)};
}

Vec4 FlowModel::boundary_state_change(int face, const Vec4& wi, const Vec4& dwi) const {
  const Face& f = mesh_.faces()[face];
  const auto& bc = bcs_[f.group];
  switch (bc.kind) {
    case BoundaryKind::Wall:
      return {dwi(0), 0, 0, dwi(3)};
    case BoundaryKind::Symmetry: {
      const double un = dwi(1) * f.normal(0) + dwi(2) * f.normal(1);
      return {dwi(0), dwi(1) - un * f.normal(0), dwi(2) - un * f.normal(1), dwi(3)};
    }
    case BoundaryKind::VelocityInlet:
      return {dwi(0), 0, 0, 0};
    case BoundaryKind::PressureOutlet: {
      const bool backflow = wi(1) * f.normal(0) + wi(2) * f.normal(1) < 0;
      return {0, dwi(1), dwi(2), backflow ? 0.0 : dwi(3)};
    }
    case BoundaryKind::FarField:
      return characteristic_change(dwi, bc.data.row(face_bc_row_[face]).transpose(), f.normal(0),
                                   f.normal(1), grid_flux_(face) / f.area, Vec4::Zero());
    case BoundaryKind::FreeStream:
    case BoundaryKind::Dirichlet:
      return Vec4::Zero();
  }
  return dwi;
}

inline Eigen::Matrix<double, 2, 4> FlowModel::cell_gradient(const State& w, int c) const {
  Eigen::Matrix<double, 2, 4> rhs = Eigen::Matrix<double, 2, 4>::Zero();
  const Vec4 wc = w.row(c).transpose();
  for (int q = cell_face_start_[c]; q < cell_face_start_[c + 1]; ++q) {
    const CellFace& e = cell_face_[q];
    const Vec4 wo = e.other < 0 ? boundary_state(e.face, wc) : Vec4(w.row(e.other).transpose());
    rhs += Vec2(e.weight[0], e.weight[1]) * (wo - wc).transpose();
  }
  return lsq_inverse_[c] * rhs;
}

inline Eigen::Matrix<double, 2, 4> FlowModel::cell_gradient_change(const State& w, const State& dw,
                                                                   int c) const {
  Eigen::Matrix<double, 2, 4> rhs = Eigen::Matrix<double, 2, 4>::Zero();
  const Vec4 dwc = dw.row(c).transpose();
  for (int q = cell_face_start_[c]; q < cell_face_start_[c + 1]; ++q) {
    const CellFace& e = cell_face_[q];
    const Vec4 dwo = e.other < 0 ? boundary_state_change(e.face, w.row(c).transpose(), dwc)
                                 : Vec4(dw.row(e.other).transpose());
    rhs += Vec2(e.weight[0], e.weight[1]) * (dwo - dwc).transpose();
  }
  return lsq_inverse_[c] * rhs;
}

void FlowModel::gradients(const State& w, Grad& g) const {
  const int nc = mesh_.n_cells();
  g.resize(nc, 8);
#pragma omp parallel for schedule(static)
  for (int c = 0; c < nc; ++c) {
    const Eigen::Matrix<double, 2, 4> gc = cell_gradient(w, c);
    for (int k = 0; k < 4; ++k) {
      g(c, k) = gc(0, k);
      g(c, 4 + k) = gc(1, k);
    }
  }
}

void FlowModel::limiters(const State& w, const Grad& g, State& phi) const {
  const int nc = mesh_.n_cells();
  phi.setOnes(nc, 4);
  if (!opt_.limiter) return;
#pragma omp parallel for schedule(static)
  for (int c = 0; c < nc; ++c) phi.row(c) = cell_limiter(w, grad_of(g, c), c).transpose();
}

Vec4 FlowModel::cell_limiter(const State& w, const Eigen::Matrix<double, 4, 2>& gc, int c) const {
  Vec4 phi = Vec4::Ones();
  if (!opt_.limiter) return phi;
  const auto& faces = mesh_.faces();
  const auto& xc = mesh_.centroids();
  {
    const Vec4 wc = w.row(c).transpose();
    Vec4 wmax = wc, wmin = wc;
    for (int f : mesh_.cell_faces()[c]) {
      const Face& fc = faces[f];
      const Vec4 wo = fc.neighbour < 0
                          ? boundary_state(f, wc)
                          : Vec4(w.row(fc.owner == c ? fc.neighbour : fc.owner).transpose());
      wmax = wmax.cwiseMax(wo);
      wmin = wmin.cwiseMin(wo);
    }
    // Venkatakrishnan: eps^2 = (K h)^3 with h = sqrt(V), in each variable's own units via
    // the local range, so the limiter is inactive in smooth regions.
    const double h = std::sqrt(mesh_.volumes()[c]);
    const double eps2 = std::pow(opt_.limiter_k * h, 3);
    for (int f : mesh_.cell_faces()[c]) {
      const Vec4 d2 = gc * (faces[f].centre - xc[c]);
      for (int k = 0; k < 4; ++k) {
        double p = 1.0;
        const double del = d2(k);
        const double scale = std::max(std::abs(wc(k)), 1.0);
        const double e2 = eps2 * scale * scale;
        if (del > 1e-300) {
          const double d1 = wmax(k) - wc(k);
          p = (d1 * d1 + e2 + 2 * del * d1) / (d1 * d1 + 2 * del * del + del * d1 + e2);
        } else if (del < -1e-300) {
          const double d1 = wmin(k) - wc(k);
          p = (d1 * d1 + e2 + 2 * del * d1) / (d1 * d1 + 2 * del * del + del * d1 + e2);
        }
        phi(k) = std::min(phi(k), p);
      }
    }
  }
  return phi;
}

inline void FlowModel::face_states(const State& w, const Grad& g, const State& phi, int face,
                                   Vec4& wl, Vec4& wr) const {
  const Face& f = mesh_.faces()[face];
  const auto& xc = mesh_.centroids();
  // The cell's state reconstructed at the face. Without the limiter phi is one: the product is
  // skipped (the same numbers).
  const auto at_face = [&](int c) {
    Vec4 v = w.row(c).transpose();
    if (opt_.second_order) {
      const Vec4 d = grad_of(g, c) * (f.centre - xc[c]);
      if (opt_.limiter)
        v += phi.row(c).transpose().cwiseProduct(d);
      else
        v += d;
    }
    return v;
  };
  wl = at_face(f.owner);
  wr = f.neighbour >= 0 ? at_face(f.neighbour) : wl;  // (a boundary face: wr unused)
}

Vec4 FlowModel::interior_flux(int face, const Vec4& wl, const Vec4& wr, const Vec4& wcl,
                              const Vec4& wcr, const Mat42& gavg) const {
  const Face& f = mesh_.faces()[face];
  const double nx = f.normal(0), ny = f.normal(1);
  const double vg = grid_flux_(face) / f.area;
  Vec4 flux = ausm_up_flux(gas_, opt_.ausm, wl, wr, nx, ny, vg);
  if (gas_.viscosity > 0) {
    const FaceGeometry& fg = face_geometry_[face];
    const Mat42 gf =
        corrected_gradient(gavg, wcl, wcr, Vec2(fg.tangent[0], fg.tangent[1]), fg.distance);
    flux -= viscous_flux(gas_, 0.5 * (wl(1) + wr(1)), 0.5 * (wl(2) + wr(2)), gf.row(1), gf.row(2),
                         gf.row(3), nx, ny);
  }
  return flux * f.area;
}

Vec4 FlowModel::boundary_flux(int face, const Vec4& wl, const Vec4& wcl, const Mat42& gl) const {
  const Face& f = mesh_.faces()[face];
  const double nx = f.normal(0), ny = f.normal(1);
  const double vg = grid_flux_(face) / f.area;
  const BoundaryKind kind = bcs_[f.group].kind;
  const Vec4 wb = boundary_state(face, wl);
  Vec4 flux;
  if (kind == BoundaryKind::Wall || kind == BoundaryKind::Symmetry)
    flux = wall_flux(gas_, wb, nx, ny, vg);
  else if (kind == BoundaryKind::FarField)
    flux = physical_inviscid_flux(gas_, wb, nx, ny, vg);  // wb is already upwinded
  else
    flux = ausm_up_flux(gas_, opt_.ausm, wl, wb, nx, ny, vg);
  if (gas_.viscosity > 0 && kind != BoundaryKind::Symmetry) {
    const Vec4 wbc = boundary_state(face, wcl);
    const FaceGeometry& fg = face_geometry_[face];
    const Mat42 gf =
        corrected_gradient(gl, wcl, wbc, Vec2(fg.tangent[0], fg.tangent[1]), fg.distance);
    flux -= viscous_flux(gas_, wb(1), wb(2), gf.row(1), gf.row(2), gf.row(3), nx, ny,
                         kind != BoundaryKind::Wall);
  }
  return flux * f.area;
}

void FlowModel::residual(const State& w, State& r, Linearization* lin) const {
  const int nc = mesh_.n_cells(), nf = mesh_.n_faces(), ni = mesh_.n_interior_faces();
  if (w.rows() != nc) throw InvalidArgument("flow model: state needs one row per cell");
  Grad g_own;
  State phi_own;
  Grad& g = lin ? lin->g : g_own;
  State& phi = lin ? lin->phi : phi_own;  // read only with the limiter on
  gradients(w, g);
  if (opt_.limiter)
    limiters(w, g, phi);
  else
    phi.resize(0, 4);
  if (lin) {
    lin->w = w;
    lin->jf.resize(float_faces_);
    lin->jd.resize(double_faces_);
    lin->viscous.resize(ni);
    lin->boundary_face_state.resize(nf - ni, 4);
  }
  State fluxes(nf, 4);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < nf; ++i) {
    const Face& f = mesh_.faces()[i];
    Vec4 wl, wr;
    face_states(w, g, phi, i, wl, wr);
    if (i >= ni) {
      fluxes.row(i) =
          boundary_flux(i, wl, w.row(f.owner).transpose(), grad_of(g, f.owner)).transpose();
      if (lin) lin->boundary_face_state.row(i - ni) = wl.transpose();
      continue;
    }
    const Vec4 wcl = w.row(f.owner).transpose(), wcr = w.row(f.neighbour).transpose();
    const Mat42 gavg = 0.5 * (grad_of(g, f.owner) + grad_of(g, f.neighbour));
    if (!lin) {
      fluxes.row(i) = interior_flux(i, wl, wr, wcl, wcr, gavg).transpose();
      continue;
    }
    Mat4 jl, jr;
    fluxes.row(i) =
        interior_face_linearization(i, wl, wr, wcl, wcr, gavg, jl, jr, lin->viscous[i]).transpose();
    const int k = jacobian_slot_[i];
    if (k >= 0) {
      lin->jf[k] << jl.cast<float>(), jr.cast<float>();
    } else {
      lin->jd[-1 - k] << jl, jr;
    }
  }
  if (lin) lin->boundary_flux = fluxes.bottomRows(nf - ni);
  gather(fluxes, &source_, r);
}

void FlowModel::gather(const State& fluxes, const State* source, State& r) const {
  const int nc = mesh_.n_cells();
  r.resize(nc, 4);
  // Per cell (deterministic: the same sums in the same order for any thread count).
#pragma omp parallel for schedule(static)
  for (int c = 0; c < nc; ++c) {
    Vec4 s = source ? Vec4(-source->row(c).transpose()) : Vec4::Zero();
    for (int q = cell_face_start_[c]; q < cell_face_start_[c + 1]; ++q) {
      const int i = cell_face_[q].face;
      if (i >= 0)
        s += fluxes.row(i).transpose();
      else
        s -= fluxes.row(-1 - i).transpose();
    }
    r.row(c) = s.transpose();
  }
}

Vec4 FlowModel::interior_face_linearization(int face, const Vec4& wl, const Vec4& wr,
                                            const Vec4& wcl, const Vec4& wcr, const Mat42& gavg,
                                            Mat4& jl, Mat4& jr,
                                            std::array<double, 4>& viscous) const {
  const Face& f = mesh_.faces()[face];
  const double nx = f.normal(0), ny = f.normal(1);
  // interior_flux's arithmetic: the same flux, bitwise.
  Vec4 flux = ausm_up_jacobian(gas_, opt_.ausm, wl, wr, nx, ny, grid_flux_(face) / f.area, jl, jr);
  jl *= f.area;
  jr *= f.area;
  viscous = {0.5 * (wl(1) + wr(1)), 0.5 * (wl(2) + wr(2)), 0, 0};
  if (gas_.viscosity > 0) {
    const FaceGeometry& fg = face_geometry_[face];
    const Mat42 gf =
        corrected_gradient(gavg, wcl, wcr, Vec2(fg.tangent[0], fg.tangent[1]), fg.distance);
    const Vec4 fv =
        viscous_flux(gas_, viscous[0], viscous[1], gf.row(1), gf.row(2), gf.row(3), nx, ny);
    viscous[2] = fv(1);
    viscous[3] = fv(2);
    flux -= fv;
  }
  return flux * f.area;
}

void FlowModel::linearize(const State& w, Linearization& lin) const {
  State r;
  residual(w, r, &lin);
}

void FlowModel::linearized_residual(const Linearization& lin, const State& dw, double h,
                                    State& dr) const {
  const int nc = mesh_.n_cells(), nf = mesh_.n_faces(), ni = mesh_.n_interior_faces();
  if (dw.rows() != nc || lin.w.rows() != nc || int(lin.jf.size()) != float_faces_ ||
      int(lin.jd.size()) != double_faces_ || int(lin.viscous.size()) != ni)
    throw InvalidArgument("flow model: the linearisation or the change is of another mesh");
  const State& w = lin.w;
  Grad dg(nc, 8);
#pragma omp parallel for schedule(static)
  for (int c = 0; c < nc; ++c) {
    const Eigen::Matrix<double, 2, 4> gc = cell_gradient_change(w, dw, c);
    for (int k = 0; k < 4; ++k) {
      dg(c, k) = gc(0, k);
      dg(c, 4 + k) = gc(1, k);
    }
  }
  State fluxes(nf, 4);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < nf; ++i) {
    const Face& f = mesh_.faces()[i];
    Vec4 dwl, dwr;
    face_states(dw, dg, lin.phi, i, dwl, dwr);  // linear in (w, g) with phi held
    if (i >= ni) {
      const int b = i - ni;
      const Vec4 wl = lin.boundary_face_state.row(b).transpose();
      const Vec4 wcl = w.row(f.owner).transpose(), dwcl = dw.row(f.owner).transpose();
      const Vec4 fp = boundary_flux(i, wl + h * dwl, wcl + h * dwcl,
                                    grad_of(lin.g, f.owner) + h * grad_of(dg, f.owner));
      fluxes.row(i) = ((fp - lin.boundary_flux.row(b).transpose()) / h).transpose();
      continue;
    }
    const int k = jacobian_slot_[i];
    Vec4 df;
    if (k >= 0) {
      // Stored in single precision, multiplied in double: the face states' changes dwl and
      // dwr must not be rounded (AUSM+-up's low-Mach pressure diffusion acts on their
      // difference; rounded to single precision, the quick preset's steps took 7x the Krylov
      // iterations).
      const Eigen::Matrix<double, 4, 8> j = lin.jf[k].cast<double>();
      df = j.leftCols<4>() * dwl + j.rightCols<4>() * dwr;
    } else {
      const Eigen::Matrix<double, 4, 8>& j = lin.jd[-1 - k];
      df = j.leftCols<4>() * dwl + j.rightCols<4>() * dwr;
    }
    if (gas_.viscosity > 0) {
      const FaceGeometry& fg = face_geometry_[i];
      const Mat42 dgf = corrected_gradient(
          0.5 * (grad_of(dg, f.owner) + grad_of(dg, f.neighbour)), dw.row(f.owner).transpose(),
          dw.row(f.neighbour).transpose(), Vec2(fg.tangent[0], fg.tangent[1]), fg.distance);
      const auto& v = lin.viscous[i];
      // The viscous flux is linear in the gradients; its energy term u fx + v fy also varies
      // with the face velocity.
      Vec4 dv = viscous_flux(gas_, v[0], v[1], dgf.row(1), dgf.row(2), dgf.row(3), f.normal(0),
                             f.normal(1));
      dv(3) += 0.5 * (dwl(1) + dwr(1)) * v[2] + 0.5 * (dwl(2) + dwr(2)) * v[3];
      df -= dv * f.area;
    }
    fluxes.row(i) = df.transpose();
  }
  gather(fluxes, nullptr, dr);
}

SpMat FlowModel::jacobian_pattern() const {
  const int nc = mesh_.n_cells(), ni = mesh_.n_interior_faces();
  std::vector<Triplet> t;
  t.reserve(16 * (nc + 2 * ni));
  auto block = [&](int i, int j) {
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b) t.emplace_back(4 * i + a, 4 * j + b, 0.0);
  };
  for (int c = 0; c < nc; ++c) block(c, c);
  for (int f = 0; f < ni; ++f) {
    block(mesh_.faces()[f].owner, mesh_.faces()[f].neighbour);
    block(mesh_.faces()[f].neighbour, mesh_.faces()[f].owner);
  }
  SpMat m(4 * nc, 4 * nc);
  m.setFromTriplets(t.begin(), t.end());
  m.makeCompressed();
  auto starts = [&](int i, int j) {
    std::array<int, 4> s;
    for (int b = 0; b < 4; ++b) s[b] = int(&m.coeffRef(4 * i, 4 * j + b) - m.valuePtr());
    return s;
  };
  diag_block_.resize(nc);
  for (int c = 0; c < nc; ++c) diag_block_[c] = starts(c, c);
  face_blocks_.resize(ni);
  for (int f = 0; f < ni; ++f) {
    const int o = mesh_.faces()[f].owner, n = mesh_.faces()[f].neighbour;
    face_blocks_[f] = {starts(o, o), starts(o, n), starts(n, o), starts(n, n)};
  }
  pattern_ready_ = true;
  return m;
}

void FlowModel::add_diagonal_block(SpMat& jac, int cell, const Mat4& block) const {
  double* v = jac.valuePtr();
  for (int b = 0; b < 4; ++b)
    for (int a = 0; a < 4; ++a) v[diag_block_[cell][b] + a] += block(a, b);
}

void FlowModel::jacobian(const State& w, SpMat& jac) const {
  if (!pattern_ready_) throw Error("flow model: call jacobian_pattern() before jacobian()");
  const int nf = mesh_.n_faces(), ni = mesh_.n_interior_faces();
  Grad g;
  gradients(w, g);
  State phi;  // read only with the limiter on
  if (opt_.limiter) limiters(w, g, phi);
  std::vector<Mat4> da(nf), db(ni);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < nf; ++i) {
    const Face& f = mesh_.faces()[i];
    Vec4 wl, wr;
    face_states(w, g, phi, i, wl, wr);
    const Vec4 wcl = w.row(f.owner).transpose();
    const Vec4 dl = wl - wcl;
    auto step = [&](const Vec4& x, int k) {
      const double s =
          k == 0   ? 1e-8 * std::abs(gas_.pressure(x))
          : k == 3 ? 1e-7 * std::abs(x(3))
                   : 1e-7 * std::max({std::abs(x(1)), std::abs(x(2)), opt_.reference_velocity});
      return s;
    };
    if (i < ni && opt_.analytic_jacobian) {
      // d/dwcl with the face state moving with the cell value and the gradients frozen:
      // AUSM+-up's Jacobian, and the viscous flux's through the face velocity (half of it)
      // and the corrected gradient (d gf / d wcr_k = e_k t^T / |d|, minus for wcl).
      const Vec4 wcr = w.row(f.neighbour).transpose();
      std::array<double, 4> v;
      interior_face_linearization(i, wl, wr, wcl, wcr,
                                  0.5 * (grad_of(g, f.owner) + grad_of(g, f.neighbour)), da[i],
                                  db[i], v);
      if (gas_.viscosity > 0) {
        const FaceGeometry& fg = face_geometry_[i];
        const Vec2 t = Vec2(fg.tangent[0], fg.tangent[1]) / fg.distance, z = Vec2::Zero();
        for (int k = 1; k < 4; ++k) {
          Vec4 dv = viscous_flux(gas_, v[0], v[1], k == 1 ? t : z, k == 2 ? t : z, k == 3 ? t : z,
                                 f.normal(0), f.normal(1));
          Vec4 vel = Vec4::Zero();
          if (k < 3) vel(3) = 0.5 * v[1 + k];
          da[i].col(k) += (dv - vel) * f.area;
          db[i].col(k) -= (dv + vel) * f.area;
        }
      }
    } else if (i < ni) {
      const Vec4 wcr = w.row(f.neighbour).transpose();
      const Vec4 dr = wr - wcr;
      const Mat42 gavg = 0.5 * (grad_of(g, f.owner) + grad_of(g, f.neighbour));
      const Vec4 f0 = interior_flux(i, wl, wr, wcl, wcr, gavg);
      for (int k = 0; k < 4; ++k) {
        Vec4 a = wcl;
        const double h = step(wcl, k);
        a(k) += h;
        da[i].col(k) = (interior_flux(i, a + dl, wr, a, wcr, gavg) - f0) / h;
        Vec4 b = wcr;
        const double hb = step(wcr, k);
        b(k) += hb;
        db[i].col(k) = (interior_flux(i, wl, b + dr, wcl, b, gavg) - f0) / hb;
      }
    } else {
      const Mat42 gl = grad_of(g, f.owner);
      const Vec4 f0 = boundary_flux(i, wl, wcl, gl);
      for (int k = 0; k < 4; ++k) {
        Vec4 a = wcl;
        const double h = step(wcl, k);
        a(k) += h;
        da[i].col(k) = (boundary_flux(i, a + dl, a, gl) - f0) / h;
      }
    }
  }
  std::fill(jac.valuePtr(), jac.valuePtr() + jac.nonZeros(), 0.0);
  double* v = jac.valuePtr();
  auto add = [&](const std::array<int, 4>& s, const Mat4& m, double sign) {
    for (int b = 0; b < 4; ++b)
      for (int a = 0; a < 4; ++a) v[s[b] + a] += sign * m(a, b);
  };
  for (int i = 0; i < ni; ++i) {
    add(face_blocks_[i][0], da[i], 1.0);
    add(face_blocks_[i][1], db[i], 1.0);
    add(face_blocks_[i][2], da[i], -1.0);
    add(face_blocks_[i][3], db[i], -1.0);
  }
  for (int i = ni; i < nf; ++i) add(diag_block_[mesh_.faces()[i].owner], da[i], 1.0);
}

Mat4 FlowModel::preconditioner(const Vec4& w, int cell) const {
  const double c = gas_.sound_speed(w(3));
  const double rho = gas_.density(w);
  const double h = std::sqrt(mesh_.volumes()[cell]);
  const double speed = std::hypot(w(1), w(2));
  double ur = std::max({speed, opt_.reference_velocity, gas_.viscosity / (rho * h)});
  ur = std::min(ur, c);
  const double theta = 1.0 / (ur * ur) + 1.0 / (gas_.cp() * w(3));
  return gas_.dq_dw(w, theta);
}

void FlowModel::local_time_step(const State& w, VecX& dt) const {
  const int nc = mesh_.n_cells();
  dt.resize(nc);
  const auto& faces = mesh_.faces();
#pragma omp parallel for schedule(static)
  for (int c = 0; c < nc; ++c) {
    const Vec4 wc = w.row(c).transpose();
    const double a = gas_.sound_speed(wc(3));
    const double rho = gas_.density(wc);
    const double vol = mesh_.volumes()[c];
    double hmin = std::sqrt(vol);
    for (int f : mesh_.cell_faces()[c]) hmin = std::min(hmin, vol / faces[f].area);
    const double speed = std::hypot(wc(1), wc(2));
    double ur = std::max({speed, opt_.reference_velocity, gas_.viscosity / (rho * hmin)});
    ur = std::min(ur, a);
    const double alpha = 0.5 * (1 - ur * ur / (a * a));
    const double nu = gas_.viscosity / rho * std::max(4.0 / 3.0, gas_.gamma / gas_.prandtl);
    double sum = 0;
    for (int f : mesh_.cell_faces()[c]) {
      const Face& fc = faces[f];
      const double un =
          std::abs(wc(1) * fc.normal(0) + wc(2) * fc.normal(1) - grid_flux_(f) / fc.area);
      const double lam = un * (1 - alpha) + std::sqrt(alpha * alpha * un * un + ur * ur);
      sum += fc.area * lam + 2 * nu * fc.area * fc.area / vol;
    }
    dt(c) = vol / sum;
  }
}

void FlowModel::wall_distribution(const State& w, int group, double p_inf, VecX& pressure,
                                  Eigen::MatrixX2d& traction) const {
  const auto& fs = mesh_.group_faces(group);
  pressure.resize(fs.size());
  traction.resize(fs.size(), 2);
  for (size_t k = 0; k < fs.size(); ++k) {
    // Only the owner's gradient and limiter are needed: computed here, not over the mesh.
    const int i = fs[k];
    const Face& f = mesh_.faces()[i];
    const Mat42 go = cell_gradient(w, f.owner).transpose();
    Vec4 wl = w.row(f.owner).transpose();
    if (opt_.second_order)
      wl += cell_limiter(w, go, f.owner).cwiseProduct(go * (f.centre - mesh_.centroids()[f.owner]));
    const Vec4 wb = boundary_state(i, wl);
    pressure(k) = wb(0) - p_inf;
    traction.row(k).setZero();
    const BoundaryKind kind = bcs_[group].kind;
    if (gas_.viscosity > 0 && kind != BoundaryKind::Symmetry) {
      const Vec4 wcl = w.row(f.owner).transpose();
      const FaceGeometry& fg = face_geometry_[i];
      const Mat42 gf = corrected_gradient(go, wcl, boundary_state(i, wcl),
                                          Vec2(fg.tangent[0], fg.tangent[1]), fg.distance);
      const Vec4 fv = viscous_flux(gas_, wb(1), wb(2), gf.row(1), gf.row(2), gf.row(3), f.normal(0),
                                   f.normal(1), false);
      // Traction on the body, whose outward normal is -n: tau.(-n).
      traction(k, 0) = -fv(1);
      traction(k, 1) = -fv(2);
    }
  }
}

WallLoads FlowModel::wall_loads(const State& w, const std::vector<int>& groups, double p_inf,
                                const Eigen::Vector2d& ref_point) const {
  WallLoads out;
  for (int g : groups) {
    VecX p;
    Eigen::MatrixX2d t;
    wall_distribution(w, g, p_inf, p, t);
    const auto& fs = mesh_.group_faces(g);
    for (size_t k = 0; k < fs.size(); ++k) {
      const Face& f = mesh_.faces()[fs[k]];
      const Vec2 fp = p(k) * f.normal * f.area;  // body normal is -n: -(p) n_body = p n
      const Vec2 fvis = t.row(k).transpose() * f.area;
      out.pressure_force += fp;
      out.viscous_force += fvis;
      const Vec2 r = f.centre - ref_point;
      const Vec2 ft = fp + fvis;
      out.moment += r(0) * ft(1) - r(1) * ft(0);
    }
  }
  return out;
}

void FlowModel::derived_fields(const State& w, VecX& density, VecX& mach) const {
  const Eigen::Index n = w.rows();
  density.resize(n);
  mach.resize(n);
  for (Eigen::Index c = 0; c < n; ++c) {
    const Vec4 wc = w.row(c).transpose();
    density(c) = gas_.density(wc);
    mach(c) = std::hypot(wc(1), wc(2)) / gas_.sound_speed(wc(3));
  }
}

Vec4 FlowModel::residual_norms(const State& r, double temperature_ref) const {
  const double rho = opt_.reference_density, u = opt_.reference_velocity, l = opt_.reference_length;
  const int nc = r.rows();
  Vec4 s = Vec4::Zero();
  for (int c = 0; c < nc; ++c) s += r.row(c).transpose().cwiseAbs2();
  s = (s / std::max(nc, 1)).cwiseSqrt();
  return {s(0) / (rho * u * l), s(1) / (rho * u * u * l), s(2) / (rho * u * u * l),
          s(3) / (rho * u * gas_.cp() * temperature_ref * l)};
}

}  // namespace dewing::fv
