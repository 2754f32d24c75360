// SPDX-License-Identifier: GPL-3.0-or-later
// Analytic test meshes with known geometry, and a small skeleton template for unit tests.
#pragma once

#include "sdstylize/skeleton.h"
#include "sdstylize/stylizer.h"
#include "sdstylize/types.h"

#include <array>
#include <cmath>
#include <map>
#include <utility>
#include <vector>

namespace sds::test {

struct Mesh {
  Vertices V;
  Faces F;
};

/// Icosphere of the given radius around `center`, `levels` times 4-split and projected.
inline Mesh icosphere(int levels, double radius = 1.0,
                      const Eigen::Vector3d& center = Eigen::Vector3d::Zero()) {
  const double g = (1.0 + std::sqrt(5.0)) / 2.0;
  std::vector<Eigen::Vector3d> v = {{-1, g, 0}, {1, g, 0}, {-1, -g, 0}, {1, -g, 0},
                                    {0, -1, g}, {0, 1, g}, {0, -1, -g}, {0, 1, -g},
                                    {g, 0, -1}, {g, 0, 1}, {-g, 0, -1}, {-g, 0, 1}};
  std::vector<std::array<int, 3>> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                       {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                       {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                       {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  for (auto& p : v) p.normalize();
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<int, int>, int> mid;
    auto midpoint = [&](int a, int b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back((v[a] + v[b]).normalized());
      return mid[key] = static_cast<int>(v.size()) - 1;
    };
    std::vector<std::array<int, 3>> next;
    for (const auto& t : f) {
      const int a = midpoint(t[0], t[1]), b = midpoint(t[1], t[2]), c = midpoint(t[2], t[0]);
      next.push_back({t[0], a, c});
      next.push_back({t[1], b, a});
      next.push_back({t[2], c, b});
      next.push_back({a, b, c});
    }
    f = std::move(next);
  }
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) m.V.row(i) = center + radius * v[i];
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(i) << f[i][0], f[i][1], f[i][2];
  return m;
}

/// Closed capsule: a cylinder of `radius` from z = 0 to z = length with hemispherical caps,
/// `around` vertices per ring, outward-oriented.
inline Mesh capsule(double radius, double length, int around = 32, int rings = 40,
                    int cap_rings = 8) {
  std::vector<Eigen::Vector3d> v;
  std::vector<std::array<int, 3>> f;
  std::vector<std::pair<double, double>> profile;  // (z, ring radius), bottom to top
  for (int k = cap_rings - 1; k >= 1; --k) {
    const double a = 0.5 * M_PI * k / cap_rings;
    profile.emplace_back(-radius * std::sin(a), radius * std::cos(a));
  }
  for (int k = 0; k <= rings; ++k) profile.emplace_back(length * k / rings, radius);
  for (int k = 1; k < cap_rings; ++k) {
    const double a = 0.5 * M_PI * k / cap_rings;
    profile.emplace_back(length + radius * std::sin(a), radius * std::cos(a));
  }
  v.emplace_back(0, 0, -radius);
  for (const auto& [z, r] : profile)
    for (int s = 0; s < around; ++s) {
      const double a = 2 * M_PI * s / around;
      v.emplace_back(r * std::cos(a), r * std::sin(a), z);
    }
  v.emplace_back(0, 0, length + radius);
  const int ring_count = static_cast<int>(profile.size());
  auto at = [&](int ring, int s) { return 1 + ring * around + (s % around); };
  for (int s = 0; s < around; ++s) f.push_back({0, at(0, s + 1), at(0, s)});
  for (int ring = 0; ring + 1 < ring_count; ++ring)
    for (int s = 0; s < around; ++s) {
      f.push_back({at(ring, s), at(ring, s + 1), at(ring + 1, s + 1)});
      f.push_back({at(ring, s), at(ring + 1, s + 1), at(ring + 1, s)});
    }
  const int top = static_cast<int>(v.size()) - 1;
  for (int s = 0; s < around; ++s)
    f.push_back({top, at(ring_count - 1, s), at(ring_count - 1, s + 1)});
  Mesh m;
  m.V.resize(static_cast<Eigen::Index>(v.size()), 3);
  for (size_t i = 0; i < v.size(); ++i) m.V.row(i) = v[i];
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (size_t i = 0; i < f.size(); ++i) m.F.row(i) << f[i][0], f[i][1], f[i][2];
  return m;
}

/// Concatenates meshes (several components).
inline Mesh merge(const Mesh& a, const Mesh& b) {
  Mesh m;
  m.V.resize(a.V.rows() + b.V.rows(), 3);
  m.V << a.V, b.V;
  m.F.resize(a.F.rows() + b.F.rows(), 3);
  m.F << a.F, (b.F.array() + static_cast<int>(a.V.rows())).matrix();
  return m;
}

inline Mesh translated(Mesh m, const Eigen::Vector3d& t) {
  m.V.rowwise() += t.transpose();
  return m;
}

/// A chain of bones along +z, for unit tests that need no semantics: joints j0..jk.
inline SkeletonTemplate chain_template(int bones) {
  SkeletonTemplate t;
  t.name = "chain";
  for (int j = 0; j <= bones; ++j) t.joint_names.push_back("j" + std::to_string(j));
  for (int b = 0; b < bones; ++b)
    t.bones.push_back(BoneSpec{"b" + std::to_string(b), b, b + 1, BoneLabel::Hand, false, -1});
  t.head_bone = 0;
  return t;
}

/// Biped joints of a big-headed unit-height character (y up, left is +x; input rho_H about
/// 3.8), for tests of the skeleton arithmetic and the solve.
inline Skeleton biped_skeleton() {
  const SkeletonTemplate& t = biped_template();
  const std::map<std::string, Eigen::Vector3d> p = {
      {"pelvis", {0, 0.50, 0}},         {"spine", {0, 0.62, 0}},
      {"neck", {0, 0.70, 0}},           {"head", {0, 0.74, 0}},
      {"head_top", {0, 0.98, 0}},       {"l_shoulder", {0.06, 0.69, 0}},
      {"l_elbow", {0.07, 0.56, 0}},     {"l_wrist", {0.08, 0.44, 0}},
      {"l_hand", {0.085, 0.36, 0}},     {"r_shoulder", {-0.06, 0.69, 0}},
      {"r_elbow", {-0.07, 0.56, 0}},    {"r_wrist", {-0.08, 0.44, 0}},
      {"r_hand", {-0.085, 0.36, 0}},    {"l_hip", {0.04, 0.48, 0}},
      {"l_knee", {0.045, 0.26, 0.01}},  {"l_ankle", {0.045, 0.04, -0.01}},
      {"l_toe", {0.045, 0.01, 0.04}},   {"r_hip", {-0.04, 0.48, 0}},
      {"r_knee", {-0.045, 0.26, 0.01}}, {"r_ankle", {-0.045, 0.04, -0.01}},
      {"r_toe", {-0.045, 0.01, 0.04}}};
  Skeleton s;
  s.layout = &t;
  s.joints.resize(t.joint_count(), 3);
  for (int j = 0; j < t.joint_count(); ++j) s.joints.row(j) = p.at(t.joint_names[j]);
  return s;
}

/// A slim ellipsoid body around biped_skeleton(), narrower than its head is long (so its own
/// proportions are within the parameter ranges).
inline StylizeSetup ellipsoid_setup(int levels) {
  Mesh m = icosphere(levels);
  m.V.col(0) *= 0.11;
  m.V.col(1) = (m.V.col(1) * 0.55).array() + 0.5;
  m.V.col(2) *= 0.07;
  StylizeSetup s;
  s.V = m.V;
  s.F = m.F;
  s.skeleton = biped_skeleton();
  return s;
}

}  // namespace sds::test
