// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/laplacian.h"

#include <algorithm>
#include <vector>

namespace sds {
namespace {

/// Position of entry (row, col) in the compressed column-major `A`, which must hold it.
int entry(const SparseMatrix& A, int row, int col) {
  const int* begin = A.innerIndexPtr() + A.outerIndexPtr()[col];
  const int* end = A.innerIndexPtr() + A.outerIndexPtr()[col + 1];
  return static_cast<int>(std::lower_bound(begin, end, row) - A.innerIndexPtr());
}

/// Neighbours of vertex i in `star` (its column without the diagonal).
int degree(const SparseMatrix& star, int i) {
  return star.outerIndexPtr()[i + 1] - star.outerIndexPtr()[i] - 1;
}

}  // namespace

SparseMatrix vertex_star(int vertex_count, const Faces& F) {
  const int n = vertex_count;
  // Every corner sees its two face neighbours: bucket them per vertex (with repeats: an inner
  // edge comes from both of its faces), then sort and drop the repeats per column.
  std::vector<int> start(n + 1, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int i = F(f, c), j = F(f, (c + 1) % 3);
      if (i == j) continue;
      ++start[i + 1];
      ++start[j + 1];
    }
  for (int i = 0; i < n; ++i) start[i + 1] += start[i] + 1;  // + 1: the diagonal
  std::vector<int> bucket(start[n]), fill(start.begin(), start.end() - 1);
  for (int i = 0; i < n; ++i) bucket[fill[i]++] = i;
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int i = F(f, c), j = F(f, (c + 1) % 3);
      if (i == j) continue;
      bucket[fill[i]++] = j;
      bucket[fill[j]++] = i;
    }
  std::vector<int> size(n);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    int* b = bucket.data() + start[i];
    std::sort(b, bucket.data() + start[i + 1]);
    size[i] = static_cast<int>(std::unique(b, bucket.data() + start[i + 1]) - b);
  }
  SparseMatrix star(n, n);
  int* p = star.outerIndexPtr();
  for (int i = 0; i < n; ++i) p[i + 1] = p[i] + size[i];
  star.resizeNonZeros(p[n]);
  for (int i = 0; i < n; ++i)
    std::copy_n(bucket.data() + start[i], size[i], star.innerIndexPtr() + p[i]);
  std::fill_n(star.valuePtr(), p[n], 0.0);
  return star;
}

SparseMatrix cotangent_stiffness(const Vertices& V, const Faces& F) {
  return cotangent_stiffness(V, F, vertex_star(static_cast<int>(V.rows()), F));
}

SparseMatrix cotangent_stiffness(const Vertices& V, const Faces& F, const SparseMatrix& star) {
  SparseMatrix C = star;
  double* value = C.valuePtr();
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int idx[3] = {F(f, 0), F(f, 1), F(f, 2)};
    const Eigen::Vector3d p[3] = {V.row(idx[0]), V.row(idx[1]), V.row(idx[2])};
    const double twice_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
    const double scale =
        (p[1] - p[0]).squaredNorm() + (p[2] - p[1]).squaredNorm() + (p[0] - p[2]).squaredNorm();
    if (!(twice_area > 1e-12 * scale)) continue;
    for (int c = 0; c < 3; ++c) {
      // Angle at corner c is opposite the edge (c+1, c+2).
      const int i = idx[(c + 1) % 3], j = idx[(c + 2) % 3];
      const Eigen::Vector3d e1 = p[(c + 1) % 3] - p[c], e2 = p[(c + 2) % 3] - p[c];
      const double w = 0.5 * e1.dot(e2) / twice_area;
      value[entry(C, i, j)] -= w;
      value[entry(C, j, i)] -= w;
      value[entry(C, i, i)] += w;
      value[entry(C, j, j)] += w;
    }
  }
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
  return uniform_laplacian(vertex_star(vertex_count, F));
}

