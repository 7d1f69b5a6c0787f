// Verification of the dewing::fv flow model and solver against mathematics: free-stream
// preservation, the discrete GCL on a moving mesh, and the order of accuracy by manufactured
// solutions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include "dewing/common/error.h"
#include "dewing/fv/flow_solver.h"
#include "fv_test_meshes.h"

using namespace dewing;
using namespace dewing::fv;
using dewing::fv::testing::box_mesh;

namespace {

constexpr double kEps = std::numeric_limits<double>::epsilon();

GasModel air(double mu) {
  GasModel g;
  g.viscosity = mu;
  return g;
}

FlowOptions options(double u_ref, double mach, bool limiter = false) {
  FlowOptions o;
  o.reference_velocity = u_ref;
  o.reference_length = 1.0;
  o.reference_density = 1.2;
  o.ausm.cutoff_mach = mach;
  o.limiter = limiter;
  return o;
}

std::vector<BoundaryCondition> uniform_far_field(const Mesh& m, const Vec4& w,
                                                 BoundaryKind kind = BoundaryKind::FarField) {
  std::vector<BoundaryCondition> bcs;
  for (size_t g = 0; g < m.group_names().size(); ++g) {
    BoundaryCondition bc;
    bc.kind = kind;
    bc.data = State(m.group_faces(int(g)).size(), 4);
    bc.data.rowwise() = w.transpose();
    bcs.push_back(bc);
  }
  return bcs;
}

}  // namespace

// A uniform flow is an exact discrete solution on any mesh: its residual is round-off.
TEST(FvFlow, FreeStreamIsPreservedOnRandomlyDistortedMixedMesh) {
  for (BoundaryKind kind : {BoundaryKind::FarField, BoundaryKind::FreeStream})
    for (bool limiter : {false, true})
      for (double speed : {30.0, 0.3}) {  // M = 0.1 and 0.001
        const Mesh m = box_mesh(16, 12, 1.0, 1.0, 0.35, true, 11);
        const Vec4 w0(0.0, speed, -0.4 * speed, 288.15);
        FlowModel model(Mesh(m), air(1e-3 * speed / 30.0), uniform_far_field(m, w0, kind),
                        options(speed, speed / 340.0, limiter));
        State w(m.n_cells(), 4);
        w.rowwise() = w0.transpose();
        State r;
        model.residual(w, r);
        const Vec4 n = model.residual_norms(r, 288.15);
        // Normalised by rho U^k L: each face flux carries round-off of eps times its largest
        // term (rho cp T U for energy, p_ref-free momentum): 1e3 eps leaves room for the sums.
        std::printf("free stream, kind %d, limiter %d, M %.3f: residual %.2e\n", int(kind),
                    int(limiter), std::hypot(w0(1), w0(2)) / model.gas().sound_speed(w0(3)),
                    n.maxCoeff());
        EXPECT_LT(n.maxCoeff(), 1e3 * kEps)
            << "kind " << int(kind) << " limiter " << limiter << ": " << n.transpose();
      }
}

namespace {

// Right eigenvectors (columns) and eigenvalues of Gamma^-1 A_n, A_n = dF.n/dW by central
// differences of the exact flux: computed independently of the boundary condition's algebra.
void preconditioned_waves(const FlowModel& model, const Vec4& w, double nx, double ny,
                          Mat4& vectors, Vec4& speeds) {
  const GasModel& gas = model.gas();
  Mat4 a;
  for (int k = 0; k < 4; ++k) {
    const double h = 1e-6 * (k == 0 ? gas.reference_pressure : k == 3 ? w(3) : 1.0);
    Vec4 wp = w, wm = w;
    wp(k) += h;
    wm(k) -= h;
    a.col(k) = (physical_inviscid_flux(gas, wp, nx, ny) - physical_inviscid_flux(gas, wm, nx, ny)) /
               (2 * h);
  }
  Eigen::EigenSolver<Mat4> es(model.preconditioner(w, 0).inverse() * a);
  vectors = es.eigenvectors().real();
  speeds = es.eigenvalues().real();
}

}  // namespace

