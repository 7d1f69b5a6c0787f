#pragma once
/// \file mesh.h
/// Unstructured 2D mesh for cell-centred finite volumes: nodes, cells (triangles and
/// quadrilaterals, counter-clockwise), faces with owner/neighbour, and named boundary groups.
#include <array>
#include <string>
#include <vector>

#include <Eigen/Dense>

namespace dewing::fv {

using Vec2 = Eigen::Vector2d;

/// Geometry of one face (an edge in 2D). The normal points out of the owner cell.
struct Face {
  int n0 = -1, n1 = -1;  ///< end nodes, ordered so that the owner lies to their left
  int owner = -1;        ///< cell on the side the normal points away from
  int neighbour = -1;    ///< the other cell, or -1 on a boundary
  int group = -1;        ///< boundary group index, -1 for an interior face
  Vec2 normal{0, 0};     ///< unit normal, out of the owner (-)
  double area = 0;       ///< edge length (m)
  Vec2 centre{0, 0};     ///< midpoint (m)
};

/// Mesh quality thresholds. Cells failing them make Mesh's constructor throw InvalidArgument.
struct QualityLimits {
  double min_volume = 0.0;     ///< cell areas must exceed this (m^2): catches inverted cells
  double max_skewness = 0.95;  ///< equiangle skewness in [0, 1); 1 is a degenerate cell
};

/// An unstructured 2D mesh. Cells list their nodes counter-clockwise (3 or 4 of them; a
/// quadrilateral may repeat no node). Boundary edges are tagged with a group name each; every
/// boundary edge must be tagged exactly once.
class Mesh {
public:
  /// \param nodes      n_nodes x 2 coordinates (m)
  /// \param cells      node lists (3 or 4 entries, counter-clockwise)
  /// \param boundary_edges  pairs of node indices on the boundary
  /// \param boundary_edge_group  group index of each boundary edge
  /// \param group_names  name of each group
  Mesh(Eigen::MatrixX2d nodes, std::vector<std::vector<int>> cells,
       const std::vector<std::array<int, 2>>& boundary_edges,
       const std::vector<int>& boundary_edge_group, std::vector<std::string> group_names,
       QualityLimits limits = {});

  int n_cells() const { return static_cast<int>(cells_.size()); }
  int n_nodes() const { return static_cast<int>(nodes_.rows()); }
  int n_faces() const { return static_cast<int>(faces_.size()); }
  /// Interior faces come first: faces [0, n_interior_faces()) have a neighbour.
  int n_interior_faces() const { return n_interior_; }

  const Eigen::MatrixX2d& nodes() const { return nodes_; }
  const std::vector<std::vector<int>>& cells() const { return cells_; }
  const std::vector<Face>& faces() const { return faces_; }
  const std::vector<std::string>& group_names() const { return group_names_; }
  /// Index of a group by name, or -1.
  int group_index(const std::string& name) const;
  /// Faces of a group, in the order they were given.
  const std::vector<int>& group_faces(int group) const { return group_faces_.at(group); }

  const std::vector<double>& volumes() const { return volumes_; }
  const std::vector<Vec2>& centroids() const { return centroids_; }
  /// Faces of each cell (indices into faces()).
  const std::vector<std::vector<int>>& cell_faces() const { return cell_faces_; }
  /// Equiangle skewness of each cell (0 for an equilateral triangle or a rectangle).
  const std::vector<double>& skewness() const { return skewness_; }

  /// Move the nodes (ALE); topology is unchanged. Recomputes the geometry and checks
  /// the volumes; on an inverted cell it throws InvalidArgument naming the cell and leaves the
  /// mesh as it was.
  void set_nodes(const Eigen::MatrixX2d& nodes);

  /// The node-dependent part of the mesh, to put back without recomputing it (snapshots).
  struct Geometry {
    Eigen::MatrixX2d nodes;
    std::vector<double> volumes, skewness, face_area;
    std::vector<Vec2> centroids, face_normal, face_centre;
  };
  Geometry geometry() const;
  /// Put back a geometry of this mesh (sizes checked; no quality check: it was checked when
  /// it was computed).
  void set_geometry(const Geometry& g);

private:
  void compute_geometry();
  void check_quality() const;

  Eigen::MatrixX2d nodes_;
  std::vector<std::vector<int>> cells_;
  std::vector<std::string> group_names_;
  QualityLimits limits_;
  std::vector<Face> faces_;
  int n_interior_ = 0;
  std::vector<std::vector<int>> group_faces_;
  std::vector<std::vector<int>> cell_faces_;
  std::vector<double> volumes_;
  std::vector<Vec2> centroids_;
  std::vector<double> skewness_;
};

/// Signed area of a polygon given by node indices (positive when counter-clockwise).
double polygon_area(const Eigen::MatrixX2d& nodes, const std::vector<int>& poly);

}  // namespace dewing::fv
