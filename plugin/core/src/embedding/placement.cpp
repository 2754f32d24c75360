// SPDX-License-Identifier: GPL-3.0-or-later
// Semantic placement of every joint from the discrete embedding. Baran and Popovic refine the
// joints by minimizing a continuous penalty (Sec. 3.3); their joints then mean "somewhere on
// the medial path". The template here has precise meanings (the head joint at chin level, tips
// at the extremities...), so each joint is placed by a local rule on the limb's axis, the curve
// through the centroids of the cross-sections of the distance field along the chain.
#include "sdstylize/embedding.h"

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <tuple>
#include <utility>
#include <vector>

namespace sds {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// A cross-section: the part of a plane inside the shape that is connected to a point.
struct Section {
  double area = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  bool bounded = false;  // the region does not reach the window's border
  double radius() const { return std::sqrt(area / M_PI); }
};

/// The cross-section through `p` across `normal`, sampled on a square window of half-side
/// `window`. With `stop_at_border`, a region that reaches the window's border is left
/// unfinished: only `bounded` is then meaningful. `probes` (points of other chains) that fall
/// in the region make it unbounded: it is not one limb's alone.
Section cross_section(const DistanceField& field, const Eigen::Vector3d& p,
                      const Eigen::Vector3d& normal, double window,
                      const std::vector<Eigen::Vector3d>* probes = nullptr,
                      bool stop_at_border = false) {
  Section s;
  const Eigen::Vector3d n = normal.normalized();
  const Eigen::Vector3d e1 = n.unitOrthogonal(), e2 = n.cross(e1);
  const double step = std::max(field.spacing * 0.75, window / 32.0);
  const int m = std::max(2, static_cast<int>(std::ceil(window / step)));
  const int w = 2 * m + 1;
  // Sampled on demand: a limb's section costs its own area, not the window's.
  std::vector<char> state(w * w, 0);  // 0 unknown, 1 inside, 2 outside, 3 reached
  auto inside = [&](int c) {
    if (state[c] == 0) {
      const int i = c % w, j = c / w;
      state[c] = field.at(p + step * ((i - m) * e1 + (j - m) * e2)) > 0 ? 1 : 2;
    }
    return state[c] == 1;
  };
  int seed = m + w * m;
  if (!inside(seed)) {
    // The point may sit a sample off a thin part: take the nearest inside sample close by.
    seed = -1;
    for (int r = 1; r <= 2 && seed < 0; ++r)
      for (int j = m - r; j <= m + r && seed < 0; ++j)
        for (int i = m - r; i <= m + r; ++i)
          if (inside(i + w * j)) {
            seed = i + w * j;
            break;
          }
    if (seed < 0) return s;
  }
  std::vector<int> stack = {seed};
  state[seed] = 3;
  int count = 0;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  bool border = false;
  while (!stack.empty() && !(border && stop_at_border)) {
    const int c = stack.back();
    stack.pop_back();
    const int i = c % w, j = c / w;
    ++count;
    sum += Eigen::Vector2d(i - m, j - m);
    if (i == 0 || j == 0 || i == w - 1 || j == w - 1) border = true;
    const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
    for (int k = 0; k < 4; ++k) {
      const int a = i + di[k], b = j + dj[k];
      if (a < 0 || b < 0 || a >= w || b >= w) continue;
      const int d = a + w * b;
      if (state[d] != 3 && inside(d)) {
        state[d] = 3;
        stack.push_back(d);
      }
    }
  }
  s.area = count * step * step;
  const Eigen::Vector2d mean = sum / count;
  s.centroid = p + step * (mean.x() * e1 + mean.y() * e2);
  s.bounded = !border;
  if (probes && s.bounded)
    for (const Eigen::Vector3d& q : *probes) {
      const Eigen::Vector3d d = q - p;
      if (std::abs(d.dot(n)) > step) continue;
      const int i = static_cast<int>(std::lround(d.dot(e1) / step)) + m;
      const int j = static_cast<int>(std::lround(d.dot(e2) / step)) + m;
      if (i >= 0 && j >= 0 && i < w && j < w && state[i + w * j] == 3) {
        s.bounded = false;
        break;
      }
    }
  return s;
}

/// Points along a limb, from its junction to its extremity, recentred in its cross-sections.
struct Axis {
  std::vector<Eigen::Vector3d> points;
  std::vector<double> radius;  // of the cross-section (equivalent disc), or the field depth
  std::vector<char> bounded;   // the cross-section is the limb's alone
  std::vector<double> arclength;

