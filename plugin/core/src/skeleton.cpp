// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/skeleton.h"

#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <iomanip>
#include <set>
#include <sstream>

namespace sds {
namespace {

struct BoneRow {
  std::string name, from, to;
  BoneLabel label;
  bool height_related;
};

std::string other_side(const std::string& name) {
  if (name.rfind("l_", 0) == 0) return "r_" + name.substr(2);
  if (name.rfind("r_", 0) == 0) return "l_" + name.substr(2);
  return name;
}

/// Template with the given mid-plane bones, left-side bones and their mirror images.
SkeletonTemplate make_template(const std::string& name, std::vector<std::string> joints,
                               std::vector<BoneRow> rows, const std::vector<BoneRow>& left,
                               const std::string& head) {
  for (const BoneRow& r : left) rows.push_back(r);
  for (const BoneRow& r : left)
    rows.push_back(BoneRow{other_side(r.name), other_side(r.from), other_side(r.to), r.label,
                           r.height_related});
  SkeletonTemplate t;
  t.name = name;
  t.joint_names = std::move(joints);
  for (const BoneRow& r : rows)
    t.bones.push_back(BoneSpec{r.name, t.joint_index(r.from), t.joint_index(r.to), r.label,
                               r.height_related, -1});
  for (BoneSpec& b : t.bones)
    if (other_side(b.name) != b.name) b.mirror = t.bone_index(other_side(b.name));
  t.head_bone = t.bone_index(head);
  return t;
}

SkeletonTemplate build_biped() {
  using L = BoneLabel;
  const std::vector<BoneRow> rows = {
      {"spine_lower", "pelvis", "spine", L::Body, true},
      {"spine_upper", "spine", "neck", L::Body, true},
      {"neck", "neck", "head", L::Body, true},
      {"head", "head", "head_top", L::Head, true},
  };
  const std::vector<BoneRow> left = {
      {"l_clavicle", "neck", "l_shoulder", L::Shoulder, false},
      {"l_upper_arm", "l_shoulder", "l_elbow", L::Hand, false},
      {"l_forearm", "l_elbow", "l_wrist", L::Hand, false},
      {"l_hand", "l_wrist", "l_hand", L::Hand, false},
      {"l_hip", "pelvis", "l_hip", L::Hip, false},
      {"l_thigh", "l_hip", "l_knee", L::Feet, true},
      {"l_shin", "l_knee", "l_ankle", L::Feet, true},
      {"l_foot", "l_ankle", "l_toe", L::Feet, false},
  };
  return make_template(
      "biped", {"pelvis",  "spine",   "neck",       "head",    "head_top", "l_shoulder", "l_elbow",
                "l_wrist", "l_hand",  "r_shoulder", "r_elbow", "r_wrist",  "r_hand",     "l_hip",
                "l_knee",  "l_ankle", "l_toe",      "r_hip",   "r_knee",   "r_ankle",    "r_toe"},
      rows, left, "head");
}

SkeletonTemplate build_quadruped() {
  using L = BoneLabel;
  const std::vector<BoneRow> rows = {
      {"spine_lower", "pelvis", "spine", L::Body, false},
      {"spine_upper", "spine", "chest", L::Body, false},
      {"neck", "chest", "head", L::Body, true},
      {"head", "head", "snout", L::Head, true},
      {"tail", "pelvis", "tail_tip", L::Tail, false},
  };
  const std::vector<BoneRow> left = {
      {"l_scapula", "chest", "l_shoulder", L::Shoulder, false},
      {"l_upper_arm", "l_shoulder", "l_elbow", L::Hand, false},
      {"l_forearm", "l_elbow", "l_wrist", L::Hand, false},
      {"l_front_foot", "l_wrist", "l_front_paw", L::Hand, false},
      {"l_hip", "pelvis", "l_hip", L::Hip, false},
      {"l_thigh", "l_hip", "l_knee", L::Feet, true},
      {"l_shin", "l_knee", "l_ankle", L::Feet, true},
      {"l_hind_foot", "l_ankle", "l_hind_paw", L::Feet, true},
  };
  return make_template(
      "quadruped",
      {"pelvis",     "spine",       "chest",   "head",        "snout",      "tail_tip",
       "l_shoulder", "l_elbow",     "l_wrist", "l_front_paw", "r_shoulder", "r_elbow",
       "r_wrist",    "r_front_paw", "l_hip",   "l_knee",      "l_ankle",    "l_hind_paw",
       "r_hip",      "r_knee",      "r_ankle", "r_hind_paw"},
      rows, left, "head");
}

std::string format_point(const Eigen::Vector3d& p) {
  std::ostringstream s;
  s << std::setprecision(6) << "(" << p.x() << ", " << p.y() << ", " << p.z() << ")";
  return s.str();
}

}  // namespace

const char* label_name(BoneLabel label) {
  switch (label) {
    case BoneLabel::Head: return "head";
    case BoneLabel::Body: return "body";
    case BoneLabel::Shoulder: return "shoulder";
    case BoneLabel::Hip: return "hip";
    case BoneLabel::Hand: return "hand";
    case BoneLabel::Feet: return "feet";
    case BoneLabel::Tail: return "tail";
  }
  return "?";
}

int SkeletonTemplate::joint_index(const std::string& n) const {
  for (size_t i = 0; i < joint_names.size(); ++i)
    if (joint_names[i] == n) return static_cast<int>(i);
  return -1;
}

int SkeletonTemplate::bone_index(const std::string& n) const {
  for (size_t i = 0; i < bones.size(); ++i)
    if (bones[i].name == n) return static_cast<int>(i);
  return -1;
}

const SkeletonTemplate& biped_template() {
  static const SkeletonTemplate t = build_biped();
  return t;
}

const SkeletonTemplate& quadruped_template() {
  static const SkeletonTemplate t = build_quadruped();
  return t;
}

const SkeletonTemplate* find_template(const std::string& name) {
  if (name == "biped") return &biped_template();
  if (name == "quadruped") return &quadruped_template();
  return nullptr;
}

Skeleton parse_skeleton_json(const std::string& text, const std::string& source) {
  using nlohmann::json;
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {  // syntax errors, and numbers beyond double's range
    throw Error("skeleton file " + source + " is not valid JSON: " + e.what());
  }
  if (!doc.is_object()) throw Error("skeleton file " + source + " must hold a JSON object");
  for (const auto& [key, value] : doc.items())
    if (key != "format" && key != "version" && key != "template" && key != "joints" &&
        key != "comment")
      throw Error("skeleton file " + source + ": unknown key \"" + key +
                  "\" (expected format, version, template, joints, comment)");
  if (doc.value("format", std::string()) != "sdstylize-skeleton")
    throw Error("skeleton file " + source +
                ": \"format\" must be \"sdstylize-skeleton\" (is this a skeleton file?)");
  if (!doc.contains("version") || !doc["version"].is_number_integer() || doc["version"] != 1)
    throw Error("skeleton file " + source + ": \"version\" must be 1");
  if (!doc.contains("template") || !doc["template"].is_string())
    throw Error("skeleton file " + source + ": \"template\" must be \"biped\" or \"quadruped\"");
  const std::string tname = doc["template"].get<std::string>();
  const SkeletonTemplate* layout = find_template(tname);
  if (!layout)
    throw Error("skeleton file " + source + ": unknown template \"" + tname +
                "\" (use \"biped\" or \"quadruped\")");
  if (!doc.contains("joints") || !doc["joints"].is_object())
    throw Error("skeleton file " + source + ": \"joints\" must map joint names to [x, y, z]");

  Skeleton s;
  s.layout = layout;
  s.joints.setZero(layout->joint_count(), 3);
  std::set<std::string> seen;
  for (const auto& [name, value] : doc["joints"].items()) {
    const int j = layout->joint_index(name);
    if (j < 0)
      throw Error("skeleton file " + source + ": unknown joint \"" + name + "\" for the " + tname +
                  " template");
    if (!value.is_array() || value.size() != 3)
      throw Error("skeleton file " + source + ": joint \"" + name +
                  "\" must be an array of three numbers");
    for (int c = 0; c < 3; ++c) {
      if (!value[c].is_number())
        throw Error("skeleton file " + source + ": joint \"" + name +
                    "\" must be an array of three numbers");
      s.joints(j, c) = value[c].get<double>();  // JSON numbers are finite
    }
    seen.insert(name);
  }
  for (const std::string& name : layout->joint_names)
    if (!seen.count(name))
      throw Error("skeleton file " + source + ": joint \"" + name + "\" of the " + tname +
                  " template is missing");
  return s;
}

Skeleton read_skeleton_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw Error("cannot read the skeleton file \"" + path + "\" (missing, or not a file)");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error("cannot read the skeleton file \"" + path + "\" (unreadable)");
  std::stringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw Error("cannot read the skeleton file \"" + path + "\"");
  return parse_skeleton_json(buffer.str(), "\"" + path + "\"");
}

