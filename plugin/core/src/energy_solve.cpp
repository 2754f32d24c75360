// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/energy_solve.h"

#include <algorithm>
#include <cmath>
#include <vector>

namespace sds {

EnergyPreconditioner energy_preconditioner(const SparseMatrix& star, const Eigen::VectorXd& s,
                                           const Eigen::VectorXd& d) {
  const int n = static_cast<int>(star.cols());
  const int* p = star.outerIndexPtr();
  Eigen::VectorXd e(n);
  for (int i = 0; i < n; ++i) {
    const int degree = p[i + 1] - p[i] - 1;
    e[i] = degree > 0 ? std::sqrt(s[i]) / degree : 0.0;
  }
  const double floor = 1e-3 * std::max(e.maxCoeff(), std::sqrt(d.maxCoeff()));
  e = e.cwiseMax(floor);
  EnergyPreconditioner M;
  M.scale = e.cwiseAbs2().cwiseInverse();
  M.C = star;
#pragma omp parallel for schedule(static)
  for (int j = 0; j < n; ++j)
    for (SparseMatrix::InnerIterator it(M.C, j); it; ++it)
      it.valueRef() = it.row() == j ? (p[j + 1] - p[j] - 1) + std::sqrt(d[j]) / e[j] : -1.0;
  return M;
}

namespace {

/// n x k blocks stored by rows: the k values of a vertex share a cache line, so a product or a
/// triangular solve fetches each vertex once for all columns.
using Block = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

template <int K>
void product_rows(const SparseMatrix& A, const Block& X, Block& Y) {
  const int n = static_cast<int>(A.cols());
  const int* p = A.outerIndexPtr();
  const int* r = A.innerIndexPtr();
  const double* v = A.valuePtr();
  const double* x = X.data();
  double* y = Y.data();
#pragma omp parallel for schedule(static)
  for (int j = 0; j < n; ++j) {
    double sum[K] = {};
    for (int a = p[j]; a < p[j + 1]; ++a)
      for (int c = 0; c < K; ++c) sum[c] += v[a] * x[K * static_cast<size_t>(r[a]) + c];
    for (int c = 0; c < K; ++c) y[K * static_cast<size_t>(j) + c] = sum[c];
  }
}

/// Y = A X by blocks of three columns (a mesh's coordinates).
void product(const SparseMatrix& A, const Block& X, Block& Y) {
  Y.resize(X.rows(), X.cols());
  if (X.cols() == 3) return product_rows<3>(A, X, Y);
  for (Eigen::Index c = 0; c < X.cols(); ++c) {
    Block x = X.col(c), y(X.rows(), 1);
    product_rows<1>(A, x, y);
    Y.col(c) = y;
  }
}

/// W = L^-T L^-1 W in place, W (n x K by rows) in the factor's (permuted) order. By supernodes:
/// the rows below a supernode's diagonal block are fetched once for all its columns (a
/// one-ring factor has about 9 columns per supernode), which is what the time goes into: W
/// does not fit in cache. Dense blocks of a few columns: plain loops beat BLAS calls.
template <int K>
void solve_rows(const FloatCholeskyFactor& L, double* w) {
  const int count = static_cast<int>(L.first.size()) - 1;
  for (int s = 0; s < count; ++s) {  // L y = w
    const int k1 = L.first[s], columns = L.first[s + 1] - k1;
    const int* rows = L.rows.data() + L.row_begin[s];
    const int height = L.row_begin[s + 1] - L.row_begin[s];
    const float* v = L.value.data() + L.value_begin[s];
    double* y = w + K * static_cast<size_t>(k1);  // the supernode's own rows are consecutive
    for (int c = 0; c < columns; ++c) {
      for (int j = 0; j < c; ++j)
        for (int k = 0; k < K; ++k) y[K * c + k] -= v[c * columns + j] * y[K * j + k];
      const double inverse = 1.0 / v[c * columns + c];
      for (int k = 0; k < K; ++k) y[K * c + k] *= inverse;
    }
    for (int r = columns; r < height; ++r) {
      const float* l = v + static_cast<size_t>(r) * columns;
      double even[K] = {},
             odd[K] = {};  // two sums: the additions' latency, not memory, bounds this
      int j = 0;
      for (; j + 1 < columns; j += 2)
        for (int k = 0; k < K; ++k) {
          even[k] += l[j] * y[K * j + k];
          odd[k] += l[j + 1] * y[K * (j + 1) + k];
        }
      if (j < columns)
        for (int k = 0; k < K; ++k) even[k] += l[j] * y[K * j + k];
      double* wr = w + K * static_cast<size_t>(rows[r]);
      for (int k = 0; k < K; ++k) wr[k] -= even[k] + odd[k];
    }
  }
  for (int s = count - 1; s >= 0; --s) {  // L^T x = y
    const int k1 = L.first[s], columns = L.first[s + 1] - k1;
    const int* rows = L.rows.data() + L.row_begin[s];
    const int height = L.row_begin[s + 1] - L.row_begin[s];
    const float* v = L.value.data() + L.value_begin[s];
    double* x = w + K * static_cast<size_t>(k1);
    for (int r = columns; r < height; ++r) {
      const float* l = v + static_cast<size_t>(r) * columns;
      const double* wr = w + K * static_cast<size_t>(rows[r]);
      double known[K];
      for (int k = 0; k < K; ++k) known[k] = wr[k];
      for (int j = 0; j < columns; ++j)
        for (int k = 0; k < K; ++k) x[K * j + k] -= l[j] * known[k];
    }
    for (int c = columns - 1; c >= 0; --c) {
      const double inverse = 1.0 / v[c * columns + c];
      for (int k = 0; k < K; ++k) x[K * c + k] *= inverse;
      for (int j = 0; j < c; ++j)
        for (int k = 0; k < K; ++k) x[K * j + k] -= v[c * columns + j] * x[K * c + k];
    }
  }
}

/// Z = M^-1 R = C^-1 diag(scale) C^-1 R, with one gather into and one scatter out of the
/// factor's order.
void precondition(const FloatCholeskyFactor& C, const Eigen::VectorXd& scale, const Block& R,
                  Block& Z, Block& work) {
  const Eigen::Index n = R.rows(), k = R.cols();
  work.resize(n, k);
  for (Eigen::Index i = 0; i < n; ++i) work.row(i) = R.row(C.perm[i]);
  auto solve = [&] {
    if (k == 3) return solve_rows<3>(C, work.data());
    for (Eigen::Index c = 0; c < k; ++c) {
      Block w = work.col(c);
      solve_rows<1>(C, w.data());
      work.col(c) = w;
    }
  };
  solve();
  for (Eigen::Index i = 0; i < n; ++i) work.row(i) *= scale[C.perm[i]];
  solve();
  Z.resize(n, k);
  for (Eigen::Index i = 0; i < n; ++i) Z.row(C.perm[i]) = work.row(i);
}

}  // namespace

void symmetric_product(const SparseMatrix& A, const Eigen::MatrixXd& X, Eigen::MatrixXd& Y) {
  Block y;
  product(A, Block(X), y);
  Y = y;
}

CgReport preconditioned_cg(const SparseMatrix& A, const FloatCholeskyFactor& C,
                           const Eigen::VectorXd& scale, const Eigen::MatrixXd& b,
                           Eigen::MatrixXd& X, double tolerance, int max_iterations) {
  const Eigen::Index k = b.cols();
  CgReport report;
  Block x = X, r = b, z, p, q, work;
  product(A, x, q);
  r -= q;
  // Per column: still iterating, goal residual, r.z.
  std::vector<char> active(k, 0);
  Eigen::VectorXd goal(k), rz = Eigen::VectorXd::Zero(k);
  int running = 0;
  for (Eigen::Index c = 0; c < k; ++c) {
    goal[c] = tolerance * b.col(c).norm();
    active[c] = r.col(c).norm() > goal[c];
    running += active[c];
  }
  if (running > 0) {
    precondition(C, scale, r, z, work);
    p = z;
    for (Eigen::Index c = 0; c < k; ++c) rz[c] = r.col(c).dot(z.col(c));
  }
  while (running > 0 && report.iterations < max_iterations) {
    ++report.iterations;
    product(A, p, q);
    for (Eigen::Index c = 0; c < k; ++c) {
      if (!active[c]) continue;
      const double pq = p.col(c).dot(q.col(c));
      if (!(pq > 0)) {  // breakdown (roundoff): A is positive definite
        active[c] = 0;
        --running;
        continue;
      }
      const double alpha = rz[c] / pq;
      x.col(c) += alpha * p.col(c);
      r.col(c) -= alpha * q.col(c);
      if (!(r.col(c).norm() > goal[c])) {
        active[c] = 0;
        --running;
      }
    }
    if (running == 0) break;
    precondition(C, scale, r, z, work);
    for (Eigen::Index c = 0; c < k; ++c) {
      if (!active[c]) continue;
      const double rz_next = r.col(c).dot(z.col(c));
      p.col(c) = z.col(c) + (rz_next / rz[c]) * p.col(c);
      rz[c] = rz_next;
    }
  }
  report.converged = running == 0;
  X = x;
  for (Eigen::Index c = 0; c < k; ++c)
    report.residual =
        std::max(report.residual, r.col(c).norm() / std::max(b.col(c).norm(), 1e-300));
  return report;
}

}  // namespace sds
