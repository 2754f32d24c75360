// SPDX-License-Identifier: GPL-3.0-or-later
// Discrete Laplace operators on triangle meshes.
#pragma once

#include "sdstylize/types.h"

namespace sds {

/// Cotangent stiffness matrix C (positive semi-definite): C_ij = -(cot a_ij + cot b_ij) / 2 for an
/// edge ij, C_ii = -sum_j C_ij. Degenerate faces contribute nothing, so a few slivers cannot
/// poison the heat solve of the bone weights.
SparseMatrix cotangent_stiffness(const Vertices& V, const Faces& F);

/// Lumped (barycentric) vertex areas: one third of the area of every incident face.
Eigen::VectorXd barycentric_areas(const Vertices& V, const Faces& F);

/// Uniform ("umbrella") Laplacian of Eq. 10: (L x)_i = x_i - mean of x over the one-ring of i.
/// Rows of vertices without neighbours are zero.
SparseMatrix uniform_laplacian(int vertex_count, const Faces& F);

/// Mean length of the mesh's edges (each edge counted once).
double mean_edge_length(const Vertices& V, const Faces& F);

/// Total surface area.
double surface_area(const Vertices& V, const Faces& F);

}  // namespace sds