  int size() const { return static_cast<int>(points.size()); }
  Eigen::Vector3d tangent(int i, int half) const {
    const int a = std::max(0, i - half), b = std::min(size() - 1, i + half);
    const Eigen::Vector3d d = points[b] - points[a];
    return d.norm() > 0 ? Eigen::Vector3d(d.normalized()) : Eigen::Vector3d::UnitY();
  }
  /// Point at arc length s (clamped).
  Eigen::Vector3d at(double s) const {
    if (s <= 0) return points.front();
    for (int i = 1; i < size(); ++i)
      if (arclength[i] >= s) {
        const double t = (s - arclength[i - 1]) / std::max(arclength[i] - arclength[i - 1], 1e-300);
        return points[i - 1] + t * (points[i] - points[i - 1]);
      }
    return points.back();
  }
  double length() const { return arclength.empty() ? 0 : arclength.back(); }
  void measure() {
    arclength.assign(size(), 0.0);
    for (int i = 1; i < size(); ++i)
      arclength[i] = arclength[i - 1] + (points[i] - points[i - 1]).norm();
  }
};

std::vector<int> graph_path(const std::vector<int>& predecessor, int from, int to) {
  std::vector<int> path;
  for (int v = to; v >= 0 && static_cast<int>(path.size()) <= static_cast<int>(predecessor.size());
       v = predecessor[v]) {
    path.push_back(v);
    if (v == from) break;
  }
  std::reverse(path.begin(), path.end());
  return path;
}

/// The axis of the chain through the graph nodes `path` (junction first): resampled every
/// cell, recentred twice in the cross-sections across its smoothed tangent where they are the
/// limb's own, then smoothed.
Axis limb_axis(const DistanceField& field, const MedialGraph& graph, const std::vector<int>& path) {
  Axis axis;
  const double h = field.spacing;
  std::vector<Eigen::Vector3d> raw;
  for (int v : path) raw.push_back(graph.centers.row(v).transpose());
  if (raw.size() == 1) raw.push_back(raw.front());
  for (size_t i = 0; i + 1 < raw.size(); ++i) {
    const double len = (raw[i + 1] - raw[i]).norm();
    const int steps = std::max(1, static_cast<int>(std::ceil(len / h)));
    for (int k = 0; k < steps; ++k)
      axis.points.push_back(raw[i] + (raw[i + 1] - raw[i]) * (double(k) / steps));
  }
  axis.points.push_back(raw.back());
  const int n = axis.size();
  axis.radius.assign(n, h);
  axis.bounded.assign(n, 0);
  for (int pass = 0; pass < 2; ++pass) {
    axis.measure();
    std::vector<Eigen::Vector3d> centred = axis.points;
#pragma omp parallel for schedule(dynamic, 8)
    for (int i = 0; i < n; ++i) {
      const double depth = std::max(field.at(axis.points[i]), h);
      const int half = std::max(2, static_cast<int>(std::ceil(1.5 * depth / h)));
      const Section s = cross_section(field, axis.points[i], axis.tangent(i, half),
                                      3.0 * depth + 2 * h, nullptr, true);
      axis.bounded[i] = s.bounded && s.area > 0;
      axis.radius[i] = axis.bounded[i] ? s.radius() : depth;
      if (axis.bounded[i]) centred[i] = s.centroid;
    }
    // Light smoothing keeps the recentred points from zigzagging by a sample.
    for (int i = 1; i + 1 < n; ++i)
      axis.points[i] = 0.25 * centred[i - 1] + 0.5 * centred[i] + 0.25 * centred[i + 1];
    axis.points.front() = centred.front();
    axis.points.back() = centred.back();
  }
  axis.measure();
  return axis;
}

/// Where the ray from p along d leaves the shape.
Eigen::Vector3d exit_point(const DistanceField& field, const Eigen::Vector3d& p,
                           const Eigen::Vector3d& d, double reach) {
  const double step = 0.5 * field.spacing;
  double t = 0;
  while (t < reach && field.at(p + (t + step) * d) > 0) t += step;
  return p + t * d;
}

/// Least-squares polyline through the axis samples [first, last] with fixed ends and two free
/// breakpoints, pulled towards the fractions `prior` of the polyline's length: the limb's two
/// middle joints where it bends, where the template expects them where it is straight. No
/// breakpoint is the start itself (an arm starts at its first sample): the bone would have no
/// length. A range too short for two breakpoints (a stump that noise left of a limb) gets them
/// on the straight line at the prior's fractions.
std::pair<Eigen::Vector3d, Eigen::Vector3d> fit_bends(const Axis& axis, int first, int last,
                                                      const Eigen::Vector3d& start,
                                                      const Eigen::Vector3d& end,
                                                      const double prior[2], double prior_weight) {
  const int n = last - first + 1;
  const double span = std::max(axis.arclength[last] - axis.arclength[first], 1e-300);
  auto segment_distance2 = [](const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                              const Eigen::Vector3d& b) {
    const Eigen::Vector3d ab = b - a;
    const double l2 = ab.squaredNorm();
    const double t = l2 > 0 ? std::clamp((p - a).dot(ab) / l2, 0.0, 1.0) : 0.0;
    return (p - a - t * ab).squaredNorm();
  };
  // Candidate breakpoints on a coarse index lattice keep the search quadratic and small.
  const int stride = std::max(1, n / 60);
  double best = kInf;
  int bi = first + n / 3, bj = first + 2 * n / 3;
  for (int i = first; i < last; i += stride)
    for (int j = i + 1; j < last; j += stride) {
      const Eigen::Vector3d a = axis.points[i], b = axis.points[j];
      if (a == start) continue;
      double e = 0;
      for (int k = first; k <= last; k += std::max(1, stride / 2)) {
        const Eigen::Vector3d& p = axis.points[k];
        const double d = k <= i   ? segment_distance2(p, start, a)
                         : k <= j ? segment_distance2(p, a, b)
                                  : segment_distance2(p, b, end);
        e += d;
      }
      e /= (span * span) * (n / std::max(1, stride / 2) + 1);
      const double l0 = (a - start).norm(), l1 = (b - a).norm(), l2 = (end - b).norm();
      const double total = std::max(l0 + l1 + l2, 1e-300);
      const double fi = l0 / total, fj = (l0 + l1) / total;
      e += prior_weight * ((fi - prior[0]) * (fi - prior[0]) + (fj - prior[1]) * (fj - prior[1]));
      if (e < best) best = e, bi = i, bj = j;
    }
  if (best == kInf) return {start + prior[0] * (end - start), start + prior[1] * (end - start)};
  return {axis.points[bi], axis.points[bj]};
}

/// Least-squares line through the axis samples [from, to]: a point on it and its direction.
std::pair<Eigen::Vector3d, Eigen::Vector3d> fit_line(const Axis& axis, int from, int to) {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (int i = from; i <= to; ++i) mean += axis.points[i];
  mean /= (to - from + 1);
  Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
  for (int i = from; i <= to; ++i)
    scatter += (axis.points[i] - mean) * (axis.points[i] - mean).transpose();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(scatter);
  return {mean, eig.eigenvectors().col(2)};
}

/// Index of the axis sample nearest to arc length s.
int sample_at(const Axis& axis, double s) {
  int best = 0;
  for (int i = 0; i < axis.size(); ++i)
    if (std::abs(axis.arclength[i] - s) < std::abs(axis.arclength[best] - s)) best = i;
  return best;
}

/// Where the limb leaves the body: walking out from the junction, the first sample from which
/// on, for a stretch of two limb radii, the cross-section is the limb's own: it stays within
/// three limb radii of the axis and holds no point of another chain's axis (`others`). The limb
/// radius is the median depth along the outer half of the chain, so that neither a flat hand or
/// foot nor a wide head makes it the torso's.
int limb_root(const DistanceField& field, const Axis& axis,
              const std::vector<Eigen::Vector3d>& others) {
  const int n = axis.size();
  std::vector<double> depth;
  for (int i = n / 2; i < n - n / 10; ++i)
    depth.push_back(std::max(field.at(axis.points[i]), field.spacing));
  if (depth.empty()) return 0;
  std::nth_element(depth.begin(), depth.begin() + depth.size() / 2, depth.end());
  const double radius = depth[depth.size() / 2];
  const double window = 3.0 * radius + 2 * field.spacing;
  int run = 0, start = 0;
  const int needed = std::max(2, static_cast<int>(std::ceil(2.0 * radius / field.spacing)));
  for (int i = 0; i < n; ++i) {
    const int half = std::max(2, static_cast<int>(std::ceil(radius / field.spacing)));
    const Section s =
        cross_section(field, axis.points[i], axis.tangent(i, half), window, &others, true);
    if (s.bounded && s.area > 0) {
      if (run++ == 0) start = i;
      if (run >= needed || i == n - 1) return start;
    } else {
      run = 0;
    }
  }
  return 0;
}

/// Midpoint of the inside interval of the line through p along d (the part containing p).
Eigen::Vector3d centred_along(const DistanceField& field, const Eigen::Vector3d& p,
                              const Eigen::Vector3d& d, double reach) {
  const double step = 0.5 * field.spacing;
  double lo = 0, hi = 0;
  while (lo > -reach && field.at(p + (lo - step) * d) > 0) lo -= step;
  while (hi < reach && field.at(p + (hi + step) * d) > 0) hi += step;
  return p + 0.5 * (lo + hi) * d;
}

Eigen::Vector3d snap_perpendicular(const Eigen::Vector3d& v, const Eigen::Vector3d& up) {
  Eigen::Vector3d w = v - v.dot(up) * up;
  int a = 0;
  w.cwiseAbs().maxCoeff(&a);
  Eigen::Vector3d axis = Eigen::Vector3d::Zero();
  axis[a] = w[a] < 0 ? -1 : 1;
  if (std::abs(axis.dot(up)) > 0.5) {
    // The dominant component was along up: take the next one.
    w[a] = 0;
    w.cwiseAbs().maxCoeff(&a);
    axis.setZero();
    axis[a] = w[a] < 0 ? -1 : 1;
  }
  return axis;
}

/// The first local maximum of the depth walking from the axis's tip to sample `stop`: where the
/// depth, having risen to 1.5 times its value at the tip (where the end cap makes it noisy) and
/// to at least `least` (a trunk's or a tail's wiggles are no skull), falls again by a sixth. A
/// skull that merges into a thicker neck without such a narrowing (a bull's lowered head) is
/// the walk's most prominent local maximum, if one dips by 2%.
int first_bulge(const DistanceField& field, const Axis& axis, int stop, double least) {
  int best = axis.size() - 1;
  const double tip = std::max(field.at(axis.points[best]), field.spacing);
  const double risen = std::max(1.5 * tip, least);
  double top = tip, low = tip, prominence = 1.02;
  int bump = -1;
  for (int i = axis.size() - 2; i >= stop; --i) {
    const double d = field.at(axis.points[i]);
    if (d > top) {
      if (top > risen && top / low > prominence) prominence = top / low, bump = best;
      top = low = d, best = i;
    } else if (d < top * 5.0 / 6.0 && top > risen) {
      return best;
    } else {
      low = std::min(low, d);
    }
  }
  return bump >= 0 ? bump : best;
}

/// limb_root of each chain, the others' axes as probes.
std::vector<int> limb_roots(const std::vector<const Axis*>& axes, const DistanceField& field) {
  std::vector<int> roots;
  for (size_t a = 0; a < axes.size(); ++a) {
    std::vector<Eigen::Vector3d> others;
    for (size_t b = 0; b < axes.size(); ++b)
      if (b != a) others.insert(others.end(), axes[b]->points.begin(), axes[b]->points.end());
    roots.push_back(limb_root(field, *axes[a], others));
  }
  return roots;
}

/// Vertex neighbours through the faces, compressed rows.
struct MeshAdjacency {
  std::vector<int> offset, neighbour;
  MeshAdjacency(int vertex_count, const Faces& F) : offset(vertex_count + 1, 0) {
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int c = 0; c < 3; ++c) offset[F(f, c) + 1] += 2;
    for (int i = 0; i < vertex_count; ++i) offset[i + 1] += offset[i];
    neighbour.resize(offset.back());
    std::vector<int> fill(offset.begin(), offset.end() - 1);
    for (Eigen::Index f = 0; f < F.rows(); ++f)
      for (int c = 0; c < 3; ++c) {
        const int v = F(f, c);
        neighbour[fill[v]++] = F(f, (c + 1) % 3);
        neighbour[fill[v]++] = F(f, (c + 2) % 3);
      }
  }
};

