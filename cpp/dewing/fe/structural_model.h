#pragma once
/// \file structural_model.h
/// The electromechanical membrane of the paper (section II.A, section IV): a strip of n_chord
/// 8-node hybrid hexahedra along the chord, one through the thickness, one along the span.
///
/// Geometry and prestretch (docs/structure.md): the stress-free strip has chord c/lambda_p and
/// thickness h0. It is stretched by lambda_p chordwise and, in the default equibiaxial reading,
/// by lambda_p spanwise too (PrestretchMode::Chordwise keeps the span at its stress-free length);
/// both stretches are then held. The spanwise stretch is imposed on every node (plane strain about
/// the stretched state) and the front and back nodes of a section share their chordwise and
/// vertical displacements, so the unknowns are the (x, y) displacements of the 2 (n_chord + 1)
/// "section nodes". The lower nodes of the leading and trailing edges are pinned at x = 0 and
/// x = c. Reference span b0 = 1/lambda_s, so every force is per metre of current span.
///
/// Sections are numbered s = 2 i + j (i = 0..n_chord along the chord, j = 0 lower, 1 upper);
/// degree of freedom 2 s + d has d = 0 for x and 1 for y. "Full" vectors hold every degree of
/// freedom (the pinned ones carry their prescribed value); "free" vectors only the unknown ones.
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/SparseCore>

#include "dewing/common/types.h"
#include "dewing/fe/hex8.h"
#include "dewing/materials/gent.h"

namespace dewing::fe {

enum class PrestretchMode { Equibiaxial, Chordwise };

/// How the membrane is held at the leading and trailing edges.
///  - LowerEdge (the paper): only the lower corner nodes are pinned. The tension then runs
///    through the pins, so the strip settles half a thickness lower away from the ends and the
///    end elements rotate; the interior stretch falls short of lambda_p (by 5.3e-4 at the
///    default mesh, measured), which lowers the tension by 1.7 % (docs/structure.md).
///  - EndFaces: both nodes of each end face are pinned (the faces bonded to rigid supports);
///    the prestressed strip is then exactly homogeneous.
enum class Supports { LowerEdge, EndFaces };

/// Everything that defines the membrane. SI units.
struct MembraneParams {
  double chord = 0.03;         ///< pinned span between the supports, c (m)
  double thickness = 0.05e-3;  ///< stress-free thickness h0 (m)
  double prestretch = 1.02;    ///< lambda_p = prestretched / stress-free length (-)
  int n_chord = 800;           ///< elements along the chord
  GentMaterial material;
  PrestretchMode prestretch_mode = PrestretchMode::Equibiaxial;
  Supports supports = Supports::LowerEdge;
  /// Electrode coverage theta per element, in [0, 1]; empty means the whole chord. The
  /// electrical energy of element e is weighted by theta_e.
  std::vector<double> electrode;

  void validate() const;  ///< throws InvalidArgument naming the bad field
  double spanwise_stretch() const {
    return prestretch_mode == PrestretchMode::Equibiaxial ? prestretch : 1.0;
  }
};

/// Distributed loads on the upper and lower faces (Pa). Each is empty (zero load) or an
/// (n_chord x 2) array with the values at the leading- and trailing-edge ends of each element
/// face, linear in between: station values and piecewise-constant face values are both exact
/// in this form, and any two loads blend. Pressure acts against the outward normal of its
/// face; shear along the current chordwise tangent (leading to trailing edge).
struct SurfaceLoads {
  using FaceValues = Eigen::MatrixX2d;
  FaceValues upper_pressure, lower_pressure, upper_shear, lower_shear;
  /// Dead forces on the section nodes (a full vector of 4 (n_chord + 1) entries, x and y of each
  /// section node, N per metre of span; empty: none): what the fluid-structure coupling applies,
  /// the fluid's tractions integrated with the shape functions (fsi/interface.h).
  VecX nodal;
  void validate(int n_chord) const;  ///< throws InvalidArgument on a bad size or a NaN
  /// From n_chord + 1 station values (continuous, linear on each face).
  static FaceValues from_stations(const VecX& v);
  /// From n_chord face values (constant on each face).
  static FaceValues from_elements(const VecX& v);
};

/// Loads and voltage that act on the membrane at one instant.
struct Actuation {
  SurfaceLoads loads;
  double voltage = 0.0;  ///< electrode voltage V (V); the Maxwell stress goes with V^2
  /// Fraction f of the prestretch that is applied: stretches 1 + f (lambda - 1). It is 1 in
  /// use; the prestressed state is reached by continuation from the stress-free strip (f = 0),
  /// because the eccentric pins make the ends rotate strongly as the tension builds up.
  double prestretch_fraction = 1.0;
  /// Fraction of the bulk modulus K in use: 1 in use; the static solver first converges with a
  /// softened volumetric penalty and then restores it (see static_solver.h).
  double bulk_fraction = 1.0;
};

/// (1 - s) a + s b for the loads and for V^2 (the Maxwell stress is linear in V^2).
Actuation blend_actuation(const Actuation& a, const Actuation& b, double s);

/// Per-element and per-station results derived from a displacement field.
struct StructuralOutput {
  VecX x;                     ///< stations x_i = i c / n_chord in the prestretched flat state (m)
  Eigen::MatrixX2d position;  ///< current mid-surface position of each station (m)
  VecX camber;   ///< mid-surface height above the chord line joining the end stations (m)
  VecX tension;  ///< chordwise stress resultant at the stations (N/m), element values averaged
  VecX tension_element;    ///< at element centres (N/m)
  VecX thickness_element;  ///< current thickness at element centres (m)
  VecX pressure_element;   ///< mean-dilatation element pressure (Pa)
};

class StructuralModel {
public:
  explicit StructuralModel(MembraneParams params);
  StructuralModel(const StructuralModel&) = delete;
  StructuralModel& operator=(const StructuralModel&) = delete;

