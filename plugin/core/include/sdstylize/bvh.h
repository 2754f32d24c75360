// SPDX-License-Identifier: GPL-3.0-or-later
// Bounding volume hierarchy over a triangle mesh, for the visibility test of the bone weights.
#pragma once

#include "sdstylize/types.h"

#include <functional>
#include <limits>
#include <vector>

namespace sds {

/// Copies the triangles it needs: the mesh may change or go away afterwards.
class TriangleBVH {
 public:
  TriangleBVH(const Vertices& V, const Faces& F);

  /// True when the segment p -> q crosses a triangle other than those incident to
  /// `skip_vertex` (pass -1 to test all triangles). Degenerate triangles are never hit.
  bool segment_hits(const Eigen::Vector3d& p, const Eigen::Vector3d& q, int skip_vertex) const;

  /// Number of triangles the segment p -> q crosses (for parity inside/outside tests).
  int count_crossings(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const;

  /// The point nearest to p on the triangles that `accept(face)` takes, `face` a row of the F
  /// given to the constructor: that face (-1 when none is taken), the point's barycentric
  /// coordinates on it and its distance to p.
  struct Nearest {
    int face = -1;
    Eigen::Vector3d barycentric = Eigen::Vector3d::Zero();
    double distance = std::numeric_limits<double>::infinity();
  };
  Nearest nearest(const Eigen::Vector3d& p, const std::function<bool(int)>& accept) const;

 private:
  struct Node {
    Eigen::Vector3d lo, hi;
    int first;  // leaf: first triangle in order_; inner: index of the left child
    int count;  // leaf: number of triangles; inner: 0 (right child is left + 1)
  };
  template <class Visit>
  void visit_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& q, Visit&& visit) const;
  void build(int slot, int begin, int end, std::vector<int>& order,
             const std::vector<Eigen::Vector3d>& centroid, const std::vector<Eigen::Vector3d>& lo,
             const std::vector<Eigen::Vector3d>& hi);

  struct Triangle {
    Eigen::Vector3d p0, e1, e2;  // corner and edge vectors, for Moller-Trumbore
    int v[3];
    int face;  // row of the constructor's F
  };
  std::vector<Triangle> triangles_;  // in leaf order
  std::vector<Node> nodes_;
};

}  // namespace sds