struct Placer {
  const MirrorPlane* mirror;
  const DistanceField& field;
  const MedialGraph& graph;
  const Vertices& V;
  const MeshAdjacency& adjacency;
  const DiscreteEmbedding& discrete;
  std::vector<std::string>* notes;
  Eigen::Vector3d up;
  double height = 0;  // extent of the mesh along up
  std::map<std::string, Eigen::Vector3d> joint;

  Eigen::Vector3d center(const std::string& name) const {
    return graph.centers.row(discrete.nodes.at(name)).transpose();
  }
  Axis chain(const std::vector<int>& predecessor, int from, const std::string& to) const {
    return limb_axis(field, graph, graph_path(predecessor, from, discrete.nodes.at(to)));
  }
  /// The coordinate axis across up that `forward` points to; across the mirror plane's normal
  /// too when there is one (the facing lies in the mirror plane).
  Eigen::Vector3d facing_axis(const Eigen::Vector3d& forward) const {
    if (mirror) {
      const Eigen::Vector3d axis = snap_perpendicular(up.cross(mirror->normal), up);
      return forward.dot(axis) >= 0 ? axis : Eigen::Vector3d(-axis);
    }
    return snap_perpendicular(forward, up);
  }
  /// Centroid of the horizontal cross-section through p (a limb of about radius r there).
  Eigen::Vector3d level_centre(const Eigen::Vector3d& p, double r) const {
    const Section s = cross_section(field, p, up, 3.0 * r + 2 * field.spacing);
    return s.area > 0 && s.bounded ? s.centroid : p;
  }
  /// The tip joint of a chain. The tip is the vertex farthest along the limb's end direction
  /// (that of its last fifth) in the patch of surface around the end that is connected to it
  /// within reach: fingers and toes thinner than the grid count, a thigh that the hand touches
  /// does not. The joint is the centre of the end cap there.
  Eigen::Vector3d tip(const Axis& axis, Eigen::Vector3d* direction) const {
    const Eigen::Vector3d end = axis.points.back();
    const Eigen::Vector3d ref = axis.at(0.8 * axis.length());
    // The end's direction: the line through the recentred axis samples of that last fifth
    // (the end cap's are not: its medial points stray).
    const int from = sample_at(axis, 0.8 * axis.length());
    int to = axis.size() - 1;
    while (to > from && !axis.bounded[to]) --to;
    Eigen::Vector3d d = end - ref;
    if (to - from >= 3) {
      const Eigen::Vector3d line = fit_line(axis, from, to).second;
      d = line.dot(d) >= 0 ? line : Eigen::Vector3d(-line);
    }
    d = d.norm() > 0 ? Eigen::Vector3d(d.normalized()) : up;
    *direction = d;
    const Eigen::Vector3d t = extreme_vertex(end, 1.5 * (end - ref).norm() + 2 * field.spacing, d);
    return end_cap(t, d, std::max(axis.radius.back(), field.spacing));
  }
  /// The vertex farthest along d in the patch of surface around `near` that is connected to it
  /// within `reach`.
  Eigen::Vector3d extreme_vertex(const Eigen::Vector3d& near, double reach,
                                 const Eigen::Vector3d& d) const {
    int seed = -1;
    double nearest = kInf;
    for (Eigen::Index i = 0; i < V.rows(); ++i) {
      const double e = (V.row(i).transpose() - near).squaredNorm();
      if (e < nearest) nearest = e, seed = static_cast<int>(i);
    }
    if (seed < 0) return near;
    std::vector<char> seen(V.rows(), 0);
    std::vector<int> stack = {seed};
    seen[seed] = 1;
    int best = -1;
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      if (best < 0 || V.row(v).dot(d) > V.row(best).dot(d)) best = v;
      for (int k = adjacency.offset[v]; k < adjacency.offset[v + 1]; ++k) {
        const int w = adjacency.neighbour[k];
        if (!seen[w] && (V.row(w).transpose() - near).norm() <= reach) {
          seen[w] = 1;
          stack.push_back(w);
        }
      }
    }
    return best < 0 ? near : Eigen::Vector3d(V.row(best).transpose());
  }
  /// The centre of the end cap at tip t of a limb pointing along d: t pulled back by the
  /// radius of the limb's cross-section there (at most `r`).
  Eigen::Vector3d end_cap(const Eigen::Vector3d& t, const Eigen::Vector3d& d, double r) const {
    const Section s = cross_section(field, t - r * d, d, 2.0 * r + 2 * field.spacing);
    if (s.area > 0) r = std::clamp(s.radius(), 0.5 * field.spacing, r);
    return t - r * d;
  }
};

