// The Jacobian-vector product of the Newton-Krylov solve: AUSM+-up's forward-mode face
// Jacobians and the linearised residual against central differences of the functions they
// differentiate.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "dewing/fv/flow_model.h"
#include "fv_test_meshes.h"

using namespace dewing;
using namespace dewing::fv;
using dewing::fv::testing::box_mesh;

// The flux the Jacobians come with is bitwise ausm_up_flux's, and the directional derivative
// (jl dwl + jr dwr) agrees with the fourth-order central difference of ausm_up_flux along
// (dwl, dwr) to 1e-6 of the sum of the terms' magnitudes (sum_k |J_ik dw_k|) in every row
// (measured 1.4e-9; a wrong term would be O(1)), at M = 0.004 (the membrane's) and 0.3, on
// moving faces, in random directions.
TEST(FvLinearization, AusmJacobianIsTheDerivativeOfTheFlux) {
  GasModel gas;
  std::mt19937 gen(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (double speed : {1.445, 100.0}) {
    AusmParams ap;
    ap.cutoff_mach = speed / 340.0;
    const double q = 0.5 * 1.2 * speed * speed;
    const Vec4 scale(q, speed, speed, 1.0);
    double worst = 0;
    int skipped = 0;
    for (int trial = 0; trial < 200; ++trial) {
      const Vec4 wl(q * u(gen), speed * (1 + 0.2 * u(gen)), 0.3 * speed * u(gen),
                    288.15 + 2 * u(gen));
      const Vec4 wr(q * u(gen), speed * (1 + 0.2 * u(gen)), 0.3 * speed * u(gen),
                    288.15 + 2 * u(gen));
      const double th = M_PI * u(gen), nx = std::cos(th), ny = std::sin(th);
      const double vg = 0.1 * speed * u(gen);
      Mat4 jl, jr;
      const Vec4 f = ausm_up_jacobian(gas, ap, wl, wr, nx, ny, vg, jl, jr);
      const Vec4 f0 = ausm_up_flux(gas, ap, wl, wr, nx, ny, vg);
      for (int i = 0; i < 4; ++i) EXPECT_EQ(f(i), f0(i));  // bitwise
      Vec4 dl, dr;
      for (int k = 0; k < 4; ++k) {
        dl(k) = scale(k) * u(gen);
        dr(k) = scale(k) * u(gen);
      }
      const auto at = [&](double t) {
        return ausm_up_flux(gas, ap, wl + t * dl, wr + t * dr, nx, ny, vg);
      };
      const auto difference = [&](double h) {
        return Vec4((8 * (at(h) - at(-h)) - (at(2 * h) - at(-2 * h))) / (12 * h));
      };
      const Vec4 jd = jl * dl + jr * dr;
      const Vec4 terms = jl.cwiseAbs() * dl.cwiseAbs() + jr.cwiseAbs() * dr.cwiseAbs();
      // A switch of a branch (the cut-off Mach number, the upwind side) within the stencil
      // spoils the difference, not the derivative: such a direction (the two steps' differences
      // disagree) is skipped, and counted.
      const Vec4 fd = difference(1e-4), fd2 = difference(2.5e-5);
      if (((fd - fd2).cwiseAbs().array() > 1e-8 * terms.array()).any()) {
        ++skipped;
        continue;
      }
      for (int i = 0; i < 4; ++i) {
        const double err = std::abs(jd(i) - fd(i)) / terms(i);
        worst = std::max(worst, err);
        EXPECT_LT(err, 1e-6) << "speed " << speed << " trial " << trial << " row " << i << ": "
                             << jd(i) << " against " << fd(i);
      }
    }
    EXPECT_LT(skipped, 20) << "speed " << speed;
    std::printf("AUSM+-up Jacobian, V = %g m/s: worst relative error %.2e (%d of 200 skipped)\n",
                speed, worst, skipped);
  }
}

namespace {

// Air, viscous (mu 1e-3 V: a low Reynolds number, the viscous terms large) or inviscid.
GasModel test_gas(double speed, bool viscous) {
  GasModel gas;
  gas.viscosity = viscous ? 1e-3 * speed : 0.0;
  return gas;
}

// The scales of a flow at `speed` (m/s), AUSM+-up's cut-off at its Mach number.
FlowOptions test_options(double speed) {
  FlowOptions o;
  o.reference_velocity = speed;
  o.reference_density = 1.2;
  o.ausm.cutoff_mach = speed / 340.0;
  return o;
}

// A smooth, non-uniform flow on a distorted mixed mesh, every boundary kind the residual
// differentiates on some group, and grid fluxes on every face.
struct Case {
  Mesh mesh;
  std::unique_ptr<FlowModel> model;
  State w;
};

Case make_case(double speed, const BoundaryKind kinds[4], bool viscous) {
  Case cs{box_mesh(10, 8, 1.0, 0.8, 0.3, true, 5), nullptr, State()};
  const Mesh& m = cs.mesh;
  const Vec4 wf(0.0, speed, 0.1 * speed, 288.15);
  std::vector<BoundaryCondition> bcs;
  for (int g = 0; g < 4; ++g) {
    BoundaryCondition bc;
    bc.kind = kinds[g];
    bc.data = State(m.group_faces(g).size(), 4);
    bc.data.rowwise() = wf.transpose();
    if (bc.kind == BoundaryKind::Wall) bc.data.col(1).setConstant(0.05 * speed);
    if (bc.kind == BoundaryKind::PressureOutlet) bc.data.col(0).setConstant(3.0);
    bcs.push_back(bc);
  }
  cs.model =
      std::make_unique<FlowModel>(Mesh(m), test_gas(speed, viscous), bcs, test_options(speed));
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  VecX gf(m.n_faces());
  for (int i = 0; i < m.n_faces(); ++i) gf(i) = 0.02 * speed * m.faces()[i].area * u(gen);
  cs.model->set_grid_flux(gf);
  cs.w.resize(m.n_cells(), 4);
  const double q = 0.5 * 1.2 * speed * speed;
  for (int c = 0; c < m.n_cells(); ++c) {
    const double x = m.centroids()[c](0), y = m.centroids()[c](1);
    cs.w.row(c) << q * std::sin(3 * x) * std::cos(2 * y), speed * (1 + 0.3 * std::sin(2 * y + x)),
        0.2 * speed * std::cos(3 * x - y), 288.15 + 3 * std::sin(x + 2 * y);
  }
  return cs;
}

}  // namespace

// (dR/dW) dw from FlowModel::linearized_residual equals the central difference of the
// residual along dw to 1e-6 of each equation's largest entry (measured 1.7e-7, as with the
// face Jacobians in single precision: the boundary faces' one-sided difference), inviscid
// and viscous, at M = 0.004 and 0.3, with walls (moving), far fields, an inlet, an outlet,
// a free stream and symmetry, on a distorted mesh of triangles and quadrilaterals; the
// residual computed with the linearisation is bitwise the plain one.
TEST(FvLinearization, LinearizedResidualIsTheDerivativeOfTheResidual) {
  const BoundaryKind set_a[4] = {BoundaryKind::VelocityInlet, BoundaryKind::PressureOutlet,
                                 BoundaryKind::Wall, BoundaryKind::FarField};
  const BoundaryKind set_b[4] = {BoundaryKind::FarField, BoundaryKind::FreeStream,
                                 BoundaryKind::Symmetry, BoundaryKind::Wall};
  for (const BoundaryKind* kinds : {set_a, set_b})
    for (double speed : {1.445, 100.0})
      for (bool viscous : {false, true}) {
        Case cs = make_case(speed, kinds, viscous);
        const FlowModel& model = *cs.model;
        const int nc = cs.mesh.n_cells();
        std::mt19937 gen(11);
        std::uniform_real_distribution<double> u(-1.0, 1.0);
        const double q = 0.5 * 1.2 * speed * speed;
        const double scale[4] = {q, speed, speed, 1.0};
        State dw(nc, 4);
        for (int c = 0; c < nc; ++c)
          for (int k = 0; k < 4; ++k) dw(c, k) = scale[k] * u(gen);
        FlowModel::Linearization lin;
        State r_plain, r_fused;
        model.residual(cs.w, r_plain);
        model.residual(cs.w, r_fused, &lin);  // the residual with its linearisation
        EXPECT_TRUE(r_fused == r_plain);      // bitwise
        State dr;
        // h as the solver sets it: the largest perturbation 1e-7 of (p_abs, U, U, T).
        double vmax = 0;
        const double ref[4] = {model.gas().reference_pressure, speed, speed, 288.15};
        for (int c = 0; c < nc; ++c)
          for (int k = 0; k < 4; ++k) vmax = std::max(vmax, std::abs(dw(c, k)) / ref[k]);
        model.linearized_residual(lin, dw, 1e-7 / vmax, dr);
        const double eps = 1e-5 / vmax;
        State rp, rm;
        model.residual(cs.w + eps * dw, rp);
        model.residual(cs.w - eps * dw, rm);
        const State fd = (rp - rm) / (2 * eps);
        double err = 0, size = 0;
        for (int k = 0; k < 4; ++k) {
          err = std::max(
              err, (dr.col(k) - fd.col(k)).cwiseAbs().maxCoeff() / fd.col(k).cwiseAbs().maxCoeff());
          size = std::max(size, fd.col(k).cwiseAbs().maxCoeff());
        }
        std::printf("linearised residual, kinds %d%d%d%d, V %g, viscous %d: error %.2e\n",
                    int(kinds[0]), int(kinds[1]), int(kinds[2]), int(kinds[3]), speed, int(viscous),
                    err);
        EXPECT_GT(size, 0);
        EXPECT_LT(err, 1e-6) << "speed " << speed << " viscous " << viscous;
      }
}

// The analytic assembly of the approximate Jacobian (FlowOptions::analytic_jacobian, AUSM+-up's
// Jacobians and the viscous flux's linear part on interior faces) equals the finite-difference
// one (8 face-flux evaluations a face) to within the latter's own error, relative to the
// largest entry of each of the 16 (equation, variable) pairs, viscous and inviscid: 1e-6 at
// M = 0.3 (measured 2e-7) and 1e-4 at M = 0.004 (measured 2e-5), where the one-sided pressure
// step, 1e-8 p_abs = 1e-3 Pa, is 1e-3 of the dynamic pressure.
TEST(FvLinearization, AnalyticJacobianEqualsTheFiniteDifferenceOne) {
  const BoundaryKind kinds[4] = {BoundaryKind::VelocityInlet, BoundaryKind::PressureOutlet,
                                 BoundaryKind::Wall, BoundaryKind::FarField};
  for (double speed : {1.445, 100.0})
    for (bool viscous : {false, true}) {
      Case cs = make_case(speed, kinds, viscous);
      FlowOptions o = cs.model->options();
      o.analytic_jacobian = true;  // cs.model's is the finite-difference assembly (the default)
      ASSERT_FALSE(cs.model->options().analytic_jacobian);
      std::vector<BoundaryCondition> bcs;
      for (int g = 0; g < 4; ++g) bcs.push_back(cs.model->boundary(g));
      FlowModel analytic_model(Mesh(cs.mesh), cs.model->gas(), bcs, o);
      analytic_model.set_grid_flux(cs.model->grid_flux());
      SpMat a = analytic_model.jacobian_pattern(), b = cs.model->jacobian_pattern();
      analytic_model.jacobian(cs.w, a);
      cs.model->jacobian(cs.w, b);
      ASSERT_EQ(a.nonZeros(), b.nonZeros());
      Mat4 err = Mat4::Zero(), size = Mat4::Zero();
      for (int col = 0; col < a.outerSize(); ++col)
        for (SpMat::InnerIterator ia(a, col), ib(b, col); ia; ++ia, ++ib) {
          ASSERT_EQ(ia.row(), ib.row());
          const int r = int(ia.row() % 4), c = col % 4;
          err(r, c) = std::max(err(r, c), std::abs(ia.value() - ib.value()));
          size(r, c) = std::max(size(r, c), std::abs(ib.value()));
        }
      double worst = 0;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c)
          if (size(r, c) > 0) worst = std::max(worst, err(r, c) / size(r, c));
      std::printf("analytic Jacobian, V %g, viscous %d: largest relative difference %.2e\n", speed,
                  int(viscous), worst);
      EXPECT_LT(worst, speed < 10 ? 1e-4 : 1e-6) << "speed " << speed << " viscous " << viscous;
    }
}

