// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/bvh.h"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace sds {
namespace {

constexpr int kLeafSize = 4;

bool segment_meets_box(const Eigen::Vector3d& p, const Eigen::Vector3d& d,
                       const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  double t0 = 0.0, t1 = 1.0;
  for (int a = 0; a < 3; ++a) {
    if (std::abs(d[a]) < 1e-300) {
      if (p[a] < lo[a] || p[a] > hi[a]) return false;
      continue;
    }
    double ta = (lo[a] - p[a]) / d[a], tb = (hi[a] - p[a]) / d[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

/// Barycentric coordinates of the point of triangle (a, a + e1, a + e2) nearest to p, by the
/// Voronoi regions of its corners and edges (Ericson, Real-Time Collision Detection, 5.1.5).
Eigen::Vector3d nearest_on_triangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                    const Eigen::Vector3d& e1, const Eigen::Vector3d& e2) {
  const Eigen::Vector3d ap = p - a;
  const double d1 = e1.dot(ap), d2 = e2.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const Eigen::Vector3d bp = ap - e1;
  const double d3 = e1.dot(bp), d4 = e2.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const Eigen::Vector3d cp = ap - e2;
  const double d5 = e1.dot(cp), d6 = e2.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double sum = va + vb + vc;
  if (!(std::abs(sum) > 0)) return {1, 0, 0};  // a degenerate triangle: its first corner
  const double v = vb / sum, w = vc / sum;
  return {1 - v - w, v, w};
}

double box_distance2(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                     const Eigen::Vector3d& hi) {
  return (lo - p).cwiseMax(p - hi).cwiseMax(0.0).squaredNorm();
}

}  // namespace

TriangleBVH::TriangleBVH(const Vertices& V, const Faces& F) {
  const int m = static_cast<int>(F.rows());
  std::vector<Eigen::Vector3d> centroid(m), lo(m), hi(m);
  for (int f = 0; f < m; ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    centroid[f] = (a + b + c) / 3.0;
    lo[f] = a.cwiseMin(b).cwiseMin(c);
    hi[f] = a.cwiseMax(b).cwiseMax(c);
  }
  std::vector<int> order(m);
  std::iota(order.begin(), order.end(), 0);
  nodes_.reserve(2 * static_cast<size_t>(m) / kLeafSize + 2);
  if (m > 0) {
    nodes_.emplace_back();
    build(0, 0, m, order, centroid, lo, hi);
  }
  triangles_.resize(m);
  for (int s = 0; s < m; ++s) {
    const int f = order[s];
    Triangle& t = triangles_[s];
    t.p0 = V.row(F(f, 0));
    t.e1 = Eigen::Vector3d(V.row(F(f, 1))) - t.p0;
    t.e2 = Eigen::Vector3d(V.row(F(f, 2))) - t.p0;
    for (int c = 0; c < 3; ++c) t.v[c] = F(f, c);
    t.face = f;
  }
}

void TriangleBVH::build(int slot, int begin, int end, std::vector<int>& order,
                        const std::vector<Eigen::Vector3d>& centroid,
                        const std::vector<Eigen::Vector3d>& lo,
                        const std::vector<Eigen::Vector3d>& hi) {
  Eigen::Vector3d box_lo = lo[order[begin]], box_hi = hi[order[begin]];
  Eigen::Vector3d c_lo = centroid[order[begin]], c_hi = c_lo;
  for (int s = begin + 1; s < end; ++s) {
    const int f = order[s];
    box_lo = box_lo.cwiseMin(lo[f]);
    box_hi = box_hi.cwiseMax(hi[f]);
    c_lo = c_lo.cwiseMin(centroid[f]);
    c_hi = c_hi.cwiseMax(centroid[f]);
  }
  int axis = 0;
  (c_hi - c_lo).maxCoeff(&axis);
  if (end - begin <= kLeafSize || !(c_hi[axis] > c_lo[axis])) {
    nodes_[slot] = Node{box_lo, box_hi, begin, end - begin};
    return;
  }
  const int mid = begin + (end - begin) / 2;
  std::nth_element(order.begin() + begin, order.begin() + mid, order.begin() + end,
                   [&](int x, int y) {
                     return centroid[x][axis] < centroid[y][axis] ||
                            (centroid[x][axis] == centroid[y][axis] && x < y);
                   });
  const int left = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  nodes_.emplace_back();
  nodes_[slot] = Node{box_lo, box_hi, left, 0};
  build(left, begin, mid, order, centroid, lo, hi);
  build(left + 1, mid, end, order, centroid, lo, hi);
}

template <class Visit>
void TriangleBVH::visit_segment(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                                Visit&& visit) const {
  if (nodes_.empty()) return;
  const Eigen::Vector3d d = q - p;
  const double d_norm = d.norm();
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (!segment_meets_box(p, d, node.lo, node.hi)) continue;
    if (node.count == 0) {
      stack[top++] = node.first;
      stack[top++] = node.first + 1;
      continue;
    }
    for (int s = node.first; s < node.first + node.count; ++s) {
      const Triangle& t = triangles_[s];
      const Eigen::Vector3d pvec = d.cross(t.e2);
      const double det = t.e1.dot(pvec);
      if (std::abs(det) <= 1e-14 * t.e1.norm() * t.e2.norm() * d_norm) continue;
      const double inv = 1.0 / det;
      const Eigen::Vector3d tvec = p - t.p0;
      const double u = tvec.dot(pvec) * inv;
      if (u < 0.0 || u > 1.0) continue;
      const Eigen::Vector3d qvec = tvec.cross(t.e1);
      const double v = d.dot(qvec) * inv;
      if (v < 0.0 || u + v > 1.0) continue;
      const double tt = t.e2.dot(qvec) * inv;
      if (tt <= 1e-9 || tt >= 1.0 - 1e-9) continue;
      if (visit(t)) return;
    }
  }
}

bool TriangleBVH::segment_hits(const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                               int skip_vertex) const {
  bool hit = false;
  visit_segment(p, q, [&](const Triangle& t) {
    if (t.v[0] == skip_vertex || t.v[1] == skip_vertex || t.v[2] == skip_vertex) return false;
    hit = true;
    return true;
  });
  return hit;
}

int TriangleBVH::count_crossings(const Eigen::Vector3d& p, const Eigen::Vector3d& q) const {
  int count = 0;
  visit_segment(p, q, [&](const Triangle&) {
    ++count;
    return false;
  });
  return count;
}

TriangleBVH::Nearest TriangleBVH::nearest(const Eigen::Vector3d& p,
                                          const std::function<bool(int)>& accept) const {
  Nearest best;
  if (nodes_.empty()) return best;
  double best2 = std::numeric_limits<double>::infinity();
  std::vector<int> stack = {0};
  while (!stack.empty()) {
    const Node& node = nodes_[stack.back()];
    stack.pop_back();
    if (box_distance2(p, node.lo, node.hi) >= best2) continue;
    if (node.count == 0) {
      // The nearer child last, so that it is visited first.
      const int a = node.first, b = node.first + 1;
      const bool a_nearer = box_distance2(p, nodes_[a].lo, nodes_[a].hi) <
                            box_distance2(p, nodes_[b].lo, nodes_[b].hi);
      stack.push_back(a_nearer ? b : a);
      stack.push_back(a_nearer ? a : b);
      continue;
    }
    for (int s = node.first; s < node.first + node.count; ++s) {
      const Triangle& t = triangles_[s];
      if (!accept(t.face)) continue;
      const Eigen::Vector3d bc = nearest_on_triangle(p, t.p0, t.e1, t.e2);
      const double d2 = (t.p0 + bc[1] * t.e1 + bc[2] * t.e2 - p).squaredNorm();
      if (d2 < best2) {
        best2 = d2;
        best.face = t.face;
        best.barycentric = bc;
      }
    }
  }
  best.distance = std::sqrt(best2);
  return best;
}

}  // namespace sds