/// Point at `height` (along up) on the line from a through b, or straight above or below b when
/// the line is not steep.
Eigen::Vector3d along_to_height(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                const Eigen::Vector3d& up, double height) {
  const Eigen::Vector3d t = b - a;
  const double dh = height - up.dot(b);
  if (t.norm() == 0 || std::abs(up.dot(t.normalized())) < 0.5) return b + dh * up;
  return b + (dh / up.dot(t)) * t;
}

/// Biped legs: toe at the foot's tip; hip on the thigh's axis a little above the crotch; knee
/// and ankle where the leg bends (or at the template's proportions).
void place_biped_leg(Placer& P, const Axis& leg, int root, const std::string& side) {
  Eigen::Vector3d dir;
  const Eigen::Vector3d toe = P.tip(leg, &dir);
  const double prior[2] = {0.43, 0.85};
  const double r_thigh = leg.radius[std::min(leg.size() - 1, root + 1)];
  const Eigen::Vector3d crotch = leg.points[root];
  // The hip joints are a little above the crotch: 1.3 thigh radii, at most a twentieth of the
  // height (a fat thigh does not raise the hips).
  const double hip_height = P.up.dot(crotch) + std::min(1.3 * r_thigh, 0.05 * P.height);
  // First guess straight above the crotch; then the thigh's axis (a line through the axis
  // samples between the crotch and the knee) continued up to the hip's height.
  Eigen::Vector3d hip = crotch + (hip_height - P.up.dot(crotch)) * P.up, knee, ankle;
  std::tie(knee, ankle) = fit_bends(leg, root, leg.size() - 1, hip, toe, prior, 0.05);
  const int lo = sample_at(leg, leg.arclength[root] + r_thigh);
  int hi = lo;
  while (hi + 1 < leg.size() && (leg.points[hi + 1] - knee).norm() > r_thigh) ++hi;
  if (hi - lo >= 3) {
    const auto [point, direction] = fit_line(leg, lo, hi);
    hip = along_to_height(point, point + direction, P.up, hip_height);
    std::tie(knee, ankle) = fit_bends(leg, root, leg.size() - 1, hip, toe, prior, 0.05);
  }
  P.joint[side + "hip"] = hip;
  P.joint[side + "knee"] = knee;
  P.joint[side + "ankle"] = ankle;
  P.joint[side + "toe"] = toe;
}