// The characteristic far field keeps exactly the outgoing waves of an interior perturbation
// and removes the incoming ones, for the waves of the preconditioned system (U_r = V) at
// low Mach and of the physical one (U_r = c) otherwise, on inflow, outflow and nearly
// tangential faces, subsonic and supersonic.
TEST(FvFlow, CharacteristicFarFieldKeepsOutgoingAndRemovesIncomingWaves) {
  const Mesh m = box_mesh(4, 4);
  struct Case {
    double speed, u_ref;
  };
  // c = 340 m/s: M = 0.001 preconditioned, M = 0.3 with U_ref = c (physical waves), M = 1.5.
  for (const Case cs : {Case{0.34, 0.34}, Case{102.0, 340.0}, Case{510.0, 510.0}}) {
    const double t0 = 340.0 * 340.0 / (1.4 * 287.05);
    const Vec4 wf(0.0, cs.speed * std::cos(0.3), cs.speed * std::sin(0.3), t0);
    FlowModel model(Mesh(m), air(0.0), uniform_far_field(m, wf), options(cs.u_ref, 0.1));
    for (double angle : {0.1, 1.2, 0.3 + M_PI / 2 - 1e-3, 2.5, 3.6}) {
      const double nx = std::cos(angle), ny = std::sin(angle);
      Mat4 r;
      Vec4 lam;
      preconditioned_waves(model, wf, nx, ny, r, lam);

      const Vec4 scale(1.2 * cs.speed * 340.0, cs.speed, cs.speed, cs.speed * 340.0 / 1005.0);
      for (int k = 0; k < 4; ++k) {
        const Vec4 dw = 1e-3 * r.col(k) / (r.col(k).cwiseQuotient(scale)).cwiseAbs().maxCoeff();
        const Vec4 wb = model.characteristic_state(wf + dw, wf, nx, ny, 0.0);
        const Vec4 expect = lam(k) > 0 ? Vec4(wf + dw) : wf;
        // Eigenvectors from finite differences of the flux (relative error ~1e-8), applied
        // to a perturbation of 1e-3 of the scales: 1e-9 of the scales is the truncation.
        EXPECT_LT(((wb - expect).cwiseQuotient(scale)).cwiseAbs().maxCoeff(), 1e-9)
            << "speed " << cs.speed << " angle " << angle << " wave " << k << " lambda " << lam(k)
            << ": wb - wf = " << (wb - wf).transpose();
      }
    }
  }
}

// The far field's wave split with U_r = min(c, k V): an outgoing acoustic wave of the
// physical system, dp = rho c du_n, on a face along the free stream (u_n = 0) comes back with
// the reflection coefficient (U_r - c) / (U_r + c): nearly whole for the preconditioned waves
// (k = 1 at M = 0.004), none for the physical ones (k V >= c).
TEST(FvFlow, FarFieldReflectsAnOutgoingAcousticWaveAsItsReferenceSpeedSays) {
  const Mesh m = box_mesh(4, 4);
  const double t0 = 340.0 * 340.0 / (1.4 * 287.05), speed = 1.36;  // c = 340 m/s, M = 0.004
  const Vec4 wf(0.0, speed, 0.0, t0);
  for (double k : {1.0, 2.0, 20.0, 1000.0}) {
    FlowOptions o = options(speed, speed / 340.0);
    o.far_field_speed_ratio = k;
    FlowModel model(Mesh(m), air(0.0), uniform_far_field(m, wf), o);
    const double rho = model.gas().density(wf), c = model.gas().sound_speed(t0);
    const double ur = std::min(c, k * speed);
    const double du = 1e-4 * speed, dp = rho * c * du;  // outgoing along n = (0, 1)
    const Vec4 wb = model.characteristic_state(
        wf + Vec4(dp, 0.0, du, dp / (rho * model.gas().cp())), wf, 0.0, 1.0, 0.0);
    const double pb = wb(0) - wf(0), ub = wb(2) - wf(2);
    const double reflected = (pb - rho * c * ub) / (pb + rho * c * ub);
    EXPECT_NEAR(reflected, (ur - c) / (ur + c), 1e-12) << "far_field_speed_ratio " << k;
  }
}

