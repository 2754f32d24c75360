// SPDX-License-Identifier: GPL-3.0-or-later
// Axes, the character's mirror plane, and mirror-symmetric joints.
#include "sdstylize/embedding.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <vector>

namespace sds {
namespace {

/// True when p is within about a cell of the surface: the grid cells around it are not all
/// inside nor all outside.
bool near_surface(const DistanceField& field, const Eigen::Vector3d& p) {
  const Eigen::Vector3d x = (p - field.origin) / field.spacing;
  const Eigen::Vector3i c = x.array().floor().cast<int>();
  bool in = false, out = false;
  for (int dk = -1; dk <= 2; ++dk)
    for (int dj = -1; dj <= 2; ++dj)
      for (int di = -1; di <= 2; ++di) {
        const Eigen::Vector3i q = c + Eigen::Vector3i(di, dj, dk);
        if ((q.array() < 0).any() || (q.array() >= field.size.array()).any()) {
          out = true;
          continue;
        }
        (field.nearest[field.index(q.x(), q.y(), q.z())] >= 0 ? in : out) = true;
        if (in && out) return true;
      }
  return false;
}

Eigen::Vector3d reflect(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double offset) {
  return p - 2.0 * (n.dot(p) - offset) * n;
}

}  // namespace

Eigen::Vector3d parse_axis(const std::string& name) {
  std::string s;
  for (char c : name)
    if (!std::isspace(static_cast<unsigned char>(c)))
      s += static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  double sign = 1.0;
  if (!s.empty() && (s[0] == '+' || s[0] == '-')) {
    sign = s[0] == '-' ? -1.0 : 1.0;
    s = s.substr(1);
  }
  if (s.size() != 1 || s[0] < 'X' || s[0] > 'Z')
    throw Error("\"" + name + "\" is not an axis: use one of +X, -X, +Y, -Y, +Z, -Z");
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  axis[s[0] - 'X'] = sign;
  return axis;
}

std::string axis_name(const Eigen::Vector3d& direction) {
  int a = 0;
  direction.cwiseAbs().maxCoeff(&a);
  return std::string(direction[a] < 0 ? "-" : "+") + static_cast<char>('X' + a);
}

MirrorPlane best_mirror_plane(const DistanceField& field, const Vertices& V) {
  const double h = field.spacing;
  // A sample of the surface's vertices is enough to score a plane.
  std::vector<Eigen::Vector3d> surface;
  const Eigen::Index step = std::max<Eigen::Index>(1, V.rows() / 3000);
  for (Eigen::Index i = 0; i < V.rows(); i += step)
    if (near_surface(field, V.row(i).transpose())) surface.push_back(V.row(i).transpose());
  auto score = [&](const Eigen::Vector3d& n, double offset) {
    int hits = 0;
    for (const Eigen::Vector3d& p : surface) hits += near_surface(field, reflect(p, n, offset));
    return surface.empty() ? 0.0 : static_cast<double>(hits) / surface.size();
  };
  const Eigen::Vector3d mean = V.colwise().mean().transpose();
  const double extent = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  MirrorPlane best;
  best.score = -1;
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d n = Eigen::Vector3d::Unit(a);
    // Coarse-to-fine search of the offset around the mean vertex.
    double offset = mean[a], value = score(n, offset);
    for (double radius = 0.05 * extent; radius >= 0.25 * h; radius *= 0.5)
      for (double trial : {offset - radius, offset + radius}) {
        const double v = score(n, trial);
        if (v > value) value = v, offset = trial;
      }
    if (value > best.score) best = {n, offset, value};
  }
  return best;
}

Skeleton symmetrized(const Skeleton& skeleton, const MirrorPlane& plane,
                     const std::map<std::string, Eigen::Vector3d>& keep) {
  Skeleton out = skeleton;
  const SkeletonTemplate& t = *skeleton.layout;
  const Eigen::Vector3d n = plane.normal.normalized();
  for (int j = 0; j < t.joint_count(); ++j) {
    const std::string& name = t.joint_names[j];
    if (keep.count(name)) continue;
    const Eigen::Vector3d p = skeleton.joints.row(j).transpose();
    std::string other = name;
    if (name.rfind("l_", 0) == 0) other = "r_" + name.substr(2);
    if (name.rfind("r_", 0) == 0) other = "l_" + name.substr(2);
    const int k = t.joint_index(other);
    if (k == j || k < 0) {
      out.joints.row(j) = (p - (n.dot(p) - plane.offset) * n).transpose();
    } else if (!keep.count(other)) {
      const Eigen::Vector3d q = skeleton.joints.row(k).transpose();
      out.joints.row(j) = (0.5 * (p + reflect(q, n, plane.offset))).transpose();
    }
  }
  return out;
}

}  // namespace sds
