// SPDX-License-Identifier: GPL-3.0-or-later
// Iterative solve of the energy's normal equations (Eq. 14) on large meshes: conjugate gradients
// preconditioned by the (scaled) square of a one-ring matrix, which costs one factorization as
// cheap as the bone heat's instead of the two-ring factorization of A.
#pragma once

#include "sdstylize/sparse_cholesky.h"
#include "sdstylize/types.h"

namespace sds {

/// One-ring preconditioner of A = diag(d) + L^T diag(s) L, L the uniform Laplacian of `star`
/// (vertex_star): M^-1 = C^-1 diag(scale) C^-1 with one factorization of C.
///
/// Why: L = G^-1 Lc with Lc the combinatorial Laplacian and G the degrees, so L^T diag(s) L =
/// Lc E^2 Lc with E = diag(e), e_i = sqrt(s_i) / degree(i). Scaled by E on both sides,
/// E A E = P^2 + Q^2 with P = E diag(d)^(1/2) and Q = E Lc E, both symmetric one-ring matrices,
/// and (P + Q)^2 = P^2 + Q^2 + PQ + QP lies below 2 E A E (and near or above E A E): CG on A
/// preconditioned by E (P + Q)^-2 E converges as if A's condition number were about 2.
/// P + Q = E C E with C = Lc + diag(d)^(1/2) E^-1, so M^-1 = C^-1 E^-2 C^-1. The scaling makes
/// the square exact whatever the vertex degrees: an unscaled B = diag(d)^(1/2) + K, K a
/// weighted Laplacian with K^2 ~ Lc E^2 Lc, needs 26 iterations instead of 12 on a decimated
/// (irregular) mesh. e is floored at 1e-3 of its largest value (or of sqrt(max d) if larger),
/// where s is 0 (detached parts, vertex quality 0) or the vertex isolated: there A ~ diag(d)
/// and so is M (the floor barely matters between 1e-8 and 1e-2).
struct EnergyPreconditioner {
  SparseMatrix C;         // on the pattern of `star`
  Eigen::VectorXd scale;  // E^-2
};
EnergyPreconditioner energy_preconditioner(const SparseMatrix& star, const Eigen::VectorXd& s,
                                           const Eigen::VectorXd& d);

/// Y = A X for a symmetric A (both triangles stored), columns of A read as rows, in parallel;
/// every entry of Y is summed in one fixed order, so the result does not depend on the threads.
void symmetric_product(const SparseMatrix& A, const Eigen::MatrixXd& X, Eigen::MatrixXd& Y);

struct CgReport {
  int iterations = 0;     // the most any column needed
  double residual = 0.0;  // largest |A x - b| / |b| over the columns when it stopped
  bool converged = false;
};

/// Solves A X = b (symmetric positive definite A), every column of b by its own conjugate
/// gradients, preconditioned by M^-1 = C^-1 diag(scale) C^-1 with C's factorization `C`; the
/// columns share each product with A and each pass over C's factor (which is what a CG
/// iteration costs on a large mesh: the factor does not fit in cache). X holds the start on
/// entry. A column stops when |A x - b| <= tolerance |b|; all stop after max_iterations. The
/// single precision of the factor only perturbs the preconditioner (by about 1e-5 relative):
/// residuals and updates are double, and the perturbed M is still symmetric positive definite.
CgReport preconditioned_cg(const SparseMatrix& A, const FloatCholeskyFactor& C,
                           const Eigen::VectorXd& scale, const Eigen::MatrixXd& b,
                           Eigen::MatrixXd& X, double tolerance, int max_iterations);

}  // namespace sds
