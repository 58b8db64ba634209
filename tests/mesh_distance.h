#pragma once
// Distance from points to a triangle mesh, for tests that check that points (scans,
// maps) lie on the simulated world's surfaces.
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

#include "pipeline/simulation/mesh.h"

namespace lidarloc::test {

// Closest point on triangle abc to p (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d closestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                  const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + d1 / (d1 - d3) * ab;
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + d2 / (d2 - d6) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0) return b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b);
  const double denom = 1 / (va + vb + vc);
  return a + ab * vb * denom + ac * vc * denom;
}

// Distance from points to a mesh, through a grid of triangle bounding boxes (xy).
class SurfaceDistance {
 public:
  explicit SurfaceDistance(const sim::TriangleMesh& mesh) : mesh_(mesh) {
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      Eigen::AlignedBox3f box;
      for (auto v : mesh.triangles[t]) box.extend(mesh.vertices[v]);
      for (int x = cell(box.min().x()); x <= cell(box.max().x()); ++x)
        for (int y = cell(box.min().y()); y <= cell(box.max().y()); ++y) cells_[{x, y}].push_back(t);
    }
  }
  double operator()(const Eigen::Vector3d& p) const {
    double best = 1e9;
    for (int x = cell(p.x()) - 1; x <= cell(p.x()) + 1; ++x)
      for (int y = cell(p.y()) - 1; y <= cell(p.y()) + 1; ++y) {
        const auto it = cells_.find({x, y});
        if (it == cells_.end()) continue;
        for (std::size_t t : it->second) {
          const auto& tri = mesh_.triangles[t];
          const Eigen::Vector3d q =
              closestOnTriangle(p, mesh_.vertices[tri[0]].cast<double>(), mesh_.vertices[tri[1]].cast<double>(),
                                mesh_.vertices[tri[2]].cast<double>());
          best = std::min(best, (q - p).norm());
        }
      }
    return best;
  }

 private:
  static int cell(double v) { return static_cast<int>(std::floor(v / 4.0)); }
  const sim::TriangleMesh& mesh_;
  std::map<std::pair<int, int>, std::vector<std::size_t>> cells_;
};

}  // namespace lidarloc::test
