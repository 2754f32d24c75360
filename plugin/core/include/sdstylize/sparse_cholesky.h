// SPDX-License-Identifier: GPL-3.0-or-later
// Sparse Cholesky factorization (CHOLMOD supernodal): factor once, solve many right-hand sides.
#pragma once

#include "sdstylize/types.h"

#include <memory>
#include <vector>

namespace sds {

/// A supernodal Cholesky factorization P A P^T = L L^T as plain arrays, its values in single
/// precision: for preconditioners, whose triangular solves run every iteration. Supernode s
/// holds the consecutive columns first[s] .. first[s + 1] - 1 of L, which share their rows
/// below the diagonal block: rows[row_begin[s] .. row_begin[s + 1]) (of P A P^T), its own
/// columns first. Its values are a dense block stored by rows from value_begin[s]: row r,
/// column c at value_begin[s] + r * (number of columns) + c (upper triangle of the diagonal
/// block unused).
struct FloatCholeskyFactor {
  std::vector<int> perm;  // row k of P A P^T is row perm[k] of A
  std::vector<int> first, row_begin, rows;
  std::vector<size_t> value_begin;
  std::vector<float> value;
};

class SparseCholesky {
 public:
  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(SparseCholesky&&) noexcept;
  SparseCholesky& operator=(SparseCholesky&&) noexcept;

  /// Orders (AMD) and analyses the pattern of a symmetric matrix (both triangles stored; the
  /// values are not read). Needs only the mesh, so the stylizer runs it while the bone
  /// visibility is computed; later factor() calls with this pattern are numeric only.
  void analyze(const SparseMatrix& pattern);
  /// Factors the symmetric positive definite matrix A (both triangles stored). After analyze(),
  /// A must have exactly the analyzed pattern (several matrices on one pattern can be factored
  /// in turn); otherwise A is analysed first. Throws Error when A is not positive definite;
  /// `what` names the system in the message.
  void factor(const SparseMatrix& A, const char* what);
  /// Converts the factor to CHOLMOD's simplicial form: its triangular solves with a few
  /// right-hand sides are about 30% faster (three columns at 416k vertices: 0.11 s against
  /// 0.15 s), which pays where they repeat (CG). factor() refactors it simplicially, slowly.
  void make_simplicial();
  /// The (supernodal) factorization in single precision.
  FloatCholeskyFactor float_factor() const;
  /// Solves A X = B for every column of B.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) const;
  bool factored() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sds