/// Biped arms: hand at the tip; shoulder where the arm meets the torso; elbow and wrist where it
/// bends (or at the template's proportions).
void place_biped_arm(Placer& P, const Axis& arm, int root, const std::string& side) {
  Eigen::Vector3d dir;
  const Eigen::Vector3d hand = P.tip(arm, &dir);
  const Eigen::Vector3d shoulder = arm.points[std::min(arm.size() - 1, root)];
  const double prior[2] = {0.45, 0.83};
  const auto [elbow, wrist] = fit_bends(arm, root, arm.size() - 1, shoulder, hand, prior, 0.05);
  P.joint[side + "shoulder"] = shoulder;
  P.joint[side + "elbow"] = elbow;
  P.joint[side + "wrist"] = wrist;
  P.joint[side + "hand"] = hand;
}

/// Biped neck and head from the horizontal slices down from the top of the head, each centred
/// on the previous slice's centroid (so they follow a head held forward). They widen over the
/// skull, narrow at the neck, widen again at the shoulders: the chin is where they have widened
/// by 30% above the neck's narrowest slice, the neck's base where they have doubled below it;
/// the head top is where the vertical through the skull's widest slice leaves the head (between
/// ears or horns), a twentieth of the head inside. A head that merges into the body before any
/// neck narrows (slices suddenly 2.5 times wider), or whose widest slice lies at the shoulders
/// (a hunched head merging into the hump), has no measurable chin: the head joint then goes a
/// quarter of the way from the shoulders' height to the crown, below the crown, and the neck
/// to the middle of the torso's slice at the shoulders' height. With `from_midline` the
/// slices start from the crown between the ears, over the shoulders' middle, not from the head
/// chain's end.
void place_biped_head(Placer& P, const Axis& head, double shoulder_height,
                      const Eigen::Vector3d& shoulder_mid, bool from_midline = false) {
  const double h = P.field.spacing;
  // The crown lies across the shoulders from the head joint: the head chain may end at an ear
  // (the Armadillo's), and the top of the head is between the ears, where the vertical through
  // that point meets the surface below the ear's tip.
  Eigen::Vector3d lateral = P.joint["a_shoulder"] - P.joint["b_shoulder"];
  lateral = (lateral - lateral.dot(P.up) * P.up).normalized();
  auto midline = [&](const Eigen::Vector3d& crown, const Eigen::Vector3d& chin) {
    if (!lateral.allFinite()) return crown;
    Eigen::Vector3d q = crown - lateral.dot(crown - chin) * lateral;
    const double lowest = P.up.dot(q) - 0.5 * (P.up.dot(q) - shoulder_height);
    while (P.field.at(q) <= 0 && P.up.dot(q) > lowest) q -= 0.5 * h * P.up;
    return P.field.at(q) > 0 ? exit_point(P.field, q, P.up, P.height) : crown;
  };
  const double window = 0.35 * P.height;
  const Eigen::Vector3d start = head.points.back();
  Eigen::Vector3d c = exit_point(P.field, start, P.up, P.height);
  if (from_midline) c = midline(c, shoulder_mid);
  c -= 0.5 * h * P.up;
  const double stop = std::min(shoulder_height, P.up.dot(head.points.front())) - 0.05 * P.height;
  std::vector<Eigen::Vector3d> centre;
  std::vector<double> area;
  while (P.up.dot(c) > stop) {
    const Section s = cross_section(P.field, c, P.up, window);
    if (s.area <= 0) break;
    centre.push_back(s.centroid);
    area.push_back(s.area);
    c = s.centroid + (P.up.dot(s.centroid) - h - P.up.dot(s.centroid)) * P.up;
  }
  const int n = static_cast<int>(area.size());
  // Skull: the widest slice before they narrow by a fifth; a sudden widening first is a merge
  // (past the first slices, which widen quickly over any rounded top).
  int skull = 0, k = 1;
  bool merged = false;
  auto read_skull = [&](int first) {
    skull = first, k = first + 1, merged = false;
    for (; k < n; ++k) {
      if (k >= first + 3 && area[k] > 2.5 * area[skull]) {
        merged = true;
        break;
      }
      if (area[k] > area[skull])
        skull = k;
      else if (area[k] < 0.8 * area[skull])
        break;
    }
  };
  read_skull(0);
  // From k down: the narrowest slice (the neck) and the first twice as wide (its base).
  auto neck_slices = [&]() {
    int narrow = k, base = k;
    for (; base + 1 < n && area[base] < 2.0 * area[narrow]; ++base)
      if (area[base] < area[narrow]) narrow = base;
    return std::make_pair(narrow, base);
  };
  // A merge into slices that then narrow to a neck half as wide, above the shoulders, was a
  // horn's or an ear's tip merging into the head (thor's horn into his helmet): the skull is
  // read from the merge.
  if (merged) {
    read_skull(k);
    if (merged || k == n || P.up.dot(centre[skull]) <= shoulder_height ||
        area[neck_slices().first] > 0.5 * area[skull])
      read_skull(0);
  }
  // A hunched figure's head, held forward, merges into its hump with no neck between: the
  // slices widen all the way down, and the widest lies at the shoulders, no skull (the
  // behemoth's, whose head bone then went up through his hump). Then the head is read as a
  // merged one, from the slice below its top (the top slice is a horn's or an ear's tip).
  const bool no_skull = n >= 3 && P.up.dot(centre[skull]) <= shoulder_height;
  if (n < 3 || merged || k == n || no_skull) {
    const int last = no_skull ? 1 : std::max(0, std::min(k, n) - 1);
    const Eigen::Vector3d top_slice = n > 0 ? centre[last] : start;
    Eigen::Vector3d crown = exit_point(P.field, top_slice, P.up, P.height);
    const double span = std::max(0.0, P.up.dot(crown) - shoulder_height);
    Eigen::Vector3d chin = crown - 0.75 * span * P.up;
    if (P.field.at(chin) <= 0) chin = 0.5 * (chin + head.points.front());
    crown = midline(crown, chin);
    const Section torso = cross_section(P.field, shoulder_mid, P.up, window);
    P.joint["head"] = chin;
    P.joint["head_top"] = crown - 0.05 * span * P.up;
    P.joint["neck"] = torso.area > 0 ? torso.centroid : shoulder_mid;
    return;
  }
  const auto [narrow, base] = neck_slices();
  int chin = narrow;
  while (chin > skull && area[chin] < 1.3 * area[narrow]) --chin;
  const Eigen::Vector3d crown =
      midline(exit_point(P.field, centre[skull], P.up, P.height), centre[chin]);
  P.joint["neck"] = centre[base];
  P.joint["head"] = centre[chin];
  P.joint["head_top"] = crown - 0.05 * std::max(0.0, P.up.dot(crown - centre[chin])) * P.up;
}

