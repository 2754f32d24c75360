// SPDX-License-Identifier: GPL-3.0-or-later
// Packed medial spheres, their graph and its extremities (Baran and Popovic, Sec. 3.1).
#include "sdstylize/embedding.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <numeric>
#include <queue>
#include <vector>

namespace sds {
namespace {

/// Spheres smaller than this many cells are not packed: below it the grid cannot tell a limb
/// from a bump of the voxelized surface.
constexpr double kMinRadiusCells = 1.0;
/// More spheres than this only slow the search down.
constexpr int kMaxSpheres = 6000;

Eigen::Vector3i cell_coordinates(const DistanceField& field, int s) {
  return {s % field.size.x(), (s / field.size.x()) % field.size.y(),
          s / (field.size.x() * field.size.y())};
}

/// Inside cells where the field's gradient is discontinuous: the nearest outside cell of the
/// cell and that of a neighbour lie more than 90 degrees apart as seen from the cell, and
/// farther apart than the cell's depth (so that the staircase of the voxelized surface, whose
/// nearest cells jump by a few cells, does not count at depth).
std::vector<int> medial_cells(const DistanceField& field) {
  const int total = field.size.prod();
  const int step[3] = {1, field.size.x(), field.size.x() * field.size.y()};
  std::vector<uint8_t> medial(total, 0);
#pragma omp parallel for schedule(static)
  for (int s = 0; s < total; ++s) {
    if (field.nearest[s] < 0 || field.phi[s] < kMinRadiusCells * field.spacing) continue;
    const Eigen::Vector3i c = cell_coordinates(field, s);
    const Eigen::Vector3i fs = cell_coordinates(field, field.nearest[s]);
    const Eigen::Vector3i a = fs - c;
    const double depth = field.phi[s] / field.spacing;
    const double jump2 = std::max(2.0, depth * depth);
    for (int axis = 0; axis < 3 && !medial[s]; ++axis)
      for (int d = -1; d <= 1; d += 2) {
        const int ca = c[axis] + d;
        if (ca < 0 || ca >= field.size[axis]) continue;
        const int t = s + d * step[axis];
        if (field.nearest[t] < 0) continue;
        const Eigen::Vector3i ft = cell_coordinates(field, field.nearest[t]);
        if ((ft - fs).squaredNorm() <= jump2) continue;
        if (a.dot(ft - c) < 0) {
          medial[s] = 1;
          break;
        }
      }
  }
  std::vector<int> cells;
  for (int s = 0; s < total; ++s)
    if (medial[s]) cells.push_back(s);
  return cells;
}

/// Smallest depth along the segment p -> q, sampled every half cell (stops early once it is
/// below `floor`).
double segment_waist(const DistanceField& field, const Eigen::Vector3d& p, const Eigen::Vector3d& q,
                     double floor) {
  const double length = (q - p).norm();
  const int steps = std::max(1, static_cast<int>(std::ceil(2.0 * length / field.spacing)));
  double waist = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= steps && waist > floor; ++i)
    waist = std::min(waist, field.at(p + (q - p) * (static_cast<double>(i) / steps)));
  return waist;
}

}  // namespace