std::string skeleton_to_json(const Skeleton& skeleton) {
  nlohmann::ordered_json doc;
  doc["format"] = "sdstylize-skeleton";
  doc["version"] = 1;
  doc["template"] = skeleton.layout->name;
  nlohmann::ordered_json joints = nlohmann::ordered_json::object();
  for (int j = 0; j < skeleton.layout->joint_count(); ++j)
    joints[skeleton.layout->joint_names[j]] = {skeleton.joints(j, 0), skeleton.joints(j, 1),
                                               skeleton.joints(j, 2)};
  doc["joints"] = joints;
  return doc.dump(2) + "\n";
}

void check_skeleton_fits_mesh(const Skeleton& skeleton, const Vertices& V) {
  const SkeletonTemplate& t = *skeleton.layout;
  const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  const double diagonal = (hi - lo).norm();
  for (int j = 0; j < t.joint_count(); ++j) {
    const Eigen::RowVector3d p = skeleton.joints.row(j);
    const double outside = (p - p.cwiseMax(lo).cwiseMin(hi)).norm();
    if (outside > 0.25 * diagonal)
      throw Error("skeleton joint \"" + t.joint_names[j] + "\" at " + format_point(p.transpose()) +
                  " lies far outside the mesh (bounding box diagonal " + std::to_string(diagonal) +
                  "): the skeleton belongs to another mesh, or uses other units or axes");
  }
  for (int b = 0; b < t.bone_count(); ++b)
    if (!(skeleton.length(b) > 1e-9 * diagonal))
      throw Error("skeleton bone \"" + t.bones[b].name + "\" has zero length: joints \"" +
                  t.joint_names[t.bones[b].from] + "\" and \"" + t.joint_names[t.bones[b].to] +
                  "\" coincide");
}

}  // namespace sds
