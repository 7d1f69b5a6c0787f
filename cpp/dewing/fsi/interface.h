#pragma once
/// \file interface.h
/// Transfer between one side of the membrane (a structural face: a polyline through the
/// stations' face nodes) and the fluid's wetted wall faces on that side, for any pair of
/// resolutions (docs/fsi.md).
///
/// Each fluid wall node has a parametric position xi on the structural polyline (station index
/// units, from its chordwise coordinate in the undeformed configuration), fixed for the run.
///  - Motion, structure -> fluid: node position = sum_i phi_i(xi) r_i, the structural linear
///    shape functions phi_i applied to the station positions r_i (and the same for any
///    nodal field).
///  - Loads, fluid -> structure: the force F_f of fluid face f (its traction times its length)
///    goes to the stations with the weights w_fi = mean of phi_i over the face's parametric
///    interval (sum_i w_fi = 1: the total force is conserved exactly). Where a fluid face spans a
///    structural node, the weighted mean of the station positions differs from the face's centre
///    by O(h x kink); a local self-equilibrated couple on the face's stations (vertical forces
///    linear in x, zero sum) removes the moment difference, so the total moment about any
///    point is conserved to round-off too.
#include <array>
#include <vector>

#include "dewing/common/types.h"

namespace dewing::fsi {

class InterfaceMap {
public:
  /// \param n_elements   structural elements along the chord (stations 0..n)
  /// \param station_spacing  reference distance between stations (m)
  /// \param node_x       chordwise reference coordinate of each fluid wall node (m), in
  ///                     [0, n * spacing]
  /// \param faces        the fluid wall faces as pairs of indices into node_x
  InterfaceMap(int n_elements, double station_spacing, const VecX& node_x,
               std::vector<std::array<int, 2>> faces);

  int n_nodes() const { return int(xi_.size()); }
  int n_faces() const { return int(faces_.size()); }
  int n_stations() const { return n_ + 1; }
  const VecX& parametric() const { return xi_; }

  /// Fluid node values (n_nodes x 2) from station values (n_stations x 2).
  Eigen::MatrixX2d interpolate(const Eigen::MatrixX2d& stations) const;
  /// Station forces (n_stations x 2, N/m of span) from the fluid face forces (n_faces x 2),
  /// given the current fluid node positions (for the face centres) and station positions.
  Eigen::MatrixX2d distribute(const Eigen::MatrixX2d& face_forces, const Eigen::MatrixX2d& nodes,
                              const Eigen::MatrixX2d& stations) const;

private:
  struct Weight {
    int station;
    double w;
  };
  int n_;
  VecX xi_;
  std::vector<std::array<int, 2>> faces_;
  std::vector<std::vector<Weight>> face_weights_;
};

}  // namespace dewing::fsi
