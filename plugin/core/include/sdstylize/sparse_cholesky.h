// SPDX-License-Identifier: GPL-3.0-or-later
// Sparse Cholesky factorization (CHOLMOD supernodal): factor once, solve many right-hand sides.
#pragma once

#include "sdstylize/types.h"

#include <memory>

namespace sds {

class SparseCholesky {
 public:
  SparseCholesky();
  ~SparseCholesky();
  SparseCholesky(SparseCholesky&&) noexcept;
  SparseCholesky& operator=(SparseCholesky&&) noexcept;

  /// Factors the symmetric positive definite matrix A (both triangles stored). Throws Error when
  /// A is not positive definite; `what` names the system in the message.
  void factor(const SparseMatrix& A, const char* what);
  /// Solves A X = B for every column of B.
  Eigen::MatrixXd solve(const Eigen::MatrixXd& B) const;
  bool factored() const { return impl_ != nullptr; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sds
