#pragma once
// Small meshes for the fv tests: a rectangle of quadrilaterals (optionally split into
// triangles) with interior nodes moved at random, groups left/right/bottom/top.
#include <cmath>
#include <random>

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

}  // namespace dewing::fv::testing