MedialGraph medial_graph(const DistanceField& field) {
  std::vector<int> cells = medial_cells(field);
  std::stable_sort(cells.begin(), cells.end(),
                   [&](int a, int b) { return field.phi[a] > field.phi[b]; });

  // Greedy packing, largest sphere first; a medial cell inside a chosen sphere is covered.
  std::vector<uint8_t> covered(field.size.prod(), 0);
  std::vector<Eigen::Vector3d> centers;
  std::vector<double> radii;
  const double h = field.spacing;
  for (int s : cells) {
    if (covered[s]) continue;
    if (static_cast<int>(centers.size()) >= kMaxSpheres) break;
    const double r = field.phi[s];
    centers.push_back(field.cell_center(s));
    radii.push_back(r);
    const Eigen::Vector3i c = cell_coordinates(field, s);
    const int reach = static_cast<int>(std::floor(r / h));
    const double r2 = (r / h) * (r / h);
    for (int k = std::max(0, c.z() - reach); k <= std::min(field.size.z() - 1, c.z() + reach); ++k)
      for (int j = std::max(0, c.y() - reach); j <= std::min(field.size.y() - 1, c.y() + reach);
           ++j)
        for (int i = std::max(0, c.x() - reach); i <= std::min(field.size.x() - 1, c.x() + reach);
             ++i) {
          const double d2 = double(i - c.x()) * (i - c.x()) + double(j - c.y()) * (j - c.y()) +
                            double(k - c.z()) * (k - c.z());
          if (d2 <= r2) covered[field.index(i, j, k)] = 1;
        }
  }

  MedialGraph graph;
  const int n = static_cast<int>(centers.size());
  graph.centers.resize(n, 3);
  graph.radii.resize(n);
  for (int i = 0; i < n; ++i) {
    graph.centers.row(i) = centers[i];
    graph.radii[i] = radii[i];
  }
  graph.adjacency.assign(n, {});
  if (n == 0) return graph;

  // Intersecting spheres (or nearly: a thin limb's spheres may miss each other by a cell)
  // whose centres see each other through the inside.
  std::vector<std::vector<std::pair<int, double>>> linked(n);
  const double slack = 1.5 * h;
#pragma omp parallel for schedule(dynamic, 16)
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double d = (centers[i] - centers[j]).norm();
      if (d >= radii[i] + radii[j] + slack) continue;
      const double waist = segment_waist(field, centers[i], centers[j], 0.0);
      if (waist > 0) linked[i].emplace_back(j, waist);
    }
  for (int i = 0; i < n; ++i)
    for (const auto& [j, waist] : linked[i]) {
      const double d = (centers[i] - centers[j]).norm();
      graph.adjacency[i].push_back({j, d, waist});
      graph.adjacency[j].push_back({i, d, waist});
    }

  // Link stray parts (a limb thinner than the smallest sphere somewhere) to the rest by their
  // closest pair of centres whose segment stays inside, or drop them.
  std::vector<int> component(n, -1);
  std::vector<double> volume;
  for (int s = 0; s < n; ++s) {
    if (component[s] >= 0) continue;
    const int id = static_cast<int>(volume.size());
    double v = 0;
    std::vector<int> stack = {s};
    component[s] = id;
    while (!stack.empty()) {
      const int a = stack.back();
      stack.pop_back();
      v += std::pow(radii[a], 3);
      for (const MedialGraph::Link& l : graph.adjacency[a])
        if (component[l.node] < 0) {
          component[l.node] = id;
          stack.push_back(l.node);
        }
    }
    volume.push_back(v);
  }
  const int count = static_cast<int>(volume.size());
  if (count > 1) {
    const int main =
        static_cast<int>(std::max_element(volume.begin(), volume.end()) - volume.begin());
    std::vector<int> joined(count, 0);
    joined[main] = 1;
    std::vector<int> by_volume(count);
    std::iota(by_volume.begin(), by_volume.end(), 0);
    std::stable_sort(by_volume.begin(), by_volume.end(),
                     [&](int a, int b) { return volume[a] > volume[b]; });
    for (int part : by_volume) {
      if (joined[part]) continue;
      double best = std::numeric_limits<double>::infinity();
      int bi = -1, bj = -1;
      for (int i = 0; i < n; ++i) {
        if (component[i] != part) continue;
        for (int j = 0; j < n; ++j) {
          if (!joined[component[j]]) continue;
          const double d = (centers[i] - centers[j]).norm() - radii[i] - radii[j];
          if (d < best && segment_waist(field, centers[i], centers[j], -0.5 * h) > -0.5 * h) {
            best = d;
            bi = i;
            bj = j;
          }
        }
      }
      if (bi < 0) continue;
      const double d = (centers[bi] - centers[bj]).norm();
      const double waist = std::max(0.0, segment_waist(field, centers[bi], centers[bj], -h));
      graph.adjacency[bi].push_back({bj, d, waist});
      graph.adjacency[bj].push_back({bi, d, waist});
      joined[part] = 1;
    }
    // Keep the joined part only.
    std::vector<int> new_index(n, -1);
    int kept = 0;
    for (int i = 0; i < n; ++i)
      if (joined[component[i]]) new_index[i] = kept++;
    if (kept < n) {
      MedialGraph reduced;
      reduced.centers.resize(kept, 3);
      reduced.radii.resize(kept);
      reduced.adjacency.assign(kept, {});
      for (int i = 0; i < n; ++i) {
        if (new_index[i] < 0) continue;
        reduced.centers.row(new_index[i]) = graph.centers.row(i);
        reduced.radii[new_index[i]] = graph.radii[i];
        for (const MedialGraph::Link& l : graph.adjacency[i])
          if (new_index[l.node] >= 0)
            reduced.adjacency[new_index[i]].push_back({new_index[l.node], l.length, l.waist});
      }
      graph = std::move(reduced);
    }
  }
  for (auto& list : graph.adjacency) std::sort(list.begin(), list.end());
  return graph;
}

