// SPDX-License-Identifier: GPL-3.0-or-later
// The distance field of a character's volume on a regular grid (Baran and Popovic, Sec. 3.1).
#include "sdstylize/embedding.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace sds {
namespace {

/// Where a ray along one axis crosses a triangle: depth in cells, and the triangle's component.
struct Crossing {
  float depth;
  int component;
  bool operator<(const Crossing& o) const {
    return depth < o.depth || (depth == o.depth && component < o.component);
  }
};

/// Calls visit(j, k, depth) for every ray (pixel centre (j, k) of the plane across `axis`,
/// in cell units) that crosses the triangle. A ray through an edge or a vertex crosses exactly
/// one of the triangles around it: each edge's side test is evaluated in one canonical
/// direction, and a point on an edge belongs to the triangle on the edge's left, as if it were
/// moved by an infinitesimal (-e^2, e).
template <class Visit>
void rasterize(const Eigen::Vector3d p[3], int axis, int nj, int nk, Visit&& visit) {
  const int b = (axis + 1) % 3, c = (axis + 2) % 3;
  double x[3], y[3];
  for (int i = 0; i < 3; ++i) x[i] = p[i][b], y[i] = p[i][c];
  const double area = (x[1] - x[0]) * (y[2] - y[0]) - (y[1] - y[0]) * (x[2] - x[0]);
  if (area == 0.0) return;  // parallel to the rays
  const double side = area > 0 ? 1.0 : -1.0;
  struct Edge {
    double ax, ay, dx, dy, sign;
  } edge[3];
  for (int i = 0; i < 3; ++i) {
    const int u = i, w = (i + 1) % 3;
    const bool forward = x[u] < x[w] || (x[u] == x[w] && y[u] < y[w]);
    const int a = forward ? u : w, e = forward ? w : u;
    edge[i] = {x[a], y[a], x[e] - x[a], y[e] - y[a], forward ? side : -side};
  }
  const int j0 = std::max(0, static_cast<int>(std::ceil(std::min({x[0], x[1], x[2]}))));
  const int j1 = std::min(nj - 1, static_cast<int>(std::floor(std::max({x[0], x[1], x[2]}))));
  const int k0 = std::max(0, static_cast<int>(std::ceil(std::min({y[0], y[1], y[2]}))));
  const int k1 = std::min(nk - 1, static_cast<int>(std::floor(std::max({y[0], y[1], y[2]}))));
  for (int k = k0; k <= k1; ++k)
    for (int j = j0; j <= j1; ++j) {
      double weight[3], total = 0;
      bool in = true;
      for (int i = 0; i < 3 && in; ++i) {
        const Edge& g = edge[i];
        const double e = g.sign * (g.dx * (k - g.ay) - g.dy * (j - g.ax));
        in = e > 0 || (e == 0 && g.sign > 0);
        weight[i] = e;
        total += e;
      }
      if (!in) continue;
      // weight[i] belongs to the edge i -> i+1, that is to the opposite corner i+2.
      double depth = p[(0 + 2) % 3][axis] * weight[0] + p[(1 + 2) % 3][axis] * weight[1] +
                     p[(2 + 2) % 3][axis] * weight[2];
      depth = total > 0 ? depth / total : (p[0][axis] + p[1][axis] + p[2][axis]) / 3.0;
      visit(j, k, depth);
    }
}

/// Adds one vote to every cell whose ray along `axis` has crossed the surface of some
/// component an odd number of times before reaching it.
void vote_along(const std::vector<Eigen::Vector3d>& P, const Faces& F,
                const Eigen::VectorXi& face_component, int component_count,
                const Eigen::Vector3i& size, int axis, std::vector<uint8_t>* votes) {
  const int b = (axis + 1) % 3, c = (axis + 2) % 3;
  const int nj = size[b], nk = size[c], n = size[axis];
  const int stride[3] = {1, size.x(), size.x() * size.y()};
  const long long columns = static_cast<long long>(nj) * nk;
  std::vector<int> offset(columns + 1, 0);
  auto corners = [&](Eigen::Index f, Eigen::Vector3d p[3]) {
    for (int i = 0; i < 3; ++i) p[i] = P[F(f, i)];
  };
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Eigen::Vector3d p[3];
    corners(f, p);
    rasterize(p, axis, nj, nk, [&](int j, int k, double) { ++offset[j + 1LL * nj * k + 1]; });
  }
  for (long long s = 0; s < columns; ++s) offset[s + 1] += offset[s];
  std::vector<Crossing> crossing(offset[columns]);
  std::vector<int> fill(offset.begin(), offset.end() - 1);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    Eigen::Vector3d p[3];
    corners(f, p);
    const int component = face_component[f];
    rasterize(p, axis, nj, nk, [&](int j, int k, double depth) {
      crossing[fill[j + 1LL * nj * k]++] = {static_cast<float>(depth), component};
    });
  }
