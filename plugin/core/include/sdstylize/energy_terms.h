// SPDX-License-Identifier: GPL-3.0-or-later
// Per-vertex target positions of the energy terms of Sec. 3.3 (Eq. 3, 6, 8, 11, 12). Every term
// is |v'_i - target_i|^2, so these targets and the term masks define the whole least-squares
// problem apart from the smoothing term.
#pragma once

#include "sdstylize/rig.h"
#include "sdstylize/target_skeleton.h"

#include <vector>

namespace sds {

/// Weight from which a marked vertex counts for a bone. The paper counts any weight > 0, but
/// heat weights are positive far away; a camel's hump sits between two spine bones at about
/// 0.4 each, so "mostly bound" (0.5) would miss it.
constexpr double kMarkWeight = 0.25;

/// How the signature marks (vertices of the selected faces) sit on each bone (Fig. 6, 7).
/// A marked vertex counts for a bone when its weight there is at least kMarkWeight.
struct MarkedBones {
  std::vector<char> touched;       // some marked vertex counts for bone j
  Eigen::VectorXd t_begin, t_end;  // marked interval [a^_j, b^_j] as bone parameters
  Eigen::VectorXd d_min, d_max;    // range of the marked vertices' distances to bone j
};

MarkedBones marked_bones(const Rig& rig, const std::vector<char>& marked);

/// The target skeleton with the signature stretch applied, in the form the terms use.
///
/// Eq. 11, our reading: the marked interval [a^_j, b^_j] of bone j is lengthened by (1 + S) on
/// top of the bone's own scale k_j and the rest of the bone keeps k_j, so the marked part ends
/// longer, relative to the rest of its bone, monotonically in S, whether the bone grows or
/// shrinks (read literally, Eq. 11 shrinks a marked part more when its bone shrinks). The
/// bone grows by k_j S (b^ - a^) and its children translate with it. S = 0, or no marks: this
/// is exactly the Eq. 1 target skeleton.
struct PosedBones {
  Skeleton skeleton;                      // joints a''_j, b''_j
  std::vector<Eigen::Vector3d> axis;      // b_j - a_j of the input skeleton
  Eigen::VectorXd length_scale;           // k_j
  Eigen::VectorXd width_scale;            // R_j
  std::vector<Eigen::Matrix3d> rotation;  // Q_j (identity for every bone that does not turn)
  Eigen::VectorXd t_begin, t_end;         // marked interval per bone (empty interval: none)
  double stretch = 0.0;                   // S

  /// Eq. 3-4 and 11: target offset of parameter t along bone j, as a multiple of b_j - a_j
  /// (linear past the ends, for the part of a vertex beyond them).
  double along(int bone, double t) const;
};

PosedBones pose_bones(const Rig& rig, const TargetSkeleton& target, const MarkedBones& marks,
                      double stretch);

/// Eq. 3: v* = sum_j w_j [a''_j + along_j(t) (b_j - a_j) + R_j (v - proj_j(v))], for all vertices.
Vertices body_proportion_targets(const Rig& rig, const PosedBones& pose);

/// Eq. 6: the head-bound part of each vertex goes to the head sphere (centre moved with the
/// head bone, radius r), the rest as in Eq. 3. Rows of vertices outside
/// rig.head_vertices are left zero.
Vertices head_sphere_targets(const Vertices& V, const Rig& rig, const PosedBones& pose);

/// Eq. 8: hand and feet bones push their part of a vertex to the capsule of radius R_j r_j
/// around the target bone. Rows outside rig.limb_vertices are left zero.
Vertices limb_capsule_targets(const Rig& rig, const PosedBones& pose);

/// Eq. 12: marked vertices move away from the bones the marks touch by (S_E d_j(v) + 1), with
/// d_j(v) in [0, 1] the vertex's distance to bone j normalised over the marks (Fig. 7). Rows of
/// unmarked vertices are left zero.
Vertices signature_targets(const Rig& rig, const PosedBones& pose, const MarkedBones& marks,
                           const std::vector<char>& marked, double enlarge);

}  // namespace sds
