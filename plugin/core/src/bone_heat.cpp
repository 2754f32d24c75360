// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/bone_heat.h"

#include "sdstylize/laplacian.h"
#include "sdstylize/mesh_diagnosis.h"
#include "sdstylize/sparse_cholesky.h"

#include <algorithm>
#include <array>
#include <numeric>
#include <vector>

namespace sds {

BoneHeat bone_heat_weights(const Vertices& V, const Faces& F, const Skeleton& skeleton,
                           const TriangleBVH& bvh, const BoneHeatOptions& options) {
  const int n = static_cast<int>(V.rows());
  const int m = skeleton.layout->bone_count();
  const double diagonal = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  const double min_distance = 1e-6 * diagonal;
  constexpr double kTie = 1e-9;  // relative distance difference still counted as a tie

  if (m > 32) throw Error("internal: bone heat supports at most 32 bones");
  int component_count = 0;
  const Eigen::VectorXi component = vertex_components(n, F, &component_count);

  // Nearest visible bones of each vertex; ties stored per vertex as a bitmask.
  std::vector<double> visible_distance(n, 0.0), any_distance(n, 0.0);
  std::vector<unsigned> visible_mask(n, 0u), any_mask(n, 0u);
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
    double best = -1.0;
    for (int r = 0; r < m; ++r) {
      const auto [d, j] = order[r];
      if (best >= 0 && d > best * (1 + kTie)) break;
      if (bvh.segment_hits(v, nearest[j], i)) continue;
      if (best < 0) best = d;
      visible_mask[i] |= 1u << j;
    }
    visible_distance[i] = best < 0 ? 0.0 : std::max(best, min_distance);
  }

  BoneHeat result;
  std::vector<char> component_sees(component_count, 0);
  for (int i = 0; i < n; ++i)
    if (component[i] >= 0 && visible_mask[i]) component_sees[component[i]] = 1;
  result.fallback_components =
      static_cast<int>(std::count(component_sees.begin(), component_sees.end(), 0));

  // Heat H and source p per vertex: visible nearest bones, or the fallbacks described above.
  const SparseMatrix C = cotangent_stiffness(V, F);
  const Eigen::VectorXd area = barycentric_areas(V, F);
  const double mean_area = area.sum() / std::max(1, n);
  Eigen::VectorXd heat = Eigen::VectorXd::Zero(n);
  Eigen::MatrixXd source = Eigen::MatrixXd::Zero(n, m);
  for (int i = 0; i < n; ++i) {
    // Loose: no non-degenerate face, so no diffusion reaches it; it must take a bone itself.
    const bool loose = !(C.coeff(i, i) > 0);
    unsigned mask = visible_mask[i];
    double d = visible_distance[i];
    if (component[i] < 0 || !component_sees[component[i]] || (loose && !mask)) {
      mask = any_mask[i];
      d = any_distance[i];
    }
    if (!mask) {
      ++result.hidden_vertices;
      continue;
    }
    const double a = loose ? mean_area : area[i];
    heat[i] = a * options.heat / (d * d);
    const int ties = __builtin_popcount(mask);
    for (int j = 0; j < m; ++j)
      if (mask & (1u << j)) source(i, j) = heat[i] / ties;
  }

  SparseMatrix H(n, n);
  H.setIdentity();
  H.diagonal() = heat;
  const SparseMatrix A = C + H;
  SparseCholesky solver;
  solver.factor(A, "bone heat");
  const Eigen::MatrixXd W = solver.solve(source);

  std::vector<Eigen::Triplet<double>> t;
  t.reserve(static_cast<size_t>(n) * 4);
  for (int i = 0; i < n; ++i) {
    double sum = 0.0;
    for (int j = 0; j < m; ++j)
      if (W(i, j) >= options.min_weight) sum += W(i, j);
    if (!(sum > 0)) {
      // Every weight below the cut (a vertex between many bones): keep its largest.
      int best = 0;
      W.row(i).maxCoeff(&best);
      t.emplace_back(i, best, 1.0);
      continue;
    }
    for (int j = 0; j < m; ++j)
      if (W(i, j) >= options.min_weight) t.emplace_back(i, j, W(i, j) / sum);
  }
  result.weights.resize(n, m);
  result.weights.setFromTriplets(t.begin(), t.end());
  return result;
}

}  // namespace sds
