// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/energy_terms.h"

#include <algorithm>
#include <limits>

namespace sds {
namespace {

/// The fraction of the neck's length past its end over which the skull takes the head's width
/// scale (bone_target).
constexpr double kSkullRamp = 0.5;

bool is_limb(BoneLabel label) {
  return label == BoneLabel::Hand || label == BoneLabel::Feet;
}

/// Target of the part of a vertex bound to bone j, given its (possibly reshaped) offset
/// from the bone: a''_j + along_j(t) (b_j - a_j) + R_j (v - proj_j(v)) (Eq. 3).
///
/// Past an end of the bone (t clamped to 0 or 1) the offset has a part along the bone. The
/// paper scales it by R_j like the part across; but that region is the next bone's start, which
/// maps it with its length scale k: where k != R (the usual SD case) the two bones disagree and
/// the surface creases at every joint. So the part along the bone follows along_j, extended
/// past the ends (the same k within a label group), and only free ends (hand and toe tips)
/// scale the whole offset by R_j as the paper does.
///
/// Past the end of the bone that leads into the head (the neck), the skull is the head's: the
/// part across takes the head's width scale, ramped in over half the neck's length from the
/// joint (so the target stays continuous there). With the neck's own, its weight in the skull
/// narrowed the head that keeps its size: humanoid_A's by 8%.
Eigen::Vector3d bone_target(const PosedBones& pose, const Rig& rig, int j, double t,
                            const Eigen::Vector3d& offset) {
  const Eigen::Vector3d& axis = pose.axis[j];
  const double past = (t >= 1.0 && rig.free_end[j]) ? 0.0 : offset.dot(axis) / axis.squaredNorm();
  const SkeletonTemplate& layout = *rig.skeleton.layout;
  const int head = layout.head_bone;
  double width = pose.width_scale[j];
  if (t >= 1.0 && j != head && layout.bones[j].to == layout.bones[head].from)
    width += (pose.width_scale[head] - width) * std::clamp(past / kSkullRamp, 0.0, 1.0);
  return Eigen::Vector3d(pose.skeleton.a(j)) +
         pose.rotation[j] * (pose.along(j, t + past) * axis + width * (offset - past * axis));
}

/// Sum over the bones of vertex i of w_j * target_j, where `reshape(j, t, offset)` gives the
/// offset each term wants from bone j.
template <class Reshape>
Eigen::Vector3d blend(const Rig& rig, const PosedBones& pose, int i, Reshape&& reshape) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (WeightMatrix::InnerIterator it(rig.weights, i); it; ++it) {
    const int j = static_cast<int>(it.col());
    const Eigen::Index k = &it.valueRef() - rig.weights.valuePtr();
    const double t = rig.bone_t[k];
    sum += it.value() * bone_target(pose, rig, j, t, reshape(j, t, rig.bone_offset[k]));
  }
  return sum;
}

}  // namespace

MarkedBones marked_bones(const Rig& rig, const std::vector<char>& marked) {
  const int m = rig.skeleton.layout->bone_count();
  MarkedBones mb;
  mb.touched.assign(m, 0);
  const double inf = std::numeric_limits<double>::infinity();
  mb.t_begin.setConstant(m, inf);
  mb.t_end.setConstant(m, -inf);
  mb.d_min.setConstant(m, inf);
  mb.d_max.setConstant(m, -inf);
  for (int i = 0; i < rig.weights.outerSize(); ++i) {
    if (!marked[i]) continue;
    for (WeightMatrix::InnerIterator it(rig.weights, i); it; ++it) {
      if (it.value() < kMarkWeight) continue;
      const int j = static_cast<int>(it.col());
      const Eigen::Index k = &it.valueRef() - rig.weights.valuePtr();
      const double t = rig.bone_t[k], d = rig.bone_offset[k].norm();
      mb.touched[j] = 1;
      mb.t_begin[j] = std::min(mb.t_begin[j], t);
      mb.t_end[j] = std::max(mb.t_end[j], t);
      mb.d_min[j] = std::min(mb.d_min[j], d);
      mb.d_max[j] = std::max(mb.d_max[j], d);
    }
  }
  for (int j = 0; j < m; ++j)
    if (!mb.touched[j]) mb.t_begin[j] = mb.t_end[j] = mb.d_min[j] = mb.d_max[j] = 0.0;
  return mb;
}

double PosedBones::along(int bone, double t) const {
  const double ta = t_begin[bone], tb = t_end[bone];
  const double marked_before = std::clamp(t, ta, tb) - ta;
  return length_scale[bone] * (t + stretch * marked_before);
}