// Uniform flow on an arbitrarily moving mesh stays uniform (discrete GCL of BDF1/BDF2).
TEST(FvFlow, GeometricConservationLawOnMovingMesh) {
  const Mesh m = box_mesh(12, 10, 1.0, 1.0, 0.25, true, 5);
  const Vec4 w0(0.0, 20.0, 5.0, 300.0);
  FlowModel model(Mesh(m), air(1e-3), uniform_far_field(m, w0), options(20.0, 0.06));
  State w(m.n_cells(), 4);
  w.rowwise() = w0.transpose();
  FlowSolver solver(model, w, 300.0);
  PseudoTimeOptions opt;
  opt.absolute_tolerance = 1e-11;
  const Eigen::MatrixX2d x0 = m.nodes();
  const double dts[] = {1e-3, 1e-3, 1.5e-3, 0.7e-3, 1e-3, 1e-3};
  double t = 0;
  for (double dt : dts) {
    t += dt;
    Eigen::MatrixX2d x = x0;
    for (int i = 0; i < x.rows(); ++i) {
      const double ix = x0(i, 0), iy = x0(i, 1);
      const double bump = ix * (1 - ix) * iy * (1 - iy);  // boundary nodes stay put
      x(i, 0) += 3.0 * bump * std::sin(40 * t + 3 * iy);
      x(i, 1) += 2.0 * bump * std::cos(55 * t + 2 * ix);
    }
    solver.set_step_options(opt);
    solver.set_next_nodes(x);
    solver.step(dt);
    const State& ws = solver.state();
    double dev = 0;
    for (int c = 0; c < ws.rows(); ++c) {
      dev = std::max(dev, std::abs(ws(c, 0)) / (1.2 * 20 * 20));
      dev = std::max(dev, (ws.row(c).segment<2>(1) - w0.segment<2>(1).transpose()).norm() / 20);
      dev = std::max(dev, std::abs(ws(c, 3) - 300.0) / 300.0);
    }
    // Round-off of the conserved sums relative to the dynamic scales above.
    EXPECT_LT(dev, 1e-9) << "t = " << t;
  }
}

namespace {

// Manufactured solution: smooth, subsonic (M ~ 0.15), viscous (Re = rho U L / mu ~ 120).
struct Manufactured {
  double u0 = 50, p1 = 800, t0 = 300;
  Vec4 w(double x, double y) const {
    return {p1 * std::sin(M_PI * x) * std::cos(0.5 * M_PI * y),
            u0 * (1 + 0.2 * std::sin(M_PI * x) * std::cos(M_PI * y)),
            u0 * 0.15 * std::cos(M_PI * x) * std::sin(1.5 * M_PI * y),
            t0 * (1 + 0.05 * std::cos(M_PI * x) * std::cos(M_PI * y))};
  }
  Eigen::Matrix<double, 4, 2> grad(double x, double y) const {
    Eigen::Matrix<double, 4, 2> g;
    g(0, 0) = p1 * M_PI * std::cos(M_PI * x) * std::cos(0.5 * M_PI * y);
    g(0, 1) = -p1 * 0.5 * M_PI * std::sin(M_PI * x) * std::sin(0.5 * M_PI * y);
    g(1, 0) = u0 * 0.2 * M_PI * std::cos(M_PI * x) * std::cos(M_PI * y);
    g(1, 1) = -u0 * 0.2 * M_PI * std::sin(M_PI * x) * std::sin(M_PI * y);
    g(2, 0) = -u0 * 0.15 * M_PI * std::sin(M_PI * x) * std::sin(1.5 * M_PI * y);
    g(2, 1) = u0 * 0.15 * 1.5 * M_PI * std::cos(M_PI * x) * std::cos(1.5 * M_PI * y);
    g(3, 0) = -t0 * 0.05 * M_PI * std::sin(M_PI * x) * std::cos(M_PI * y);
    g(3, 1) = -t0 * 0.05 * M_PI * std::cos(M_PI * x) * std::sin(M_PI * y);
    return g;
  }
};

// Error of the discrete steady solution against the manufactured one (RMS over cells of the
// velocity error / u0), on an n x n smoothly distorted mesh.
double mms_error(int n, bool triangles, int* iterations) {
  const Manufactured ms;
  const GasModel gas = air(0.5);
  const Mesh m = box_mesh(n, n, 1.0, 1.0, 0.04, triangles, 0);
  std::vector<BoundaryCondition> bcs;
  for (size_t g = 0; g < m.group_names().size(); ++g) {
    BoundaryCondition bc;
    bc.kind = BoundaryKind::Dirichlet;
    const auto& fs = m.group_faces(int(g));
    bc.data = State(fs.size(), 4);
    for (size_t k = 0; k < fs.size(); ++k) {
      const Vec2 c = m.faces()[fs[k]].centre;
      bc.data.row(k) = ms.w(c(0), c(1)).transpose();
    }
    bcs.push_back(bc);
  }
  FlowModel model(Mesh(m), gas, bcs, options(50.0, 0.15));
  // Source = integral over each cell of div(F_exact): by the divergence theorem, the exact
  // flux through its faces, with 3-point Gauss quadrature (exact to O(h^6) per face).
  const double gx[3] = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)};
  const double gw[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  State face_flux(m.n_faces(), 4);
  for (int i = 0; i < m.n_faces(); ++i) {
    const Face& f = m.faces()[i];
    const Vec2 a = m.nodes().row(f.n0).transpose(), b = m.nodes().row(f.n1).transpose();
    Vec4 s = Vec4::Zero();
    for (int q = 0; q < 3; ++q) {
      const Vec2 p = 0.5 * (a + b) + 0.5 * gx[q] * (b - a);
      const Vec4 we = ms.w(p(0), p(1));
      const auto ge = ms.grad(p(0), p(1));
      const Vec4 fl = physical_inviscid_flux(gas, we, f.normal(0), f.normal(1)) -
                      viscous_flux(gas, we(1), we(2), ge.row(1), ge.row(2), ge.row(3), f.normal(0),
                                   f.normal(1));
      s += 0.5 * gw[q] * f.area * fl;
    }
    face_flux.row(i) = s.transpose();
  }
  State src = State::Zero(m.n_cells(), 4);
  for (int c = 0; c < m.n_cells(); ++c)
    for (int i : m.cell_faces()[c])
      src.row(c) += (m.faces()[i].owner == c ? 1.0 : -1.0) * face_flux.row(i);
  model.set_source(src);
  State w(m.n_cells(), 4);
  for (int c = 0; c < m.n_cells(); ++c)
    w.row(c) = ms.w(m.centroids()[c](0), m.centroids()[c](1)).transpose();
  FlowSolver solver(model, w, 300.0);
  PseudoTimeOptions opt;
  opt.cfl_initial = 50;
  opt.relative_tolerance = 1e-9;
  opt.absolute_tolerance = 1e-13;
  const SolveReport rep = solver.solve_steady(opt);
  if (iterations) *iterations = rep.iterations;
  double e2 = 0, vol = 0;
  for (int c = 0; c < m.n_cells(); ++c) {
    const Vec4 we = ms.w(m.centroids()[c](0), m.centroids()[c](1));
    const double v = m.volumes()[c];
    e2 += v * (solver.state().row(c).segment<2>(1).transpose() - we.segment<2>(1)).squaredNorm();
    vol += v;
  }
  return std::sqrt(e2 / vol) / ms.u0;
}

}  // namespace

