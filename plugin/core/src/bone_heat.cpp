// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/bone_heat.h"

#include "sdstylize/folds.h"
#include "sdstylize/laplacian.h"
#include "sdstylize/mesh_diagnosis.h"
#include "sdstylize/sparse_cholesky.h"
#include "sdstylize/subdivision.h"

#include <algorithm>
#include <array>
#include <limits>
#include <numeric>
#include <vector>

namespace sds {

BoneVisibility bone_visibility(const Vertices& V, const Faces& F, const Skeleton& skeleton,
                               const TriangleBVH& bvh) {
  const int n = static_cast<int>(V.rows());
  const int m = skeleton.layout->bone_count();
  const double diagonal = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  const double min_distance = 1e-6 * diagonal;
  constexpr double kTie = 1e-9;       // relative distance difference still counted as a tie
  constexpr double kCone = 0.5;       // cos 60 degrees
  constexpr double kConeReach = 2.0;  // how much farther a bone in the cone may be

  if (m > 32) throw Error("internal: bone heat supports at most 32 bones");
  const int head = skeleton.layout->head_bone;
  BoneVisibility result;
  result.bone_count = m;
  int component_count = 0;
  const Eigen::VectorXi component = vertex_components(n, F, &component_count);

  // Area-weighted vertex normals, used as lines (either winding works).
  Vertices normal = Vertices::Zero(n, 3);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d c = face_normal(V, F, f);
    for (int k = 0; k < 3; ++k) normal.row(F(f, k)) += c.transpose();
  }

  // Nearest visible bones of each vertex; ties stored per vertex as a bitmask.
  std::vector<double>& visible_distance = result.visible_distance;
  std::vector<double>& any_distance = result.nearest_distance;
  std::vector<unsigned>& visible_mask = result.visible;
  std::vector<unsigned>& any_mask = result.nearest;
  visible_distance.assign(n, 0.0);
  any_distance.assign(n, 0.0);
  visible_mask.assign(n, 0u);
  any_mask.assign(n, 0u);
#pragma omp parallel for schedule(dynamic, 256)
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d v = V.row(i);
    std::array<std::pair<double, int>, 32> order;
    std::array<Eigen::Vector3d, 32> nearest;
    for (int j = 0; j < m; ++j) {
      const Eigen::Vector3d a = skeleton.a(j), b = skeleton.b(j);
      nearest[j] = a + segment_parameter(v, a, b) * (b - a);
      order[j] = {(v - nearest[j]).norm(), j};
    }
    std::sort(order.begin(), order.begin() + m);
    any_distance[i] = std::max(order[0].first, min_distance);
    for (int r = 0; r < m && order[r].first <= order[0].first * (1 + kTie); ++r)
      any_mask[i] |= 1u << order[r].second;
    if (component[i] < 0) continue;
    // A bone qualifies when the segment to it crosses no triangle. Among qualifying bones not
    // much farther than the nearest, prefer those the segment leaves the surface towards within
    // 60 degrees of the normal (Pinocchio's cone test): a belly vertex beside a thigh sees the
    // thigh sideways and belongs to the spine. Not much farther: near a joint that sits at the
    // surface (the crown's head_top) every vertex sees its bone sideways, and the next bone
    // (the neck) would take the whole top of the head.
    const Eigen::Vector3d n_i = normal.row(i);
    unsigned tested = 0, visible = 0;
    auto sees = [&](int j) {
      if (!(tested & (1u << j))) {
        tested |= 1u << j;
        if (!bvh.segment_hits(v, nearest[j], i)) visible |= 1u << j;
      }
      return (visible & (1u << j)) != 0;
    };
    auto search = [&](bool cone, double reach, unsigned& mask) {
      double best = -1.0;
      for (int r = 0; r < m; ++r) {
        const auto [d, j] = order[r];
        if (d > reach || (best >= 0 && d > best * (1 + kTie))) break;
        const Eigen::Vector3d to_vertex = v - nearest[j];
        if (cone && !(std::abs(to_vertex.dot(n_i)) >= kCone * to_vertex.norm() * n_i.norm()))
          continue;
        if (!sees(j)) continue;
        if (best < 0) best = d;
        mask |= 1u << j;
      }
      return best;
    };
    unsigned mask = 0, cone_mask = 0;
    double best = search(false, std::numeric_limits<double>::infinity(), mask);
    if (best < 0) continue;
    const double cone_best = search(true, kConeReach * best, cone_mask);
    if (cone_best >= 0) {
      best = cone_best;
      mask = cone_mask;
    }
    // A vertex whose nearest point is the head joint, shared by the head bone and the neck, is
    // the back of the skull (a quadruped's ears, behind its head joint): it is the head's.
    // (A layout without a head bone has head -1.)
    if (head >= 0 && (mask & (1u << head))) mask = 1u << head;
    visible_mask[i] = mask;
    visible_distance[i] = std::max(best, min_distance);
  }
  std::vector<char> component_sees(component_count, 0);
  for (int i = 0; i < n; ++i)
    if (component[i] >= 0 && visible_mask[i]) component_sees[component[i]] = 1;
  result.fallback_components =
      static_cast<int>(std::count(component_sees.begin(), component_sees.end(), 0));
  result.detached.resize(n);
  for (int i = 0; i < n; ++i)
    result.detached[i] = component[i] < 0 || !component_sees[component[i]];
  return result;
}

