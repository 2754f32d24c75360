// SPDX-License-Identifier: GPL-3.0-or-later
// Discrete Laplace operators on triangle meshes.
#pragma once

#include "sdstylize/types.h"

namespace sds {

/// Pattern of the one-ring: column i holds i itself and its neighbours through the faces, sorted
/// (all values 0). Every operator below that couples only neighbours is stored on this pattern,
/// so that one symbolic Cholesky analysis serves them all (explicit zeros where, say, only a
/// degenerate face joins two vertices).
SparseMatrix vertex_star(int vertex_count, const Faces& F);

/// Cotangent stiffness matrix C (positive semi-definite): C_ij = -(cot a_ij + cot b_ij) / 2 for an
/// edge ij, C_ii = -sum_j C_ij. Degenerate faces contribute nothing, so a few slivers cannot
/// poison the heat solve of the bone weights.
SparseMatrix cotangent_stiffness(const Vertices& V, const Faces& F);
/// The same on the pattern `star` = vertex_star(V.rows(), F).
SparseMatrix cotangent_stiffness(const Vertices& V, const Faces& F, const SparseMatrix& star);

/// Lumped (barycentric) vertex areas: one third of the area of every incident face.
Eigen::VectorXd barycentric_areas(const Vertices& V, const Faces& F);

/// Uniform ("umbrella") Laplacian of Eq. 10: (L x)_i = x_i - mean of x over the one-ring of i.
/// Rows of vertices without neighbours are zero.
SparseMatrix uniform_laplacian(int vertex_count, const Faces& F);
/// The same on the pattern `star` = vertex_star(n, F) (explicit zero diagonals where isolated).
SparseMatrix uniform_laplacian(const SparseMatrix& star);

/// Pattern of L^T diag(s) L + diag(d) for the uniform Laplacian L of `star`: column k holds the
/// vertices within two rings of k.
SparseMatrix two_ring_pattern(const SparseMatrix& star);

/// Fills A (two_ring_pattern(star)) with L^T diag(s) L + diag(d), L = uniform_laplacian(star),
/// Lt its transpose. Column k sums s_i L_ik (row i of L) over the vertices i of its one-ring:
/// a few dozen products per column instead of two general sparse products (5 s at 1M vertices).
void fill_smoothing_matrix(const SparseMatrix& L, const SparseMatrix& Lt, const Eigen::VectorXd& s,
                           const Eigen::VectorXd& d, SparseMatrix& A);

/// Mean length of the mesh's edges (each edge counted once).
double mean_edge_length(const Vertices& V, const Faces& F);
/// The same with `star` = vertex_star(V.rows(), F).
double mean_edge_length(const Vertices& V, const SparseMatrix& star);

/// Total surface area.
double surface_area(const Vertices& V, const Faces& F);

}  // namespace sds
