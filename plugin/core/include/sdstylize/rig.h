// SPDX-License-Identifier: GPL-3.0-or-later
// A skeleton bound to a mesh: bone weights, each vertex's coordinates relative to its bones,
// and the primitives the energy terms fit (head sphere, limb capsules).
#pragma once

#include "sdstylize/bone_heat.h"

#include <vector>

namespace sds {

struct Rig {
  Skeleton skeleton;
  /// w_j(v): n x bones, non-negative, rows sum to one.
  WeightMatrix weights;
  /// For every stored weight (same order as weights' values): t_j(v), the parameter of
  /// proj_j(v) on bone j, and v - proj_j(v).
  std::vector<double> bone_t;
  std::vector<Eigen::Vector3d> bone_offset;

  /// Eq. 6-7: the head sphere fitted to the vertices mostly bound to the head bone.
  Eigen::Vector3d head_center = Eigen::Vector3d::Zero();
  double head_radius = 0.0;
  /// Eq. 8: capsule radius r_j of every hand/feet bone (0 for other bones, or when no vertex
  /// is mostly bound to the bone).
  Eigen::VectorXd limb_radius;
  /// Bones whose child joint starts no other bone (hand and toe tips).
  std::vector<char> free_end;

  /// Vertices the head sphere term (w_H > 0) and the limb capsule term (weight on a hand or
  /// feet bone) apply to.
  std::vector<char> head_vertices, limb_vertices;
  /// The bone with the largest weight, per vertex.
  Eigen::VectorXi dominant_bone;
};

/// Weight from which a vertex counts as "mostly bound" to a bone, for fitting radii: lower
/// weights inflate them (the paper's formula over every weighted vertex makes limbs 16% fatter).
constexpr double kBoundWeight = 0.5;

/// Binds `skeleton` to the mesh with the given weights. head_radius > 0 replaces the fitted
/// radius (Sec. 3.3.2: the user may give it).
Rig bind_rig(const Vertices& V, const Skeleton& skeleton, WeightMatrix weights, double head_radius);

}  // namespace sds
