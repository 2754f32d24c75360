// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/rig.h"

#include <Eigen/Dense>

#include <cmath>

namespace sds {
namespace {

bool is_limb(BoneLabel label) {
  return label == BoneLabel::Hand || label == BoneLabel::Feet;
}

/// Least-squares sphere through weighted points: the algebraic (Kasa) fit, refined by
/// Gauss-Newton on the geometric distance |p - c| - r (20 steps at most; a long head converges
/// slowly, and the last step stands). Returns false when it breaks down.
bool fit_sphere(const std::vector<Eigen::Vector3d>& p, const std::vector<double>& w,
                Eigen::Vector3d& center, double& radius) {
  if (p.size() < 4) return false;
  Eigen::Matrix4d N = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  for (size_t i = 0; i < p.size(); ++i) {
    const Eigen::Vector4d row(2 * p[i].x(), 2 * p[i].y(), 2 * p[i].z(), 1.0);
    N += w[i] * row * row.transpose();
    rhs += w[i] * row * p[i].squaredNorm();
  }
  const Eigen::Vector4d x = N.ldlt().solve(rhs);
  center = x.head<3>();
  const double r2 = x[3] + center.squaredNorm();
  if (!(r2 > 0) || !x.allFinite()) return false;
  radius = std::sqrt(r2);
  for (int iteration = 0; iteration < 20; ++iteration) {
    Eigen::Matrix4d JtJ = Eigen::Matrix4d::Zero();
    Eigen::Vector4d Jtr = Eigen::Vector4d::Zero();
    for (size_t i = 0; i < p.size(); ++i) {
      const Eigen::Vector3d d = p[i] - center;
      const double dist = d.norm();
      if (!(dist > 0)) continue;
      Eigen::Vector4d J;
      J << -d / dist, -1.0;
      const double r = dist - radius;
      JtJ += w[i] * J * J.transpose();
      Jtr += w[i] * J * r;
    }
    const Eigen::Vector4d step = JtJ.ldlt().solve(-Jtr);
    if (!step.allFinite()) return false;
    center += step.head<3>();
    radius += step[3];
    if (step.norm() < 1e-10 * radius) break;
  }
  return radius > 0 && center.allFinite();
}

}  // namespace

Rig bind_rig(const Vertices& V, const Skeleton& skeleton, WeightMatrix weights,
             double head_radius) {
  const SkeletonTemplate& t = *skeleton.layout;
  const int n = static_cast<int>(V.rows());
  const int m = t.bone_count();
  Rig rig;
  rig.skeleton = skeleton;
  rig.weights = std::move(weights);
  rig.weights.makeCompressed();
  rig.bone_t.resize(rig.weights.nonZeros());
  rig.bone_offset.resize(rig.weights.nonZeros());
  rig.head_vertices.assign(n, 0);
  rig.limb_vertices.assign(n, 0);
  rig.dominant_bone.setConstant(n, 0);

  const int H = t.head_bone;
  std::vector<Eigen::Vector3d> head_points;
  std::vector<double> head_weights;
  Eigen::VectorXd radius_sum = Eigen::VectorXd::Zero(m), radius_weight = Eigen::VectorXd::Zero(m);
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d v = V.row(i);
    double best = -1.0;
    for (WeightMatrix::InnerIterator it(rig.weights, i); it; ++it) {
      const int j = static_cast<int>(it.col());
      const double w = it.value();
      const Eigen::Vector3d a = skeleton.a(j), b = skeleton.b(j);
      const double tj = segment_parameter(v, a, b);
      const Eigen::Vector3d offset = v - (a + tj * (b - a));
      const Eigen::Index k = &it.valueRef() - rig.weights.valuePtr();
      rig.bone_t[k] = tj;
      rig.bone_offset[k] = offset;
      if (w > best) {
        best = w;
        rig.dominant_bone[i] = j;
      }
      if (j == H) rig.head_vertices[i] = 1;
      if (is_limb(t.bones[j].label)) {
        rig.limb_vertices[i] = 1;
        // Interior projections only: the caps around the joints are not the limb's radius.
        if (w >= kBoundWeight && tj > 0.1 && tj < 0.9) {
          radius_sum[j] += w * offset.norm();
          radius_weight[j] += w;
        }
      }
      if (j == H && w >= kBoundWeight) {
        head_points.push_back(v);
        head_weights.push_back(w);
      }
    }
  }

  rig.free_end.assign(m, 1);
  for (int j = 0; j < m; ++j)
    for (const BoneSpec& other : t.bones)
      if (other.from == t.bones[j].to) rig.free_end[j] = 0;

  rig.limb_radius = Eigen::VectorXd::Zero(m);
  for (int j = 0; j < m; ++j)
    if (radius_weight[j] > 0) rig.limb_radius[j] = radius_sum[j] / radius_weight[j];

  // The head bone's midpoint sits behind the face for most characters: fit the centre too, and
  // fall back to the paper's midpoint and weighted mean distance when the fit is implausible.
  const Eigen::Vector3d midpoint = 0.5 * (skeleton.a(H) + skeleton.b(H));
  const double bone_length = skeleton.length(H);
  Eigen::Vector3d center;
  double radius = 0;
  const bool fitted = fit_sphere(head_points, head_weights, center, radius) &&
                      (center - midpoint).norm() < bone_length && radius < 2 * bone_length;
  if (!fitted) {
    center = midpoint;
    double sum = 0, weight = 0;
    for (size_t i = 0; i < head_points.size(); ++i) {
      sum += head_weights[i] * (head_points[i] - center).norm();
      weight += head_weights[i];
    }
    radius = weight > 0 ? sum / weight : 0.5 * bone_length;
  }
  rig.head_center = center;
  rig.head_radius = head_radius > 0 ? head_radius : radius;
  return rig;
}

}  // namespace sds