/// The crotch: the highest level below the pelvis at which the horizontal slices through the
/// two legs' axes are apart (each slice holds only its own leg). Returns each leg's axis sample
/// at that level.
std::pair<int, int> crotch(const Placer& P, const Axis& a, const Axis& b) {
  const double h = P.field.spacing;
  auto sample_below = [&](const Axis& axis, double height) {
    for (int i = 0; i < axis.size(); ++i)
      if (P.up.dot(axis.points[i]) <= height) return i;
    return axis.size() - 1;
  };
  const double top = P.up.dot(a.points.front());
  const double bottom =
      std::max(P.up.dot(a.at(0.6 * a.length())), P.up.dot(b.at(0.6 * b.length())));
  int run = 0;
  for (double y = top; y > bottom; y -= h) {
    const int i = sample_below(a, y), j = sample_below(b, y);
    const double r = std::max({P.field.at(a.points[i]), P.field.at(b.points[j]), h});
    const std::vector<Eigen::Vector3d> other = {b.points[j]};
    const Section s = cross_section(P.field, a.points[i], P.up, 3.0 * r + 2 * h, &other, true);
    run = s.bounded && s.area > 0 ? run + 1 : 0;
    if (run == 2) return {i, j};
  }
  return {sample_below(a, bottom), sample_below(b, bottom)};
}

void place_biped(Placer& P, Eigen::Vector3d* facing) {
  std::vector<double> dist;
  std::vector<int> pred0, pred1;
  graph_distances(P.graph, {{P.discrete.nodes.at("pelvis"), 0.0}}, &dist, &pred0);
  graph_distances(P.graph, {{P.discrete.nodes.at("neck"), 0.0}}, &dist, &pred1);
  const int pelvis = P.discrete.nodes.at("pelvis"), neck = P.discrete.nodes.at("neck");
  const Axis leg_a = P.chain(pred0, pelvis, "l_toe"), leg_b = P.chain(pred0, pelvis, "r_toe");
  const Axis arm_a = P.chain(pred1, neck, "l_hand"), arm_b = P.chain(pred1, neck, "r_hand");
  const Axis head = P.chain(pred1, neck, "head_top");
  std::vector<int> root = limb_roots({&leg_a, &leg_b, &arm_a, &arm_b, &head}, P.field);
  std::tie(root[0], root[1]) = crotch(P, leg_a, leg_b);
  place_biped_leg(P, leg_a, root[0], "a_");
  place_biped_leg(P, leg_b, root[1], "b_");
  place_biped_arm(P, arm_a, root[2], "a_");
  place_biped_arm(P, arm_b, root[3], "b_");
  const Eigen::Vector3d shoulder_mid = 0.5 * (P.joint["a_shoulder"] + P.joint["b_shoulder"]);
  place_biped_head(P, head, P.up.dot(shoulder_mid), shoulder_mid);
  // Slices down a tall ear (anubis's jackal head) put the top below the head joint: again from
  // the crown between the ears.
  if (P.up.dot(P.joint["head_top"] - P.joint["head"]) <= 0)
    place_biped_head(P, head, P.up.dot(shoulder_mid), shoulder_mid, true);

  // Facing: the feet stick out forward of the shins and point forward, the elbows bend
  // forward (the hands are ahead of the shoulders), the face sticks out of the head forward.
  // Each cue is horizontal, in mesh units; their sum decides.
  if (facing->squaredNorm() == 0) {
    auto flat = [&](const Eigen::Vector3d& v) { return Eigen::Vector3d(v - v.dot(P.up) * P.up); };
    Eigen::Vector3d forward = Eigen::Vector3d::Zero();
    for (const std::string side : {"a_", "b_"}) {
      const Eigen::Vector3d ankle = P.joint[side + "ankle"], toe = P.joint[side + "toe"];
      const Eigen::Vector3d shin = 0.5 * (ankle + P.joint[side + "knee"]);
      const double r_shin = std::max(P.field.at(shin), P.field.spacing);
      const double sole = P.up.dot(toe) - std::max(P.field.at(toe), P.field.spacing);
      const Eigen::Vector3d below = shin + (sole + 0.5 * P.field.spacing - P.up.dot(shin)) * P.up;
      const Section print = cross_section(P.field, below, P.up, 4.0 * r_shin);
      forward += flat(toe - ankle) + flat(P.joint[side + "hand"] - P.joint[side + "shoulder"]);
      if (print.area > 0) forward += 2.0 * flat(print.centroid - below);
    }
    const Eigen::Vector3d mid_head = 0.5 * (P.joint["head"] + P.joint["head_top"]);
    const Section face =
        cross_section(P.field, mid_head, P.up, (P.joint["head_top"] - P.joint["head"]).norm());
    if (face.area > 0) forward += 2.0 * flat(face.centroid - P.joint["neck"]);
    *facing = P.facing_axis(forward);
    P.notes->push_back("facing " + axis_name(*facing) +
                       ": where the feet stick out and point, the elbows bend and the face is");
  }
  const Eigen::Vector3d f = *facing;
  const Eigen::Vector3d pelvis_point = 0.5 * (P.joint["a_hip"] + P.joint["b_hip"]);
  P.joint["pelvis"] = pelvis_point;
  const Eigen::Vector3d mid = 0.5 * (pelvis_point + P.joint["neck"]);
  P.joint["spine"] = centred_along(P.field, mid, f, P.height);
}

