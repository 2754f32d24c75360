// SPDX-License-Identifier: GPL-3.0-or-later
// What the embedding keeps of the input mesh: its large components, simplified when dense.
#include "sdstylize/embedding.h"
#include "sdstylize/laplacian.h"
#include "sdstylize/mesh_diagnosis.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <unordered_map>
#include <vector>

namespace sds {
namespace {

/// Merges the vertices of each cubic cell of side `cell` into their mean and keeps the faces
/// whose corners land in three different cells, with their component. Faces of a component
/// that now coincide cancel in pairs, so that crossing parities, hence the inside volume, are
/// unchanged.
void cluster_vertices(const Vertices& V, const Faces& F, const Eigen::VectorXi& face_component,
                      double cell, Vertices* out_V, Faces* out_F, Eigen::VectorXi* out_component) {
  const Eigen::RowVector3d lo = V.colwise().minCoeff();
  std::unordered_map<long long, int> cell_of;
  std::vector<int> remap(V.rows());
  std::vector<Eigen::RowVector3d> sum;
  std::vector<int> count;
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const Eigen::Array3d c = ((V.row(i) - lo) / cell).array().floor();
    const long long key =
        (static_cast<long long>(c[0]) * 2097152LL + static_cast<long long>(c[1])) * 2097152LL +
        static_cast<long long>(c[2]);
    auto [it, fresh] = cell_of.emplace(key, static_cast<int>(sum.size()));
    if (fresh) {
      sum.emplace_back(Eigen::RowVector3d::Zero());
      count.push_back(0);
    }
    remap[i] = it->second;
    sum[it->second] += V.row(i);
    ++count[it->second];
  }
  out_V->resize(static_cast<Eigen::Index>(sum.size()), 3);
  for (size_t c = 0; c < sum.size(); ++c) out_V->row(c) = sum[c] / count[c];

  // Component, sorted corners, then the face's position.
  std::vector<std::array<int, 5>> faces;
  faces.reserve(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    std::array<int, 5> t = {face_component[f], remap[F(f, 0)], remap[F(f, 1)], remap[F(f, 2)],
                            static_cast<int>(f)};
    if (t[1] == t[2] || t[2] == t[3] || t[1] == t[3]) continue;
    std::sort(t.begin() + 1, t.begin() + 4);
    faces.push_back(t);
  }
  std::sort(faces.begin(), faces.end());
  std::vector<int> kept;
  for (size_t s = 0; s < faces.size();) {
    size_t e = s;
    while (e < faces.size() && std::equal(faces[e].begin(), faces[e].begin() + 4, faces[s].begin()))
      ++e;
    if ((e - s) % 2 == 1) kept.push_back(faces[s][4]);
    s = e;
  }
  std::sort(kept.begin(), kept.end());
  out_F->resize(static_cast<Eigen::Index>(kept.size()), 3);
  out_component->resize(static_cast<Eigen::Index>(kept.size()));
  for (size_t k = 0; k < kept.size(); ++k) {
    for (int c = 0; c < 3; ++c) (*out_F)(k, c) = remap[F(kept[k], c)];
    (*out_component)[k] = face_component[kept[k]];
  }
}

/// F without repeats of a face (the same three vertices, in either orientation), keeping each
/// first one. A doubled face is one surface to the user; to the inside test's crossing parity it
/// would be two, and a mesh with every face doubled would enclose nothing.
Faces unique_faces(const Faces& F, int* duplicates) {
  std::vector<std::array<int, 4>> sorted(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    sorted[f] = {F(f, 0), F(f, 1), F(f, 2), static_cast<int>(f)};
    std::sort(sorted[f].begin(), sorted[f].begin() + 3);
  }
  std::sort(sorted.begin(), sorted.end());
  std::vector<int> first;
  for (size_t s = 0; s < sorted.size(); ++s)
    if (s == 0 || !std::equal(sorted[s].begin(), sorted[s].begin() + 3, sorted[s - 1].begin()))
      first.push_back(sorted[s][3]);
  std::sort(first.begin(), first.end());
  *duplicates = static_cast<int>(F.rows()) - static_cast<int>(first.size());
  Faces out(static_cast<Eigen::Index>(first.size()), 3);
  for (size_t k = 0; k < first.size(); ++k) out.row(k) = F.row(first[k]);
  return out;
}

}  // namespace

