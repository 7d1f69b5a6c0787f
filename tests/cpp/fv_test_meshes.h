#pragma once
// Small meshes for the fv tests: a rectangle of quadrilaterals (optionally split into
// triangles) with interior nodes moved at random, groups left/right/bottom/top.
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "dewing/fv/mesh.h"

namespace dewing::fv::testing {

inline Eigen::MatrixX2d box_nodes(int nx, int ny, double lx, double ly, double distortion,
                                  unsigned seed) {
  Eigen::MatrixX2d x((nx + 1) * (ny + 1), 2);
  std::mt19937 gen(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      double px = lx * i / nx, py = ly * j / ny;
      if (i > 0 && i < nx && j > 0 && j < ny) {
        if (seed == 0) {  // smooth distortion (for convergence studies)
          const double xi = double(i) / nx, eta = double(j) / ny;
          px += distortion * lx * std::sin(2 * M_PI * xi) * std::sin(2 * M_PI * eta);
          py += distortion * ly * std::sin(2 * M_PI * xi) * std::sin(2 * M_PI * eta);
        } else {
          px += distortion * lx / nx * u(gen);
          py += distortion * ly / ny * u(gen);
        }
      }
      x.row(j * (nx + 1) + i) << px, py;
    }
  return x;
}

inline Mesh box_mesh(int nx, int ny, double lx = 1.0, double ly = 1.0, double distortion = 0.0,
                     bool triangles = false, unsigned seed = 1) {
  auto id = [&](int i, int j) { return j * (nx + 1) + i; };
  std::vector<std::vector<int>> cells;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const int a = id(i, j), b = id(i + 1, j), c = id(i + 1, j + 1), d = id(i, j + 1);
      if (triangles && (i + j) % 2 == 0) {
        cells.push_back({a, b, c});
        cells.push_back({a, c, d});
      } else {
        cells.push_back({a, b, c, d});
      }
    }
  std::vector<std::array<int, 2>> edges;
  std::vector<int> group;
  for (int i = 0; i < nx; ++i) {
    edges.push_back({id(i, 0), id(i + 1, 0)});
    group.push_back(2);
    edges.push_back({id(i, ny), id(i + 1, ny)});
    group.push_back(3);
  }
  for (int j = 0; j < ny; ++j) {
    edges.push_back({id(0, j), id(0, j + 1)});
    group.push_back(0);
    edges.push_back({id(nx, j), id(nx, j + 1)});
    group.push_back(1);
  }
  return Mesh(box_nodes(nx, ny, lx, ly, distortion, seed), cells, edges, group,
              {"left", "right", "bottom", "top"});
}

// A C-grid with a wake cut about an airfoil-like body, from the conformal map z = zeta^2:
// zeta = xi + i eta' with xi in [-a, a] along the C (lower wake exit, lower surface, nose,
// upper surface, upper wake exit) and eta in [0, eta_far] across. On the cut (eta = 0,
// |xi| >= 1) zeta and -zeta map to the same point x = xi^2, y = 0: the two sides' nodes are
// shared, so the cells above and below the cut are face neighbours. The body is the line
// eta' = eta0 b(xi) (1 - eta / eta_far), b = (1 - xi^2)^2 on |xi| < 1 (a blunt nose at
// x = -eta0^2, thickness 12 %, a sharp trailing edge at (1, 0)). The wake columns grow
// geometrically from the body's spacing to the exit x = a^2 (`wake_chords` + 1) and the rows
// from `first` at the cut, so the last wake cells next to the cut have the aspect ratio
// (xi spacing) / (eta spacing), thousands. Groups: "wall" (the body), "far_field" (the outer
// line and both exit planes).
inline Mesh c_mesh(int n_body = 16, int n_wake = 10, int n_across = 10, double first = 1e-3,
                   double wake_chords = 50.0, double eta_far = 3.0, double eta0 = 0.1) {
  const double a = std::sqrt(1.0 + wake_chords);
  // Stations xi (one side's wake: geometric from the body's spacing, its ratio by bisection).
  const double h0 = 2.0 / n_body;
  double lo = 1.0, hi = 4.0;
  for (int it = 0; it < 100; ++it) {
    const double r = 0.5 * (lo + hi);
    (h0 * (std::pow(r, n_wake) - 1) / (r - 1) < a - 1 ? lo : hi) = r;
  }
  std::vector<double> wake(n_wake + 1, 1.0);
  for (int k = 1; k <= n_wake; ++k) wake[k] = wake[k - 1] + h0 * std::pow(lo, k - 1);
  wake[n_wake] = a;
  std::vector<double> xi;
  for (int k = n_wake; k > 0; --k) xi.push_back(-wake[k]);
  for (int k = 0; k <= n_body; ++k) xi.push_back(-1.0 + h0 * k);
  for (int k = 1; k <= n_wake; ++k) xi.push_back(wake[k]);
  // Rows eta: geometric from `first` to eta_far.
  double glo = 1.0, ghi = 4.0;
  for (int it = 0; it < 100; ++it) {
    const double r = 0.5 * (glo + ghi);
    (first * (std::pow(r, n_across) - 1) / (r - 1) < eta_far ? glo : ghi) = r;
  }
  std::vector<double> eta(n_across + 1, 0.0);
  for (int j = 1; j <= n_across; ++j) eta[j] = eta[j - 1] + first * std::pow(glo, j - 1);
  eta[n_across] = eta_far;
  const int ni = int(xi.size()), nj = n_across + 1;
  // Node ids: row 0's cut nodes (|xi| >= 1, the trailing edge included) of the upper side are
  // those of the lower side.
  std::vector<int> id(ni * nj, -1);
  std::vector<std::array<double, 2>> pts;
  for (int j = 0; j < nj; ++j)
    for (int i = 0; i < ni; ++i) {
      if (j == 0 && i >= n_wake + n_body) {
        id[i] = id[ni - 1 - i];  // xi -> -xi
        continue;
      }
      const double bump = std::abs(xi[i]) < 1 ? std::pow(1 - xi[i] * xi[i], 2) : 0.0;
      const double e = eta[j] + eta0 * bump * (1 - eta[j] / eta_far);
      id[j * ni + i] = int(pts.size());
      pts.push_back({xi[i] * xi[i] - e * e, 2 * xi[i] * e});
    }
  Eigen::MatrixX2d x(pts.size(), 2);
  for (size_t k = 0; k < pts.size(); ++k) x.row(k) << pts[k][0], pts[k][1];
  const auto at = [&](int i, int j) { return id[j * ni + i]; };
  std::vector<std::vector<int>> cells;
  for (int j = 0; j + 1 < nj; ++j)
    for (int i = 0; i + 1 < ni; ++i)
      cells.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j + 1)});
  std::vector<std::array<int, 2>> edges;
  std::vector<int> group;
  for (int i = n_wake; i < n_wake + n_body; ++i) {
    edges.push_back({at(i, 0), at(i + 1, 0)});
    group.push_back(0);
  }
  for (int i = 0; i + 1 < ni; ++i) {
    edges.push_back({at(i, nj - 1), at(i + 1, nj - 1)});
    group.push_back(1);
  }
  for (int j = 0; j + 1 < nj; ++j) {
    edges.push_back({at(0, j), at(0, j + 1)});
    group.push_back(1);
    edges.push_back({at(ni - 1, j), at(ni - 1, j + 1)});
    group.push_back(1);
  }
  return Mesh(x, cells, edges, group, {"wall", "far_field"});
}

}  // namespace dewing::fv::testing
