// SPDX-License-Identifier: GPL-3.0-or-later
// Folded faces, and the last step of their repair: a face is folded where its normal turned by
// more than a right angle from the input's, the surface there turned inside out.
#pragma once

#include "sdstylize/types.h"

#include <vector>

namespace sds {

/// The (area-weighted) normal of face f of F laid on the positions P.
template <class Positions>
Eigen::Vector3d face_normal(const Positions& P, const Faces& F, Eigen::Index f) {
  const Eigen::Vector3d a = P.row(F(f, 0));
  return (Eigen::Vector3d(P.row(F(f, 1))) - a).cross(Eigen::Vector3d(P.row(F(f, 2))) - a);
}

/// The faces around each of n vertices.
std::vector<std::vector<int>> face_stars(const Faces& F, Eigen::Index n);

/// Whether face f, from V to X, turned by more than a right angle (a sliver never does).
inline bool is_folded(const Vertices& V, const Eigen::MatrixXd& X, const Faces& F,
                      const std::vector<char>& slivers, Eigen::Index f) {
  return !slivers[f] && face_normal(V, F, f).dot(face_normal(X, F, f)) < 0;
}

/// Unfolds X vertex by vertex. Face (i, b, c) with input normal n keeps its side where
/// n . ((b - p) x (c - p)) > 0, linear in i's position p: the half-space beyond the plane
/// through bc that contains n. Each vertex of a folded face moves to the least-squares point a
/// tenth of |bc| (else a hundredth) inside the half-spaces it is short of, kept within the
/// ball of its neighbours (else the point can lie far off and draw a spike), where fewer of
/// its faces fold, or as many less deep; a vertex left folded queues its neighbours and itself
/// for the next of at most 256 sweeps. Returns the folded faces left.
int untangle_folds(const Vertices& V, const Faces& F, const std::vector<char>& slivers,
                   Eigen::MatrixXd& X);

}  // namespace sds
