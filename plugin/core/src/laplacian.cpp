// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/laplacian.h"

#include <vector>

namespace sds {
namespace {

/// Adjacency matrix of the edges (1 per neighbour pair, no diagonal).
SparseMatrix adjacency(int n, const Faces& F) {
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(6 * static_cast<size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int i = F(f, c), j = F(f, (c + 1) % 3);
      if (i == j) continue;
      t.emplace_back(i, j, 1.0);
      t.emplace_back(j, i, 1.0);
    }
  SparseMatrix A(n, n);
  A.setFromTriplets(t.begin(), t.end(), [](double, double) { return 1.0; });
  return A;
}

}  // namespace

SparseMatrix cotangent_stiffness(const Vertices& V, const Faces& F) {
  const int n = static_cast<int>(V.rows());
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(12 * static_cast<size_t>(F.rows()));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int idx[3] = {F(f, 0), F(f, 1), F(f, 2)};
    const Eigen::Vector3d p[3] = {V.row(idx[0]), V.row(idx[1]), V.row(idx[2])};
    const double twice_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    const double scale = (p[1] - p[0]).squaredNorm() + (p[2] - p[1]).squaredNorm() +
                         (p[0] - p[2]).squaredNorm();
    if (!(twice_area > 1e-12 * scale)) continue;
    for (int c = 0; c < 3; ++c) {
      // Angle at corner c is opposite the edge (c+1, c+2).
      const int i = idx[(c + 1) % 3], j = idx[(c + 2) % 3];
      const Eigen::Vector3d e1 = p[(c + 1) % 3] - p[c], e2 = p[(c + 2) % 3] - p[c];
      const double w = 0.5 * e1.dot(e2) / twice_area;
      t.emplace_back(i, j, -w);
      t.emplace_back(j, i, -w);
      t.emplace_back(i, i, w);
      t.emplace_back(j, j, w);
    }
  }
  SparseMatrix C(n, n);
  C.setFromTriplets(t.begin(), t.end());
  return C;
}

Eigen::VectorXd barycentric_areas(const Vertices& V, const Faces& F) {
  Eigen::VectorXd a = Eigen::VectorXd::Zero(V.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d e1 = V.row(F(f, 1)) - V.row(F(f, 0));
    const Eigen::Vector3d e2 = V.row(F(f, 2)) - V.row(F(f, 0));
    const double third = e1.cross(e2).norm() / 6.0;
    for (int c = 0; c < 3; ++c) a[F(f, c)] += third;
  }
  return a;
}

SparseMatrix uniform_laplacian(int vertex_count, const Faces& F) {
  SparseMatrix A = adjacency(vertex_count, F);
  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<size_t>(A.nonZeros() + vertex_count));
  for (int i = 0; i < A.outerSize(); ++i) {
    const double degree = static_cast<double>(A.outerIndexPtr()[i + 1] - A.outerIndexPtr()[i]);
    if (degree == 0.0) continue;
    t.emplace_back(i, i, 1.0);
    for (SparseMatrix::InnerIterator it(A, i); it; ++it)
      t.emplace_back(i, static_cast<int>(it.row()), -1.0 / degree);
  }
  SparseMatrix L(vertex_count, vertex_count);
  L.setFromTriplets(t.begin(), t.end());
  return L;
}

double mean_edge_length(const Vertices& V, const Faces& F) {
  const SparseMatrix A = adjacency(static_cast<int>(V.rows()), F);
  double sum = 0;
  for (int i = 0; i < A.outerSize(); ++i)
    for (SparseMatrix::InnerIterator it(A, i); it; ++it) sum += (V.row(i) - V.row(it.row())).norm();
  return A.nonZeros() > 0 ? sum / static_cast<double>(A.nonZeros()) : 0.0;
}

double surface_area(const Vertices& V, const Faces& F) {
  return barycentric_areas(V, F).sum();
}

}  // namespace sds
