#include "dewing/fv/mesh.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <sstream>

#include "dewing/common/error.h"

namespace dewing::fv {

double polygon_area(const Eigen::MatrixX2d& nodes, const std::vector<int>& poly) {
  double a = 0;
  const size_t n = poly.size();
  for (size_t k = 0; k < n; ++k) {
    const auto p = nodes.row(poly[k]);
    const auto q = nodes.row(poly[(k + 1) % n]);
    a += p(0) * q(1) - q(0) * p(1);
  }
  return 0.5 * a;
}

Mesh::Mesh(Eigen::MatrixX2d nodes, std::vector<std::vector<int>> cells,
           const std::vector<std::array<int, 2>>& boundary_edges,
           const std::vector<int>& boundary_edge_group, std::vector<std::string> group_names,
           QualityLimits limits)
    : nodes_(std::move(nodes)),
      cells_(std::move(cells)),
      group_names_(std::move(group_names)),
      limits_(limits) {
  if (!nodes_.allFinite()) throw InvalidArgument("mesh: node coordinates contain NaN or inf");
  if (cells_.empty()) throw InvalidArgument("mesh: no cells");
  if (boundary_edges.size() != boundary_edge_group.size())
    throw InvalidArgument("mesh: one group index per boundary edge is needed");
  const int nn = n_nodes();
  for (size_t c = 0; c < cells_.size(); ++c) {
    const auto& cell = cells_[c];
    if (cell.size() != 3 && cell.size() != 4)
      throw InvalidArgument("mesh: cell " + std::to_string(c) + " has " +
                            std::to_string(cell.size()) + " nodes (3 or 4 expected)");
    for (int v : cell)
      if (v < 0 || v >= nn)
        throw InvalidArgument("mesh: cell " + std::to_string(c) + " refers to node " +
                              std::to_string(v) + " out of range");
  }
  // Edges keyed by sorted node pair -> (cell, local edge) occurrences.
  std::map<std::pair<int, int>, std::vector<std::pair<int, int>>> edges;
  for (size_t c = 0; c < cells_.size(); ++c) {
    const auto& cell = cells_[c];
    for (size_t k = 0; k < cell.size(); ++k) {
      int a = cell[k], b = cell[(k + 1) % cell.size()];
      edges[{std::min(a, b), std::max(a, b)}].push_back({int(c), int(k)});
    }
  }
  std::map<std::pair<int, int>, int> bgroup;
  for (size_t e = 0; e < boundary_edges.size(); ++e) {
    int a = boundary_edges[e][0], b = boundary_edges[e][1];
    const int g = boundary_edge_group[e];
    if (g < 0 || g >= int(group_names_.size()))
      throw InvalidArgument("mesh: boundary edge " + std::to_string(e) + " has group index " +
                            std::to_string(g) + " out of range");
    if (!bgroup.emplace(std::make_pair(std::min(a, b), std::max(a, b)), g).second)
      throw InvalidArgument("mesh: boundary edge (" + std::to_string(a) + ", " + std::to_string(b) +
                            ") is tagged twice");
  }
  std::vector<Face> interior, boundary;
  std::vector<std::pair<int, int>> boundary_key;
  for (const auto& [key, occ] : edges) {
    Face f;
    const auto& cell = cells_[occ[0].first];
    const int k = occ[0].second;
    f.n0 = cell[k];
    f.n1 = cell[(k + 1) % cell.size()];
    f.owner = occ[0].first;
    if (occ.size() == 2) {
      f.neighbour = occ[1].first;
      interior.push_back(f);
    } else if (occ.size() == 1) {
      auto it = bgroup.find(key);
      if (it == bgroup.end())
        throw InvalidArgument("mesh: boundary edge (" + std::to_string(key.first) + ", " +
                              std::to_string(key.second) + ") of cell " + std::to_string(f.owner) +
                              " belongs to no boundary group");
      f.group = it->second;
      boundary.push_back(f);
    } else {
      throw InvalidArgument("mesh: edge (" + std::to_string(key.first) + ", " +
                            std::to_string(key.second) + ") is shared by " +
                            std::to_string(occ.size()) + " cells (non-manifold mesh)");
    }
  }
  if (boundary.size() != bgroup.size())
    throw InvalidArgument("mesh: some tagged boundary edges are not edges of a single cell");
  n_interior_ = int(interior.size());
  faces_ = std::move(interior);
  // Boundary faces in the order the edges were given, so group_faces follows the user's order.
  std::map<std::pair<int, int>, Face> bmap;
  for (const auto& f : boundary) bmap[{std::min(f.n0, f.n1), std::max(f.n0, f.n1)}] = f;
  group_faces_.assign(group_names_.size(), {});
  for (const auto& e : boundary_edges) {
    const Face& f = bmap.at({std::min(e[0], e[1]), std::max(e[0], e[1])});
    group_faces_[f.group].push_back(int(faces_.size()));
    faces_.push_back(f);
  }
  cell_faces_.assign(cells_.size(), {});
  for (int i = 0; i < n_faces(); ++i) {
    cell_faces_[faces_[i].owner].push_back(i);
    if (faces_[i].neighbour >= 0) cell_faces_[faces_[i].neighbour].push_back(i);
  }
  compute_geometry();
  check_quality();
}

int Mesh::group_index(const std::string& name) const {
  for (size_t g = 0; g < group_names_.size(); ++g)
    if (group_names_[g] == name) return int(g);
  return -1;
}

void Mesh::set_nodes(const Eigen::MatrixX2d& nodes) {
  if (nodes.rows() != nodes_.rows())
    throw InvalidArgument("mesh: set_nodes needs " + std::to_string(nodes_.rows()) + " nodes");
  if (!nodes.allFinite()) throw InvalidArgument("mesh: node coordinates contain NaN or inf");
  const Geometry old = geometry();
  nodes_ = nodes;
  compute_geometry();
  try {
    check_quality();
  } catch (...) {
    set_geometry(old);
    throw;
  }
}

Mesh::Geometry Mesh::geometry() const {
  Geometry g;
  g.nodes = nodes_;
  g.volumes = volumes_;
  g.skewness = skewness_;
  g.centroids = centroids_;
  const size_t nf = faces_.size();
  g.face_area.resize(nf);
  g.face_normal.resize(nf);
  g.face_centre.resize(nf);
  for (size_t i = 0; i < nf; ++i) {
    g.face_area[i] = faces_[i].area;
    g.face_normal[i] = faces_[i].normal;
    g.face_centre[i] = faces_[i].centre;
  }
  return g;
}

void Mesh::set_geometry(const Geometry& g) {
  if (g.nodes.rows() != nodes_.rows() || g.volumes.size() != volumes_.size() ||
      g.face_area.size() != faces_.size() || g.face_normal.size() != faces_.size() ||
      g.face_centre.size() != faces_.size() || g.centroids.size() != centroids_.size() ||
      g.skewness.size() != skewness_.size())
    throw InvalidArgument("mesh: the geometry belongs to another mesh (sizes differ)");
  nodes_ = g.nodes;
  volumes_ = g.volumes;
  skewness_ = g.skewness;
  centroids_ = g.centroids;
  for (size_t i = 0; i < faces_.size(); ++i) {
    faces_[i].area = g.face_area[i];
    faces_[i].normal = g.face_normal[i];
    faces_[i].centre = g.face_centre[i];
  }
}

void Mesh::compute_geometry() {
  const int nc = n_cells();
  volumes_.assign(nc, 0.0);
  centroids_.assign(nc, Vec2::Zero());
  skewness_.assign(nc, 0.0);
  for (int c = 0; c < nc; ++c) {
    const auto& cell = cells_[c];
    const size_t n = cell.size();
    double a = 0;
    Vec2 s = Vec2::Zero();
    for (size_t k = 0; k < n; ++k) {
      const Vec2 p = nodes_.row(cell[k]).transpose();
      const Vec2 q = nodes_.row(cell[(k + 1) % n]).transpose();
      const double cr = p(0) * q(1) - q(0) * p(1);
      a += cr;
      s += cr * (p + q);
    }
    a *= 0.5;
    volumes_[c] = a;
    centroids_[c] = std::abs(a) > 0 ? Vec2(s / (6.0 * a)) : Vec2(nodes_.row(cell[0]).transpose());
    // Equiangle skewness: max((θmax-θe)/(180-θe), (θe-θmin)/θe).
    const double theta_e = (n == 3 ? 60.0 : 90.0) * M_PI / 180.0;
    double tmax = 0, tmin = M_PI;
    for (size_t k = 0; k < n; ++k) {
      const Vec2 p = nodes_.row(cell[(k + n - 1) % n]).transpose();
      const Vec2 o = nodes_.row(cell[k]).transpose();
      const Vec2 q = nodes_.row(cell[(k + 1) % n]).transpose();
      const Vec2 u = p - o, v = q - o;
      const double t = std::atan2(std::abs(u(0) * v(1) - u(1) * v(0)), u.dot(v));
      tmax = std::max(tmax, t);
      tmin = std::min(tmin, t);
    }
    skewness_[c] = std::max((tmax - theta_e) / (M_PI - theta_e), (theta_e - tmin) / theta_e);
  }
  for (auto& f : faces_) {
    const Vec2 p = nodes_.row(f.n0).transpose(), q = nodes_.row(f.n1).transpose();
    const Vec2 d = q - p;
    f.area = d.norm();
    f.normal = f.area > 0 ? Vec2(Vec2(d(1), -d(0)) / f.area) : Vec2::Zero();
    f.centre = 0.5 * (p + q);
  }
}

void Mesh::check_quality() const {
  for (int c = 0; c < n_cells(); ++c) {
    if (!(volumes_[c] > limits_.min_volume)) {
      std::ostringstream os;
      os << "mesh: cell " << c << " is inverted or degenerate (signed area " << volumes_[c]
         << " m^2; cells must list their nodes counter-clockwise) at (" << centroids_[c](0) << ", "
         << centroids_[c](1) << ")";
      throw InvalidArgument(os.str());
    }
    if (skewness_[c] > limits_.max_skewness) {
      std::ostringstream os;
      os << "mesh: cell " << c << " has skewness " << skewness_[c] << " above the limit "
         << limits_.max_skewness << " at (" << centroids_[c](0) << ", " << centroids_[c](1) << ")";
      throw InvalidArgument(os.str());
    }
  }
}

}  // namespace dewing::fv