PreparedMesh prepare_mesh(const Vertices& V, const Faces& all_faces, int vertex_budget,
                          double min_fraction, std::vector<std::string>* notes) {
  std::vector<std::string> ignored;
  if (!notes) notes = &ignored;
  int duplicates = 0;
  const Faces F = unique_faces(all_faces, &duplicates);
  if (duplicates > 0)
    notes->push_back("ignored " + std::to_string(duplicates) +
                     " duplicate faces for the skeleton (faces given twice, as Filters > Cleaning "
                     "and Repairing > Remove Duplicate Faces would)");
  const MeshDiagnosis d = diagnose_mesh(V, F);
  if (d.boundary_edge_count > 0 || d.non_manifold_edge_count > 0)
    notes->push_back("the mesh has " + std::to_string(d.boundary_edge_count) + " boundary and " +
                     std::to_string(d.non_manifold_edge_count) +
                     " non-manifold edges: the inside is decided by a vote of three ray "
                     "directions, so small holes do not matter");

  // Components by the size of their bounding box: small parts (eyes, teeth, props) would only
  // add spurious branches. Large ones, even overlapping, make up the volume together.
  std::vector<Eigen::RowVector3d> lo(d.component_count, Eigen::RowVector3d::Constant(INFINITY));
  std::vector<Eigen::RowVector3d> hi(d.component_count, Eigen::RowVector3d::Constant(-INFINITY));
  for (Eigen::Index i = 0; i < V.rows(); ++i) {
    const int c = d.vertex_component[i];
    if (c < 0) continue;
    lo[c] = lo[c].cwiseMin(V.row(i));
    hi[c] = hi[c].cwiseMax(V.row(i));
  }
  std::vector<int> keep_component(d.component_count, 0);
  int dropped = 0;
  for (int c = 0; c < d.component_count; ++c) {
    const double diagonal = (hi[c] - lo[c]).norm();
    keep_component[c] = diagonal >= min_fraction * d.diagonal && diagonal > 0;
    dropped += !keep_component[c];
  }
  if (dropped > 0)
    notes->push_back("ignored " + std::to_string(dropped) + " of " +
                     std::to_string(d.component_count) + " components smaller than " +
                     std::to_string(static_cast<int>(100 * min_fraction)) +
                     "% of the mesh's bounding box (floating details)");

  // Compact vertices and faces of the kept components.
  std::vector<int> new_index(V.rows(), -1);
  int vertex_count = 0;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (d.vertex_component[i] >= 0 && keep_component[d.vertex_component[i]])
      new_index[i] = vertex_count++;
  Vertices KV(vertex_count, 3);
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (new_index[i] >= 0) KV.row(new_index[i]) = V.row(i);
  int face_count = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) face_count += new_index[F(f, 0)] >= 0;
  Faces KF(face_count, 3);
  Eigen::VectorXi component(face_count);
  std::vector<int> component_id(d.component_count, -1);
  int components = 0;
  for (Eigen::Index f = 0, k = 0; f < F.rows(); ++f) {
    if (new_index[F(f, 0)] < 0) continue;
    for (int c = 0; c < 3; ++c) KF(k, c) = new_index[F(f, c)];
    int& id = component_id[d.vertex_component[F(f, 0)]];
    if (id < 0) id = components++;
    component[k++] = id;
  }

  PreparedMesh out;
  if (vertex_budget > 0 && vertex_count > vertex_budget) {
    // A surface of area A sampled at cell size s has about A / s^2 vertices.
    const double cell = std::sqrt(surface_area(KV, KF) / vertex_budget);
    cluster_vertices(KV, KF, component, cell, &out.V, &out.F, &out.face_component);
    notes->push_back("simplified the mesh from " + std::to_string(vertex_count) + " to " +
                     std::to_string(out.V.rows()) +
                     " vertices by vertex clustering for the embedding (vertex budget " +
                     std::to_string(vertex_budget) + ")");
  } else {
    out.V = std::move(KV);
    out.F = std::move(KF);
    out.face_component = std::move(component);
  }
  if (out.F.rows() == 0) throw Error("the mesh has no triangles left to embed a skeleton in");
  out.component_count = components;
  return out;
}

}  // namespace sds
