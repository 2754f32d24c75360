// SPDX-License-Identifier: GPL-3.0-or-later
// Discrete embedding of the reduced template in the medial graph by penalized search (Baran and
// Popovic, Sec. 3.2).
//
// The reduced template keeps the joints that are not of degree two: the extremities (biped: two
// toes, two hands, the head top; quadruped: four paws, the snout, the tail tip) and the two
// junctions (pelvis and neck; pelvis and chest). Extremities go on the graph's extremities, the
// junctions on any nodes; each bone chain is the shortest graph path between its ends. Like
// Pinocchio, the penalty is a weighted sum of features that flag a wrong embedding; unlike it,
// the character's orientation is not given, so every candidate up axis is tried. The features,
// each about 1 when clearly wrong (D = the mesh's bounding-box diagonal):
//   overlap     chains that share their start: the length of the common start of the shortest
//               paths from a junction to two of its chain ends (or to an end and the other
//               junction) beyond the junction's sphere, summed, / D (0 when the junction is
//               their branch point, or within a sphere radius of it in a fat body);
//   symmetry    |l - r| / mean of the graph lengths of left and right chains beyond 10% (25%
//               for a quadruped: it strides and rears), and,
//               when the mesh has a mirror plane, the distance of each end to its partner's
//               mirror image / D (a biped's hands: beyond half the arm's length, kArmPose);
//   proportion  squared log-excess of length ratios outside generous bounds (arm / leg, spine
//               / leg, head / spine; front / hind leg, leg / spine, neck and head / spine);
//   direction   the spine along up (biped) or across it (quadruped, a slope of 15 degrees is
//               free; and from the pelvis towards a given forward direction), feet or paws at
//               the bottom (quadratic in their height, see lift; one of a pair may be lifted
//               at a quarter of the cost), the head at the top (biped), the snout not behind
//               the chest (quadruped);
//   thickness   a head (a bulge before the neck, see branch_radius) on the quadruped's neck
//               chain rather than on its tail chain, and its snout on the branch off the head
//               with the thickest tip (a muzzle, not a horn or an ear); a mirror pair of
//               branches off the tail chain (ears: the head taken for a bushy tail);
//   unused      extremities of the graph left without a joint, (branch length / leg length)^2,
//               a quarter of it for branches off the head (ears, horns);
//   pin         squared distance of pinned reduced joints to their hint, / D^2, times 100.
// The search enumerates the two junctions on a sample of the thick nodes and, per junction
// pair and up axis, the best few assignments of each chain group, then combines the groups;
// the winner's junctions are then also tried on the whole graph (the nodes minimizing the
// total chain length, a two-point Steiner problem solved by one multi-source shortest-path
// pass), and the better pair kept.
#include "sdstylize/embedding.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

