#pragma once
/// \file flow_model.h
/// The spatial operator of the 2D laminar compressible Navier-Stokes equations on a moving
/// unstructured mesh: R(W) = sum over faces of (inviscid - viscous) flux times length, minus a
/// source. It knows nothing of time integration: it exposes the residual, an approximate
/// Jacobian dR/dW, dQ/dW (the "mass") and the low-Mach preconditioner, and integrators step it.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "dewing/common/types.h"
#include "dewing/fv/flux.h"
#include "dewing/fv/gas.h"
#include "dewing/fv/mesh.h"

namespace dewing::fv {

/// Cell states, one row (p - p_ref, u, v, T) per cell (row-major, so each row is contiguous).
using State = Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>;

/// Kinds of boundary condition. `data` (one row of 4 per face of the group) means:
enum class BoundaryKind {
  Wall,            ///< no-slip, adiabatic; data columns 1, 2 = wall velocity (m/s)
  VelocityInlet,   ///< data columns 1, 2 = velocity, 3 = temperature; pressure extrapolated
  PressureOutlet,  ///< data column 0 = gauge pressure; velocity and T extrapolated
                   ///< (backflow takes T from column 3)
  FarField,        ///< data = free-stream state; characteristic boundary state (locally 1D,
                   ///< preconditioned characteristics linearised about the free stream)
  FreeStream,      ///< data = free-stream state, used as the outer state of the upwind flux
  Symmetry,        ///< slip wall without shear; data unused
  Dirichlet,       ///< every variable prescribed (data = state); for verification
};

struct BoundaryCondition {
  BoundaryKind kind = BoundaryKind::Wall;
  State data;  ///< one row per face of the group, in the group's face order
};

/// Discretisation options with their defaults.
struct FlowOptions {
  bool second_order = true;         ///< linear reconstruction from least-squares gradients
  bool limiter = false;             ///< Venkatakrishnan limiter on the reconstruction
  double limiter_k = 5.0;           ///< Venkatakrishnan's K
  AusmParams ausm;                  ///< inviscid flux parameters (cut-off Mach = free-stream Mach)
  double reference_velocity = 1.0;  ///< U_ref (m/s): preconditioning floor, residual scale
  double reference_length = 1.0;    ///< L_ref (m): residual scale
  double reference_density = 1.0;   ///< rho_ref (kg/m^3): residual scale
  /// FarField: the wave split's reference speed U_r as a multiple of max(|V|, U_ref) (see
  /// characteristic_state). 1: the waves of the preconditioned system.
  double far_field_speed_ratio = 1.0;
  /// The approximate Jacobian's interior-face blocks from AUSM+-up's exact Jacobians and the
  /// viscous flux's linear part (true), or finite differences of the face flux, 8 flux
  /// evaluations a face (false, the default). Boundary faces: finite differences either way.
  /// Measured (benchmarks/README.md): the assembly 3 % of the steady solve's time on the quick
  /// O-grid, which it shortens by that, but the quick C-grid's fragile steady solve then takes
  /// 51 Newton iterations instead of 28: not the default.
  bool analytic_jacobian = false;
  /// The linearised product keeps a face's AUSM+-up Jacobians in single precision when the
  /// aspect ratio (longest over shortest face) of both its cells is at most this, in double
  /// otherwise (see FlowModel::Linearization); 0: double everywhere. The rounding error of a
  /// cell's product grows as its aspect ratio x 6e-8: at 32 below 2e-6 (the product's
  /// checks ask for 1e-5). The membrane O-grids' cells are below ~70, the C-grid's wake cells
  /// reach ~1e4.
  double float_jacobian_aspect = 32.0;
};

/// Forces on a set of wall faces, per unit span, by the fluid on the body.
struct WallLoads {
  /// -integral of (p - p_inf) n_body over the faces, n_body the body's outward normal (N/m)
  Eigen::Vector2d pressure_force{0, 0};
  Eigen::Vector2d viscous_force{0, 0};  ///< integral of shear traction (N/m)
  double moment = 0;  ///< z-moment about the reference point, counter-clockwise (N m / m)
};

class FlowModel {
public:
  using Grad = Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor>;
  /// The residual linearised about a state W (linearize fills it, linearized_residual reads
  /// it): what the Jacobian-vector product reuses from one Krylov iteration to the next.
  struct Linearization {
    State w;    ///< W
    Grad g;     ///< its least-squares gradients
    State phi;  ///< its limiter values, held fixed (empty without the limiter)
    /// Per interior face: d(AUSM+-up flux x length) / d(wl, wr) at its face states, [jl jr],
    /// in single precision (jf) where no cell of the face is long and thin, in double (jd)
    /// where one is (FlowOptions::float_jacobian_aspect; double_jacobian_faces() counts the
    /// latter; faces in order within each array). In a long thin cell the changes of the fluxes
    /// through its two long faces nearly cancel: Jacobians rounded to single precision made the
    /// product of the membrane C-grid's wake cells (aspect ratio ~2e4) wrong by ~aspect x 6e-8 of
    /// its size, enough to stall the second-order steady solve
    /// (tests/cpp/test_fv_linearization.cpp); elsewhere single precision halves the bytes the
    /// product streams.
    std::vector<Eigen::Matrix<float, 4, 8>> jf;
    std::vector<Eigen::Matrix<double, 4, 8>> jd;
    /// Per interior face: the viscous flux's face velocity (u, v) and its (fx, fy) per length.
    std::vector<std::array<double, 4>> viscous;
    State boundary_face_state;  ///< per boundary face (in face order): the owner's face state
    State boundary_flux;        ///< per boundary face: its flux x length
  };

