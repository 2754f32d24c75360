// SPDX-License-Identifier: GPL-3.0-or-later
// The energy's assembly on mesh patterns, the shared Cholesky analysis, and the iterative
// (preconditioned CG) solve against the direct one.
#include "sdstylize/energy_solve.h"
#include "sdstylize/laplacian.h"
#include "sdstylize/stylizer.h"
#include "shapes.h"

#include <gtest/gtest.h>

#include <random>

using namespace sds;

namespace {

/// An icosphere with an isolated vertex appended (no face uses it).
test::Mesh sphere_and_loose_vertex(int levels) {
  test::Mesh m = test::icosphere(levels);
  m.V.conservativeResize(m.V.rows() + 1, 3);
  m.V.row(m.V.rows() - 1) << 3, 0, 0;
  return m;
}

SparseMatrix diagonal(const Eigen::VectorXd& d) {
  SparseMatrix D(d.size(), d.size());
  D.setIdentity();
  D.diagonal() = d;
  return D;
}

/// Smoothing and position weights as the stylizer produces them: s = `smooth` but 0 on a
/// detached part (here the vertices with z > 0.6), d with head and limb masks. With `noisy`,
/// s is also scaled per vertex by a random importance in [0, 1] (a worst case for CG).
void stylizer_like_weights(const Vertices& V, double smooth, bool noisy, Eigen::VectorXd& s,
                           Eigen::VectorXd& d) {
  const Eigen::Index n = V.rows();
  std::mt19937 random(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  s.resize(n);
  d.resize(n);
  for (Eigen::Index i = 0; i < n; ++i) {
    s[i] = V(i, 2) > 0.6 ? 0.0 : smooth * (noisy ? unit(random) : 1.0);
    d[i] = 1.0 + (V(i, 1) > 0.3 ? 0.3 : 0.0) + (V(i, 0) > 0.5 ? 0.2 : 0.0);
  }
}

/// A = L^T diag(s) L + diag(d) by Eigen's sparse products, as the stylizer assembled it before.
SparseMatrix reference_energy(const SparseMatrix& L, const Eigen::VectorXd& s,
                              const Eigen::VectorXd& d) {
  const SparseMatrix Lt = L.transpose();
  return SparseMatrix(Lt * diagonal(s) * L) + diagonal(d);
}

double bbox_diagonal(const Vertices& V) {
  return (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
}

}  // namespace

TEST(MeshPatterns, StarHoldsEachVertexAndItsNeighbours) {
  const test::Mesh m = sphere_and_loose_vertex(2);
  const int n = static_cast<int>(m.V.rows());
  const SparseMatrix star = vertex_star(n, m.F);
  const SparseMatrix L = uniform_laplacian(n, m.F);
  for (int j = 0; j < n; ++j) {
    int entries = 0;
    for (SparseMatrix::InnerIterator it(star, j); it; ++it) {
      ++entries;
      EXPECT_TRUE(it.row() == j || L.coeff(j, it.row()) < 0) << j << " " << it.row();
    }
    EXPECT_EQ(entries, j == n - 1 ? 1 : (j < 12 ? 6 : 7));  // icosahedron vertices: valence 5
  }
  // The loose vertex's row of L is zero (an explicit zero diagonal).
  EXPECT_EQ(L.coeff(n - 1, n - 1), 0.0);
  EXPECT_NEAR((L * Eigen::VectorXd::Ones(n)).norm(), 0.0, 1e-12);
}

TEST(MeshPatterns, SmoothingMatrixEqualsTheSparseProducts) {
  const test::Mesh m = sphere_and_loose_vertex(3);
  const int n = static_cast<int>(m.V.rows());
  Eigen::VectorXd s, d;
  stylizer_like_weights(m.V, 10.0, true, s, d);
  const SparseMatrix star = vertex_star(n, m.F);
  const SparseMatrix L = uniform_laplacian(star), Lt = L.transpose();
  SparseMatrix A = two_ring_pattern(star);
  fill_smoothing_matrix(L, Lt, s, d, A);
  const SparseMatrix reference = reference_energy(L, s, d);
  // Same summation order as Eigen's product: equal to the last bit, on the same pattern.
  EXPECT_EQ((A - reference).norm(), 0.0);
  EXPECT_EQ(A.nonZeros(), reference.nonZeros());
}

TEST(SparseCholesky, OneAnalysisFactorsSeveralMatricesOfItsPattern) {
  const test::Mesh m = test::icosphere(3);
  const int n = static_cast<int>(m.V.rows());
  const SparseMatrix star = vertex_star(n, m.F);
  SparseCholesky solver;
  solver.analyze(star);
  const Eigen::MatrixXd b = Eigen::MatrixXd::Random(n, 3);
  for (double shift : {1.0, 0.01}) {
    SparseMatrix C = cotangent_stiffness(m.V, m.F, star);
    for (int i = 0; i < n; ++i) C.coeffRef(i, i) += shift;
    solver.factor(C, "test");
    EXPECT_LT((C * solver.solve(b) - b).norm(), 1e-10 * b.norm()) << shift;
  }
  SparseMatrix singular = cotangent_stiffness(m.V, m.F, star);  // constants in its kernel
  for (int i = 0; i < n; ++i) singular.coeffRef(i, i) -= 1.0;
  EXPECT_THROW(solver.factor(singular, "test"), Error);
}

TEST(EnergySolve, PreconditionedCgMatchesTheDirectSolve) {
  // smooth 1e4: as much smoothing as 1M vertices get at the defaults. Iterations (to 1e-10):
  // 11 without the detached part, 35 with it (a sharp drop of s to 0 on a connected surface,
  // as painting vertex quality 0 gives; detached components are separate), more with a random
  // per-vertex importance, CG's worst case.
  struct Case {
    double smooth;
    bool noisy;
    int iterations;
  };
  for (const Case c :
       {Case{0.0, false, 3}, Case{10.0, false, 20}, Case{1e4, false, 40}, Case{1e4, true, 80}}) {
    const test::Mesh m = sphere_and_loose_vertex(4);
    const int n = static_cast<int>(m.V.rows());
    Eigen::VectorXd s, d;
    stylizer_like_weights(m.V, c.smooth, c.noisy, s, d);
    const SparseMatrix star = vertex_star(n, m.F);
    const SparseMatrix L = uniform_laplacian(star), Lt = L.transpose();
    SparseMatrix A = two_ring_pattern(star);
    fill_smoothing_matrix(L, Lt, s, d, A);
    const Eigen::MatrixXd b = d.asDiagonal() * Eigen::MatrixXd(m.V);
    SparseCholesky direct;
    direct.factor(A, "test");
    const Eigen::MatrixXd exact = direct.solve(b);

    const EnergyPreconditioner M = energy_preconditioner(star, s, d);
    SparseCholesky C;
    C.analyze(star);
    C.factor(M.C, "test");
    Eigen::MatrixXd X = d.cwiseInverse().asDiagonal() * b;
    const CgReport cg = preconditioned_cg(A, C.float_factor(), M.scale, b, X, 1e-10, 300);
    SCOPED_TRACE(testing::Message() << "smooth " << c.smooth << " noisy " << c.noisy);
    EXPECT_TRUE(cg.converged);
    EXPECT_LT(cg.residual, 1e-10);
    EXPECT_LE(cg.iterations, c.iterations);
    EXPECT_LT((X - exact).cwiseAbs().maxCoeff(), 1e-9 * bbox_diagonal(m.V));
    Eigen::MatrixXd AX;
    symmetric_product(A, X, AX);
    for (int k = 0; k < 3; ++k)  // the true residual, not only CG's recurrence
      EXPECT_LT((AX - b).col(k).norm(), 2e-10 * b.col(k).norm());
  }
}

TEST(EnergySolve, CgStopsAtOnceOnAnExactStartAndZeroColumns) {
  const test::Mesh m = test::icosphere(2);
  const int n = static_cast<int>(m.V.rows());
  Eigen::VectorXd s = Eigen::VectorXd::Constant(n, 5.0), d = Eigen::VectorXd::Ones(n);
  const SparseMatrix star = vertex_star(n, m.F);
  const SparseMatrix L = uniform_laplacian(star), Lt = L.transpose();
  SparseMatrix A = two_ring_pattern(star);
  fill_smoothing_matrix(L, Lt, s, d, A);
  const EnergyPreconditioner M = energy_preconditioner(star, s, d);
  SparseCholesky C;
  C.factor(M.C, "test");
  // Constant columns: L kills them, so A x = d x = b at the start; and a zero column.
  Eigen::MatrixXd b(n, 2);
  b.col(0).setConstant(2.0);
  b.col(1).setZero();
  Eigen::MatrixXd X = b;
  const CgReport cg = preconditioned_cg(A, C.float_factor(), M.scale, b, X, 1e-8, 50);
  EXPECT_TRUE(cg.converged);
  EXPECT_EQ(cg.iterations, 0);
  EXPECT_TRUE((X.array() == b.array()).all());
}

TEST(Stylizer, IterativeSolveAgreesWithTheDirectOne) {
  StylizeSetup setup = test::ellipsoid_setup(4);
  setup.smoothing_weight.setOnes(setup.V.rows());
  for (Eigen::Index i = 0; i < setup.V.rows(); i += 3) setup.smoothing_weight[i] = 0.25;
  setup.energy_solve = EnergySolve::Direct;
  const Stylizer direct(setup);
  setup.energy_solve = EnergySolve::Iterative;
  const Stylizer iterative(setup), again(setup);
  for (const StylizeParameters& p : {StylizeParameters{{2.0, 0.0, 0.5}, 0.0, 0.0},
                                     StylizeParameters{{3.0, 1.0, 0.8}, 0.0, 0.0}}) {
    const StylizeResult rd = direct.stylize(p), ri = iterative.stylize(p);
    EXPECT_EQ(rd.cg_iterations, 0);
    EXPECT_GT(ri.cg_iterations, 0);
    EXPECT_LT(ri.cg_iterations, 30);
    EXPECT_LT(ri.relative_residual, 1e-8);
    EXPECT_LT((ri.V - rd.V).cwiseAbs().maxCoeff(), 1e-7 * bbox_diagonal(setup.V));
    EXPECT_EQ(ri.inverted_faces, rd.inverted_faces);
    EXPECT_TRUE((again.stylize(p).V.array() == ri.V.array()).all());  // deterministic
  }
}

TEST(Stylizer, IterativeSolveKeepsASymmetricMeshSymmetric) {
  // The ellipsoid and the test biped are symmetric under x -> -x.
  StylizeSetup setup = test::ellipsoid_setup(3);
  setup.energy_solve = EnergySolve::Iterative;
  const Stylizer stylizer(setup);
  const StylizeResult r = stylizer.stylize({{2.0, 0.0, 0.5}, 0.0, 0.0});
  const Eigen::Index n = setup.V.rows();
  double worst = 0;
  for (Eigen::Index i = 0; i < n; ++i) {
    Eigen::Index mirror = -1;
    for (Eigen::Index j = 0; j < n && mirror < 0; ++j)
      if ((setup.V.row(j) - Eigen::RowVector3d(-setup.V(i, 0), setup.V(i, 1), setup.V(i, 2)))
              .norm() < 1e-12)
        mirror = j;
    ASSERT_GE(mirror, 0);
    worst = std::max(
        worst, (r.V.row(mirror) - Eigen::RowVector3d(-r.V(i, 0), r.V(i, 1), r.V(i, 2))).norm());
  }
  EXPECT_LT(worst, 1e-8 * bbox_diagonal(setup.V));
}