  const MembraneParams& params() const { return params_; }
  int n_elements() const { return params_.n_chord; }
  int n_dofs() const { return 4 * (params_.n_chord + 1); }
  int n_free() const { return static_cast<int>(free_.size()); }
  const std::vector<int>& free_dofs() const { return free_; }
  /// Section-node coordinates (x, y) in the stress-free reference, full vector (m).
  const VecX& reference_coordinates() const { return X_; }

  /// Initial guess for the prestressed state: the homogeneous stretch (thickness from
  /// sigma_yy = 0), lowered by half a thickness away from the pinned end columns so that the
  /// tension passes through the pins. Satisfies the supports.
  VecX prestretched_guess() const;
  /// Full displacement of the homogeneous prestretched strip (m), supports not applied.
  VecX homogeneous_prestretch() const;
  /// Full vector with the prescribed support values (full prestretch) and `u_free` in the
  /// free entries.
  VecX expand(const VecX& u_free) const;
  /// Sets the prescribed entries of a full vector for prestretch fraction f.
  void apply_supports(VecX& u_full, double prestretch_fraction) const;
  VecX restrict_free(const VecX& full) const;

  /// Residual r = f_int(u) - f_ext(u) on the free dofs (N), optionally the free-free tangent
  /// dr/du (N/m) and the stored energy (J: elastic plus electrical at fixed voltage; the
  /// follower loads have no potential and are not in it).
  /// Returns false when u is inadmissible (an inverted or over-stretched element).
  /// `external`, when given, receives the external (surface-load) force on the free dofs (N).
  bool residual(const VecX& u_full, const Actuation& act, VecX& r_free, SpMat* tangent,
                double* energy = nullptr, VecX* external = nullptr) const;
  /// What evaluate() returns: the residual r = f_int - f_ext on the free dofs (N), the tangent
  /// dr/du (N/m; empty unless asked), the stored energy (J) and the external force f_ext on
  /// the free dofs (N).
  struct Evaluation {
    VecX residual;
    SpMat tangent;
    double energy = 0.0;
    VecX external;
  };
  /// residual() with its inputs checked (InvalidArgument on a wrong size or a bad load) and an
  /// inadmissible displacement reported (dewing::Error).
  Evaluation evaluate(const VecX& u_full, const Actuation& act, bool tangent) const;
  /// Consistent mass matrix on the free dofs (kg).
  const SpMat& mass() const { return mass_; }
  /// A force scale for convergence tests: mu h0 (N per metre of span).
  double force_scale() const { return params_.material.mu * params_.thickness; }

  StructuralOutput output(const VecX& u_full, double voltage) const;
  /// Mid-surface y of each station (n_chord + 1) of a full vector: of the positions when
  /// `positions` (X + u), else of the vector itself (a velocity or an acceleration).
  VecX mid_surface_y(const VecX& full, bool positions) const;
  /// Identifies the model (every parameter, hashed): see common/fingerprint.h.
  std::string fingerprint() const;

private:
  void build_mesh();
  void build_pattern();
  /// Nodal displacements (3x8) of element e; z from the held spanwise stretch at fraction f.
  void element_displacements(int e, const VecX& u_full, double f, Coords8& u) const;
  Vec3 nominal_field(int e, double voltage) const;

  MembraneParams params_;
  double span0_ = 1.0;             // reference span b0 = 1 / lambda_s
  double span_ = 1.0;              // current span b0 lambda_s = 1 m
  VecX X_;                         // reference section coordinates (full)
  std::vector<int> free_;          // free dof -> full dof
  std::vector<int> full_to_free_;  // full dof -> free dof or -1
  VecX prescribed_;                // prescribed displacement on the full vector (zero on free dofs)
  std::vector<Hex8Reference> ref_;
  std::vector<Coords8> ref_X_;                    // reference nodal coordinates of each element
  std::vector<std::array<int, 8>> elem_dofs_;     // section dofs of element e: 4 sections x (x, y)
  SpMat pattern_;                                 // free-free sparsity with zero values
  std::vector<std::array<int, 64>> value_index_;  // element 8x8 -> index in pattern_ values or -1
  SpMat mass_;
};

}  // namespace dewing::fe