  FlowModel(Mesh mesh, GasModel gas, std::vector<BoundaryCondition> boundaries,
            FlowOptions options);
  FlowModel(const FlowModel&) = delete;
  FlowModel& operator=(const FlowModel&) = delete;

  const Mesh& mesh() const { return mesh_; }
  const GasModel& gas() const { return gas_; }
  const FlowOptions& options() const { return opt_; }
  int n_cells() const { return mesh_.n_cells(); }
  /// Interior faces whose linearisation keeps its Jacobians in double precision (see
  /// FlowOptions::float_jacobian_aspect).
  int double_jacobian_faces() const { return double_faces_; }
  /// Boundary condition of a group; `data` may be changed between steps (gusts, wall motion).
  BoundaryCondition& boundary(int group) { return bcs_.at(group); }
  const BoundaryCondition& boundary(int group) const { return bcs_.at(group); }

  /// Volume source subtracted from the residual (one row per cell, integrated over the cell).
  void set_source(const State& source);
  /// Grid flux (v_g . n) * length per face (m^2/s), from a GCL-consistent integrator.
  void set_grid_flux(const VecX& grid_flux);
  const VecX& grid_flux() const { return grid_flux_; }
  /// Move the mesh nodes (topology unchanged); on an inverted cell it throws and changes
  /// nothing.
  void set_nodes(const Eigen::MatrixX2d& nodes);
  /// The node-dependent geometry (mesh and gradient operator), to put back without
  /// recomputing it; `geometry_version()` changes whenever the nodes do.
  struct Geometry {
    Mesh::Geometry mesh;
    std::vector<Eigen::Matrix2d> lsq_inverse;
    long version = 0;
  };
  Geometry geometry() const { return {mesh_.geometry(), lsq_inverse_, geometry_version_}; }
  void set_geometry(const Geometry& g);
  long geometry_version() const { return geometry_version_; }
  /// Every boundary condition's data, in group order (snapshots and checkpoints).
  std::vector<State> boundary_data() const;
  void set_boundary_data(const std::vector<State>& data);
  /// One group's data (one row per face, finite; InvalidArgument naming the group otherwise).
  void set_boundary_data(int group, const State& data);
  const State& boundary_data(int group) const { return bcs_.at(group).data; }
  const State& source() const { return source_; }