PosedBones pose_bones(const Rig& rig, const TargetSkeleton& target, const MarkedBones& marks,
                      double stretch) {
  const Skeleton& s = rig.skeleton;
  const SkeletonTemplate& t = *s.layout;
  PosedBones pose;
  pose.length_scale = target.length_scale;
  pose.width_scale = target.width_scale;
  pose.rotation = target.rotation;
  pose.rotation.resize(t.bone_count(), Eigen::Matrix3d::Identity());
  pose.t_begin = marks.t_begin;
  pose.t_end = marks.t_end;
  pose.stretch = stretch;
  pose.axis.resize(t.bone_count());
  pose.skeleton = target.skeleton;
  for (int j = 0; j < t.bone_count(); ++j) {
    pose.axis[j] = s.b(j) - s.a(j);
    const BoneSpec& bone = t.bones[j];
    pose.skeleton.joints.row(bone.to) =
        pose.skeleton.joints.row(bone.from) +
        pose.along(j, 1.0) * (pose.rotation[j] * pose.axis[j]).transpose();
  }
  return pose;
}

Vertices body_proportion_targets(const Rig& rig, const PosedBones& pose) {
  const int n = static_cast<int>(rig.weights.rows());
  Vertices T(n, 3);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i)
    T.row(i) = blend(rig, pose, i, [](int, double, const Eigen::Vector3d& o) { return o; });
  return T;
}

Vertices head_sphere_targets(const Vertices& V, const Rig& rig, const PosedBones& pose) {
  const int n = static_cast<int>(rig.weights.rows());
  const int H = rig.skeleton.layout->head_bone;
  // The sphere's centre moves with the head bone's start joint (Eq. 6: a'_H + (o - a_H)).
  const Eigen::Vector3d center = Eigen::Vector3d(pose.skeleton.a(H)) +
                                 pose.rotation[H] * (rig.head_center - rig.skeleton.a(H));
  Vertices T = Vertices::Zero(n, 3);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    if (!rig.head_vertices[i]) continue;
    const Eigen::Vector3d v = V.row(i);
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    for (WeightMatrix::InnerIterator it(rig.weights, i); it; ++it) {
      const int j = static_cast<int>(it.col());
      const Eigen::Index k = &it.valueRef() - rig.weights.valuePtr();
      const Eigen::Vector3d from_center = v - rig.head_center;
      const double dist = from_center.norm();
      if (j == H && dist > 0)
        sum += it.value() * (center + pose.rotation[H] * from_center * (rig.head_radius / dist));
      else
        sum += it.value() * bone_target(pose, rig, j, rig.bone_t[k], rig.bone_offset[k]);
    }
    T.row(i) = sum;
  }
  return T;
}

Vertices limb_capsule_targets(const Rig& rig, const PosedBones& pose) {
  const int n = static_cast<int>(rig.weights.rows());
  const SkeletonTemplate& t = *rig.skeleton.layout;
  Vertices T = Vertices::Zero(n, 3);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    if (!rig.limb_vertices[i]) continue;
    T.row(i) = blend(rig, pose, i, [&](int j, double tj, const Eigen::Vector3d& offset) {
      const double r = rig.limb_radius[j];
      if (!is_limb(t.bones[j].label) || !(r > 0)) return offset;
      // J_j(v) = r_j / |v - proj_j(v)|. Past a joint shared with the next bone the vertex
      // belongs to that bone's capsule: there only the part across the bone is rescaled (the
      // union of the two capsules), and only free ends (hand and toe tips) get a round cap.
      if ((tj > 0 && tj < 1) || (tj >= 1 && rig.free_end[j])) {
        const double dist = offset.norm();
        return dist > 0 ? Eigen::Vector3d(offset * (r / dist)) : offset;
      }
      const Eigen::Vector3d dir = pose.axis[j].normalized();
      const Eigen::Vector3d along = offset.dot(dir) * dir, across = offset - along;
      const double dist = across.norm();
      return dist > 0 ? Eigen::Vector3d(along + across * (r / dist)) : offset;
    });
  }
  return T;
}

Vertices signature_targets(const Rig& rig, const PosedBones& pose, const MarkedBones& marks,
                           const std::vector<char>& marked, double enlarge) {
  const int n = static_cast<int>(rig.weights.rows());
  Vertices T = Vertices::Zero(n, 3);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    if (!marked[i]) continue;
    T.row(i) = blend(rig, pose, i, [&](int j, double, const Eigen::Vector3d& offset) {
      const double range = marks.d_max[j] - marks.d_min[j];
      if (!marks.touched[j] || !(range > 0)) return offset;
      const double d = std::clamp((offset.norm() - marks.d_min[j]) / range, 0.0, 1.0);
      return Eigen::Vector3d(offset * (enlarge * d + 1.0));
    });
  }
  return T;
}

}  // namespace sds
