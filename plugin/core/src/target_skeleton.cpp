// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/target_skeleton.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace sds {
namespace {

void check_range(const char* name, double value, double lo, double hi, const char* extra = "") {
  if (std::isfinite(value) && value >= lo && value <= hi) return;
  std::ostringstream s;
  s << name << " = " << value << " is outside its range [" << lo << ", " << hi << "]" << extra;
  throw Error(s.str());
}

/// Sec. 3.1: corresponding left/right bones count with their average length.
double symmetric_length(const Skeleton& s, int bone) {
  const int m = s.layout->bones[bone].mirror;
  return m < 0 ? s.length(bone) : 0.5 * (s.length(bone) + s.length(m));
}

}  // namespace

void check_proportions(const Proportions& p) {
  if (p.head != 0.0)
    check_range("head_proportion", p.head, 1.5, 5.0, " (or 0 for an SD head on any character)");
  if (p.body_to_feet != 0.0)
    check_range("body_to_feet_proportion", p.body_to_feet, 0.3, 5.0,
                " (or 0 to keep the input's own ratio)");
  check_range("body_width_proportion", p.body_width, 0.2, 1.0);
}

double sd_head_proportion(double input_head_proportion) {
  return std::max(kSdHeadFloor, std::min(kSdHeadProportion, input_head_proportion / kSdHeadGrowth));
}

SkeletonProportions skeleton_proportions(const Skeleton& s, double body_width) {
  const SkeletonTemplate& t = *s.layout;
  SkeletonProportions p;
  p.head_length = s.length(t.head_bone);
  p.body_width = body_width;
  for (int j = 0; j < t.bone_count(); ++j) {
    const BoneSpec& bone = t.bones[j];
    const double length = symmetric_length(s, j);
    // A height-related pair is one leg of the height chain: each side counts half.
    const double share = bone.mirror < 0 ? 1.0 : 0.5;
    if (bone.height_related && bone.label == BoneLabel::Body) p.body_sum += share * length;
    if (bone.height_related && bone.label == BoneLabel::Feet) p.feet_sum += share * length;
  }
  return p;
}

double shoulder_width(const Skeleton& s) {
  double sum = 0;
  for (int j = 0; j < s.layout->bone_count(); ++j)
    if (s.layout->bones[j].label == BoneLabel::Shoulder) sum += symmetric_length(s, j);
  return sum;
}

TargetSkeleton target_skeleton(const Skeleton& s, const Proportions& p, double body_width,
                               double sd_head, const Eigen::Vector3d& neck_lift) {
  check_proportions(p);
  const SkeletonTemplate& t = *s.layout;
  const SkeletonProportions in = skeleton_proportions(s, body_width);
  if (!(in.head_length > 0 && in.body_sum > 0 && in.feet_sum > 0))
    throw Error("the skeleton has a zero-length head, body or feet group");
  if (!(body_width > 0)) throw Error("the body has no width (no vertex is bound to the torso)");

  // Eq. 1 solved for the target sums.
  const double rho_h = p.head != 0.0   ? p.head
                       : sd_head > 0.0 ? sd_head
                                       : sd_head_proportion(in.head());
  const double rho_bf = p.body_to_feet == 0.0 ? in.body_to_feet() : p.body_to_feet;
  const double feet_target = (rho_h - 1.0) * in.head_length / (1.0 + rho_bf);
  const double body_target = rho_bf * feet_target;
  const double width_target = p.body_width * in.head_length;

  const double body_scale = body_target / in.body_sum;
  const double feet_scale = feet_target / in.feet_sum;
  // A grounded head lengthens the height chain only: the trunk (a quadruped's spine and tail)
  // shrinks as the plain SD head asks.
  const double trunk_scale =
      p.head == 0.0 && sd_head > 0.0
          ? body_scale * (sd_head_proportion(in.head()) - 1.0) / (rho_h - 1.0)
          : body_scale;
  const double width_scale = width_target / in.body_width;

  TargetSkeleton out;
  out.head_proportion = rho_h;
  out.skeleton.layout = s.layout;
  out.skeleton.joints = s.joints;
  out.length_scale.resize(t.bone_count());
  out.width_scale.resize(t.bone_count());
  out.rotation.assign(t.bone_count(), Eigen::Matrix3d::Identity());
  if (neck_lift.norm() > 0) {
    const Eigen::Matrix3d lift =
        Eigen::AngleAxisd(neck_lift.norm(), neck_lift.normalized()).toRotationMatrix();
    // The neck and the head beyond it turn about the neck's start.
    std::vector<char> lifted(t.joint_count(), 0);
    for (int j = 0; j < t.bone_count(); ++j)
      if (t.bones[j].to == t.bones[t.head_bone].from || lifted[t.bones[j].from]) {
        out.rotation[j] = lift;
        lifted[t.bones[j].to] = 1;
      }
  }
  for (int j = 0; j < t.bone_count(); ++j) {
    double group_scale = 1.0;
    switch (t.bones[j].label) {
      case BoneLabel::Head: group_scale = 1.0; break;
      case BoneLabel::Body:
        group_scale = t.bones[j].height_related ? body_scale : trunk_scale;
        break;
      case BoneLabel::Tail: group_scale = trunk_scale; break;
      case BoneLabel::Feet:
      case BoneLabel::Hand: group_scale = feet_scale; break;
      case BoneLabel::Shoulder:
      case BoneLabel::Hip: group_scale = width_scale; break;
    }
    const double target_length =
        j == t.head_bone ? s.length(j) : group_scale * symmetric_length(s, j);
    out.length_scale[j] = target_length / s.length(j);
    const double k = out.length_scale[j];
    const bool limb = t.bones[j].label == BoneLabel::Hand || t.bones[j].label == BoneLabel::Feet;
    // Stubby limbs: hardly thinner for their length than the input's (R_j >= kStubbyLimb k_j).
    const double across = std::min(width_scale, kMaxWidthToLength * k);
    out.width_scale[j] = j == t.head_bone ? 1.0
                         : limb           ? std::max(across, std::min(1.0, kStubbyLimb * k))
                                          : across;
    const BoneSpec& bone = t.bones[j];
    out.skeleton.joints.row(bone.to) =
        out.skeleton.joints.row(bone.from) +
        out.length_scale[j] *
            (out.rotation[j] * (s.joints.row(bone.to) - s.joints.row(bone.from)).transpose())
                .transpose();
  }
  out.proportions = skeleton_proportions(out.skeleton, width_target);
  return out;
}