#pragma omp parallel
  {
    std::vector<uint8_t> parity(component_count, 0);
#pragma omp for schedule(dynamic, 64)
    for (long long s = 0; s < columns; ++s) {
      const int begin = offset[s], end = offset[s + 1];
      if (begin == end) continue;
      std::sort(crossing.begin() + begin, crossing.begin() + end);
      const int j = static_cast<int>(s % nj), k = static_cast<int>(s / nj);
      const long long base = 1LL * j * stride[b] + 1LL * k * stride[c];
      int odd = 0;
      for (int h = begin; h < end; ++h) {
        uint8_t& q = parity[crossing[h].component];
        odd += q ? -1 : 1;
        q ^= 1;
        if (odd == 0 || h + 1 == end) continue;
        const int from = std::max(0, static_cast<int>(std::floor(crossing[h].depth)) + 1);
        const int to = std::min(n - 1, static_cast<int>(std::floor(crossing[h + 1].depth)));
        for (int i = from; i <= to; ++i) ++(*votes)[base + 1LL * i * stride[axis]];
      }
      for (int h = begin; h < end; ++h) parity[crossing[h].component] = 0;
    }
  }
}

/// Keeps the largest 6-connected region of inside cells; returns the fraction of inside cells
/// dropped.
double keep_largest_region(const Eigen::Vector3i& size, std::vector<uint8_t>* inside) {
  const int total = size.prod();
  std::vector<int> label(total, -1);
  std::vector<int> region_size, stack;
  const int step[3] = {1, size.x(), size.x() * size.y()};
  for (int s = 0; s < total; ++s) {
    if (!(*inside)[s] || label[s] >= 0) continue;
    const int id = static_cast<int>(region_size.size());
    int count = 0;
    label[s] = id;
    stack.push_back(s);
    while (!stack.empty()) {
      const int v = stack.back();
      stack.pop_back();
      ++count;
      const int coord[3] = {v % size.x(), (v / size.x()) % size.y(), v / step[2]};
      for (int a = 0; a < 3; ++a)
        for (int d = -1; d <= 1; d += 2) {
          const int ca = coord[a] + d;
          if (ca < 0 || ca >= size[a]) continue;
          const int w = v + d * step[a];
          if ((*inside)[w] && label[w] < 0) {
            label[w] = id;
            stack.push_back(w);
          }
        }
    }
    region_size.push_back(count);
  }
  if (region_size.empty()) return 0.0;
  const int best = static_cast<int>(std::max_element(region_size.begin(), region_size.end()) -
                                    region_size.begin());
  long long all = 0;
  for (int c : region_size) all += c;
  for (int s = 0; s < total; ++s)
    if ((*inside)[s] && label[s] != best) (*inside)[s] = 0;
  return 1.0 - static_cast<double>(region_size[best]) / static_cast<double>(all);
}

/// One line of the squared Euclidean distance transform (Felzenszwalb and Huttenlocher 2012):
/// d[q] = min_p (q - p)^2 + f[p] and the minimizing p, by the lower envelope of parabolas.
void distance_transform_line(const std::vector<double>& f, int n, std::vector<double>* d,
                             std::vector<int>* arg, std::vector<int>* v, std::vector<double>* z) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (f[q] == kInf) continue;
    double s = -kInf;
    while (k >= 0) {
      const int r = (*v)[k];
      s = ((f[q] + double(q) * q) - (f[r] + double(r) * r)) / (2.0 * (q - r));
      if (s > (*z)[k]) break;
      --k;
    }
    if (k < 0) s = -kInf;
    ++k;
    (*v)[k] = q;
    (*z)[k] = s;
    (*z)[k + 1] = kInf;
  }
  if (k < 0) {
    std::fill(d->begin(), d->begin() + n, kInf);
    std::fill(arg->begin(), arg->begin() + n, -1);
    return;
  }
  int j = 0;
  for (int q = 0; q < n; ++q) {
    while ((*z)[j + 1] < q) ++j;
    const int r = (*v)[j];
    (*d)[q] = double(q - r) * (q - r) + f[r];
    (*arg)[q] = r;
  }
}

}  // namespace