  /// R(W): net outflow of (inviscid - viscous) flux from each cell, minus the source. With
  /// `lin`, also linearize(w, lin) in the same pass (the residual bitwise the same).
  void residual(const State& w, State& r, Linearization* lin = nullptr) const;
  /// Approximate Jacobian dR/dW (first-neighbour stencil, frozen gradients), finite
  /// differences of each face flux. `jac` must have the pattern of jacobian_pattern().
  void jacobian(const State& w, SpMat& jac) const;
  /// Fills `lin` for the Jacobian-vector products about `w` (gradients, limiter values, face
  /// states, AUSM+-up's exact face Jacobians; about two residuals' cost).
  void linearize(const State& w, Linearization& lin) const;
  /// dr = (dR/dW) dw about lin.w with the limiter values held (the exact derivative when the
  /// limiter is off): gradients and face states of dw (linear), on interior faces AUSM+-up's
  /// Jacobians and the viscous flux's exact linear part; on boundary faces, whose flux
  /// functions are of every kind, the one-sided difference (F(W + h dw) - F(W)) / h.
  void linearized_residual(const Linearization& lin, const State& dw, double h, State& dr) const;
  /// The change of the boundary-face state of face f for a change dw_inner of the owner's
  /// face state about w_inner (boundary_state is affine in it for every kind; the outlet's
  /// backflow switch is that of w_inner).
  Vec4 boundary_state_change(int face, const Vec4& w_inner, const Vec4& dw_inner) const;
  /// Sparse matrix with the block pattern of the Jacobian (4x4 blocks, zeros).
  SpMat jacobian_pattern() const;
  /// Add `block` (4x4) to the diagonal block of `cell` in a matrix of jacobian_pattern().
  void add_diagonal_block(SpMat& jac, int cell, const Mat4& block) const;

  /// Local pseudo-time step at CFL 1, using the preconditioned wave speeds (s).
  void local_time_step(const State& w, VecX& dt) const;
  /// Weiss-Smith preconditioner Gamma of a cell state (theta from the reference velocity).
  Mat4 preconditioner(const Vec4& w, int cell) const;

