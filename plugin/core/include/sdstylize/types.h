// SPDX-License-Identifier: GPL-3.0-or-later
// Matrix types shared by the SD stylization core, and its error type.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/SparseCore>

#include <stdexcept>
#include <string>

namespace sds {

/// One vertex (or joint) per row.
using Vertices = Eigen::Matrix<double, Eigen::Dynamic, 3, Eigen::RowMajor>;
/// One triangle per row, indices into a Vertices matrix.
using Faces = Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor>;
using SparseMatrix = Eigen::SparseMatrix<double>;
/// Per-vertex bone weights: row i holds the (sparse) weights of vertex i.
using WeightMatrix = Eigen::SparseMatrix<double, Eigen::RowMajor>;

/// A problem with the caller's input. The message names the problem and how to fix it.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
};

}  // namespace sds
