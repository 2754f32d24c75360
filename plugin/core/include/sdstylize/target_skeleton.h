// SPDX-License-Identifier: GPL-3.0-or-later
// The target skeleton S' of Sec. 3.2: bone lengths from the SD proportions of Eq. 1.
#pragma once

#include "sdstylize/skeleton.h"

namespace sds {

/// The user's SD proportions (Sec. 3). Ranges: head in [1.5, 5], or 0 for the SD head of
/// sd_head_proportion; body_to_feet in [0.3, 5] or 0 to keep the input's own ratio; body_width in
/// [0.2, 1] (the paper says [0.3, 1] but its own Fig. 8 uses 0.2). Defaults are our pick: with
/// the body width measured on the mesh (target_skeleton), 0.8 makes the body a little narrower
/// than the head, chubby for its shortened length (0.55, the paper's pairing for 2.5 by shoulder
/// bones, keeps the input's slimness).
struct Proportions {
  double head = 0.0;          // rho_H: character height / head length (0: sd_head_proportion)
  double body_to_feet = 0.0;  // rho_BF: body length / feet (leg) length
  double body_width = 0.8;    // delta_WB: body (torso) width / head length
};

/// Throws Error naming the parameter (by its filter keyword) and its range.
void check_proportions(const Proportions& p);

/// The SD head of head_proportion 0, for every character: the classic kSdHeadProportion where
/// that makes the head at least kSdHeadGrowth times bigger relative to the height, otherwise the
/// input's own proportion divided by kSdHeadGrowth, never below kSdHeadFloor. A fixed 2.5 would
/// leave the head of a long-snouted animal as it is (the snout makes its head bone long: the
/// CGAL elephant's skeleton is 2.6 heads tall, a pig's 2.3) or shrink a big-headed cartoon's.
constexpr double kSdHeadProportion = 2.5;
constexpr double kSdHeadGrowth = 2.0;
constexpr double kSdHeadFloor = 1.2;
double sd_head_proportion(double input_head_proportion);

/// The lengths Eq. 1 relates. Left/right pairs use their mean length (Sec. 3.1 symmetrization)
/// and a height-related pair counts once, as one leg of the height chain.
struct SkeletonProportions {
  double head_length = 0;  // L(b_H)
  double body_sum = 0;     // sum over height-related body bones
  double feet_sum = 0;     // sum over height-related feet bones
  double body_width = 0;   // the body width (see target_skeleton)

