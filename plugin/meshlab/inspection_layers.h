// SPDX-License-Identifier: GPL-3.0-or-later
// Layers that show what the filter did: the skeletons as edge meshes, the bone weights as
// per-vertex colours on a copy of the input. A layer is found again by its name, so previews
// and re-runs update it instead of piling up copies.
#pragma once

#include "mesh_conversion.h"

#include <common/ml_document/mesh_document.h>
#include <sdstylize/rig.h>
#include <sdstylize/weld.h>

namespace sds::meshlab {

inline const QString kEmbeddedSkeletonLayer = "SD skeleton (input)";
inline const QString kTargetSkeletonLayer = "SD skeleton (target)";
inline const QString kBoneWeightsLayer = "SD bone weights";

/// The skeleton as an edge mesh: a vertex per joint, an edge per bone, coloured `color`.
void show_skeleton(MeshDocument& md, const QString& label, const Skeleton& skeleton,
                   const vcg::Color4b& color);

/// A copy of `input` (before the stylization) coloured by its bone weights (the rig's, on the
/// welded mesh): each bone has a colour, each vertex the weighted mix of its bones'.
void show_bone_weights(MeshDocument& md, const CMeshO& input, const MeshMatrices& mm,
                       const WeldedMesh& welded, const Rig& rig);

}  // namespace sds::meshlab
