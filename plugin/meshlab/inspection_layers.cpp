// SPDX-License-Identifier: GPL-3.0-or-later
#include "inspection_layers.h"

#include <vcg/complex/algorithms/update/bounding.h>
#include <vcg/complex/append.h>

#include <cmath>

namespace sds::meshlab {
namespace {

/// The layer called `label`, emptied, or a new one (not made current: the input stays so).
MeshModel& layer(MeshDocument& md, const QString& label) {
  for (MeshModel& m : md.meshIterator())
    if (m.label() == label) {
      m.cm.Clear();
      return m;
    }
  return *md.addNewMesh("", label, false);
}

/// Distinct colours for neighbouring bone indices (hues a golden angle apart).
vcg::Color4b bone_color(int bone) {
  const double hue = std::fmod(bone * 0.618033988749895, 1.0) * 6.0;
  const double x = 1.0 - std::abs(std::fmod(hue, 2.0) - 1.0);
  const double rgb[6][3] = {{1, x, 0}, {x, 1, 0}, {0, 1, x}, {0, x, 1}, {x, 0, 1}, {1, 0, x}};
  const double* c = rgb[static_cast<int>(hue) % 6];
  auto channel = [](double v) { return static_cast<unsigned char>(40 + 200 * v); };
  return vcg::Color4b(channel(c[0]), channel(c[1]), channel(c[2]), 255);
}

}  // namespace

void show_skeleton(MeshDocument& md, const QString& label, const Skeleton& skeleton,
                   const vcg::Color4b& color) {
  MeshModel& m = layer(md, label);
  CMeshO& cm = m.cm;
  const SkeletonTemplate& t = *skeleton.layout;
  vcg::tri::Allocator<CMeshO>::AddVertices(cm, t.joint_count());
  for (int j = 0; j < t.joint_count(); ++j) {
    cm.vert[j].P() = Point3m(skeleton.joints(j, 0), skeleton.joints(j, 1), skeleton.joints(j, 2));
    cm.vert[j].C() = color;
  }
  vcg::tri::Allocator<CMeshO>::AddEdges(cm, t.bone_count());
  for (int b = 0; b < t.bone_count(); ++b) {
    cm.edge[b].V(0) = &cm.vert[t.bones[b].from];
    cm.edge[b].V(1) = &cm.vert[t.bones[b].to];
  }
  m.updateDataMask(MeshModel::MM_VERTCOLOR);
  vcg::tri::UpdateBounding<CMeshO>::Box(cm);
}

void show_bone_weights(MeshDocument& md, const CMeshO& input, const MeshMatrices& mm,
                       const WeldedMesh& welded, const Rig& rig) {
  MeshModel& m = layer(md, kBoneWeightsLayer);
  // Append copies the live elements in order: row r of the matrices is vertex r of the copy.
  vcg::tri::Append<CMeshO, CMeshO>::MeshCopyConst(m.cm, input);
  m.updateDataMask(MeshModel::MM_VERTCOLOR);
  for (size_t r = 0; r < mm.vertex_of_row.size(); ++r) {
    Eigen::Vector3d mix = Eigen::Vector3d::Zero();
    for (WeightMatrix::InnerIterator it(rig.weights,
                                        welded.welded_of[static_cast<Eigen::Index>(r)]);
         it; ++it) {
      const vcg::Color4b c = bone_color(static_cast<int>(it.col()));
      mix += it.value() * Eigen::Vector3d(c[0], c[1], c[2]);
    }
    m.cm.vert[r].C() =
        vcg::Color4b(static_cast<unsigned char>(mix.x()), static_cast<unsigned char>(mix.y()),
                     static_cast<unsigned char>(mix.z()), 255);
  }
  vcg::tri::UpdateBounding<CMeshO>::Box(m.cm);
}

}  // namespace sds::meshlab
