// SPDX-License-Identifier: GPL-3.0-or-later
// Skeleton templates with the paper's semantic bone labels (Sec. 3.1, Fig. 2), embedded
// skeletons, and the JSON skeleton file.
#pragma once

#include "sdstylize/types.h"

#include <string>
#include <vector>

namespace sds {

/// Semantic label of a bone. Head, Body, Shoulder, Hand and Feet are the paper's; Hip (the
/// pelvis-to-hip-joint bones) and Tail are ours: they are not named by Eq. 1.
enum class BoneLabel { Head, Body, Shoulder, Hip, Hand, Feet, Tail };

const char* label_name(BoneLabel label);

struct BoneSpec {
  std::string name;
  int from = -1;  // parent joint a_j
  int to = -1;    // child joint b_j
  BoneLabel label = BoneLabel::Body;
  /// Part of the chain from the ground to the crown that Eq. 1 calls the height (red in Fig. 2).
  bool height_related = false;
  /// The left/right counterpart, -1 for bones on the mid-plane.
  int mirror = -1;
};

/// A skeleton's topology and semantics. Bones are ordered parents first, so joints can be
/// rebuilt from the root outward.
struct SkeletonTemplate {
  std::string name;
  std::vector<std::string> joint_names;  // joint 0 is the root
  std::vector<BoneSpec> bones;
  int head_bone = -1;

  int joint_index(const std::string& name) const;  // -1 when unknown
  int bone_index(const std::string& name) const;   // -1 when unknown
  int joint_count() const { return static_cast<int>(joint_names.size()); }
  int bone_count() const { return static_cast<int>(bones.size()); }
};

/// Human skeleton: head bone from the chin level to the crown, so that its length is the head
/// length an artist measures; a neck bone (body group) below it.
const SkeletonTemplate& biped_template();
/// Four-legged animal: head bone from the skull base to the tip of the snout.
const SkeletonTemplate& quadruped_template();
/// The template called `name` ("biped" or "quadruped"), or nullptr.
const SkeletonTemplate* find_template(const std::string& name);

/// A template embedded in a mesh: one position per template joint.
struct Skeleton {
  const SkeletonTemplate* layout = nullptr;
  Vertices joints;

  Eigen::Vector3d a(int bone) const { return joints.row(layout->bones[bone].from); }
  Eigen::Vector3d b(int bone) const { return joints.row(layout->bones[bone].to); }
  double length(int bone) const { return (b(bone) - a(bone)).norm(); }
};

/// Parses the JSON skeleton file:
///   {"format": "sdstylize-skeleton", "version": 1, "template": "biped",
///    "joints": {"pelvis": [x, y, z], ...}}
/// Every joint of the template must be given, once, with three finite numbers. Throws Error
/// naming the first problem; `source` names the file in messages.
Skeleton parse_skeleton_json(const std::string& text, const std::string& source);
Skeleton read_skeleton_file(const std::string& path);
std::string skeleton_to_json(const Skeleton& skeleton);

/// Throws Error when a bone has zero length or a joint lies far outside the mesh (more than a
/// quarter of the bounding-box diagonal beyond the box): a skeleton for another mesh, or in
/// other units.
void check_skeleton_fits_mesh(const Skeleton& skeleton, const Vertices& V);

}  // namespace sds
