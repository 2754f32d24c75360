// SPDX-License-Identifier: GPL-3.0-or-later
// Bone weights by heat equilibrium: Baran and Popovic, "Automatic rigging and animation of 3D
// characters", SIGGRAPH 2007 (the paper's [3]).
#pragma once

#include "sdstylize/bvh.h"
#include "sdstylize/skeleton.h"
#include "sdstylize/sparse_cholesky.h"

#include <vector>

namespace sds {

struct BoneHeatOptions {
  /// c in H_ii = c / d(v_i)^2, with barycentric vertex areas as M. Pinocchio's c = 1 weighs H by
  /// the whole one-ring area (our c = 3); the wider blend of c = 1 measured fewer folds: none on
  /// the sample characters at rho_H >= 2, against 13 on the Armadillo and 12 on a long-necked
  /// quadruped with c = 3.
  double heat = 1.0;
  /// Every weight is lowered by this (and clamped at 0), then renormalised: far bones cannot
  /// drag a vertex, and no weight jumps where it reaches 0.
  double min_weight = 0.01;
};

struct BoneHeat {
  WeightMatrix weights;         // n x bones, non-negative, rows sum to 1
  int hidden_vertices = 0;      // vertices that see no bone (their weights diffuse in)
  int fallback_components = 0;  // components that see no bone at all: nearest bone used
  /// Vertices of those components and unreferenced vertices: parts outside the body (eyes,
  /// accessories) that should follow their bone rather than be reshaped.
  std::vector<char> detached;
  /// Solved on a midpoint subdivision (surface_bone_heat_weights): its levels (0: on the mesh
  /// itself), and the bone with the largest weight at each of its vertices (the mesh's first).
  int subdivision_levels = 0;
  Eigen::VectorXi fine_dominant;
};

/// Which bones each vertex sees (the first half of bone_heat_weights, and most of its time).
struct BoneVisibility {
  int bone_count = 0;
  /// Per vertex, as bitmasks of bones (ties share): the nearest visible bones after the cone
  /// preference and head rule, and the nearest bones regardless of visibility; with distances.
  std::vector<unsigned> visible, nearest;
  std::vector<double> visible_distance, nearest_distance;
  int fallback_components = 0;  // components in which no vertex sees a bone
  std::vector<char> detached;   // their vertices and unreferenced ones (as BoneHeat::detached)
};

BoneVisibility bone_visibility(const Vertices& V, const Faces& F, const Skeleton& skeleton,
                               const TriangleBVH& bvh);

/// The heat solve of bone_heat_weights on the mesh's vertex_star pattern. `solver` may have
/// been analysed on `star` beforehand (the stylizer does it while the visibility runs, and
/// factors its own one-ring matrices with the same analysis afterwards).
BoneHeat bone_heat_weights(const Vertices& V, const Faces& F, const SparseMatrix& star,
                           const BoneVisibility& visibility, SparseCholesky& solver,
                           const BoneHeatOptions& options = {});

/// Solves (C + M H) w_j = M H p_j for every bone j with one factorization: C the cotangent
/// stiffness, M the vertex areas (this form does not depend on the mesh's scale), H_ii = c/d^2
/// with d the distance from v_i to the nearest bone it sees (the segment to the bone crosses
/// no triangle), and p_ij = 1 when bone j is that bone (ties share). Unreferenced vertices and
/// components that see no bone take their nearest bone, visible or not.
BoneHeat bone_heat_weights(const Vertices& V, const Faces& F, const Skeleton& skeleton,
                           const TriangleBVH& bvh, const BoneHeatOptions& options = {});

/// Meshes with fewer vertices get their weights from a midpoint subdivision with at least this
/// many (at most kWeightSubdivisionLevels levels): the heat solve and the nearest visible bone
/// are sampled at the vertices, so a 150-vertex character's weights otherwise differ from its
/// 8,000-vertex original's by up to 0.67 (L1, per vertex), and its SD shape by 3% of the height.
constexpr int kWeightVertices = 2500;
constexpr int kWeightSubdivisionLevels = 4;

/// bone_heat_weights of (V, F) solved on its midpoint subdivision (midpoint_subdivision) until
/// it has kWeightVertices vertices, the rows of V's own vertices kept: weights of the surface
/// rather than of its sampling. Unsubdivided when V has that many already.
BoneHeat surface_bone_heat_weights(const Vertices& V, const Faces& F, const Skeleton& skeleton,
                                   const BoneHeatOptions& options = {});

/// Nearest point of segment a-b to v, as its parameter t in [0, 1].
inline double segment_parameter(const Eigen::Vector3d& v, const Eigen::Vector3d& a,
                                const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double dd = d.squaredNorm();
  if (!(dd > 0)) return 0.0;
  const double t = (v - a).dot(d) / dd;
  return t < 0 ? 0.0 : (t > 1 ? 1.0 : t);
}

}  // namespace sds