namespace sds {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kMaxExtremities = 12;  // plus pinned ones; at most 64 in all (bit sets)
constexpr int kMaxJunctions = 40;
constexpr int kKeepPerGroup = 6;

constexpr double kWeightOverlap = 3.0;
constexpr double kWeightSymmetry = 1.0;
constexpr double kWeightMirror = 2.0;
constexpr double kWeightProportion = 2.0;
constexpr double kWeightSpine = 2.0;
constexpr double kWeightGround = 2.0;
constexpr double kWeightHeadTop = 1.0;
constexpr double kWeightThickness = 0.5;
constexpr double kWeightUnused = 1.0;
constexpr double kWeightPin = 100.0;
constexpr double kNoTailPenalty = 0.05;
/// Left and right chains may differ this much (relative) for free: a quadruped striding or
/// rearing bends and spreads its legs more than a biped standing in one of the poses.
constexpr double kBipedTolerance = 0.1;
/// A biped's arms: their group, and how far (a fraction of the arm's length) a hand may lie from
/// its partner's mirror image before the pose costs (one arm raised holds a hammer on thor's
/// shoulder; both on a sword before her, the valkyrie's: without it one went down the sword).
constexpr size_t kBipedArms = 1;
constexpr double kArmPose = 0.5;
constexpr double kQuadrupedTolerance = 0.25;
/// A lifted foot or paw costs this fraction of lift (see pair_lift).
constexpr double kRaisedFoot = 0.25;
/// Unused branches off the head (ears, horns, a trunk's loop) cost this fraction.
constexpr double kHeadAppendage = 0.25;
/// A branch's tip thickness: its thickest sphere within this fraction of D of the tip.
constexpr double kTipReach = 0.06;
/// Ears: two unused branches off the tail's chain, mirror images within kEarPartner D, their
/// tips at least kEarSide D off the mirror plane, cost this much thickness.
constexpr double kEarsOnTheTail = 1.0;
constexpr double kEarPartner = 0.05;
constexpr double kEarSide = 0.01;
/// A quadruped's back may slope this much (cosine to the horizontal) for free.
constexpr double kSlope = 0.25;

/// A group of chains that start at the same junction: a left/right pair or a single chain.
struct GroupSpec {
  int junction;  // 0 or 1
  std::array<std::string, 2> ends;
  bool pair;
  bool optional;  // may be left out (the quadruped's tail)
};

struct TemplateSpec {
  bool biped;
  std::array<std::string, 2> junctions;
  std::vector<GroupSpec> groups;  // biped: legs, arms, head; quadruped: hind, front, head, tail
};

TemplateSpec spec_of(const SkeletonTemplate& layout) {
  if (layout.name == "biped")
    return {true,
            {"pelvis", "neck"},
            {{0, {"l_toe", "r_toe"}, true, false},
             {1, {"l_hand", "r_hand"}, true, false},
             {1, {"head_top", ""}, false, false}}};
  if (layout.name == "quadruped")
    return {false,
            {"pelvis", "chest"},
            {{0, {"l_hind_paw", "r_hind_paw"}, true, false},
             {1, {"l_front_paw", "r_front_paw"}, true, false},
             {1, {"snout", ""}, false, false},
             {0, {"tail_tip", ""}, false, true}}};
  throw Error("no automatic embedding for the template \"" + layout.name + "\"");
}

/// Penalty of a foot or paw at `height` (a fraction of the character's height) above the
/// lowest point: quadratic, so that a raised foot (a fifth of the height: 0.16) costs little
/// and a hand or a head taken for a foot (half the height: 1) a lot.
double lift(double height) {
  return 4.0 * height * height;
}

/// Penalty of a pair of feet or paws: the lower one at the ground, the other may be lifted (a
/// step, a rearing quadruped) at a quarter of the cost; two hands taken for feet are both high.
double pair_lift(double a, double b) {
  return lift(std::min(a, b)) + kRaisedFoot * lift(std::max(a, b));
}

/// Relative difference of two chain lengths beyond a tolerance (poses bend limbs unequally).
double asymmetry(double a, double b, double tolerance) {
  return std::max(0.0, std::abs(a - b) / std::max(0.5 * (a + b), 1e-300) - tolerance);
}

/// Squared log-excess of `ratio` outside [lo, hi].
double outside(double ratio, double lo, double hi) {
  if (!(ratio > 0)) return 4.0;
  const double e = ratio < lo ? std::log(lo / ratio) : ratio > hi ? std::log(ratio / hi) : 0.0;
  return e * e;
}

/// Shortest paths towards a root: the distance of every node to it and the next node on the
/// way (-1 at the root and where it cannot be reached).
struct Tree {
  int root = -1;
  std::vector<double> dist;
  std::vector<int> next;
};

Tree tree_towards(const MedialGraph& graph, int root) {
  Tree t;
  t.root = root;
  graph_distances(graph, {{root, 0.0}}, &t.dist, &t.next);
  return t;
}

/// Length of the common start of the shortest paths from x towards the roots of a and b.
/// Unlike the Gromov product (a|b)_x it stays 0 for two chains that touch further on (legs
/// that meet at the knees, a hand resting on a hip).
double common_start(int x, const Tree& a, const Tree& b) {
  double length = 0;
  for (size_t steps = 0, u = x; steps < a.next.size(); ++steps) {
    const int na = a.next[u], nb = b.next[u];
    if (na < 0 || na != nb) break;
    length += a.dist[u] - a.dist[na];
    u = na;
  }
  return length;
}

/// Everything the penalty reads, computed once per search.
struct Context {
  const MedialGraph& graph;
  const TemplateSpec& spec;
  const MirrorPlane* mirror;
  const std::map<std::string, Eigen::Vector3d>& pinned;
  const Eigen::Vector3d* forward;
  double diagonal = 0;
  std::vector<int> ends;            // extremity nodes
  std::vector<double> persistence;  // per extremity
  std::vector<Tree> end_tree;       // per extremity
  std::vector<double> tip_radius;   // per extremity, see kTipReach

