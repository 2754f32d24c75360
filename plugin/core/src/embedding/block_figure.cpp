// SPDX-License-Identifier: GPL-3.0-or-later
// Block figures (Minetest-, Minecraft- and Roblox-style avatars): a head, a torso, two arms and
// two legs, each an axis-aligned box. Touching boxes make one slab to the distance field, whose
// medial spheres are all rims and sheets, so the search cannot part the legs; the boxes' own
// layout says where every joint is.
#include "sdstylize/embedding.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <optional>

namespace sds {
namespace {

/// Grid lines above this many per axis: not a figure of a few boxes (voxel art, a scan), and
/// the search's job.
constexpr int kMaxGridLines = 128;
/// A block below this share of the figure's volume is trim (a second skin over the head, a
/// belt): it rides on the bones of the boxes around it.
constexpr double kMinBlockVolume = 0.02;
/// A block fills at least this share of its bounding box: a box.
constexpr double kMinBoxFill = 0.9;

/// The distinct values of x, those within `tolerance` of the previous one merged.
std::vector<double> grid_lines(std::vector<double> x, double tolerance) {
  std::sort(x.begin(), x.end());
  std::vector<double> lines;
  for (double v : x)
    if (lines.empty() || v - lines.back() > tolerance) lines.push_back(v);
  return lines;
}

int line_index(const std::vector<double>& lines, double v) {
  const auto it = std::lower_bound(lines.begin(), lines.end(), v);
  if (it == lines.end()) return static_cast<int>(lines.size()) - 1;
  if (it == lines.begin()) return 0;
  return v - *(it - 1) < *it - v ? static_cast<int>(it - lines.begin()) - 1
                                 : static_cast<int>(it - lines.begin());
}

struct Block {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  double volume = 0;
  Eigen::Vector3d center() const { return 0.5 * (lo + hi); }
  Eigen::Vector3d extent() const { return hi - lo; }
};

/// The boxes of an axis-aligned figure: the grid of its vertices' coordinates cut into cells,
/// the cells inside it (those the outside does not reach), joined across every cell side that
/// no face covers. Empty when a face is not axis-aligned.
std::vector<Block> axis_aligned_blocks(const Vertices& V, const Faces& F) {
  const double diagonal = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  const double tolerance = 1e-6 * diagonal;
  std::vector<int> normal_axis(F.rows(), -1);
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.norm() <= 1e-12 * diagonal * diagonal) continue;  // degenerate: covers nothing
    int axis = 0;
    if (n.cwiseAbs().maxCoeff(&axis) < (1 - 1e-6) * n.norm()) return {};
    normal_axis[f] = axis;
  }
  std::array<std::vector<double>, 3> lines;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> x(V.rows());
    for (Eigen::Index i = 0; i < V.rows(); ++i) x[i] = V(i, a);
    lines[a] = grid_lines(std::move(x), tolerance);
    if (lines[a].size() < 2 || lines[a].size() > kMaxGridLines) return {};
  }
  const Eigen::Vector3i cells(static_cast<int>(lines[0].size()) - 1,
                              static_cast<int>(lines[1].size()) - 1,
                              static_cast<int>(lines[2].size()) - 1);
  const int count = cells.prod();
  auto index = [&](const Eigen::Vector3i& c) {
    return c.x() + cells.x() * (c.y() + cells.y() * c.z());
  };
  auto cell_of = [&](int i) {
    return Eigen::Vector3i(i % cells.x(), (i / cells.x()) % cells.y(), i / (cells.x() * cells.y()));
  };

  // covered[a]: the sides across axis a (line c[a] of 0..cells[a]) that a face covers.
  auto side = [&](int a, const Eigen::Vector3i& c) {
    Eigen::Vector3i d = cells;
    d[a] += 1;
    return c.x() + d.x() * (c.y() + d.y() * c.z());
  };
  std::array<std::vector<char>, 3> covered;
  for (int a = 0; a < 3; ++a) {
    Eigen::Vector3i d = cells;
    d[a] += 1;
    covered[a].assign(d.prod(), 0);
  }
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int a = normal_axis[f];
    if (a < 0) continue;
    const int u = (a + 1) % 3, v = (a + 2) % 3;
    const Eigen::Vector3d p0 = V.row(F(f, 0)), p1 = V.row(F(f, 1)), p2 = V.row(F(f, 2));
    const Eigen::Vector2d q0(p0[u], p0[v]), q1(p1[u], p1[v]), q2(p2[u], p2[v]);
    const double area = (q1 - q0).x() * (q2 - q0).y() - (q1 - q0).y() * (q2 - q0).x();
    auto covers = [&](const Eigen::Vector2d& q) {  // q inside the triangle (barycentrics)
      const double w1 = ((q - q0).x() * (q2 - q0).y() - (q - q0).y() * (q2 - q0).x()) / area;
      const double w2 = ((q1 - q0).x() * (q - q0).y() - (q1 - q0).y() * (q - q0).x()) / area;
      return w1 >= -1e-9 && w2 >= -1e-9 && w1 + w2 <= 1 + 1e-9;
    };
    const int u0 = line_index(lines[u], std::min({p0[u], p1[u], p2[u]}));
    const int u1 = line_index(lines[u], std::max({p0[u], p1[u], p2[u]}));
    const int v0 = line_index(lines[v], std::min({p0[v], p1[v], p2[v]}));
    const int v1 = line_index(lines[v], std::max({p0[v], p1[v], p2[v]}));
    Eigen::Vector3i c;
    c[a] = line_index(lines[a], p0[a]);
    for (c[u] = u0; c[u] < u1; ++c[u])
      for (c[v] = v0; c[v] < v1; ++c[v])
        if (covers(Eigen::Vector2d(0.5 * (lines[u][c[u]] + lines[u][c[u] + 1]),
                                   0.5 * (lines[v][c[v]] + lines[v][c[v] + 1]))))
          covered[a][side(a, c)] = 1;
  }
  // The side between cell c and its neighbour one step along axis a.
  auto between = [&](int a, Eigen::Vector3i c, int step) {
    if (step > 0) c[a] += 1;
    return covered[a][side(a, c)] != 0;
  };

  // Fills from `stack` across uncovered sides into the cells `take` accepts (and marks).
  auto flood = [&](std::vector<int> stack, auto&& take) {
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      const Eigen::Vector3i c = cell_of(i);
      for (int a = 0; a < 3; ++a)
        for (int step : {-1, 1}) {
          Eigen::Vector3i n = c;
          n[a] += step;
          if (n[a] < 0 || n[a] >= cells[a] || between(a, c, step)) continue;
          if (take(index(n))) stack.push_back(index(n));
        }
    }
  };

  // Outside: what the grid's border reaches through uncovered sides. Orientation plays no part,
  // so a wall two boxes share may be there once or twice, and boxes may overlap.
  std::vector<char> inside(count, 1);
  std::vector<int> border;
  for (int i = 0; i < count; ++i) {
    const Eigen::Vector3i c = cell_of(i);
    for (int a = 0; a < 3 && inside[i]; ++a)
      if ((c[a] == 0 && !between(a, c, -1)) || (c[a] == cells[a] - 1 && !between(a, c, 1))) {
        inside[i] = 0;
        border.push_back(i);
      }
  }
  flood(std::move(border), [&](int j) {
    if (!inside[j]) return false;
    inside[j] = 0;
    return true;
  });

  // Blocks: the inside cells joined across uncovered sides.
  std::vector<int> block(count, -1);
  int block_count = 0;
  for (int seed = 0; seed < count; ++seed) {
    if (!inside[seed] || block[seed] >= 0) continue;
    const int id = block[seed] = block_count++;
    flood({seed}, [&](int j) {
      if (!inside[j] || block[j] >= 0) return false;
      block[j] = id;
      return true;
    });
  }
  std::vector<Block> blocks(block_count);
  for (int i = 0; i < count; ++i) {
    if (block[i] < 0) continue;
    const Eigen::Vector3i c = cell_of(i);
    Eigen::Vector3d lo, hi;
    for (int a = 0; a < 3; ++a) {
      lo[a] = lines[a][c[a]];
      hi[a] = lines[a][c[a] + 1];
    }
    Block& b = blocks[block[i]];
    b.lo = b.lo.cwiseMin(lo);
    b.hi = b.hi.cwiseMax(hi);
    b.volume += (hi - lo).prod();
  }
  return blocks;
}