/// A quadruped leg's visible top: the centroid of its horizontal slice a leg radius below the
/// axis sample where it leaves the body, and the leg's radius there.
std::pair<Eigen::Vector3d, double> leg_top(const Placer& P, const Axis& leg, int root) {
  const double r_leg = leg.radius[std::min(leg.size() - 1, root + 1)];
  const int below = sample_at(leg, leg.arclength[root] + r_leg);
  return {P.level_centre(leg.points[below], r_leg), r_leg};
}

/// A pair of quadruped legs: paws at the tips; the two middle joints where the legs bend. The
/// upper leg hides in the body, so the shoulder or hip comes from the body: at its mid-height
/// between the legs, one body half-height inside its front (shoulder) or rear (hip) end, within
/// 2.5 leg radii of the legs' visible tops, at each leg's own lateral offset.
void place_quadruped_legs(Placer& P, const Axis* legs[2], const int roots[2],
                          const std::string sides[2], bool front, const Eigen::Vector3d& towards) {
  const auto [ra, ra_leg] = leg_top(P, *legs[0], roots[0]);
  const auto [rb, rb_leg] = leg_top(P, *legs[1], roots[1]);
  const Eigen::Vector3d r[2] = {ra, rb};
  const double r_leg[2] = {ra_leg, rb_leg};
  Eigen::Vector3d outward = 0.5 * (ra + rb) - towards;  // away from the other pair
  outward = (outward - outward.dot(P.up) * P.up).normalized();
  // Between the legs, at the height of the pair's junction side of the spine.
  Eigen::Vector3d mid = 0.5 * (ra + rb);
  mid += (P.up.dot(P.center(front ? "chest" : "pelvis")) - P.up.dot(mid)) * P.up;
  const Eigen::Vector3d body_mid = centred_along(P.field, mid, P.up, P.height);
  const double half = 0.5 * (exit_point(P.field, body_mid, P.up, P.height) -
                             exit_point(P.field, body_mid, -P.up, P.height))
                                .norm();
  // The body's end: where the depth falls to a fifth of the body's (a tail or a neck there is
  // thinner), plus that fifth.
  const double deep = P.field.at(body_mid);
  Eigen::Vector3d end = body_mid;
  while ((end - body_mid).norm() < 4 * P.height &&
         P.field.at(end + 0.5 * P.field.spacing * outward) > 0.2 * deep)
    end += 0.5 * P.field.spacing * outward;
  end += 0.2 * deep * outward;
  const double prior_front[2] = {0.42, 0.79}, prior_hind[2] = {0.38, 0.74};
  for (int k = 0; k < 2; ++k) {
    Eigen::Vector3d dir;
    const Eigen::Vector3d paw = P.tip(*legs[k], &dir);
    const double beyond =
        std::clamp((end - r[k]).dot(outward) - half, -2.5 * r_leg[k], 2.5 * r_leg[k]);
    Eigen::Vector3d top = r[k] + beyond * outward;
    top += (P.up.dot(body_mid) - P.up.dot(top)) * P.up;
    const auto [upper, low] = fit_bends(*legs[k], roots[k], legs[k]->size() - 1, top, paw,
                                        front ? prior_front : prior_hind, 0.05);
    const std::string& side = sides[k];
    P.joint[side + (front ? "shoulder" : "hip")] = top;
    P.joint[side + (front ? "elbow" : "knee")] = upper;
    P.joint[side + (front ? "wrist" : "ankle")] = low;
    P.joint[side + (front ? "front_paw" : "hind_paw")] = paw;
  }
}

