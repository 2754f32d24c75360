// SPDX-License-Identifier: GPL-3.0-or-later
// Folded faces and their untangling, on a flat grid whose exact unfolded states are known.
#include "sdstylize/folds.h"

#include <gtest/gtest.h>

#include <cmath>

using namespace sds;

namespace {

/// An n x n grid of unit squares in the plane z = 0, two triangles each, facing +z.
struct Grid {
  Vertices V;
  Faces F;
  int n;
  int at(int x, int y) const { return y * n + x; }
};

Grid grid(int n) {
  Grid g{Vertices(n * n, 3), Faces(2 * (n - 1) * (n - 1), 3), n};
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) g.V.row(g.at(x, y)) << x, y, 0.0;
  int f = 0;
  for (int y = 0; y + 1 < n; ++y)
    for (int x = 0; x + 1 < n; ++x) {
      g.F.row(f++) << g.at(x, y), g.at(x + 1, y), g.at(x + 1, y + 1);
      g.F.row(f++) << g.at(x, y), g.at(x + 1, y + 1), g.at(x, y + 1);
    }
  return g;
}

int count_folded(const Grid& g, const Eigen::MatrixXd& X, const std::vector<char>& slivers) {
  int count = 0;
  for (Eigen::Index f = 0; f < g.F.rows(); ++f) count += is_folded(g.V, X, g.F, slivers, f);
  return count;
}

}  // namespace

TEST(Folds, AFaceIsFoldedWhereItsNormalTurnedPastARightAngle) {
  const Grid g = grid(2);
  const std::vector<char> none(g.F.rows(), 0);
  Eigen::MatrixXd X = g.V;
  EXPECT_EQ(count_folded(g, X, none), 0);
  // Tilted by 80 degrees about x: still the same side.
  const double t = 80.0 * M_PI / 180.0;
  for (Eigen::Index i = 0; i < X.rows(); ++i)
    X.row(i) << g.V(i, 0), std::cos(t) * g.V(i, 1), std::sin(t) * g.V(i, 1);
  EXPECT_EQ(count_folded(g, X, none), 0);
  // Mirrored in x: both faces turned over; a sliver never counts.
  X = g.V;
  X.col(0) *= -1.0;
  EXPECT_EQ(count_folded(g, X, none), 2);
  std::vector<char> sliver(g.F.rows(), 0);
  sliver[0] = 1;
  EXPECT_EQ(count_folded(g, X, sliver), 1);
  EXPECT_EQ(face_normal(g.V, g.F, 0), Eigen::Vector3d(0, 0, 1));
}

TEST(Folds, AVertexPushedAcrossItsRingUnfoldsWithOnlyTheFoldsVerticesMoving) {
  const Grid g = grid(5);
  const std::vector<char> none(g.F.rows(), 0);
  Eigen::MatrixXd X = g.V;
  X.row(g.at(2, 2)) << 3.6, 2.3, 0.0;  // past its right-hand neighbours
  std::vector<char> in_fold(X.rows(), 0);
  for (Eigen::Index f = 0; f < g.F.rows(); ++f)
    if (is_folded(g.V, X, g.F, none, f))
      for (int c = 0; c < 3; ++c) in_fold[g.F(f, c)] = 1;
  ASSERT_GT(count_folded(g, X, none), 0);
  Eigen::MatrixXd moved = X;
  EXPECT_EQ(untangle_folds(g.V, g.F, none, moved), 0);
  EXPECT_EQ(count_folded(g, moved, none), 0);
  for (Eigen::Index i = 0; i < X.rows(); ++i) {
    if (!in_fold[i]) {
      EXPECT_EQ(moved.row(i), X.row(i)) << "vertex " << i << " moved";
    }
    // Within the ball of its neighbours (a unit grid: at most a diagonal from where it was).
    EXPECT_LE((moved.row(i) - X.row(i)).norm(), 2.0) << "vertex " << i;
  }
}

TEST(Folds, APatchFoldedThroughUnfoldsFromItsRimIn) {
  // The inner 3 x 3 vertices of a 7 x 7 grid are mirrored about the centre column: the
  // faces among and around them turn over, and no single move unfolds the centre first.
  const Grid g = grid(7);
  const std::vector<char> none(g.F.rows(), 0);
  Eigen::MatrixXd X = g.V;
  for (int y = 2; y <= 4; ++y)
    for (int x = 2; x <= 4; ++x) X(g.at(x, y), 0) = 6.0 - x;
  const int before = count_folded(g, X, none);
  ASSERT_GE(before, 8);
  EXPECT_EQ(untangle_folds(g.V, g.F, none, X), 0);
  EXPECT_EQ(count_folded(g, X, none), 0);
  EXPECT_TRUE(X.allFinite());
  // No spike: every vertex stays within the grid it started in.
  EXPECT_LE(X.col(0).maxCoeff(), 6.0);
  EXPECT_GE(X.col(0).minCoeff(), 0.0);
  EXPECT_LE(X.col(2).cwiseAbs().maxCoeff(), 1e-12);  // in the plane: nothing pulls it out
}

TEST(Folds, LeavesAnUnfoldedSurfaceAsItIs) {
  const Grid g = grid(4);
  const std::vector<char> none(g.F.rows(), 0);
  Eigen::MatrixXd X = 2.0 * g.V;
  X.col(2) = X.col(0).array().square() * 0.1;  // scaled and bent, not folded
  const Eigen::MatrixXd before = X;
  EXPECT_EQ(untangle_folds(g.V, g.F, none, X), 0);
  EXPECT_EQ(X, before);
}
