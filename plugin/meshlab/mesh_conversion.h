// SPDX-License-Identifier: GPL-3.0-or-later
// CMeshO <-> Eigen for the SD stylization filter: live (non-deleted) elements only.
#pragma once

#include <common/ml_document/mesh_model.h>
#include <sdstylize/types.h>

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace sds::meshlab {

struct MeshMatrices {
  Vertices V;
  Faces F;
  std::vector<char> marked;        // vertices of selected faces (the signature marks)
  std::vector<int> vertex_of_row;  // index into m.vert of each row of V
  int selected_faces = 0;
};

/// Copies the live vertices and faces of m; a vertex is marked when a selected face uses it.
MeshMatrices to_matrices(const CMeshO& m);

/// Per-vertex quality of the live vertices, in the rows' order.
Eigen::VectorXd vertex_quality(const CMeshO& m, const MeshMatrices& mm);

/// Per-vertex scalar attributes named kBoneWeightPrefix + a template bone's name
/// ("bone_weight_l_thigh") carry bone weights from outside (use_weight_attributes).
inline const std::string kBoneWeightPrefix = "bone_weight_";

/// Every per-vertex scalar attribute named kBoneWeightPrefix + NAME, as NAME -> values in the rows'
/// order.
std::map<std::string, Eigen::VectorXd> bone_weight_attributes(const CMeshO& m,
                                                              const MeshMatrices& mm);

/// Writes new positions back and updates normals and the bounding box.
void write_positions(CMeshO& m, const MeshMatrices& mm, const Vertices& V);

/// 64-bit FNV-1a digest of bytes, to recognise a mesh (and settings) seen before.
class Digest {
 public:
  void add(const void* data, size_t bytes);
  template <class T>
  void add_value(const T& value) {
    add(&value, sizeof(T));
  }
  uint64_t value() const { return hash_; }

 private:
  uint64_t hash_ = 1469598103934665603ull;
};

}  // namespace sds::meshlab