  Eigen::Vector3d center(int node) const { return graph.centers.row(node).transpose(); }
};

/// The head on the path from node x to extremity e: coming back from e along the depth of the
/// spheres and of the links' narrowest points, the first depth that, having risen to 1.5 times
/// the tip's, is followed by a sixth less (a skull before a neck); 0 when the depth only grows
/// into the body, as along a tail.
double branch_radius(const Context& c, int x, int e) {
  std::vector<double> r;
  const Tree& t = c.end_tree[e];
  for (int v = x, steps = 0; v >= 0 && steps < c.graph.size(); v = t.next[v], ++steps) {
    r.push_back(c.graph.radii[v]);
    if (t.next[v] >= 0)
      if (const MedialGraph::Link* l = c.graph.link(v, t.next[v])) r.push_back(l->waist);
  }
  if (r.empty()) return 0;
  const double tip = std::max(r.back(), 1e-12);
  double top = tip;
  for (int i = static_cast<int>(r.size()) - 2; i >= 0; --i) {
    if (r[i] > top)
      top = r[i];
    else if (r[i] < top * 5.0 / 6.0 && top > 1.5 * tip)
      return top;
  }
  return 0;
}

/// A junction node, its shortest-path tree and its branch radius to every extremity.
struct Junction {
  int node = -1;
  Tree tree;
  std::vector<double> branch;
};

Junction make_junction(const Context& c, int node) {
  Junction j{node, tree_towards(c.graph, node), {}};
  for (size_t e = 0; e < c.ends.size(); ++e)
    j.branch.push_back(branch_radius(c, node, static_cast<int>(e)));
  return j;
}

/// The common start of two chains from junction x beyond x's own sphere: within it the chains
/// are still in the joint (a hip whose leg hangs ahead of it in a fat body).
double shared_start(const Context& c, int x, const Tree& a, const Tree& b) {
  return std::max(0.0, common_start(x, a, b) - c.graph.radii[x]);
}

/// Orientation-dependent data of one up axis.
struct Frame {
  Eigen::Vector3d up;
  double lo, hi;
};

/// How far the quadruped's snout (extremity e) lies behind its chest along the spine, as a
/// penalty: 1 from a tenth of the height H on (a head chain leaving backwards is a tail or an
/// ear taken for the head).
double snout_behind(const Context& c, int pelvis, int chest, int e, double H) {
  const Eigen::Vector3d spine = c.center(chest) - c.center(pelvis);
  const double n = spine.norm();
  if (!(n > 0)) return 0;
  const double ahead = spine.dot(c.center(c.ends[e]) - c.center(chest)) / n;
  return std::min(1.0, std::max(0.0, -ahead) / (0.1 * H));
}

/// The mirror image of p in the mesh's mirror plane.
Eigen::Vector3d reflect(const Context& c, const Eigen::Vector3d& p) {
  return p - 2.0 * (c.mirror->normal.dot(p) - c.mirror->offset) * c.mirror->normal;
}

/// How far extremity b lies from the mirror image of extremity a (pair group g, chains of graph
/// lengths da and db), less the reach of a posed arm.
double mirror_offset(const Context& c, size_t g, int a, int b, double da, double db) {
  const Eigen::Vector3d image = reflect(c, c.center(c.ends[a])), pb = c.center(c.ends[b]);
  const double reach = c.spec.biped && g == kBipedArms ? kArmPose * 0.5 * (da + db) : 0.0;
  return std::max(0.0, (image - pb).norm() - reach);
}

/// Penalty of a complete embedding: junctions j[0], j[1] and extremities per group (-1 for an
/// optional group left out), for the frame `f`. Fills `terms` when given.
double penalty(const Context& c, const Frame& f, const Junction* j[2],
               const std::vector<std::array<int, 2>>& group_ends,
               std::map<std::string, double>* terms) {
  const TemplateSpec& s = c.spec;
  const Eigen::Vector3d p0 = c.center(j[0]->node), p1 = c.center(j[1]->node);
  const double D = c.diagonal, H = std::max(f.hi - f.lo, 1e-12 * D);
  const double spine = j[0]->tree.dist[j[1]->node];
  double overlap = 0, symmetry = 0, mirror = 0, proportion = 0, direction = 0, thickness = 0,
         unused = 0, pin = 0;
  std::array<double, 4> length = {0, 0, 0, 0};
  uint64_t used = 0;
  for (size_t g = 0; g < s.groups.size(); ++g) {
    const GroupSpec& gs = s.groups[g];
    const Junction& x = *j[gs.junction];
    const Junction& y = *j[1 - gs.junction];
    const auto& e = group_ends[g];
    if (e[0] < 0) continue;
    const int members = gs.pair ? 2 : 1;
    for (int m = 0; m < members; ++m) {
      used |= uint64_t{1} << e[m];
      // The chain does not start towards the other junction.
      overlap += shared_start(c, x.node, c.end_tree[e[m]], y.tree);
      length[g] += c.end_tree[e[m]].dist[x.node] / members;
    }
    if (gs.pair) {
      const double da = c.end_tree[e[0]].dist[x.node], db = c.end_tree[e[1]].dist[x.node];
      overlap += shared_start(c, x.node, c.end_tree[e[0]], c.end_tree[e[1]]);
      symmetry += asymmetry(da, db, s.biped ? kBipedTolerance : kQuadrupedTolerance);
      if (c.mirror) mirror += mirror_offset(c, g, e[0], e[1], da, db) / D;
    } else if (c.mirror) {
      mirror += std::abs(c.mirror->normal.dot(c.center(c.ends[e[0]])) - c.mirror->offset) / D;
    }
    // Chains of different groups at the same junction leave it apart too.
    for (size_t k = g + 1; k < s.groups.size(); ++k) {
      const auto& b = group_ends[k];
      if (s.groups[k].junction != gs.junction || b[0] < 0) continue;
      for (int m = 0; m < members; ++m)
        for (int n = 0; n < (s.groups[k].pair ? 2 : 1); ++n)
          overlap += shared_start(c, x.node, c.end_tree[e[m]], c.end_tree[b[n]]);
    }
  }
  overlap /= D;

  const double cos_spine =
      spine > 0 ? f.up.dot(p1 - p0) / std::max((p1 - p0).norm(), 1e-12 * D) : 0;
  auto height = [&](int e) { return (f.up.dot(c.center(c.ends[e])) - f.lo) / H; };
  const double safe_spine = std::max(spine, 1e-12 * D);
  const double floor = 0.1 * c.graph.radii.maxCoeff();  // of branch and tip radii
  if (s.biped) {
    const double leg = length[0], arm = length[1], head = length[2];
    proportion += outside(arm / leg, 0.45, 1.7) + outside(spine / leg, 0.25, 1.6) +
                  outside(head / safe_spine, 0.2, 2.5);
    direction += kWeightSpine / kWeightGround * 0.5 * (1.0 - cos_spine);
    direction += pair_lift(height(group_ends[0][0]), height(group_ends[0][1]));
    direction += kWeightHeadTop / kWeightGround * (1.0 - height(group_ends[2][0]));
  } else {
    const double hind = length[0], front = length[1], head = length[2];
    proportion += outside(front / hind, 0.6, 1.6) +
                  outside(0.5 * (hind + front) / safe_spine, 0.3, 3.0) +
                  outside(head / safe_spine, 0.2, 3.0);
    direction +=
        kWeightSpine / kWeightGround * std::max(0.0, std::abs(cos_spine) - kSlope) / (1 - kSlope);
    direction +=
        kWeightSpine / kWeightGround * snout_behind(c, j[0]->node, j[1]->node, group_ends[2][0], H);
    if (c.forward && c.forward->dot(p1 - p0) < 0) direction += kWeightSpine / kWeightGround;
    for (int g = 0; g < 2; ++g)
      direction += pair_lift(height(group_ends[g][0]), height(group_ends[g][1]));
    if (group_ends[3][0] >= 0) {
      // A head, not a tail, at the end of the neck.
      const double r_head = j[1]->branch[group_ends[2][0]], r_tail = j[0]->branch[group_ends[3][0]];
      thickness += std::max(0.0, std::log((r_tail + floor) / (r_head + floor)));
    } else {
      unused += kNoTailPenalty / kWeightUnused;
    }
  }
  // An unused branch's length is its persistence, or its distance to the embedded skeleton
  // when shorter: the Gromov product of its tip with the chain it leaves from (a horn leaves
  // the snout's chain at the skull, wherever it ranks in the merge tree). Branches off the
  // head beyond the neck are cheap: the head's snout is the one with the thickest tip, and
  // a thicker tail tip, or branch off the tail's chain (a muzzle), says that the head was
  // taken for the tail.
  const double reference = std::max(length[0], 1e-12 * D);
  const int head = 2, tail = 3;
  double thickest_appendage = 0;
  std::vector<int> tail_appendages;
  for (size_t u = 0; u < c.ends.size(); ++u) {
    if (used >> u & 1) continue;
    const Tree& tu = c.end_tree[u];
    double branch = tu.dist[j[1]->node] + tu.dist[j[0]->node] - spine;
    bool off_head = false, off_tail = false;
    for (size_t g = 0; g < s.groups.size(); ++g)
      for (int m = 0; m < (s.groups[g].pair ? 2 : 1); ++m) {
        const int e = group_ends[g][m];
        if (e < 0) continue;
        const int x = j[s.groups[g].junction]->node;
        const double b = tu.dist[x] + tu.dist[c.ends[e]] - c.end_tree[e].dist[x];
        if (b < branch) {
          branch = b;
          const bool beyond = tu.dist[x] - 0.5 * b > c.graph.radii[x];
          off_head = static_cast<int>(g) == head && beyond;
          off_tail = !s.biped && static_cast<int>(g) == tail && beyond;
        }
      }
    const double length = std::min(c.persistence[u], 0.5 * branch);
    unused += (off_head ? kHeadAppendage : 1.0) * std::pow(std::min(length / reference, 1.5), 2);
    if (off_head || off_tail) thickest_appendage = std::max(thickest_appendage, c.tip_radius[u]);
    if (off_tail) tail_appendages.push_back(static_cast<int>(u));
  }
  // Two mirror-image branches off the tail's chain are ears: the head was taken for the tail
  // (a fox's bushy tail is thicker than its head, so the thickness alone reads it reversed).
  if (c.mirror)
    for (size_t a = 0; a < tail_appendages.size(); ++a)
      for (size_t b = a + 1; b < tail_appendages.size(); ++b) {
        const Eigen::Vector3d pa = c.center(c.ends[tail_appendages[a]]);
        const Eigen::Vector3d pb = c.center(c.ends[tail_appendages[b]]);
        const bool off_plane = std::abs(c.mirror->normal.dot(pa) - c.mirror->offset) > kEarSide * D;
        if (off_plane && (reflect(c, pa) - pb).norm() < kEarPartner * D)
          thickness += kEarsOnTheTail;
      }
  if (!s.biped) {
    if (group_ends[tail][0] >= 0)
      thickest_appendage = std::max(thickest_appendage, c.tip_radius[group_ends[tail][0]]);
    thickness += std::max(
        0.0, std::log((thickest_appendage + floor) / (c.tip_radius[group_ends[head][0]] + floor)));
  }

  auto pin_cost = [&](const std::string& name, const Eigen::Vector3d& at) {
    auto it = c.pinned.find(name);
    return it == c.pinned.end() ? 0.0 : (at - it->second).squaredNorm() / (D * D);
  };
  pin += pin_cost(s.junctions[0], p0) + pin_cost(s.junctions[1], p1);
  for (size_t g = 0; g < s.groups.size(); ++g)
    for (int m = 0; m < (s.groups[g].pair ? 2 : 1); ++m) {
      const int e = group_ends[g][m];
      if (e < 0) continue;
      const Eigen::Vector3d at = c.center(c.ends[e]);
      // A pair's sides are not decided yet: a pin binds either member.
      double best = pin_cost(s.groups[g].ends[m], at);
      if (s.groups[g].pair) best = std::min(best, pin_cost(s.groups[g].ends[1 - m], at));
      pin += best;
    }

  const double total = kWeightOverlap * overlap + kWeightSymmetry * symmetry +
                       kWeightMirror * mirror + kWeightProportion * proportion +
                       kWeightGround * direction + kWeightThickness * thickness +
                       kWeightUnused * unused + kWeightPin * pin;
  if (terms)
    *terms = {
        {"overlap", kWeightOverlap * overlap},    {"symmetry", kWeightSymmetry * symmetry},
        {"mirror", kWeightMirror * mirror},       {"proportion", kWeightProportion * proportion},
        {"direction", kWeightGround * direction}, {"thickness", kWeightThickness * thickness},
        {"unused", kWeightUnused * unused},       {"pin", kWeightPin * pin}};
  return std::isfinite(total) ? total : kInf;
}

/// The extremities: the graph's, the nodes nearest to pinned extremities, topped up with far
/// nodes when the graph has fewer than the template needs (the embedding then costs a lot,
/// but exists).
void find_extremities(Context* c, int needed) {
  const MedialGraph& g = c->graph;
  std::vector<double> d;
  graph_distances(g, {{graph_center(g), 0.0}}, &d, nullptr);
  double reach = 0;
  for (double x : d)
    if (std::isfinite(x)) reach = std::max(reach, x);
  // Branches down to 5% of the graph's reach count: a bull's muzzle is that short.
  std::vector<Extremity> found = graph_extremities(g, 0.05 * reach);
  if (static_cast<int>(found.size()) < needed) found = graph_extremities(g, 0.0);
  if (static_cast<int>(found.size()) > kMaxExtremities) found.resize(kMaxExtremities);
  for (const Extremity& e : found) {
    c->ends.push_back(e.node);
    c->persistence.push_back(e.persistence);
  }
  auto nearest = [&](const Eigen::Vector3d& at) {
    int best = 0;
    for (int v = 1; v < g.size(); ++v)
      if ((c->center(v) - at).squaredNorm() < (c->center(best) - at).squaredNorm()) best = v;
    return best;
  };
  for (const auto& [name, at] : c->pinned)
    for (const GroupSpec& gs : c->spec.groups)
      for (const std::string& end : gs.ends)
        if (!end.empty() && end == name) {
          const int v = nearest(at);
          if (std::find(c->ends.begin(), c->ends.end(), v) == c->ends.end()) {
            c->ends.push_back(v);
            c->persistence.push_back(0.0);
          }
        }
  std::vector<double> far = d;
  for (int e : c->ends) {
    std::vector<double> de;
    graph_distances(g, {{e, 0.0}}, &de, nullptr);
    for (int v = 0; v < g.size(); ++v) far[v] = std::min(far[v], de[v]);
  }
  while (static_cast<int>(c->ends.size()) < std::min(needed, g.size())) {
    int best = -1;
    for (int v = 0; v < g.size(); ++v)
      if (std::isfinite(far[v]) && (best < 0 || far[v] > far[best])) best = v;
    if (best < 0 || far[best] <= 0) break;
    c->ends.push_back(best);
    c->persistence.push_back(0.0);
    std::vector<double> de;
    graph_distances(g, {{best, 0.0}}, &de, nullptr);
    for (int v = 0; v < g.size(); ++v) far[v] = std::min(far[v], de[v]);
  }
  for (int e : c->ends) {
    c->end_tree.push_back(tree_towards(g, e));
    double r = 0;
    for (int v = 0; v < g.size(); ++v)
      if (c->end_tree.back().dist[v] <= kTipReach * c->diagonal) r = std::max(r, g.radii[v]);
    c->tip_radius.push_back(r);
  }
}

/// Thick nodes (the torso, where the junctions are), thinned by farthest-point sampling, and
/// the nodes nearest to pinned junctions.
std::vector<Junction> sample_junctions(const Context& c) {
  const MedialGraph& g = c.graph;
  const double r_max = g.radii.maxCoeff();
  std::vector<int> thick;
  for (int v = 0; v < g.size(); ++v)
    if (g.radii[v] >= 0.3 * r_max) thick.push_back(v);
  std::vector<int> chosen;
  std::vector<double> gap(thick.size(), kInf);
  int next = 0;
  for (size_t i = 0; i < thick.size(); ++i)
    if (g.radii[thick[i]] > g.radii[thick[next]]) next = static_cast<int>(i);
  while (!thick.empty() && static_cast<int>(chosen.size()) < kMaxJunctions) {
    chosen.push_back(thick[next]);
    int far = -1;
    for (size_t i = 0; i < thick.size(); ++i) {
      gap[i] = std::min(gap[i], (c.center(thick[i]) - c.center(thick[next])).norm());
      if (gap[i] > 0 && (far < 0 || gap[i] > gap[far])) far = static_cast<int>(i);
    }
    if (far < 0) break;
    next = far;
  }
  for (const std::string& name : c.spec.junctions) {
    auto it = c.pinned.find(name);
    if (it == c.pinned.end()) continue;
    int best = 0;
    for (int v = 1; v < g.size(); ++v)
      if ((c.center(v) - it->second).squaredNorm() < (c.center(best) - it->second).squaredNorm())
        best = v;
    if (std::find(chosen.begin(), chosen.end(), best) == chosen.end()) chosen.push_back(best);
  }
  std::vector<Junction> junctions(chosen.size());
#pragma omp parallel for schedule(dynamic, 1)
  for (int i = 0; i < static_cast<int>(chosen.size()); ++i)
    junctions[i] = make_junction(c, chosen[i]);
  return junctions;
}

/// One option of one group: the extremities used and a lower bound of their share of the
/// penalty.
struct Option {
  double cost = kInf;
  std::array<int, 2> ends = {-1, -1};  // extremity indices (-1: none)
};

/// The best few options of group g at junctions x (the group's) and y (the other one).
std::vector<Option> group_options(const Context& c, const Frame& f, int g, const Junction& x,
                                  const Junction& y) {
  const GroupSpec& gs = c.spec.groups[g];
  const int k = static_cast<int>(c.ends.size());
  const double D = c.diagonal, H = std::max(f.hi - f.lo, 1e-12 * D);
  auto height = [&](int e) { return (f.up.dot(c.center(c.ends[e])) - f.lo) / H; };
  auto through = [&](int e) { return shared_start(c, x.node, c.end_tree[e], y.tree); };
  auto pin_of = [&](int e, const std::string& name) {
    auto it = c.pinned.find(name);
    return it == c.pinned.end()
               ? 0.0
               : kWeightPin * (c.center(c.ends[e]) - it->second).squaredNorm() / (D * D);
  };
  std::vector<Option> options;
  const bool ground = gs.pair && (g == 0 || !c.spec.biped);
  for (int a = 0; a < k; ++a) {
    if (!std::isfinite(c.end_tree[a].dist[x.node])) continue;
    if (!gs.pair) {
      double cost = kWeightOverlap * through(a) / D + pin_of(a, gs.ends[0]);
      if (c.spec.biped)
        cost += kWeightHeadTop * (1.0 - height(a));
      else if (gs.ends[0] == "snout")
        cost += kWeightSpine * snout_behind(c, y.node, x.node, a, H);
      options.push_back({cost, {a, -1}});
      continue;
    }
    for (int b = a + 1; b < k; ++b) {
      if (!std::isfinite(c.end_tree[b].dist[x.node])) continue;
      const double da = c.end_tree[a].dist[x.node], db = c.end_tree[b].dist[x.node];
      double cost =
          kWeightOverlap *
          (shared_start(c, x.node, c.end_tree[a], c.end_tree[b]) + through(a) + through(b)) / D;
      cost +=
          kWeightSymmetry * asymmetry(da, db, c.spec.biped ? kBipedTolerance : kQuadrupedTolerance);
      if (ground) cost += kWeightGround * pair_lift(height(a), height(b));
      if (c.mirror) cost += kWeightMirror * mirror_offset(c, g, a, b, da, db) / D;
      cost += std::min(pin_of(a, gs.ends[0]) + pin_of(b, gs.ends[1]),
                       pin_of(a, gs.ends[1]) + pin_of(b, gs.ends[0]));
      options.push_back({cost, {a, b}});
    }
  }
  if (gs.optional) options.push_back({kNoTailPenalty, {-1, -1}});
  const size_t keep = std::min<size_t>(kKeepPerGroup, options.size());
  std::partial_sort(options.begin(), options.begin() + keep, options.end(),
                    [](const Option& p, const Option& q) { return p.cost < q.cost; });
  options.resize(keep);
  return options;
}

struct Choice {
  double cost = kInf;
  int up = -1;
  std::array<int, 2> junction = {-1, -1};  // indices into the junction samples
  std::vector<std::array<int, 2>> group_ends;
};

/// Best embedding over the sampled junction pairs and the frames.
Choice coarse_search(const Context& c, const std::vector<Junction>& junctions,
                     const std::vector<Frame>& frames) {
  const int nj = static_cast<int>(junctions.size());
  const size_t groups = c.spec.groups.size();
  std::vector<Choice> best_of(nj);
#pragma omp parallel for schedule(dynamic, 1)
  for (int a = 0; a < nj; ++a) {
    Choice& best = best_of[a];
    for (int b = 0; b < nj; ++b) {
      if (a == b) continue;
      const Junction* j[2] = {&junctions[a], &junctions[b]};
      const double spine = j[0]->tree.dist[j[1]->node];
      if (!std::isfinite(spine) || spine < 0.05 * c.diagonal) continue;
      for (size_t u = 0; u < frames.size(); ++u) {
        std::vector<std::vector<Option>> options(groups);
        bool feasible = true;
        for (size_t g = 0; g < groups && feasible; ++g) {
          const int own = c.spec.groups[g].junction;
          options[g] = group_options(c, frames[u], static_cast<int>(g), *j[own], *j[1 - own]);
          feasible = !options[g].empty();
        }
        if (!feasible) continue;
        // Combine the groups' best options with distinct extremities; each option's cost is
        // a part of the penalty, so their sum bounds it from below.
        std::vector<size_t> pick(groups, 0);
        std::vector<std::array<int, 2>> ends(groups);
        while (true) {
          uint64_t taken = 0;
          bool distinct = true;
          double partial = 0;
          for (size_t g = 0; g < groups && distinct; ++g) {
            const Option& o = options[g][pick[g]];
            ends[g] = o.ends;
            partial += o.cost;
            for (int e : o.ends) {
              if (e < 0) continue;
              distinct = distinct && !(taken >> e & 1);
              taken |= uint64_t{1} << e;
            }
          }
          if (distinct && partial < best.cost) {
            const double total = penalty(c, frames[u], j, ends, nullptr);
            if (total < best.cost) best = {total, static_cast<int>(u), {a, b}, ends};
          }
          size_t g = 0;
          while (g < groups && ++pick[g] == options[g].size()) pick[g++] = 0;
          if (g == groups) break;
        }
      }
    }
  }
  Choice best;
  for (const Choice& c : best_of)
    if (c.cost < best.cost) best = c;
  return best;
}

/// The junction pair of least total chain length for the chosen ends (a Steiner problem with
/// two free points): with S0(x) the sum of distances from x to junction 0's ends, one
/// multi-source pass gives min_x S0(x) + d(x, y) for every y; junction 1 is the y minimizing it
/// plus the distances to its own ends, junction 0 the source of its path.
std::array<int, 2> steiner_junctions(const Context& c,
                                     const std::vector<std::array<int, 2>>& ends) {
  const int n = c.graph.size();
  std::vector<double> sum[2] = {std::vector<double>(n, 0.0), std::vector<double>(n, 0.0)};
  for (size_t g = 0; g < c.spec.groups.size(); ++g)
    for (int m = 0; m < (c.spec.groups[g].pair ? 2 : 1); ++m) {
      const int e = ends[g][m];
      if (e < 0) continue;
      for (int v = 0; v < n; ++v) sum[c.spec.groups[g].junction][v] += c.end_tree[e].dist[v];
    }
  std::vector<std::pair<int, double>> sources;
  for (int v = 0; v < n; ++v)
    if (std::isfinite(sum[0][v])) sources.emplace_back(v, sum[0][v]);
  std::vector<double> reach;
  std::vector<int> back;
  graph_distances(c.graph, sources, &reach, &back);
  int j1 = 0;
  for (int v = 1; v < n; ++v)
    if (reach[v] + sum[1][v] < reach[j1] + sum[1][j1]) j1 = v;
  int j0 = j1;
  while (back[j0] >= 0) j0 = back[j0];
  return {j0, j1};
}

}  // namespace

