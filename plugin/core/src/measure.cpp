// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/measure.h"

#include "sdstylize/folds.h"

#include <algorithm>
#include <limits>

namespace sds {
namespace {

Eigen::Vector3d joint(const Skeleton& s, const char* name) {
  return s.joints.row(s.layout->joint_index(name));
}

struct Extent {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  void add(double x) {
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  double length() const { return hi > lo ? hi - lo : 0.0; }
};

}  // namespace

BodyAxes body_axes(const Skeleton& s) {
  Eigen::Vector3d feet, top, lateral;
  if (s.layout->name == "quadruped") {
    feet = 0.25 * (joint(s, "l_front_paw") + joint(s, "r_front_paw") + joint(s, "l_hind_paw") +
                   joint(s, "r_hind_paw"));
    top = 0.5 * (joint(s, "pelvis") + joint(s, "chest"));
    lateral =
        joint(s, "l_shoulder") - joint(s, "r_shoulder") + joint(s, "l_hip") - joint(s, "r_hip");
  } else {
    feet = 0.5 * (joint(s, "l_ankle") + joint(s, "r_ankle"));
    top = joint(s, "head_top");
    lateral = joint(s, "l_shoulder") - joint(s, "r_shoulder");
  }
  BodyAxes axes;
  axes.up = (top - feet).normalized();
  axes.lateral = (lateral - lateral.dot(axes.up) * axes.up).normalized();
  return axes;
}

MeshProportions measure_proportions(const Vertices& V, const Rig& rig, const BodyAxes& axes) {
  return measure_proportions(V, rig.dominant_bone, *rig.skeleton.layout, axes);
}

MeshProportions measure_proportions(const Vertices& V, const Eigen::VectorXi& dominant,
                                    const SkeletonTemplate& t, const BodyAxes& axes) {
  Extent height, head, width;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const Eigen::Vector3d v = V.row(i);
    const double up = v.dot(axes.up);
    height.add(up);
    const int j = dominant[i];
    const BoneLabel label = t.bones[j].label;
    if (j == t.head_bone) head.add(up);
    if (label == BoneLabel::Body || label == BoneLabel::Shoulder || label == BoneLabel::Hip)
      width.add(v.dot(axes.lateral));
  }
  return MeshProportions{height.length(), head.length(), width.length()};
}

double head_share(const Vertices& V, const std::vector<int>& head) {
  if (head.empty() || V.rows() == 0) return 0.0;
  Eigen::Vector3d lo = V.row(head[0]), hi = lo;
  for (int i : head) {
    lo = lo.cwiseMin(V.row(i).transpose());
    hi = hi.cwiseMax(V.row(i).transpose());
  }
  const double whole = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  return whole > 0 ? (hi - lo).norm() / whole : 0.0;
}

bool is_sliver_face(const Vertices& V, const Faces& F, Eigen::Index f) {
  const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
  const double longest =
      std::max({(b - a).squaredNorm(), (c - b).squaredNorm(), (a - c).squaredNorm()});
  // Twice the area over the longest edge is the height on it.
  return (b - a).cross(c - a).norm() < 0.02 * longest;
}

int count_inverted_faces(const Vertices& before, const Vertices& after, const Faces& F) {
  int count = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    if (is_sliver_face(before, F, f)) continue;
    const Eigen::Vector3d n0 = face_normal(before, F, f), n1 = face_normal(after, F, f);
    if (n0.norm() > 0 && n1.norm() > 0 && n0.dot(n1) < 0) ++count;
  }
  return count;
}

}  // namespace sds
