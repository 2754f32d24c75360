// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/sparse_cholesky.h"

#include <cholmod.h>

#include <string>

namespace sds {
namespace {

/// CHOLMOD's view of the lower triangle of a symmetric A (both triangles stored).
cholmod_sparse view(const SparseMatrix& A) {
  cholmod_sparse s{};
  s.nrow = static_cast<size_t>(A.rows());
  s.ncol = static_cast<size_t>(A.cols());
  s.nzmax = static_cast<size_t>(A.nonZeros());
  s.p = const_cast<int*>(A.outerIndexPtr());
  s.i = const_cast<int*>(A.innerIndexPtr());
  s.x = const_cast<double*>(A.valuePtr());
  s.stype = -1;
  s.itype = CHOLMOD_INT;
  s.xtype = CHOLMOD_REAL;
  s.dtype = CHOLMOD_DOUBLE;
  s.sorted = 1;
  s.packed = 1;
  return s;
}

}  // namespace

struct SparseCholesky::Impl {
  Impl() {
    cholmod_start(&common);
    // AMD only. CHOLMOD's default also tries METIS when AMD fills much: on the two-ring energy
    // matrix at 416k vertices METIS halves the flops of AMD's 4.4e10 but its ordering costs 8 s,
    // more than it saves, and on the one-ring matrices it orders 416k vertices in 3.9 s against
    // AMD's 0.7 s for 2.4x fewer flops (1.5 s of factorization).
    common.nmethods = 1;
    common.method[0].ordering = CHOLMOD_AMD;
    common.postorder = 1;
    common.supernodal = CHOLMOD_SUPERNODAL;
  }
  ~Impl() {
    if (factor) cholmod_free_factor(&factor, &common);
    cholmod_finish(&common);
  }
  Impl(const Impl&) = delete;
  Impl& operator=(const Impl&) = delete;

  mutable cholmod_common common;  // CHOLMOD's workspace, also used by the solves
  cholmod_factor* factor = nullptr;
  bool factored = false;
};

SparseCholesky::SparseCholesky() : impl_(std::make_unique<Impl>()) {}
SparseCholesky::~SparseCholesky() = default;
SparseCholesky::SparseCholesky(SparseCholesky&&) noexcept = default;
SparseCholesky& SparseCholesky::operator=(SparseCholesky&&) noexcept = default;

void SparseCholesky::analyze(const SparseMatrix& pattern) {
  if (!impl_) impl_ = std::make_unique<Impl>();
  if (impl_->factor) cholmod_free_factor(&impl_->factor, &impl_->common);
  impl_->factored = false;
  cholmod_sparse A = view(pattern);
  impl_->factor = cholmod_analyze(&A, &impl_->common);
  if (!impl_->factor) throw Error("internal: CHOLMOD could not analyse a matrix (out of memory?)");
}

void SparseCholesky::factor(const SparseMatrix& A, const char* what) {
  if (!impl_ || !impl_->factor) analyze(A);
  impl_->factored = false;
  cholmod_sparse a = view(A);
  cholmod_factorize(&a, impl_->factor, &impl_->common);
  if (impl_->common.status != CHOLMOD_OK || impl_->factor->minor < impl_->factor->n)
    throw Error(std::string("the ") + what +
                " system is not positive definite (CHOLMOD could not factor it); check the "
                "mesh for isolated or duplicated parts");
  impl_->factored = true;
}

void SparseCholesky::make_simplicial() {
  if (!factored()) throw Error("internal: make_simplicial before factor");
  cholmod_change_factor(CHOLMOD_REAL, 1, 0, 1, 1, impl_->factor, &impl_->common);
}

FloatCholeskyFactor SparseCholesky::float_factor() const {
  if (!factored() || !impl_->factor->is_super) throw Error("internal: no supernodal factor");
  const cholmod_factor& L = *impl_->factor;
  const int n = static_cast<int>(L.n), count = static_cast<int>(L.nsuper);
  const int* super = static_cast<const int*>(L.super);
  const int* pi = static_cast<const int*>(L.pi);
  const int* px = static_cast<const int*>(L.px);
  const int* s = static_cast<const int*>(L.s);
  const double* x = static_cast<const double*>(L.x);
  FloatCholeskyFactor f;
  f.perm.assign(static_cast<const int*>(L.Perm), static_cast<const int*>(L.Perm) + n);
  f.first.assign(super, super + count + 1);
  f.row_begin.assign(pi, pi + count + 1);
  f.rows.assign(s, s + pi[count]);
  f.value_begin.resize(count + 1);
  f.value_begin[0] = 0;
  for (int k = 0; k < count; ++k)
    f.value_begin[k + 1] = f.value_begin[k] + static_cast<size_t>(pi[k + 1] - pi[k]) *
                                                  static_cast<size_t>(super[k + 1] - super[k]);
  f.value.resize(f.value_begin[count]);
  for (int k = 0; k < count; ++k) {  // CHOLMOD stores each block by columns
    const int columns = super[k + 1] - super[k], rows = pi[k + 1] - pi[k];
    float* out = f.value.data() + f.value_begin[k];
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < columns; ++c)
        out[static_cast<size_t>(r) * columns + c] =
            static_cast<float>(x[px[k] + static_cast<size_t>(c) * rows + r]);
  }
  return f;
}

Eigen::MatrixXd SparseCholesky::solve(const Eigen::MatrixXd& B) const {
  if (!factored()) throw Error("internal: solve before factor");
  cholmod_dense b{};
  b.nrow = static_cast<size_t>(B.rows());
  b.ncol = static_cast<size_t>(B.cols());
  b.nzmax = b.nrow * b.ncol;
  b.d = b.nrow;
  b.x = const_cast<double*>(B.data());
  b.xtype = CHOLMOD_REAL;
  b.dtype = CHOLMOD_DOUBLE;
  cholmod_dense* x = cholmod_solve(CHOLMOD_A, impl_->factor, &b, &impl_->common);
  if (!x) throw Error("internal: CHOLMOD could not solve (out of memory?)");
  Eigen::MatrixXd X =
      Eigen::Map<const Eigen::MatrixXd>(static_cast<double*>(x->x), B.rows(), B.cols());
  cholmod_free_dense(&x, &impl_->common);
  return X;
}

bool SparseCholesky::factored() const {
  return impl_ && impl_->factored;
}

}  // namespace sds
