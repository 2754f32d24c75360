// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/subdivision.h"

#include <algorithm>
#include <unordered_map>
#include <vector>

namespace sds {

void midpoint_subdivision(const Vertices& V, const Faces& F, int levels, Vertices& V_out,
                          Faces& F_out) {
  V_out = V;
  F_out = F;
  for (int level = 0; level < levels; ++level) {
    const Eigen::Index n = V_out.rows();
    std::unordered_map<long long, int> midpoint;
    midpoint.reserve(static_cast<size_t>(F_out.rows()) * 2);
    std::vector<Eigen::Vector3d> added;
    auto split = [&](int a, int b) {
      const long long key = static_cast<long long>(std::min(a, b)) * n + std::max(a, b);
      const auto [it, inserted] = midpoint.emplace(key, static_cast<int>(n + added.size()));
      if (inserted) added.push_back(0.5 * (V_out.row(a) + V_out.row(b)).transpose());
      return it->second;
    };
    Faces finer(4 * F_out.rows(), 3);
    for (Eigen::Index f = 0; f < F_out.rows(); ++f) {
      const int a = F_out(f, 0), b = F_out(f, 1), c = F_out(f, 2);
      const int ab = split(a, b), bc = split(b, c), ca = split(c, a);
      finer.row(4 * f) << a, ab, ca;
      finer.row(4 * f + 1) << ab, b, bc;
      finer.row(4 * f + 2) << ca, bc, c;
      finer.row(4 * f + 3) << ab, bc, ca;
    }
    Vertices grown(n + static_cast<Eigen::Index>(added.size()), 3);
    grown.topRows(n) = V_out;
    for (size_t k = 0; k < added.size(); ++k)
      grown.row(n + static_cast<Eigen::Index>(k)) = added[k].transpose();
    V_out = std::move(grown);
    F_out = std::move(finer);
  }
}

}  // namespace sds