// The same on a C-grid with a wake cut (testing::c_mesh: the cells above and below the cut
// are face neighbours through shared nodes, and the wake cells next to the cut reach an
// aspect ratio of ~2000), second order, viscous and inviscid, with a smooth non-uniform flow
// and a smooth direction, measured in every cell against that cell's own change:
// |dr_c - fd_c| <= 1e-5 (|fd_c| + 1e-5 max |fd|) for each equation (measured 2.7e-7 at
// M = 0.004, 1.0e-6 at M = 0.3 in a far-field corner cell: the boundary faces' one-sided
// difference). In a long thin cell the fluxes through its two long faces nearly cancel
// (their sum is ~1/aspect of each), so face Jacobians rounded to single precision (6e-8)
// made the cell's product wrong by ~aspect x 6e-8: 7e-5 and 1.3e-4 here, in the long wake
// cells at the cut, and the quick membrane C-grid's second-order steady solve stalled at a
// residual drop of 2e-5 (it converges with the Jacobians in double). The largest-entry
// measure of the test above does not see it (3e-8 with either on the membrane C-grid).
// That is the exact product (FlowOptions::float_jacobian_aspect = 0, double everywhere). With
// the default (single precision where both cells' aspect ratios are <= 32) the long cells'
// products are bitwise the exact ones (all their faces keep double Jacobians), and the other
// cells' differ from the exact ones by the single-precision rounding of their faces'
// Jacobians times their own cancellation (the net change against its faces' changes; measured
// 4.4e-5 at most at M = 0.3, 2.8e-5 at M = 0.004).
TEST(FvLinearization, LinearizedResidualOnACGridWithAWakeCut) {
  const Mesh mesh = dewing::fv::testing::c_mesh();
  const int nc = mesh.n_cells();
  double aspect = 0;
  std::vector<double> lmin(nc, 1e300), lmax(nc, 0.0);  // each cell's shortest and longest face
  for (int c = 0; c < nc; ++c) {
    for (int f : mesh.cell_faces()[c]) {
      lmin[c] = std::min(lmin[c], mesh.faces()[f].area);
      lmax[c] = std::max(lmax[c], mesh.faces()[f].area);
    }
    aspect = std::max(aspect, lmax[c] / lmin[c]);
  }
  std::printf("C-grid: %d cells, largest aspect ratio %.0f\n", nc, aspect);
  EXPECT_GT(aspect, 1000);
  for (double speed : {1.445, 100.0})
    for (bool viscous : {false, true}) {
      const Vec4 wf(0.0, speed, 0.07 * speed, 288.15);
      std::vector<BoundaryCondition> bcs(2);
      bcs[0].kind = BoundaryKind::Wall;
      bcs[0].data = State::Zero(mesh.group_faces(0).size(), 4);
      bcs[1].kind = BoundaryKind::FarField;
      bcs[1].data = State(mesh.group_faces(1).size(), 4);
      bcs[1].data.rowwise() = wf.transpose();
      FlowOptions exact = test_options(speed);
      exact.float_jacobian_aspect = 0;
      const FlowModel model(Mesh(mesh), test_gas(speed, viscous), bcs, exact);
      const FlowModel mixed(Mesh(mesh), test_gas(speed, viscous), bcs, test_options(speed));
      EXPECT_EQ(model.double_jacobian_faces(), mesh.n_interior_faces());
      EXPECT_GT(mixed.double_jacobian_faces(), 0);
      EXPECT_LT(mixed.double_jacobian_faces(), mesh.n_interior_faces());
      const double q = 0.5 * 1.2 * speed * speed;
      State w(nc, 4), dw(nc, 4);
      for (int c = 0; c < nc; ++c) {
        const double x = mesh.centroids()[c](0), y = mesh.centroids()[c](1);
        const double r = std::hypot(x, y) + 1;  // the flow varies over the body's size near it
        w.row(c) << q * std::sin(3 * x / r) * std::cos(2 * y / r),
            speed * (1 + 0.3 * std::sin(2 * y / r + x / r)), 0.2 * speed * std::cos(3 * x / r - y),
            288.15 + 3 * std::sin(x / r + 2 * y);
        dw.row(c) << q * std::cos(2 * x / r + y), speed * std::sin(x / r - 3 * y / r),
            speed * std::cos(x / r + y), std::sin(3 * y / r - x / r);
      }
      FlowModel::Linearization lin;
      State r0;
      model.residual(w, r0, &lin);
      double vmax = 0;
      const double ref[4] = {model.gas().reference_pressure, speed, speed, 288.15};
      for (int c = 0; c < nc; ++c)
        for (int k = 0; k < 4; ++k) vmax = std::max(vmax, std::abs(dw(c, k)) / ref[k]);
      State dr;
      model.linearized_residual(lin, dw, 1e-7 / vmax, dr);
      const auto along = [&](double t) {
        State rt;
        model.residual(w + t * dw, rt);
        return rt;
      };
      // Fourth-order central difference at 1e-4 of p_abs: its truncation and round-off both
      // below 1e-6 of a cell's change (1e-5: round-off 2e-5 in the cells next to the cut at
      // M = 0.004; 1e-3: the truncation 3e-3).
      const double eps = 1e-4 / vmax;
      const State fd =
          (8 * (along(eps) - along(-eps)) - (along(2 * eps) - along(-2 * eps))) / (12 * eps);
      double worst = 0;
      for (int k = 0; k < 4; ++k) {
        const double floor = 1e-5 * fd.col(k).cwiseAbs().maxCoeff();
        for (int c = 0; c < nc; ++c) {
          const double err = std::abs(dr(c, k) - fd(c, k)) / (std::abs(fd(c, k)) + floor);
          worst = std::max(worst, err);
          EXPECT_LT(err, 1e-5) << "V " << speed << " viscous " << viscous << " cell " << c
                               << " equation " << k << ": " << dr(c, k) << " against " << fd(c, k);
        }
      }
      std::printf("C-grid linearised residual, V %g, viscous %d: worst cell error %.2e\n", speed,
                  int(viscous), worst);
      FlowModel::Linearization lin_mixed;
      mixed.residual(w, r0, &lin_mixed);
      State dr_mixed;
      mixed.linearized_residual(lin_mixed, dw, 1e-7 / vmax, dr_mixed);
      double worst_mixed = 0;
      int long_cells = 0;
      for (int c = 0; c < nc; ++c) {
        const bool long_cell = lmax[c] > test_options(speed).float_jacobian_aspect * lmin[c];
        long_cells += long_cell;
        for (int k = 0; k < 4; ++k) {
          if (long_cell) {
            EXPECT_EQ(dr_mixed(c, k), dr(c, k)) << "long cell " << c << " equation " << k;
            continue;
          }
          const double floor = 1e-5 * dr.col(k).cwiseAbs().maxCoeff();
          const double err = std::abs(dr_mixed(c, k) - dr(c, k)) / (std::abs(dr(c, k)) + floor);
          worst_mixed = std::max(worst_mixed, err);
          EXPECT_LT(err, 1e-4) << "V " << speed << " viscous " << viscous << " cell " << c
                               << " equation " << k;
        }
      }
      EXPECT_GT(long_cells, nc / 10);
      std::printf(
          "  single precision where aspect <= 32: %d long cells exact, the others within "
          "%.2e of the exact product\n",
          long_cells, worst_mixed);
    }
}