/// Overlap of [a0, a1] and [b0, b1], negative for a gap.
double overlap(double a0, double a1, double b0, double b1) {
  return std::min(a1, b1) - std::max(a0, b0);
}

}  // namespace

std::optional<Skeleton> block_figure_skeleton(const Vertices& V, const Faces& F,
                                              const std::string& up_name,
                                              const std::string& facing_name) {
  if (V.rows() == 0 || F.rows() == 0) return std::nullopt;
  std::vector<Block> all = axis_aligned_blocks(V, F);
  const double total = std::accumulate(all.begin(), all.end(), 0.0,
                                       [](double s, const Block& b) { return s + b.volume; });
  std::vector<Block> boxes;
  for (const Block& b : all)
    if (b.volume >= kMinBlockVolume * total && b.volume >= kMinBoxFill * b.extent().prod())
      boxes.push_back(b);
  if (boxes.size() < 6) return std::nullopt;

  const Eigen::Vector3d given_up =
      up_name == "auto" ? Eigen::Vector3d::Zero() : parse_axis(up_name);
  const Eigen::Vector3d given_facing = facing_name.empty() || facing_name == "auto"
                                           ? Eigen::Vector3d::Zero()
                                           : parse_axis(facing_name);
  for (int ua = 0; ua < 3; ++ua)
    for (double us : {1.0, -1.0}) {
      Eigen::Vector3d up = Eigen::Vector3d::Zero();
      up[ua] = us;
      if (given_up.squaredNorm() > 0 && given_up != up) continue;
      auto low = [&](const Block& b) { return us > 0 ? b.lo[ua] : -b.hi[ua]; };
      auto high = [&](const Block& b) { return us > 0 ? b.hi[ua] : -b.lo[ua]; };
      const double height = (V.col(ua).maxCoeff() - V.col(ua).minCoeff());
      const double touch = 0.02 * height;
      const int h1 = (ua + 1) % 3, h2 = (ua + 2) % 3;
      auto over_horizontally = [&](const Block& a, const Block& b) {
        return overlap(a.lo[h1], a.hi[h1], b.lo[h1], b.hi[h1]) > 0 &&
               overlap(a.lo[h2], a.hi[h2], b.lo[h2], b.hi[h2]) > 0;
      };
      // The head: the highest box; the torso: the biggest box it stands on.
      const auto head =
          std::max_element(boxes.begin(), boxes.end(),
                           [&](const Block& a, const Block& b) { return high(a) < high(b); });
      const Block* torso = nullptr;
      for (const Block& b : boxes)
        if (&b != &*head && std::abs(high(b) - low(*head)) <= touch &&
            over_horizontally(b, *head) && (!torso || b.volume > torso->volume))
          torso = &b;
      if (!torso) continue;
      std::vector<const Block*> legs;
      for (const Block& b : boxes)
        if (&b != torso && std::abs(high(b) - low(*torso)) <= touch && over_horizontally(b, *torso))
          legs.push_back(&b);
      if (legs.size() != 2) continue;
      // Left and right: the axis the legs stand apart along.
      const Eigen::Vector3d apart = legs[1]->center() - legs[0]->center();
      const int la = std::abs(apart[h1]) >= std::abs(apart[h2]) ? h1 : h2;
      const int fa = la == h1 ? h2 : h1;
      const Block* arms[2] = {nullptr, nullptr};  // on the torso's low and high side along la
      for (const Block& b : boxes) {
        if (&b == torso || &b == &*head || &b == legs[0] || &b == legs[1]) continue;
        if (overlap(low(b), high(b), low(*torso), high(*torso)) <= 0) continue;
        if (overlap(b.lo[fa], b.hi[fa], torso->lo[fa], torso->hi[fa]) <= 0) continue;
        if (std::abs(b.hi[la] - torso->lo[la]) <= touch) arms[0] = &b;
        if (std::abs(b.lo[la] - torso->hi[la]) <= touch) arms[1] = &b;
      }
      if (!arms[0] || !arms[1]) continue;

      Eigen::Vector3d facing = Eigen::Vector3d::Zero();
      facing[fa] = given_facing[fa] < 0 ? -1.0 : 1.0;
      // The character's left: facing x up points to its right.
      const Eigen::Vector3d left = up.cross(facing);
      const int left_side = left[la] > 0 ? 1 : 0;
      const Block* l_arm = arms[left_side];
      const Block* r_arm = arms[1 - left_side];
      const Block* l_leg =
          (legs[0]->center()[la] - legs[1]->center()[la]) * left[la] > 0 ? legs[0] : legs[1];
      const Block* r_leg = l_leg == legs[0] ? legs[1] : legs[0];

      const SkeletonTemplate& t = biped_template();
      Skeleton s;
      s.layout = &t;
      s.joints.resize(t.joint_count(), 3);
      auto set = [&](const char* name, const Eigen::Vector3d& p) {
        s.joints.row(t.joint_index(name)) = p.transpose();
      };
      auto at_height = [&](const Block& b, double fraction) {  // on b's vertical axis
        Eigen::Vector3d p = b.center();
        p[ua] =
            us > 0 ? b.lo[ua] + fraction * b.extent()[ua] : b.hi[ua] - fraction * b.extent()[ua];
        return p;
      };
      set("pelvis", at_height(*torso, 0.1));
      set("spine", at_height(*torso, 0.5));
      set("neck", at_height(*torso, 0.9));
      set("head", at_height(*head, 0.0));
      set("head_top", at_height(*head, 1.0));
      // An arm hangs from its top or, in a T-pose, reaches out from the torso's side.
      auto arm = [&](const Block& b, const std::string& side) {
        const double outward = b.center()[la] > torso->center()[la] ? 1.0 : -1.0;
        Eigen::Vector3d root, tip;
        if (b.extent()[ua] >= b.extent()[la]) {
          const double thick = b.extent()[la];
          root = at_height(b, 1.0 - 0.5 * thick / b.extent()[ua]);
          tip = at_height(b, 0.02);
        } else {
          root = tip = b.center();
          root[la] = (outward > 0 ? b.lo[la] : b.hi[la]) + outward * 0.5 * b.extent()[ua];
          tip[la] = (outward > 0 ? b.hi[la] : b.lo[la]) - outward * 0.02 * b.extent()[la];
        }
        set((side + "_shoulder").c_str(), root);
        set((side + "_elbow").c_str(), root + 0.5 * (tip - root));
        set((side + "_wrist").c_str(), root + 0.85 * (tip - root));
        set((side + "_hand").c_str(), tip);
      };
      arm(*l_arm, "l");
      arm(*r_arm, "r");
      auto leg = [&](const Block& b, const std::string& side) {
        const double foot = std::min(0.5, 0.5 * b.extent()[fa] / b.extent()[ua]);
        set((side + "_hip").c_str(), at_height(b, 0.95));
        set((side + "_knee").c_str(), at_height(b, 0.5));
        set((side + "_ankle").c_str(), at_height(b, foot));
        Eigen::Vector3d toe = at_height(b, 0.02);
        toe[fa] =
            facing[fa] > 0 ? b.hi[fa] - 0.02 * b.extent()[fa] : b.lo[fa] + 0.02 * b.extent()[fa];
        set((side + "_toe").c_str(), toe);
      };
      leg(*l_leg, "l");
      leg(*r_leg, "r");
      return s;
    }
  return std::nullopt;
}

}  // namespace sds
