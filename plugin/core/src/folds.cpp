// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/folds.h"

#include "sdstylize/laplacian.h"

#include <Eigen/Dense>

#include <algorithm>

namespace sds {

std::vector<std::vector<int>> face_stars(const Faces& F, Eigen::Index n) {
  std::vector<std::vector<int>> star(n);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) star[F(f, c)].push_back(static_cast<int>(f));
  return star;
}

int untangle_folds(const Vertices& V, const Faces& F, const std::vector<char>& slivers,
                   Eigen::MatrixXd& X) {
  const int n = static_cast<int>(X.rows());
  const std::vector<std::vector<int>> star = face_stars(F, n);
  auto folded = [&](int f) { return is_folded(V, X, F, slivers, f); };
  const SparseMatrix ring = vertex_star(n, F);  // column i: i and its neighbours, sorted
  // Face f around vertex i, whose other corners are b and c in the face's order, keeps the
  // input's side for p where n_f . ((b - p) x (c - p)) > 0: linear in p, the half-space
  // beyond the plane through bc that contains the input normal n_f. A vertex is moved to the
  // nearest point `depth` |bc| inside all its faces' half-spaces (least squares on the ones
  // it is short of, an active set): a tenth of the edge, or a hundredth where that fails.
  struct HalfSpace {
    Eigen::Vector3d normal;
    double offset, margin;  // inside where normal . p + offset >= margin
  };
  auto place = [&](int i, double depth) {
    std::vector<HalfSpace> sides;
    for (int f : star[i]) {
      if (slivers[f]) continue;
      int k = 0;
      while (F(f, k) != i) ++k;
      const Eigen::Vector3d b = X.row(F(f, (k + 1) % 3)), c = X.row(F(f, (k + 2) % 3));
      const Eigen::Vector3d n_in = face_normal(V, F, f).normalized();
      Eigen::Vector3d g = (b - c).cross(n_in);
      const double length = g.norm();
      if (!(length > 0)) continue;
      g /= length;
      sides.push_back({g, n_in.dot(b.cross(c)) / length, depth * (b - c).norm()});
    }
    const Eigen::Vector3d start = X.row(i).transpose();
    Eigen::Vector3d p = start;
    const double regular = 1e-3;
    for (int iteration = 0; iteration < 12; ++iteration) {
      Eigen::Matrix3d M = regular * Eigen::Matrix3d::Identity();
      Eigen::Vector3d r = regular * start;
      bool short_of = false;
      for (const HalfSpace& h : sides)
        if (h.normal.dot(p) + h.offset < h.margin) {
          M += h.normal * h.normal.transpose();
          r += h.normal * (h.margin - h.offset);
          short_of = true;
        }
      if (!short_of) break;
      const Eigen::Vector3d next = M.ldlt().solve(r);
      if ((next - p).norm() <= 1e-12 * (1 + p.norm())) break;
      p = next;
    }
    // Where the half-spaces have no common part near i, the least squares point can lie far
    // off: it is kept in the ball its neighbours span, or it draws a spike.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int degree = 0;
    for (SparseMatrix::InnerIterator it(ring, i); it; ++it)
      if (it.row() != i) mean += X.row(it.row()).transpose(), ++degree;
    if (degree == 0) return start;
    mean /= degree;
    double radius = 0;
    for (SparseMatrix::InnerIterator it(ring, i); it; ++it)
      if (it.row() != i) radius = std::max(radius, (X.row(it.row()).transpose() - mean).norm());
    if ((p - mean).norm() > radius) p = mean + radius * (p - mean).normalized();
    return p.allFinite() ? p : start;  // (a NaN would pass for unfolded: no comparison holds)
  };
  auto folds_around = [&](int i) {
    int count = 0;
    for (int f : star[i]) count += folded(f);
    return count;
  };
  auto inverted_area = [&](int i) {  // of i's folded faces, projected on the input's normals
    double area = 0;
    for (int f : star[i])
      if (!slivers[f])
        area += std::max(0.0, -face_normal(V, F, f).normalized().dot(face_normal(X, F, f)));
    return area;
  };
  std::vector<char> queued(n, 0);
  std::vector<int> todo;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    if (folded(static_cast<int>(f)))
      for (int c = 0; c < 3; ++c)
        if (!queued[F(f, c)]) queued[F(f, c)] = 1, todo.push_back(F(f, c));
  constexpr int kSweeps = 256;
  for (int sweep = 0; sweep < kSweeps && !todo.empty(); ++sweep) {
    std::vector<int> next;
    for (int i : todo) queued[i] = 0;
    for (int i : todo) {
      const int before = folds_around(i);
      if (before == 0) continue;
      const double deficit = inverted_area(i);
      const Eigen::Vector3d start = X.row(i).transpose();
      int after = before;
      for (double depth : {0.1, 0.01}) {
        X.row(i) = place(i, depth).transpose();
        after = folds_around(i);
        // Fewer folds, or as many less deep: a patch folded through unfolds from its rim in.
        if (after < before || (after == before && inverted_area(i) < deficit)) break;
        X.row(i) = start.transpose();
        after = before;
      }
      if (after == 0) continue;
      // Still folded: its neighbours move next, and it again after them.
      for (SparseMatrix::InnerIterator it(ring, i); it; ++it)  // (i itself among them)
        if (!queued[it.row()]) queued[it.row()] = 1, next.push_back(static_cast<int>(it.row()));
    }
    todo.swap(next);
  }
  int count = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) count += folded(static_cast<int>(f));
  return count;
}

}  // namespace sds