SparseMatrix uniform_laplacian(const SparseMatrix& star) {
  // Column j of L: L_jj = 1 and L_ij = -1 / degree(i) for the neighbours i of j.
  SparseMatrix L = star;
  for (int j = 0; j < L.outerSize(); ++j)
    for (SparseMatrix::InnerIterator it(L, j); it; ++it) {
      const int i = static_cast<int>(it.row()), d = degree(star, i);
      it.valueRef() = i == j ? (d > 0 ? 1.0 : 0.0) : -1.0 / d;
    }
  return L;
}

SparseMatrix two_ring_pattern(const SparseMatrix& star) {
  const int n = static_cast<int>(star.cols());
  const int* p = star.outerIndexPtr();
  const int* r = star.innerIndexPtr();
  SparseMatrix A(n, n);
  int* q = A.outerIndexPtr();
  // Two passes over the columns: count the two-ring, then list and sort it in place.
  auto visit = [&](int k, std::vector<char>& seen, auto&& add) {
    for (int a = p[k]; a < p[k + 1]; ++a)
      for (int b = p[r[a]]; b < p[r[a] + 1]; ++b)
        if (!seen[r[b]]) {
          seen[r[b]] = 1;
          add(r[b]);
        }
  };
#pragma omp parallel
  {
    std::vector<char> seen(n, 0);
    std::vector<int> rows;
#pragma omp for schedule(dynamic, 1024)
    for (int k = 0; k < n; ++k) {
      rows.clear();
      visit(k, seen, [&](int j) { rows.push_back(j); });
      for (int j : rows) seen[j] = 0;
      q[k + 1] = static_cast<int>(rows.size());
    }
#pragma omp single
    {
      for (int k = 0; k < n; ++k) q[k + 1] += q[k];
      A.resizeNonZeros(q[n]);
    }
#pragma omp for schedule(dynamic, 1024)
    for (int k = 0; k < n; ++k) {
      int* out = A.innerIndexPtr() + q[k];
      visit(k, seen, [&](int j) { *out++ = j; });
      for (int* j = A.innerIndexPtr() + q[k]; j != out; ++j) seen[*j] = 0;
      std::sort(A.innerIndexPtr() + q[k], out);
    }
  }
  std::fill_n(A.valuePtr(), q[n], 0.0);
  return A;
}

void fill_smoothing_matrix(const SparseMatrix& L, const SparseMatrix& Lt, const Eigen::VectorXd& s,
                           const Eigen::VectorXd& d, SparseMatrix& A) {
  const int n = static_cast<int>(A.cols());
#pragma omp parallel
  {
    std::vector<double> sum(n, 0.0);
#pragma omp for schedule(dynamic, 1024)
    for (int k = 0; k < n; ++k) {
      // Column k of L^T S L: sum over the rows i of column k of L of (row i of L) s_i L_ik, in
      // the order and grouping of Eigen's product (L^T S) L, which this replaces.
      for (SparseMatrix::InnerIterator ik(L, k); ik; ++ik) {
        const int i = static_cast<int>(ik.row());
        for (SparseMatrix::InnerIterator ij(Lt, i); ij; ++ij)
          sum[ij.row()] += (ij.value() * s[i]) * ik.value();
      }
      for (SparseMatrix::InnerIterator it(A, k); it; ++it) {
        it.valueRef() = sum[it.row()] + (it.row() == k ? d[k] : 0.0);
        sum[it.row()] = 0.0;
      }
    }
  }
}

double mean_edge_length(const Vertices& V, const Faces& F) {
  return mean_edge_length(V, vertex_star(static_cast<int>(V.rows()), F));
}

double mean_edge_length(const Vertices& V, const SparseMatrix& star) {
  double sum = 0;
  Eigen::Index edges = 0;
  for (int i = 0; i < star.outerSize(); ++i)
    for (SparseMatrix::InnerIterator it(star, i); it; ++it)
      if (it.row() != i) {
        sum += (V.row(i) - V.row(it.row())).norm();
        ++edges;
      }
  return edges > 0 ? sum / static_cast<double>(edges) : 0.0;
}

double surface_area(const Vertices& V, const Faces& F) {
  return barycentric_areas(V, F).sum();
}

}  // namespace sds