BoneHeat bone_heat_weights(const Vertices& V, const Faces& F, const SparseMatrix& star,
                           const BoneVisibility& visibility, SparseCholesky& solver,
                           const BoneHeatOptions& options) {
  const int n = static_cast<int>(V.rows());
  const int m = visibility.bone_count;
  const std::vector<unsigned>& visible_mask = visibility.visible;
  const std::vector<unsigned>& any_mask = visibility.nearest;
  BoneHeat result;
  result.fallback_components = visibility.fallback_components;
  result.detached = visibility.detached;

  // Heat H and source p per vertex: visible nearest bones, or the fallbacks described above.
  SparseMatrix A = cotangent_stiffness(V, F, star);  // becomes C + H
  const Eigen::VectorXd area = barycentric_areas(V, F);
  const double mean_area = area.sum() / std::max(1, n);
  Eigen::VectorXd heat = Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd source = Eigen::MatrixXd::Zero(n, m);
  for (int i = 0; i < n; ++i) {
    // Loose: no non-degenerate face, so no diffusion reaches it; it must take a bone itself.
    double& diagonal = A.coeffRef(i, i);
    const bool loose = !(diagonal > 0);
    unsigned mask = visible_mask[i];
    double d = visibility.visible_distance[i];
    if (result.detached[i] || (loose && !mask)) {
      mask = any_mask[i];
      d = visibility.nearest_distance[i];
    }
    if (!mask) {
      ++result.hidden_vertices;
      continue;
    }
    const double a = loose ? mean_area : area[i];
    heat[i] = a * options.heat / (d * d);
    diagonal += heat[i];
    const int ties = __builtin_popcount(mask);
    for (int j = 0; j < m; ++j)
      if (mask & (1u << j)) source(i, j) = heat[i] / ties;
  }

  solver.factor(A, "bone heat");
  const Eigen::MatrixXd W = solver.solve(source);

  // Soft threshold: max(w - cut, 0), renormalised. A hard cut would make the weights jump by
  // the cut where they cross it, and the targets with them by cut * (difference of the bones'
  // targets): a 1% neck weight on a camel's lip, unscaled head against a shrunk neck, folds it.
  // Rows of the weights in place, in parallel (one row per vertex, its bones in order).
  WeightMatrix& weights = result.weights;
  weights.resize(n, m);
  int* start = weights.outerIndexPtr();
  bool finite = true;
#pragma omp parallel for schedule(static) reduction(&& : finite)
  for (int i = 0; i < n; ++i) {
    int count = 0;
    for (int j = 0; j < m; ++j) count += W(i, j) > options.min_weight;
    start[i + 1] = count;
    finite = finite && count > 0;
  }
  if (!finite)
    throw Error(
        "the bone weights are not finite (the heat solve failed); check the mesh for "
        "isolated or duplicated parts");
  for (int i = 0; i < n; ++i) start[i + 1] += start[i];
  weights.resizeNonZeros(start[n]);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < n; ++i) {
    double sum = 0.0;
    for (int j = 0; j < m; ++j) sum += std::max(W(i, j) - options.min_weight, 0.0);
    int k = start[i];
    for (int j = 0; j < m; ++j)
      if (W(i, j) > options.min_weight) {
        weights.innerIndexPtr()[k] = j;
        weights.valuePtr()[k++] = (W(i, j) - options.min_weight) / sum;
      }
  }
  return result;
}

BoneHeat bone_heat_weights(const Vertices& V, const Faces& F, const Skeleton& skeleton,
                           const TriangleBVH& bvh, const BoneHeatOptions& options) {
  SparseCholesky solver;
  return bone_heat_weights(V, F, vertex_star(static_cast<int>(V.rows()), F),
                           bone_visibility(V, F, skeleton, bvh), solver, options);
}

BoneHeat surface_bone_heat_weights(const Vertices& V, const Faces& F, const Skeleton& skeleton,
                                   const BoneHeatOptions& options) {
  Vertices V_fine = V;
  Faces F_fine = F;
  int levels = 0;
  while (levels < kWeightSubdivisionLevels && V_fine.rows() < kWeightVertices &&
         F_fine.rows() > 0) {
    midpoint_subdivision(Vertices(V_fine), Faces(F_fine), 1, V_fine, F_fine);
    ++levels;
  }
  const BoneVisibility visibility =
      bone_visibility(V_fine, F_fine, skeleton, TriangleBVH(V_fine, F_fine));
  SparseCholesky solver;
  BoneHeat heat =
      bone_heat_weights(V_fine, F_fine, vertex_star(static_cast<int>(V_fine.rows()), F_fine),
                        visibility, solver, options);
  if (levels == 0) return heat;
  heat.subdivision_levels = levels;
  heat.fine_dominant.setZero(V_fine.rows());
  for (int i = 0; i < heat.weights.outerSize(); ++i) {
    double best = -1;
    for (WeightMatrix::InnerIterator it(heat.weights, i); it; ++it)
      if (it.value() > best) {
        best = it.value();
        heat.fine_dominant[i] = static_cast<int>(it.col());
      }
  }
  const int n = static_cast<int>(V.rows());
  heat.weights = WeightMatrix(heat.weights.topRows(n));
  heat.detached.resize(static_cast<size_t>(n));
  heat.hidden_vertices = 0;  // of V's own vertices
  for (int i = 0; i < n; ++i) heat.hidden_vertices += !heat.detached[i] && !visibility.visible[i];
  return heat;
}

}  // namespace sds