  /// Boundary-face state of face f (index into mesh faces) given the owner's face state.
  Vec4 boundary_state(int face, const Vec4& w_inner) const;
  /// FarField: the face state from locally 1D characteristics normal to the face, linearised
  /// about the free stream `w_free` (outgoing waves from `w_inner`, incoming ones from the free
  /// stream). Affine in w_inner, so smooth for the finite-difference Jacobian, and exactly
  /// w_free when w_inner is. The waves are those of the system preconditioned with
  /// U_r = min(c, k max(|V|, U_ref)), k = far_field_speed_ratio: U_r = c gives the physical
  /// ones; an outgoing acoustic wave of the physical system is reflected with the coefficient
  /// -(c - U_r) / (c + U_r) on a face along the flow, nearly wholly at low Mach.
  Vec4 characteristic_state(const Vec4& w_inner, const Vec4& w_free, double nx, double ny,
                            double grid_speed) const;
  /// Per wall face of `group`: (p - p_inf) and traction on the body (tx, ty) (Pa).
  void wall_distribution(const State& w, int group, double p_inf, VecX& pressure,
                         Eigen::MatrixX2d& traction) const;
  /// Loads on the listed groups, moment about `ref_point`.
  WallLoads wall_loads(const State& w, const std::vector<int>& groups, double p_inf,
                       const Eigen::Vector2d& ref_point) const;
  /// Least-squares gradients of W (n_cells rows of [dW/dx (4), dW/dy (4)]).
  void gradients(const State& w,
                 Eigen::Matrix<double, Eigen::Dynamic, 8, Eigen::RowMajor>& g) const;
  /// Per cell: density (kg/m^3) and Mach number (-) of a state.
  void derived_fields(const State& w, VecX& density, VecX& mach) const;
  /// RMS over cells of each equation's residual, normalised by rho U L (mass), rho U^2 L
  /// (momentum) and rho U c_p T L (energy), with the reference density, velocity and length
  /// of the options and the temperature given.
  Vec4 residual_norms(const State& r, double temperature_ref) const;

private:
  /// The node-dependent geometry the residual's kernels read, computed once per geometry (the
  /// same expressions they evaluated per call, so the results are bitwise those of computing
  /// it on the fly): per face the unit vector and distance along which the face gradient is
  /// corrected (owner centroid to the neighbour's, or to the face centre on a boundary). Plain
  /// doubles, no padding: the face loop streams it next to the faces.
  struct FaceGeometry {
    double tangent[2];  // unit vector of the correction
    double distance;    // its length
  };
  /// One face of a cell (cells' faces in CSR order, as Mesh::cell_faces lists them).
  struct CellFace {
    int face;          // the face, or -1 - face when the cell is its neighbour (not its owner)
    int other;         // the cell across the face, -1 on a boundary
    double weight[2];  // least-squares weight d / |d|^2, d to the other centroid or face centre
  };
  void build_gradient_operator();
  void build_kernel_geometry();
  void build_boundary_map();
  void limiters(const State& w, const Grad& g, State& phi) const;
  /// Least-squares gradient of one cell (rows d/dx, d/dy; columns the variables).
  Eigen::Matrix<double, 2, 4> cell_gradient(const State& w, int c) const;
  /// Its change for a change dw of the state about w (the boundary values' changes included).
  Eigen::Matrix<double, 2, 4> cell_gradient_change(const State& w, const State& dw, int c) const;
  /// characteristic_state's arithmetic for d = w_inner - w_free: `base` plus the boundary
  /// state's change (base = w_free: the state; base = 0: the change, linear in d).
  Vec4 characteristic_change(const Vec4& d, const Vec4& w_free, double nx, double ny,
                             double grid_speed, const Vec4& base) const;
  /// Each cell's net outflow of the face fluxes, minus `source` if given (in a fixed order).
  void gather(const State& fluxes, const State* source, State& r) const;
  /// Venkatakrishnan limiter of one cell given its gradient (ones when the limiter is off).
  Vec4 cell_limiter(const State& w, const Eigen::Matrix<double, 4, 2>& gc, int c) const;
  /// Face flux between given face states, with viscous gradient from the given averaged
  /// gradient corrected by the cell values wcl, wcr (interior faces).
  Vec4 interior_flux(int face, const Vec4& wl, const Vec4& wr, const Vec4& wcl, const Vec4& wcr,
                     const Eigen::Matrix<double, 4, 2>& gavg) const;
  Vec4 boundary_flux(int face, const Vec4& wl, const Vec4& wcl,
                     const Eigen::Matrix<double, 4, 2>& gl) const;
  void face_states(const State& w, const Grad& g, const State& phi, int face, Vec4& wl,
                   Vec4& wr) const;
  /// An interior face at face states wl, wr (cell values wcl, wcr, averaged gradient gavg):
  /// AUSM+-up's Jacobians d(F x length)/d(wl, wr), and the viscous flux's face velocity
  /// (u, v) and (fx, fy) per length (zeros when inviscid); returns interior_flux (bitwise).
  Vec4 interior_face_linearization(int face, const Vec4& wl, const Vec4& wr, const Vec4& wcl,
                                   const Vec4& wcr, const Eigen::Matrix<double, 4, 2>& gavg,
                                   Mat4& jl, Mat4& jr, std::array<double, 4>& viscous) const;

  Mesh mesh_;
  GasModel gas_;
  std::vector<BoundaryCondition> bcs_;
  FlowOptions opt_;
  State source_;
  VecX grid_flux_;
  long geometry_version_ = 0;
  long geometry_counter_ = 0;     // never decreases: a version names one geometry
  std::vector<int> face_bc_row_;  // position of a boundary face within its group
  std::vector<Eigen::Matrix2d> lsq_inverse_;
  std::vector<FaceGeometry> face_geometry_;
  std::vector<int> cell_face_start_;  // CSR rows of cell_face_
  std::vector<CellFace> cell_face_;
  // Per interior face: its Jacobians' place in Linearization::jf (k >= 0) or jd (-1 - k), and
  // the two arrays' sizes (from the cells' aspect ratios, FlowOptions::float_jacobian_aspect).
  std::vector<int> jacobian_slot_;
  int float_faces_ = 0, double_faces_ = 0;
  // Jacobian block offsets: for each face, blocks (owner,owner), (owner,nb), (nb,owner),
  // (nb,nb); for each cell its diagonal block. Each is 4 column start positions in valuePtr.
  mutable std::vector<std::array<int, 4>> diag_block_;
  mutable std::vector<std::array<std::array<int, 4>, 4>> face_blocks_;
  mutable bool pattern_ready_ = false;
};

}  // namespace dewing::fv