GroundedHead grounded_sd_head(const Skeleton& s, const Proportions& p, double body_width,
                              const Vertices& V, const std::vector<int>& head_vertices,
                              const Eigen::Vector3d& up) {
  const SkeletonTemplate& t = *s.layout;
  const SkeletonProportions in = skeleton_proportions(s, body_width);
  const double input = in.head();
  const double sd = sd_head_proportion(input);
  GroundedHead plain{sd, Eigen::Vector3d::Zero()};
  if (head_vertices.empty() || !(input > sd)) return plain;
  double ground = std::numeric_limits<double>::infinity();
  double head_low = std::numeric_limits<double>::infinity();
  double head_high = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < V.rows(); ++i) ground = std::min(ground, V.row(i).dot(up));
  for (int i : head_vertices) {
    head_low = std::min(head_low, V.row(i).dot(up));
    head_high = std::max(head_high, V.row(i).dot(up));
  }
  // Clear of the ground by 0.3 of the head's height, or by half the input's clearance
  // where the input's head hangs lower.
  const double wanted =
      std::min(kQuadrupedHeadClearance * (head_high - head_low), 0.5 * (head_low - ground));
  if (!(wanted > 0)) return plain;

  std::vector<int> paws;  // the legs' free ends (a quadruped's fore legs are labelled hand)
  for (const BoneSpec& bone : t.bones)
    if ((bone.label == BoneLabel::Feet || bone.label == BoneLabel::Hand) &&
        std::none_of(t.bones.begin(), t.bones.end(),
                     [&](const BoneSpec& other) { return other.from == bone.to; }))
      paws.push_back(bone.to);
  const int head_joint = t.bones[t.head_bone].from;
  // The neck turns up about its start, in the plane of the spine (from the root, the pelvis).
  int neck = -1;
  for (int j = 0; j < t.bone_count(); ++j)
    if (t.bones[j].to == head_joint) neck = j;
  Eigen::Vector3d lateral = Eigen::Vector3d::Zero();
  if (neck >= 0) {
    Eigen::Vector3d forward = s.a(neck) - s.joints.row(t.bones[0].from).transpose();
    forward -= forward.dot(up) * up;
    if (forward.norm() > 0) lateral = forward.cross(up).normalized();
  }
  auto clearance = [&](double rho, double angle) {
    const Eigen::Vector3d lift = angle * lateral;
    const Skeleton target = target_skeleton(s, p, body_width, rho, lift).skeleton;
    auto rise = [&](int joint) { return (target.joints.row(joint) - s.joints.row(joint)).dot(up); };
    double ground_rise = std::numeric_limits<double>::infinity();
    for (int paw : paws) ground_rise = std::min(ground_rise, rise(paw));
    // The head turns with the neck: its lowest point along up, about the head joint (only a
    // turned head needs its vertices again).
    const Eigen::Vector3d a = s.joints.row(head_joint).transpose();
    double low = head_low - a.dot(up);
    if (angle != 0.0) {
      const Eigen::Vector3d turned_up = Eigen::AngleAxisd(-angle, lateral).toRotationMatrix() * up;
      low = std::numeric_limits<double>::infinity();
      for (int i : head_vertices) low = std::min(low, (V.row(i).transpose() - a).dot(turned_up));
    }
    return target.joints.row(head_joint).dot(up) + low - (ground + ground_rise);
  };
  // The lowest rho_H at which longer legs hold the head up, the neck as it is (a scan, in case
  // the neck droops).
  constexpr int kSteps = 64;
  double legs_rho = input;
  for (int step = 0; step <= kSteps; ++step) {
    const double rho = sd + (input - sd) * step / kSteps;
    if (clearance(rho, 0.0) >= wanted) {
      legs_rho = rho;
      break;
    }
  }
  // Shorter legs and a lifted neck instead: the plain SD head's legs, or kMinLiftedLegs of
  // their length if those are shorter (a boar's would keep 0.23, a war elephant's 0.21, too
  // short to hold up their bodies; the legs scale as rho - 1), and the smallest lift that
  // holds the head up on them. Not where the neck bone is longer than the head's: the skull
  // then lies in the neck (the head bone is the snout, a boar's), and turning it tilts the
  // forequarters.
  const double plain_legs =
      target_skeleton(s, p, body_width, sd).proportions.feet_sum / in.feet_sum;
  const double lift_rho =
      plain_legs >= kMinLiftedLegs ? sd : 1.0 + (sd - 1.0) * kMinLiftedLegs / plain_legs;
  constexpr int kLiftSteps = 8;
  if (lateral.norm() > 0 && lift_rho < legs_rho && s.length(neck) <= s.length(t.head_bone))
    for (int step = 1; step <= kLiftSteps; ++step) {
      const double angle = kMaxNeckLift * step / kLiftSteps;
      if (clearance(lift_rho, angle) >= wanted) return {lift_rho, angle * lateral};
    }
  return {legs_rho, Eigen::Vector3d::Zero()};
}

}  // namespace sds