void place_quadruped(Placer& P, Eigen::Vector3d* facing) {
  std::vector<double> dist;
  std::vector<int> pred0, pred1;
  const int pelvis = P.discrete.nodes.at("pelvis"), chest = P.discrete.nodes.at("chest");
  graph_distances(P.graph, {{pelvis, 0.0}}, &dist, &pred0);
  graph_distances(P.graph, {{chest, 0.0}}, &dist, &pred1);
  const Axis hind_a = P.chain(pred0, pelvis, "l_hind_paw"),
             hind_b = P.chain(pred0, pelvis, "r_hind_paw");
  const Axis front_a = P.chain(pred1, chest, "l_front_paw"),
             front_b = P.chain(pred1, chest, "r_front_paw");
  // The head chain through the skull, not along a thin dewlap or jaw under a lowered head.
  std::vector<int> thick;
  thick_paths(P.graph, chest, P.field.spacing, &thick);
  const Axis head = P.chain(thick, chest, "snout");
  std::vector<const Axis*> axes = {&hind_a, &hind_b, &front_a, &front_b, &head};
  Axis tail;
  if (P.discrete.nodes.count("tail_tip")) {
    tail = P.chain(pred0, pelvis, "tail_tip");
    axes.push_back(&tail);
  }
  const std::vector<int> roots = limb_roots(axes, P.field);
  const Axis* hind[2] = {&hind_a, &hind_b};
  const Axis* fore[2] = {&front_a, &front_b};
  const int hind_roots[2] = {roots[0], roots[1]}, fore_roots[2] = {roots[2], roots[3]};
  const std::string hind_sides[2] = {"a_", "b_"}, fore_sides[2] = {"c_", "d_"};
  place_quadruped_legs(P, hind, hind_roots, hind_sides, false, P.center("chest"));
  place_quadruped_legs(P, fore, fore_roots, fore_sides, true, P.center("pelvis"));
  Eigen::Vector3d dir;
  P.joint["snout"] = P.tip(head, &dir);
  // Head: the skull is the first bulge of the field coming back from the snout, at least a
  // quarter as deep as the torso, and not inside the chest's sphere; the neck meets it about 0.7
  // of its radius behind its centre. (Where the head chain leaves the torso is no bound: a
  // trunk is taken for the limb there.)
  const double r_chest = std::max(P.field.at(head.points.front()), P.field.spacing);
  int stop = roots[4];
  for (int i = 0; i < stop; ++i)
    if ((head.points[i] - head.points.front()).norm() > r_chest) {
      stop = i;
      break;
    }
  const int skull = first_bulge(P.field, head, stop, P.graph.radii.maxCoeff() / 4);
  const double r_skull = std::max(P.field.at(head.points[skull]), P.field.spacing);
  P.joint["head"] = head.at(std::max(head.arclength[stop], head.arclength[skull] - 0.7 * r_skull));
  P.joint["pelvis"] = 0.5 * (P.joint["a_hip"] + P.joint["b_hip"]);
  P.joint["chest"] = 0.5 * (P.joint["c_shoulder"] + P.joint["d_shoulder"]);
  if (P.discrete.nodes.count("tail_tip")) {
    P.joint["tail_tip"] = P.tip(tail, &dir);
  } else {
    const Eigen::Vector3d back = (P.joint["pelvis"] - P.joint["chest"]).normalized();
    const Eigen::Vector3d end = exit_point(P.field, P.joint["pelvis"], back, P.height * 4);
    P.joint["tail_tip"] = end - 0.5 * P.field.at(P.joint["pelvis"]) * 0.3 * back;
    P.notes->push_back("no tail branch: tail_tip placed at the rear end of the body");
  }
  const Eigen::Vector3d mid = 0.5 * (P.joint["pelvis"] + P.joint["chest"]);
  P.joint["spine"] = centred_along(P.field, mid, P.up, P.height);
  if (facing->squaredNorm() == 0) {
    *facing = P.facing_axis(P.joint["chest"] - P.joint["pelvis"]);
    P.notes->push_back("facing " + axis_name(*facing) + ": from the pelvis to the chest");
  }
  // The snout is the head's front-most point, leaning down (a muzzle, not the forehead of a
  // lowered head), where it is thick: the extreme surface vertex near the head and within two
  // skull radii of the chain's end (which the search put on the thickest branch off the head:
  // a muzzle, or an elephant's trunk), not far below the head, with a third of the head's depth
  // behind it. (Vertices deep inside are those of overlapping components.)
  const Eigen::Vector3d level = (*facing - facing->dot(P.up) * P.up).normalized();
  const Eigen::Vector3d forward = (level - 0.4 * P.up).normalized();
  const Eigen::Vector3d nape = P.joint["head"];
  const double depth = std::max(P.field.at(nape), P.field.spacing);
  const double reach = std::max(1.5 * (P.joint["snout"] - nape).norm(), 5 * depth);
  const Eigen::Vector3d end = P.joint["snout"];
  double best = -kInf;
  for (Eigen::Index i = 0; i < P.V.rows(); ++i) {
    const Eigen::Vector3d v = P.V.row(i).transpose();
    const double ahead = (v - nape).dot(forward);
    if (ahead <= best || (v - nape).norm() > reach || (v - end).norm() > 2 * depth ||
        P.up.dot(v - nape) < -2 * depth || P.field.at(v) > P.field.spacing ||
        P.field.at(v - depth / 3 * forward) < depth / 6)
      continue;
    best = ahead;
    P.joint["snout"] = P.end_cap(v, level, depth);
  }
}

}  // namespace

Skeleton place_joints(const DistanceField& field, const MedialGraph& graph, const Vertices& V,
                      const Faces& F, const DiscreteEmbedding& discrete, const MirrorPlane* mirror,
                      Eigen::Vector3d* facing, std::vector<std::string>* notes) {
  const MeshAdjacency adjacency(static_cast<int>(V.rows()), F);
  Placer P{mirror, field, graph, V, adjacency, discrete, notes, discrete.up.normalized(), 0.0, {}};
  const Eigen::VectorXd h = V * P.up;
  P.height = h.maxCoeff() - h.minCoeff();
  const bool biped = discrete.layout->name == "biped";
  if (biped)
    place_biped(P, facing);
  else
    place_quadruped(P, facing);

  // Left is up x facing; each pair's member on that side gets the l_ name.
  const Eigen::Vector3d left = P.up.cross(*facing);
  const Eigen::Vector3d middle = P.joint["pelvis"];
  auto assign = [&](const std::string& a, const std::string& b,
                    const std::vector<std::string>& parts) {
    const std::string& probe = parts.back();
    const bool a_left =
        left.dot(P.joint[a + probe] - middle) >= left.dot(P.joint[b + probe] - middle);
    for (const std::string& part : parts) {
      P.joint["l_" + part] = P.joint[(a_left ? a : b) + part];
      P.joint["r_" + part] = P.joint[(a_left ? b : a) + part];
    }
  };
  if (biped) {
    assign("a_", "b_", {"hip", "knee", "ankle", "toe"});
    assign("a_", "b_", {"shoulder", "elbow", "wrist", "hand"});
  } else {
    assign("a_", "b_", {"hip", "knee", "ankle", "hind_paw"});
    assign("c_", "d_", {"shoulder", "elbow", "wrist", "front_paw"});
  }
  Skeleton s;
  s.layout = discrete.layout;
  s.joints.resize(s.layout->joint_count(), 3);
  for (int j = 0; j < s.layout->joint_count(); ++j)
    s.joints.row(j) = P.joint.at(s.layout->joint_names[j]).transpose();
  return s;
}

}  // namespace sds
