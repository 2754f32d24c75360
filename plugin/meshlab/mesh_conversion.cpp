// SPDX-License-Identifier: GPL-3.0-or-later
#include "mesh_conversion.h"

#include <vcg/complex/algorithms/update/bounding.h>
#include <vcg/complex/algorithms/update/normal.h>

namespace sds::meshlab {

MeshMatrices to_matrices(const CMeshO& m) {
  MeshMatrices mm;
  std::vector<int> row_of_vertex(m.vert.size(), -1);
  for (size_t i = 0; i < m.vert.size(); ++i)
    if (!m.vert[i].IsD()) {
      row_of_vertex[i] = static_cast<int>(mm.vertex_of_row.size());
      mm.vertex_of_row.push_back(static_cast<int>(i));
    }
  const int n = static_cast<int>(mm.vertex_of_row.size());
  mm.V.resize(n, 3);
  for (int r = 0; r < n; ++r) {
    const auto& p = m.vert[mm.vertex_of_row[r]].cP();
    mm.V.row(r) << p[0], p[1], p[2];
  }
  mm.marked.assign(n, 0);
  int live_faces = 0;
  for (const auto& f : m.face) live_faces += f.IsD() ? 0 : 1;
  mm.F.resize(live_faces, 3);
  int row = 0;
  for (const auto& f : m.face) {
    if (f.IsD()) continue;
    for (int c = 0; c < 3; ++c) {
      const int v = static_cast<int>(vcg::tri::Index(m, f.cV(c)));
      mm.F(row, c) = row_of_vertex[v];
      if (f.IsS()) mm.marked[row_of_vertex[v]] = 1;
    }
    mm.selected_faces += f.IsS() ? 1 : 0;
    ++row;
  }
  return mm;
}

Eigen::VectorXd vertex_quality(const CMeshO& m, const MeshMatrices& mm) {
  Eigen::VectorXd q(mm.vertex_of_row.size());
  for (size_t r = 0; r < mm.vertex_of_row.size(); ++r) q[r] = m.vert[mm.vertex_of_row[r]].cQ();
  return q;
}

std::map<std::string, Eigen::VectorXd> bone_weight_attributes(const CMeshO& m,
                                                              const MeshMatrices& mm) {
  std::vector<std::string> names;
  vcg::tri::Allocator<CMeshO>::GetAllPerVertexAttribute<Scalarm>(m, names);
  std::map<std::string, Eigen::VectorXd> weights;
  for (const std::string& name : names) {
    if (name.rfind(kBoneWeightPrefix, 0) != 0) continue;
    const auto h = vcg::tri::Allocator<CMeshO>::FindPerVertexAttribute<Scalarm>(m, name);
    Eigen::VectorXd& w = weights[name.substr(kBoneWeightPrefix.size())];
    w.resize(mm.vertex_of_row.size());
    for (size_t r = 0; r < mm.vertex_of_row.size(); ++r) w[r] = h[mm.vertex_of_row[r]];
  }
  return weights;
}

void write_positions(CMeshO& m, const MeshMatrices& mm, const Vertices& V) {
  for (size_t r = 0; r < mm.vertex_of_row.size(); ++r)
    m.vert[mm.vertex_of_row[r]].P() = Point3m(V(r, 0), V(r, 1), V(r, 2));
  vcg::tri::UpdateNormal<CMeshO>::PerVertexNormalizedPerFaceNormalized(m);
  vcg::tri::UpdateBounding<CMeshO>::Box(m);
}

void Digest::add(const void* data, size_t bytes) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (size_t i = 0; i < bytes; ++i) {
    hash_ ^= p[i];
    hash_ *= 1099511628211ull;
  }
}

}  // namespace sds::meshlab
