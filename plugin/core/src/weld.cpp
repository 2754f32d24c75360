// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/weld.h"

#include "sdstylize/mesh_diagnosis.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <utility>

namespace sds {
std::vector<char> WeldedMesh::any_copy(const std::vector<char>& flags) const {
  std::vector<char> out(V.rows(), 0);
  for (size_t i = 0; i < flags.size(); ++i) out[welded_of[i]] |= flags[i] ? 1 : 0;
  return out;
}

Eigen::VectorXd WeldedMesh::least_copy(const Eigen::VectorXd& values) const {
  Eigen::VectorXd out =
      Eigen::VectorXd::Constant(V.rows(), std::numeric_limits<double>::infinity());
  for (Eigen::Index i = 0; i < values.size(); ++i)
    out[welded_of[i]] = std::min(out[welded_of[i]], values[i]);
  return out;
}

WeldedMesh weld_vertices(const Vertices& V, const Faces& F, double tolerance) {
  const double diagonal = check_mesh_input(V, F);
  const int n = static_cast<int>(V.rows());
  if (!(tolerance > 0.0)) throw Error("internal: the weld tolerance must be positive");
  const double radius = tolerance * diagonal;
  // Buckets much larger than the radius: a vertex's neighbours within it lie in its own bucket,
  // or, when it is within the radius of a bucket's side, also in the bucket across.
  const double bucket = 1024.0 * radius;
  const Eigen::RowVector3d low = V.colwise().minCoeff();
  constexpr int kBits = 21;  // the diagonal spans at most 1/(1024 tolerance) < 2^21 buckets
  auto cell = [&](const Eigen::RowVector3d& p, int axis) {
    return static_cast<int64_t>(std::floor((p[axis] - low[axis]) / bucket));
  };
  auto key = [](const std::array<int64_t, 3>& c) {
    return (static_cast<uint64_t>(c[0]) << (2 * kBits)) | (static_cast<uint64_t>(c[1]) << kBits) |
           static_cast<uint64_t>(c[2]);
  };
  std::vector<std::pair<uint64_t, int>> sorted(n);
  for (int i = 0; i < n; ++i)
    sorted[i] = {key({cell(V.row(i), 0), cell(V.row(i), 1), cell(V.row(i), 2)}), i};
  std::sort(sorted.begin(), sorted.end());

  std::vector<int> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  const double radius2 = radius * radius;
  for (int i = 0; i < n; ++i) {
    const Eigen::RowVector3d p = V.row(i);
    // The buckets the ball around p reaches: per axis its own, and the one across a near side.
    std::array<std::array<int64_t, 2>, 3> range;
    for (int a = 0; a < 3; ++a) {
      const int64_t c = cell(p, a);
      const double offset = p[a] - low[a] - static_cast<double>(c) * bucket;
      range[a] = {offset < radius && c > 0 ? c - 1 : c, offset > bucket - radius ? c + 1 : c};
    }
    for (int64_t x = range[0][0]; x <= range[0][1]; ++x)
      for (int64_t y = range[1][0]; y <= range[1][1]; ++y)
        for (int64_t z = range[2][0]; z <= range[2][1]; ++z) {
          const uint64_t k = key({x, y, z});
          auto it = std::lower_bound(sorted.begin(), sorted.end(), std::pair<uint64_t, int>{k, 0});
          for (; it != sorted.end() && it->first == k; ++it) {
            const int j = it->second;
            if (j >= i || (V.row(j) - p).squaredNorm() > radius2) continue;
            const int ri = find_root(parent, i), rj = find_root(parent, j);
            if (ri != rj) parent[std::max(ri, rj)] = std::min(ri, rj);
          }
        }
  }

  WeldedMesh w;
  w.welded_of.resize(n);
  std::vector<int> row_of_root(n, -1);
  std::vector<int> first;
  for (int i = 0; i < n; ++i) {
    const int r = find_root(parent, i);
    if (row_of_root[r] < 0) {
      row_of_root[r] = static_cast<int>(first.size());
      first.push_back(r);
    }
    w.welded_of[i] = row_of_root[r];
  }
  w.merged_vertices = n - static_cast<int>(first.size());
  w.V = V(first, Eigen::all);

  // Faces a merge made degenerate go; of the faces on one triangle (a doubled face, the two
  // sides of a card) the first stays.
  std::vector<std::pair<std::array<int, 3>, int>> triangles;
  triangles.reserve(F.rows());
  for (int f = 0; f < static_cast<int>(F.rows()); ++f) {
    std::array<int, 3> t = {w.welded_of[F(f, 0)], w.welded_of[F(f, 1)], w.welded_of[F(f, 2)]};
    std::sort(t.begin(), t.end());
    if (t[0] != t[1] && t[1] != t[2]) triangles.emplace_back(t, f);
  }
  std::sort(triangles.begin(), triangles.end());
  std::vector<int> kept;
  for (size_t s = 0; s < triangles.size(); ++s)
    if (s == 0 || triangles[s].first != triangles[s - 1].first) kept.push_back(triangles[s].second);
  std::sort(kept.begin(), kept.end());
  std::vector<std::array<int, 3>> faces;
  for (int f : kept)
    faces.push_back({w.welded_of[F(f, 0)], w.welded_of[F(f, 1)], w.welded_of[F(f, 2)]});
  w.collapsed_faces = static_cast<int>(F.rows() - triangles.size());
  w.repeated_faces = static_cast<int>(triangles.size() - faces.size());
  w.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (size_t f = 0; f < faces.size(); ++f)
    w.F.row(static_cast<Eigen::Index>(f)) << faces[f][0], faces[f][1], faces[f][2];
  return w;
}

}  // namespace sds