const MedialGraph::Link* MedialGraph::link(int a, int b) const {
  for (const Link& l : adjacency[a])
    if (l.node == b) return &l;
  return nullptr;
}

namespace {

template <class Cost>
void shortest_paths(const MedialGraph& graph, const std::vector<std::pair<int, double>>& sources,
                    std::vector<double>* distance, std::vector<int>* predecessor, Cost cost) {
  const int n = graph.size();
  distance->assign(n, std::numeric_limits<double>::infinity());
  if (predecessor) predecessor->assign(n, -1);
  using Item = std::pair<double, int>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (const auto& [s, d] : sources)
    if (s >= 0 && s < n && d < (*distance)[s]) {
      (*distance)[s] = d;
      queue.emplace(d, s);
    }
  while (!queue.empty()) {
    const auto [d, a] = queue.top();
    queue.pop();
    if (d > (*distance)[a]) continue;
    for (const MedialGraph::Link& l : graph.adjacency[a]) {
      const int b = l.node;
      const double nd = d + cost(l);
      if (nd < (*distance)[b]) {
        (*distance)[b] = nd;
        if (predecessor) (*predecessor)[b] = a;
        queue.emplace(nd, b);
      }
    }
  }
}

}  // namespace

void graph_distances(const MedialGraph& graph, const std::vector<std::pair<int, double>>& sources,
                     std::vector<double>* distance, std::vector<int>* predecessor) {
  shortest_paths(graph, sources, distance, predecessor,
                 [](const MedialGraph::Link& l) { return l.length; });
}

void thick_paths(const MedialGraph& graph, int source, double floor,
                 std::vector<int>* predecessor) {
  std::vector<double> cost;
  shortest_paths(graph, {{source, 0.0}}, &cost, predecessor, [floor](const MedialGraph::Link& l) {
    return l.length / std::max(l.waist, floor);
  });
}

int graph_center(const MedialGraph& graph) {
  // Double sweep: the farthest node u from the thickest one, the farthest v from u; u -> v is
  // (nearly) a longest path, and the centre is its middle.
  int start = 0;
  graph.radii.maxCoeff(&start);
  std::vector<double> d;
  std::vector<int> back;
  auto farthest = [&](int from) {
    graph_distances(graph, {{from, 0.0}}, &d, &back);
    int best = from;
    for (int v = 0; v < graph.size(); ++v)
      if (std::isfinite(d[v]) && d[v] > d[best]) best = v;
    return best;
  };
  const int u = farthest(start);
  int v = farthest(u);
  const double half = 0.5 * d[v];
  while (back[v] >= 0 && d[back[v]] >= half) v = back[v];
  return v;
}

std::vector<Extremity> graph_extremities(const MedialGraph& graph, double min_persistence) {
  const int n = graph.size();
  if (n == 0) return {};
  const int root = graph_center(graph);
  std::vector<double> d;
  graph_distances(graph, {{root, 0.0}}, &d, nullptr);
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return d[a] > d[b]; });

  // Merge tree of the superlevel sets of d: when two branches meet, the one with the lower
  // peak ends there, and its persistence is its peak's height above the meeting node.
  std::vector<int> parent(n, -1), peak(n, -1);
  std::function<int(int)> find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  std::vector<Extremity> found;
  for (int v : order) {
    if (!std::isfinite(d[v])) continue;
    parent[v] = v;
    peak[v] = v;
    for (const MedialGraph::Link& l : graph.adjacency[v]) {
      const int w = l.node;
      if (parent[w] < 0) continue;
      int a = find(v), b = find(w);
      if (a == b) continue;
      int high = peak[a], low = peak[b];
      if (d[low] > d[high] || (d[low] == d[high] && low < high)) std::swap(high, low);
      // Only the part of the branch beyond the sphere it merges into counts: a bump on the
      // surface of a big sphere is no limb.
      const double persistence = d[low] - d[v] - graph.radii[v];
      if (persistence >= min_persistence && persistence > 0) found.push_back({low, persistence, v});
      parent[b] = a;
      peak[a] = high;
    }
  }
  const int top = order.front();
  if (d[top] >= min_persistence) found.push_back({top, d[top], root});
  std::stable_sort(found.begin(), found.end(), [](const Extremity& a, const Extremity& b) {
    return a.persistence > b.persistence;
  });
  return found;
}

}  // namespace sds
