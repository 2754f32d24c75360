// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/sparse_cholesky.h"

#include <Eigen/CholmodSupport>

#include <string>

namespace sds {

struct SparseCholesky::Impl {
  Eigen::CholmodSupernodalLLT<SparseMatrix, Eigen::Lower> llt;
};

SparseCholesky::SparseCholesky() = default;
SparseCholesky::~SparseCholesky() = default;
SparseCholesky::SparseCholesky(SparseCholesky&&) noexcept = default;
SparseCholesky& SparseCholesky::operator=(SparseCholesky&&) noexcept = default;

void SparseCholesky::factor(const SparseMatrix& A, const char* what) {
  auto impl = std::make_unique<Impl>();
  impl->llt.compute(A);
  if (impl->llt.info() != Eigen::Success)
    throw Error(std::string("the ") + what +
                " system is not positive definite (CHOLMOD could not factor it); check the "
                "mesh for isolated or duplicated parts");
  impl_ = std::move(impl);
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& B) const {
  if (!impl_) throw Error("internal: solve before factor");
  Eigen::MatrixXd X = impl_->llt.solve(B);
  return X;
}

}  // namespace sds
