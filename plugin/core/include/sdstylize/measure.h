// SPDX-License-Identifier: GPL-3.0-or-later
// Proportions measured on a mesh (not on its skeleton), and fold detection: what a user sees.
#pragma once

#include "sdstylize/rig.h"

namespace sds {

/// The character's axes, from its input skeleton: the deformation has no rotation, so the
/// same axes serve the input and the output.
struct BodyAxes {
  Eigen::Vector3d up;       // from the feet to the top of the body
  Eigen::Vector3d lateral;  // from the character's right to its left, orthogonal to up
};

BodyAxes body_axes(const Skeleton& skeleton);

struct MeshProportions {
  double height = 0;       // extent of the mesh along up
  double head_length = 0;  // extent along up of the vertices mostly bound to the head bone
  double body_width = 0;   // extent along lateral of the torso (body, shoulder, hip bones)

  double head() const { return height / head_length; }                  // measured rho_H
  double body_width_ratio() const { return body_width / head_length; }  // measured delta_WB
};

/// Measures V (the input, or an output with the input's connectivity) with the rig's
/// vertex-to-bone assignment.
MeshProportions measure_proportions(const Vertices& V, const Rig& rig, const BodyAxes& axes);
/// The same with the vertex-to-bone assignment given: `dominant` bone per vertex of V.
MeshProportions measure_proportions(const Vertices& V, const Eigen::VectorXi& dominant,
                                    const SkeletonTemplate& t, const BodyAxes& axes);

/// The head's share of the figure: the bounding-box diagonal of the `head` vertices of V over
/// that of all of V (0 without head vertices).
double head_share(const Vertices& V, const std::vector<int>& head);

/// A sliver in V: its height is below 2% of its longest edge. Its normal turns over when a
/// vertex crosses the near-straight opposite side by that height (CGAL's man has three, under
/// 0.02% of its height thick), which no one sees: it is no fold.
bool is_sliver_face(const Vertices& V, const Faces& F, Eigen::Index f);

/// Faces whose normal turned by more than 90 degrees between `before` and `after`: folds, since
/// the stylization rotates nothing. Degenerate faces and slivers of `before` are not counted.
int count_inverted_faces(const Vertices& before, const Vertices& after, const Faces& F);

}  // namespace sds