DiscreteEmbedding discrete_embedding(const MedialGraph& graph, const SkeletonTemplate& layout,
                                     const std::vector<Eigen::Vector3d>& up_candidates,
                                     const Vertices& V, const MirrorPlane* mirror,
                                     const std::map<std::string, Eigen::Vector3d>& pinned,
                                     const Eigen::Vector3d* forward) {
  if (graph.size() < 2)
    throw Error(
        "the shape has no limbs (its medial axis is a single sphere): a skeleton needs a "
        "character with a body and limbs");
  if (up_candidates.empty()) throw Error("no candidate up axis");
  const TemplateSpec spec = spec_of(layout);
  Context c{graph, spec, mirror, pinned, forward, 0.0, {}, {}, {}, {}};
  c.diagonal = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  int needed = 0;
  for (const GroupSpec& g : spec.groups) needed += g.optional ? 0 : (g.pair ? 2 : 1);
  find_extremities(&c, needed);
  const std::vector<Junction> junctions = sample_junctions(c);

  std::vector<Frame> frames;
  for (const Eigen::Vector3d& u : up_candidates) {
    const Eigen::VectorXd h = V * u.normalized();
    frames.push_back({u.normalized(), h.minCoeff(), h.maxCoeff()});
  }
  const Choice best = coarse_search(c, junctions, frames);
  if (!std::isfinite(best.cost))
    throw Error("the shape has too few branches for a " + layout.name + " skeleton");

  // Keep the better of the coarse junctions and the Steiner ones.
  const Frame& f = frames[best.up];
  DiscreteEmbedding out;
  out.layout = &layout;
  out.cost = best.cost;
  out.up = f.up;
  std::array<int, 2> nodes = {junctions[best.junction[0]].node, junctions[best.junction[1]].node};
  const std::array<int, 2> steiner = steiner_junctions(c, best.group_ends);
  if (steiner[0] != steiner[1]) {
    const Junction j0 = make_junction(c, steiner[0]), j1 = make_junction(c, steiner[1]);
    const Junction* j[2] = {&j0, &j1};
    const double cost = penalty(c, f, j, best.group_ends, nullptr);
    if (cost < out.cost) out.cost = cost, nodes = steiner;
  }
  {
    const Junction j0 = make_junction(c, nodes[0]), j1 = make_junction(c, nodes[1]);
    const Junction* j[2] = {&j0, &j1};
    penalty(c, f, j, best.group_ends, &out.terms);
  }
  out.nodes[spec.junctions[0]] = nodes[0];
  out.nodes[spec.junctions[1]] = nodes[1];
  for (size_t g = 0; g < spec.groups.size(); ++g)
    for (int m = 0; m < (spec.groups[g].pair ? 2 : 1); ++m) {
      const int e = best.group_ends[g][m];
      if (e >= 0) out.nodes[spec.groups[g].ends[m]] = c.ends[e];
    }
  return out;
}

}  // namespace sds
