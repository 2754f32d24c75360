// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/mesh_diagnosis.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

namespace sds {
int find_root(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

Eigen::VectorXi vertex_components(int vertex_count, const Faces& F, int* count) {
  std::vector<int> parent(vertex_count);
  std::iota(parent.begin(), parent.end(), 0);
  std::vector<char> referenced(vertex_count, 0);
  for (Eigen::Index f = 0; f < F.rows(); ++f)
    for (int c = 0; c < 3; ++c) {
      const int i = F(f, c), j = F(f, (c + 1) % 3);
      referenced[i] = 1;
      const int ri = find_root(parent, i), rj = find_root(parent, j);
      if (ri != rj) parent[std::max(ri, rj)] = std::min(ri, rj);
    }
  Eigen::VectorXi component = Eigen::VectorXi::Constant(vertex_count, -1);
  std::vector<int> label(vertex_count, -1);
  int components = 0;
  for (int i = 0; i < vertex_count; ++i) {
    if (!referenced[i]) continue;
    const int r = find_root(parent, i);
    if (label[r] < 0) label[r] = components++;
    component[i] = label[r];
  }
  if (count) *count = components;
  return component;
}

bool is_degenerate_face(const Vertices& V, const Faces& F, int f, double diagonal) {
  const int i = F(f, 0), j = F(f, 1), k = F(f, 2);
  if (i == j || j == k || i == k) return true;
  const Eigen::Vector3d e1 = V.row(j) - V.row(i);
  const Eigen::Vector3d e2 = V.row(k) - V.row(i);
  const double tiny = 1e-12 * diagonal;
  return 0.5 * e1.cross(e2).norm() <= tiny * tiny;
}

double check_mesh_input(const Vertices& V, const Faces& F) {
  const auto vertices = V.rows(), faces = F.rows();
  if (vertices == 0 || faces == 0)
    throw Error("the mesh has no triangles (" + std::to_string(vertices) + " vertices, " +
                std::to_string(faces) +
                " faces); SD stylization deforms a triangle mesh: load or reconstruct a surface "
                "first");
  if (!V.allFinite()) {
    int bad = 0;
    for (Eigen::Index i = 0; i < vertices; ++i) bad += V.row(i).allFinite() ? 0 : 1;
    throw Error(std::to_string(bad) +
                " vertices have non-finite (NaN or infinite) coordinates; remove or repair them "
                "(e.g. Filters > Cleaning and Repairing) before stylizing");
  }
  if (F.minCoeff() < 0 || F.maxCoeff() >= vertices)
    throw Error("a face refers to a vertex that does not exist; the mesh is corrupt");
  const double diagonal = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  if (!(diagonal > 0.0)) throw Error("all vertices of the mesh coincide; nothing to deform");
  return diagonal;
}

MeshDiagnosis diagnose_mesh(const Vertices& V, const Faces& F) {
  MeshDiagnosis d;
  d.diagonal = check_mesh_input(V, F);
  d.vertex_count = static_cast<int>(V.rows());
  d.face_count = static_cast<int>(F.rows());

  std::vector<std::pair<int, int>> edges;
  edges.reserve(3 * static_cast<size_t>(d.face_count));
  for (int f = 0; f < d.face_count; ++f) {
    if (is_degenerate_face(V, F, f, d.diagonal)) ++d.degenerate_face_count;
    for (int c = 0; c < 3; ++c) {
      const int i = F(f, c), j = F(f, (c + 1) % 3);
      if (i != j) edges.emplace_back(std::min(i, j), std::max(i, j));
    }
  }

  std::sort(edges.begin(), edges.end());
  for (size_t s = 0; s < edges.size();) {
    size_t e = s;
    while (e < edges.size() && edges[e] == edges[s]) ++e;
    const size_t count = e - s;
    if (count == 1) ++d.boundary_edge_count;
    if (count > 2) ++d.non_manifold_edge_count;
    s = e;
  }

  d.vertex_component = vertex_components(d.vertex_count, F, &d.component_count);
  d.unreferenced_vertex_count = static_cast<int>((d.vertex_component.array() < 0).count());
  return d;
}

}  // namespace sds
