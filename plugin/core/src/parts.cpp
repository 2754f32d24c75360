// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/parts.h"

#include "sdstylize/bvh.h"

#include <Eigen/Dense>

#include <algorithm>
#include <numeric>

namespace sds {
namespace {

/// True when p is inside the closed surface of `bvh`: rays along two directions both cross it
/// an odd number of times (one ray can graze an edge).
bool inside(const TriangleBVH& bvh, const Eigen::Vector3d& p, double reach) {
  const Eigen::Vector3d d1 = Eigen::Vector3d(1.0, 0.1234, 0.0567).normalized() * reach;
  const Eigen::Vector3d d2 = Eigen::Vector3d(-0.0789, 1.0, 0.1357).normalized() * reach;
  return bvh.count_crossings(p, p + d1) % 2 == 1 && bvh.count_crossings(p, p + d2) % 2 == 1;
}

/// Whether a bone runs through the closed parts of the component: sample points between 10%
/// and 90% of each bone inside it.
bool holds_a_bone(const Vertices& V, const Faces& part_faces, const Skeleton& skeleton,
                  double reach) {
  const TriangleBVH bvh(V, part_faces);
  for (int j = 0; j < skeleton.layout->bone_count(); ++j)
    for (int s = 1; s <= 9; ++s) {
      const double t = 0.1 * s;
      if (inside(bvh, (1 - t) * skeleton.a(j) + t * skeleton.b(j), reach)) return true;
    }
  return false;
}

}  // namespace

std::vector<AttachedPart> find_attached_parts(const Vertices& V, const Faces& F,
                                              const Eigen::VectorXi& vertex_component,
                                              int component_count, const Skeleton& skeleton) {
  std::vector<AttachedPart> parts;
  if (component_count < 2) return parts;
  const double diagonal = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  std::vector<double> area(component_count, 0.0);
  std::vector<std::vector<int>> faces_of(component_count), vertices_of(component_count);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const int k = vertex_component[F(f, 0)];
    area[k] += 0.5 * (b - a).cross(c - a).norm();
    faces_of[k].push_back(static_cast<int>(f));
  }
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (vertex_component[i] >= 0) vertices_of[vertex_component[i]].push_back(static_cast<int>(i));
  // Rank 0 is the largest component; a part sits on components ranked before it.
  std::vector<int> order(component_count), rank(component_count);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return area[x] > area[y]; });
  for (int r = 0; r < component_count; ++r) rank[order[r]] = r;

  const TriangleBVH all(V, F);
  for (int r = 1; r < component_count; ++r) {
    const int c = order[r];
    Faces part_faces(static_cast<Eigen::Index>(faces_of[c].size()), 3);
    for (size_t f = 0; f < faces_of[c].size(); ++f)
      part_faces.row(static_cast<Eigen::Index>(f)) = F.row(faces_of[c][f]);
    if (holds_a_bone(V, part_faces, skeleton, 3.0 * diagonal)) continue;
    AttachedPart part;
    part.faces = faces_of[c];
    double gap = std::numeric_limits<double>::infinity();
    for (int i : vertices_of[c]) {
      const TriangleBVH::Nearest n =
          all.nearest(V.row(i), [&](int f) { return rank[vertex_component[F(f, 0)]] < r; });
      if (n.face < 0) break;
      part.vertices.push_back(i);
      part.anchor_face.push_back(n.face);
      part.anchor_barycentric.push_back(n.barycentric);
      part.anchor_distance.push_back(n.distance);
      gap = std::min(gap, n.distance);
    }
    if (part.vertices.size() == vertices_of[c].size() && gap <= kAttachGap * diagonal)
      parts.push_back(std::move(part));
  }
  return parts;
}

void attach_parts(const std::vector<AttachedPart>& parts, const Vertices& V, const Faces& F,
                  Eigen::MatrixXd& X) {
  if (parts.empty()) return;
  const double diagonal = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  // Anchors a part's nearest one plus this much farther off count half.
  const double falloff = 0.01 * diagonal;
  for (const AttachedPart& part : parts) {
    const size_t n = part.vertices.size();
    const double nearest =
        *std::min_element(part.anchor_distance.begin(), part.anchor_distance.end());
    std::vector<Eigen::Vector3d> q(n), x(n);
    std::vector<double> w(n);
    Eigen::Vector3d q_mean = Eigen::Vector3d::Zero(), x_mean = Eigen::Vector3d::Zero();
    double w_sum = 0;
    for (size_t s = 0; s < n; ++s) {
      q[s] = x[s] = Eigen::Vector3d::Zero();
      for (int c = 0; c < 3; ++c) {
        const int v = F(part.anchor_face[s], c);
        q[s] += part.anchor_barycentric[s][c] * Eigen::Vector3d(V.row(v));
        x[s] += part.anchor_barycentric[s][c] * Eigen::Vector3d(X.row(v));
      }
      const double u = (part.anchor_distance[s] - nearest) / falloff;
      w[s] = 1.0 / (1.0 + u * u);
      q_mean += w[s] * q[s];
      x_mean += w[s] * x[s];
      w_sum += w[s];
    }
    q_mean /= w_sum;
    x_mean /= w_sum;
    Eigen::Matrix3d QQ = Eigen::Matrix3d::Zero(), XQ = Eigen::Matrix3d::Zero();
    for (size_t s = 0; s < n; ++s) {
      const Eigen::Vector3d dq = q[s] - q_mean, dx = x[s] - x_mean;
      QQ += w[s] * dq * dq.transpose();
      XQ += w[s] * dx * dq.transpose();
    }
    // The nearest similarity (Umeyama): rotation R and scale s of XQ's polar decomposition.
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(XQ, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
    if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) D(2, 2) = -1;
    const Eigen::Matrix3d R = svd.matrixU() * D * svd.matrixV().transpose();
    const double spread = QQ.trace();
    const double scale = spread > 0 ? (svd.singularValues().asDiagonal() * D).trace() / spread : 1;
    const Eigen::Matrix3d similarity = (scale > 0 ? scale : 1.0) * R;
    // The affine fit, drawn to the similarity where the anchors do not determine it (a flat
    // patch says nothing about the thickness across it).
    const double lambda = 1e-2 * spread;
    Eigen::Matrix3d A =
        (XQ + lambda * similarity) * (QQ + lambda * Eigen::Matrix3d::Identity()).inverse();
    // A shear can turn a face by more than a right angle (a fold, to count_inverted_faces).
    auto turns_a_face = [&] {
      for (int f : part.faces) {
        const Eigen::Vector3d a = V.row(F(f, 0)), e1 = Eigen::Vector3d(V.row(F(f, 1))) - a,
                              e2 = Eigen::Vector3d(V.row(F(f, 2))) - a;
        if (e1.cross(e2).dot((A * e1).cross(A * e2)) < 0) return true;
      }
      return false;
    };
    if (!(A.determinant() > 0) || !A.allFinite() || turns_a_face()) A = similarity;
    for (size_t s = 0; s < n; ++s) {
      const int i = part.vertices[s];
      X.row(i) = (x_mean + A * (Eigen::Vector3d(V.row(i)) - q_mean)).transpose();
    }
  }
}

}  // namespace sds
