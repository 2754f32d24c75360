// SPDX-License-Identifier: GPL-3.0-or-later
// What the stylization needs to know about a triangle mesh before it touches it.
#pragma once

#include "sdstylize/types.h"

#include <vector>

namespace sds {

struct MeshDiagnosis {
  int vertex_count = 0;
  int face_count = 0;
  /// Connected components of the faces (unreferenced vertices are not a component).
  int component_count = 0;
  int unreferenced_vertex_count = 0;
  /// Faces with a repeated index or (numerically) zero area.
  int degenerate_face_count = 0;
  /// Edges shared by more than two faces.
  int non_manifold_edge_count = 0;
  /// Edges of exactly one face (holes).
  int boundary_edge_count = 0;
  /// Component id of each vertex, -1 for unreferenced vertices.
  Eigen::VectorXi vertex_component;
  /// Length of the bounding box diagonal.
  double diagonal = 0.0;
};

/// Checks what no algorithm here can work with (no vertices or faces, a face index out of range,
/// a non-finite coordinate, all vertices at one point) and throws Error naming it and the fix.
/// Returns the bounding-box diagonal.
double check_mesh_input(const Vertices& V, const Faces& F);

/// Diagnoses a mesh. Throws Error for what no algorithm here can work with: no vertices or
/// faces, a face index out of range, a non-finite coordinate. Everything else is reported, and
/// the caller decides what to warn about.
MeshDiagnosis diagnose_mesh(const Vertices& V, const Faces& F);

/// Connected component of each vertex through the faces (-1 for unreferenced vertices);
/// `count` receives the number of components.
Eigen::VectorXi vertex_components(int vertex_count, const Faces& F, int* count);

/// Root of i in a union-find forest (`parent[r] == r` at a root), halving the path on the way.
int find_root(std::vector<int>& parent, int i);

/// True when face f has a repeated index or an area below (1e-12 * diagonal)^2.
bool is_degenerate_face(const Vertices& V, const Faces& F, int f, double diagonal);

}  // namespace sds