TEST(FvFlow, ManufacturedSolutionIsSecondOrderOnQuads) {
  int it[3];
  const double e8 = mms_error(8, false, &it[0]);
  const double e16 = mms_error(16, false, &it[1]);
  const double e32 = mms_error(32, false, &it[2]);
  const double r1 = std::log2(e8 / e16), r2 = std::log2(e16 / e32);
  std::printf("MMS quads: errors %.3e %.3e %.3e, orders %.3f %.3f, iterations %d %d %d\n", e8, e16,
              e32, r1, r2, it[0], it[1], it[2]);
  EXPECT_GT(r2, 1.8);  // second-order scheme; 1.8 allows pre-asymptotic drift
}

TEST(FvFlow, ManufacturedSolutionIsSecondOrderOnTriangles) {
  const double e8 = mms_error(8, true, nullptr);
  const double e16 = mms_error(16, true, nullptr);
  const double e32 = mms_error(32, true, nullptr);
  const double r1 = std::log2(e8 / e16), r2 = std::log2(e16 / e32);
  std::printf("MMS mixed: errors %.3e %.3e %.3e, orders %.3f %.3f\n", e8, e16, e32, r1, r2);
  EXPECT_GT(r2, 1.8);
}

TEST(FvFlow, BadStateIsRejected) {
  const Mesh m = box_mesh(4, 4);
  const Vec4 w0(0.0, 1.0, 0.0, 288.15);
  FlowModel model(Mesh(m), air(1e-3), uniform_far_field(m, w0), options(1.0, 0.01));
  State w(m.n_cells(), 4);
  w.rowwise() = w0.transpose();
  w(3, 1) = std::nan("");
  EXPECT_THROW(FlowSolver(model, w, 288.15), InvalidArgument);
}
