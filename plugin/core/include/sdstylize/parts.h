// SPDX-License-Identifier: GPL-3.0-or-later
// Separate parts that sit on the body: eyes in their sockets, a hat, hair cards, a mane's plates,
// a belt, a cape, a held prop. Game characters are built of such shells, touching or piercing the
// body or floating a hair's breadth off it. Their own bone weights would tear them off (a plate
// bound to the neck's bone while the skin under it follows the head sphere), so they follow the
// body surface under them instead.
#pragma once

#include "sdstylize/skeleton.h"
#include "sdstylize/types.h"

#include <vector>

namespace sds {

/// A part is a component, other than the largest, that lies within this share of the bounding-box
/// diagonal of a larger component...
constexpr double kAttachGap = 0.02;
/// ...and holds no bone: bone points (between 10% and 90% of each bone) inside a closed part make
/// it a limb or a body, for the energy to shape (limbs modelled as separate shapes). A rider,
/// whose mount alone holds the skeleton (embed_skeleton), is a part of any size.

/// A part and where it sits on the body: for each of its vertices the nearest point of a larger
/// component, as a face of F and barycentric coordinates, and its distance.
struct AttachedPart {
  std::vector<int> vertices;
  std::vector<int> faces;
  std::vector<int> anchor_face;
  std::vector<Eigen::Vector3d> anchor_barycentric;
  std::vector<double> anchor_distance;
};

/// The parts of a mesh (components as `vertex_component` numbers them, -1 unreferenced) that sit
/// on a larger component, largest first.
std::vector<AttachedPart> find_attached_parts(const Vertices& V, const Faces& F,
                                              const Eigen::VectorXi& vertex_component,
                                              int component_count, const Skeleton& skeleton);

/// Moves each part (in order: a part on a part follows it) with the affine map that best fits
/// the deformation, V -> X, of the body surface under it, near contact counting most: the part
/// keeps its shape and its gap, scaled as the body under it is, and cannot fold. Where that
/// surface is too flat to say how the part's thickness scales, or where the fit would shear the
/// part so far that a face turns its back on its input side, the map is the nearest similarity
/// (rotation and uniform scale).
void attach_parts(const std::vector<AttachedPart>& parts, const Vertices& V, const Faces& F,
                  Eigen::MatrixXd& X);

}  // namespace sds