  double head() const { return (head_length + body_sum + feet_sum) / head_length; }
  double body_to_feet() const { return body_sum / feet_sum; }
  double body_width_ratio() const { return body_width / head_length; }
};

/// Eq. 1's lengths of skeleton s, for a character whose body is `body_width` wide.
SkeletonProportions skeleton_proportions(const Skeleton& s, double body_width);

struct TargetSkeleton {
  Skeleton skeleton;             // joints J' (root in place, bones keep their directions)
  Eigen::VectorXd length_scale;  // k_j = L(b'_j) / L(b_j)
  Eigen::VectorXd width_scale;   // R_j: body width scale for every bone but the head (1)
  SkeletonProportions proportions;
  double head_proportion = 0;  // the rho_H solved for: the requested one, or the SD head's
  /// Q_j: the turn of bone j's part about its start (a quadruped's lifted neck and head);
  /// empty, none turns.
  std::vector<Eigen::Matrix3d> rotation;
};

/// Solves Eq. 1 for the target bone lengths. The head bone keeps its length; each label group
/// is scaled uniformly to its target sum: body (and tail) to sum_B, feet and hand to sum_F
/// (stubby limbs); left and right get their mean length. Joints are rebuilt from the root
/// outward, so children translate with their parents.
///
/// Eq. 1's third line relates the body width to the head length. The paper takes the width as
/// the shoulder bones' length, which says little about how wide a body looks: a quadruped's
/// legs stand under a body twice as wide (the camel: 0.86 head lengths by bones, 2.74 on the
/// mesh), and a clavicle placed 3% off moves it by a third. `body_width` is the torso's width
/// measured on the mesh (measure_proportions); R = delta_WB L_H / body_width scales every bone
/// but the head across, and the shoulder and hip bones along.
///
/// A bone's part may become at most kMaxWidthToLength times wider, relative to its input, than
/// it becomes long: R_j <= kMaxWidthToLength k_j. Where a bent limb or spine shrinks along far
/// more than across (k = 0.1, R = 0.5 at rho_H 1.5), its inner side has too little length left
/// for its width and folds over itself (the elephant's knees and elbows at its SD head, the
/// camel's at rho_H 1.5: 597 folded faces, 67 with the cap).
///
/// A limb (hand and feet bones) becomes hardly thinner for its length than the input's:
/// R_j >= min(1, kStubbyLimb k_j), stubby limbs. A quadruped's body is narrowed to delta_WB
/// head lengths (a rhino's R is 0.32) while its legs keep most of their length to hold the head
/// off the ground (k 0.6 to 0.8): with R alone its legs became sticks under a big head.
///
/// `sd_head`, when positive, is the rho_H that head 0 stands for (grounded_sd_head);
/// otherwise head 0 stands for sd_head_proportion. `neck_lift` (axis times angle, zero for
/// none) turns the bone that ends at the head's start, and every bone beyond it, about that
/// bone's start: a quadruped's neck raised with its head.
TargetSkeleton target_skeleton(const Skeleton& s, const Proportions& p, double body_width,
                               double sd_head = 0.0,
                               const Eigen::Vector3d& neck_lift = Eigen::Vector3d::Zero());
constexpr double kMaxWidthToLength = 2.0;
/// 1 (the input's own thickness for the length) pinched a biped's shoulder, between the narrow
/// clavicle and the arm, into a fold (anubis_warrior); 0.8 did not, and keeps legs stubby.
constexpr double kStubbyLimb = 0.8;

/// The paper's body width: the summed length of the shoulder bones. Also a floor for the
/// measured width, for meshes whose torso binds few vertices.
double shoulder_width(const Skeleton& s);

/// The SD head of head_proportion 0 for a quadruped, whose head hangs in front of its legs
/// rather than sitting on top of them. At the plain SD head a pig's, a rhino's or a fox's
/// shrunken legs sink the head into the ground; the head's lowest vertex must stay above the
/// ground (the lowest paw) by kQuadrupedHeadClearance of the head's height (0.2 let a boar's
/// head span the whole height once the skull kept its size), or by half the input's clearance
/// if that is less.
///
/// Two ways to hold it up. Longer legs: the lowest rho_H from sd_head_proportion up to the
/// input's own (65 steps) that clears it, the head moving with its joint; target_skeleton then
/// lengthens the height chain (legs and neck) only, and the trunk shrinks as the plain SD head
/// asks, so the head still grows against the body. Or a lifted neck on short legs: the legs of
/// the plain SD head, or kMinLiftedLegs of their length if those are shorter, and the smallest
/// of 8 angles up to kMaxNeckLift by which the neck and head, turned up about the neck's
/// start, clear the ground. The lift is taken where its legs are the shorter: the rhino's keep
/// 0.37 of their length under a neck lifted by 39 degrees, against 0.73 with the neck as it is;
/// the war elephant's 0.3 (45 degrees) against 0.63. Below 0.3 legs vanish under a long body.
/// No lift where the neck bone is longer than the head bone (the boar's: its head bone is the
/// snout, the skull lies in the neck, and the lift tilted its forequarters into a wedge).
/// `head_vertices` are those bound mostly to the head bone; `up` points up.
constexpr double kQuadrupedHeadClearance = 0.3;
constexpr double kMaxNeckLift = 0.7853981633974483;  // 45 degrees
constexpr double kMinLiftedLegs = 0.3;
struct GroundedHead {
  double proportion = 0;                                // rho_H (0: sd_head_proportion)
  Eigen::Vector3d neck_lift = Eigen::Vector3d::Zero();  // axis times angle, for target_skeleton
};
GroundedHead grounded_sd_head(const Skeleton& s, const Proportions& p, double body_width,
                              const Vertices& V, const std::vector<int>& head_vertices,
                              const Eigen::Vector3d& up);

}  // namespace sds
