// SPDX-License-Identifier: GPL-3.0-or-later
// Game and web characters duplicate a vertex along every UV and hard-normal seam (one position,
// several indices), and STL-like exports give every face its own three. The stylization works on
// the mesh with those copies merged, so both sides of a seam are one surface, and gives every copy
// the same output position.
#pragma once

#include "sdstylize/types.h"

#include <vector>

namespace sds {

/// The mesh with coincident vertices merged, and the map back to the caller's vertices.
struct WeldedMesh {
  Vertices V;                 // one row per distinct position, in order of first appearance
  Faces F;                    // the caller's faces on V, less those a merge made degenerate
                              // (a repeated index) and repeats of one triangle (either winding)
  Eigen::VectorXi welded_of;  // caller's vertex -> row of V
  int merged_vertices = 0;    // caller's vertices that became a copy of an earlier one
  int collapsed_faces = 0;    // caller's faces left out of F: a repeated corner once welded
  int repeated_faces = 0;     // and repeats of a triangle kept once

  /// Per-welded-vertex values (rows) spread back to the caller's vertices: every copy of a
  /// position gets bit-identical rows.
  template <class Matrix>
  Matrix unweld(const Matrix& welded) const {
    Matrix out(welded_of.size(), welded.cols());
    for (Eigen::Index i = 0; i < welded_of.size(); ++i) out.row(i) = welded.row(welded_of[i]);
    return out;
  }
  /// Per-vertex rows of the caller's vertices on the welded ones: each takes its first copy's.
  template <class Matrix>
  Matrix first_copy(const Matrix& rows) const {
    Matrix out(V.rows(), rows.cols());
    for (Eigen::Index i = welded_of.size() - 1; i >= 0; --i) out.row(welded_of[i]) = rows.row(i);
    return out;
  }
  /// A per-vertex flag of the caller's vertices on the welded ones: set when any copy has it.
  std::vector<char> any_copy(const std::vector<char>& flags) const;
  /// A per-vertex value of the caller's vertices on the welded ones: the least of the copies'.
  Eigen::VectorXd least_copy(const Eigen::VectorXd& values) const;
};

/// Relative weld tolerance: vertices closer than this fraction of the bounding-box diagonal are
/// one vertex. Exporters write the copies of a seam vertex bit-identical or within float rounding
/// (about 1e-7 of the model's size); distinct vertices of a character are far apart by comparison.
constexpr double kWeldTolerance = 1e-6;

/// Merges vertices within `tolerance` * (bounding-box diagonal) of each other (transitively); each
/// merged vertex takes the position of its first copy. Throws Error like diagnose_mesh for
/// input nothing can work with (no faces, a bad index, a non-finite coordinate).
WeldedMesh weld_vertices(const Vertices& V, const Faces& F, double tolerance = kWeldTolerance);

}  // namespace sds