Eigen::Vector3d DistanceField::cell_center(int s) const {
  const int i = s % size.x(), j = (s / size.x()) % size.y(), k = s / (size.x() * size.y());
  return origin + spacing * Eigen::Vector3d(i, j, k);
}

DistanceField signed_distance_field(const Vertices& V, const Faces& F,
                                    const Eigen::VectorXi& face_component, double spacing,
                                    double* dropped_fraction) {
  if (!(spacing > 0) || V.rows() == 0 || F.rows() == 0)
    throw Error("the distance field needs a mesh with triangles and a positive grid spacing");
  DistanceField field;
  field.spacing = spacing;
  const Eigen::Vector3d lo = V.colwise().minCoeff().transpose();
  const Eigen::Vector3d hi = V.colwise().maxCoeff().transpose();
  const double margin = 2.0 * spacing;
  field.origin = lo - Eigen::Vector3d::Constant(margin);
  for (int a = 0; a < 3; ++a)
    field.size[a] = static_cast<int>(std::ceil((hi[a] - lo[a] + 2 * margin) / spacing)) + 1;
  if (static_cast<double>(field.size.x()) * field.size.y() * field.size.z() > 2.0e8)
    throw Error("the distance-field grid would be too large; use a smaller voxel budget");
  const int total = field.size.prod();
  const int component_count = F.rows() ? face_component.maxCoeff() + 1 : 0;

  std::vector<Eigen::Vector3d> P(V.rows());
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    P[i] = (V.row(i).transpose() - field.origin) / spacing;
  std::vector<uint8_t> inside(total, 0);
  for (int axis = 0; axis < 3; ++axis)
    vote_along(P, F, face_component, component_count, field.size, axis, &inside);
  for (uint8_t& s : inside) s = s >= 2;
  const double dropped = keep_largest_region(field.size, &inside);
  if (dropped_fraction) *dropped_fraction = dropped;

  // Separable squared distance transform to the outside cells, tracking the nearest one.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> dist(total);
  std::vector<int> nearest(total);
  for (int s = 0; s < total; ++s) {
    dist[s] = inside[s] ? kInf : 0.0;
    nearest[s] = s;
  }
  const int stride[3] = {1, field.size.x(), field.size.x() * field.size.y()};
  for (int axis = 0; axis < 3; ++axis) {
    const int n = field.size[axis], b = (axis + 1) % 3, c = (axis + 2) % 3;
    const int lines = field.size[b] * field.size[c];
#pragma omp parallel
    {
      std::vector<double> f(n), d(n), z(n + 1);
      std::vector<int> arg(n), v(n), near(n);
#pragma omp for schedule(static)
      for (int line = 0; line < lines; ++line) {
        const int jb = line % field.size[b], jc = line / field.size[b];
        const long long base = 1LL * jb * stride[b] + 1LL * jc * stride[c];
        bool any = false;
        for (int q = 0; q < n; ++q) {
          f[q] = dist[base + 1LL * q * stride[axis]];
          near[q] = nearest[base + 1LL * q * stride[axis]];
          any = any || f[q] > 0;
        }
        if (!any) continue;
        distance_transform_line(f, n, &d, &arg, &v, &z);
        for (int q = 0; q < n; ++q) {
          dist[base + 1LL * q * stride[axis]] = d[q];
          nearest[base + 1LL * q * stride[axis]] = arg[q] >= 0 ? near[arg[q]] : -1;
        }
      }
    }
  }
  field.phi.resize(total);
  field.nearest.assign(total, -1);
  for (int s = 0; s < total; ++s) {
    if (inside[s]) {
      field.phi[s] = static_cast<float>(spacing * (std::sqrt(dist[s]) - 0.5));
      field.nearest[s] = nearest[s];
    } else {
      field.phi[s] = static_cast<float>(-0.5 * spacing);
    }
  }
  return field;
}

}  // namespace sds
