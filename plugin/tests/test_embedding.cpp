// SPDX-License-Identifier: GPL-3.0-or-later
// Automatic skeleton embedding: its pieces against analytic shapes, and the whole pipeline on
// characters built from primitives, under rotations, mirrors, rescaling, winding flips, extra
// components, holes and hints.
#include "sdstylize/embedding.h"
#include "sdstylize/weld.h"
#include "shapes.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>
#include <vector>

using namespace sds;

namespace {

/// A closed capsule from a to b (a sphere when they coincide): a copy of test::capsule turned
/// onto the segment.
test::Mesh capsule_between(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius) {
  const double length = (b - a).norm();
  if (length < 1e-9) return test::icosphere(2, radius, a);
  test::Mesh m = test::capsule(radius, length, 16, std::max(2, int(length / radius * 2)), 4);
  const Eigen::Matrix3d R =
      Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), (b - a) / length)
          .toRotationMatrix();
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    m.V.row(i) = (R * m.V.row(i).transpose() + a).transpose();
  return m;
}

/// Adds a capsule from a to b to `mesh` (as a separate component).
void add_capsule(test::Mesh* mesh, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                 double radius) {
  const test::Mesh part = capsule_between(a, b, radius);
  *mesh = mesh->V.rows() ? test::merge(*mesh, part) : part;
}

struct Character {
  test::Mesh mesh;
  std::map<std::string, Eigen::Vector3d> joints;  // the construction's joints
  double height = 0;
};

/// Mirror-symmetric biped, Y up, facing +Z, its left at +X, about 1.75 tall, made of
/// overlapping closed capsules (one component each): arms in an A, elbows bent forward, feet
/// pointing forward. `joints` are the capsules' ends, in the template's meaning.
Character biped() {
  Character c;
  auto& j = c.joints;
  j["pelvis"] = {0, 0.9, 0};
  j["spine"] = {0, 1.15, 0};
  j["neck"] = {0, 1.42, 0};
  j["head"] = {0, 1.52, 0};
  j["head_top"] = {0, 1.72, 0};
  for (double s : {1.0, -1.0}) {
    const std::string p = s > 0 ? "l_" : "r_";
    j[p + "shoulder"] = {s * 0.2, 1.4, 0};
    j[p + "elbow"] = {s * 0.4, 1.2, 0.04};
    j[p + "wrist"] = {s * 0.58, 1.02, 0.1};
    j[p + "hand"] = {s * 0.64, 0.96, 0.12};
    j[p + "hip"] = {s * 0.1, 0.9, 0};
    j[p + "knee"] = {s * 0.1, 0.48, 0.02};
    j[p + "ankle"] = {s * 0.1, 0.07, 0};
    j[p + "toe"] = {s * 0.1, 0.04, 0.16};
  }
  auto add = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r) {
    add_capsule(&c.mesh, a, b, r);
  };
  add({0, 0.95, 0}, {0, 1.33, 0}, 0.14);
  add({-0.1, 0.9, 0}, {0.1, 0.9, 0}, 0.1);
  add({0, 1.33, 0}, {0, 1.55, 0}, 0.05);
  add({0, 1.62, 0}, {0, 1.62, 0}, 0.11);
  for (double s : {1.0, -1.0}) {
    const std::string p = s > 0 ? "l_" : "r_";
    add({0, 1.4, 0}, j[p + "shoulder"], 0.05);
    add(j[p + "shoulder"], j[p + "elbow"], 0.045);
    add(j[p + "elbow"], j[p + "wrist"], 0.04);
    add(j[p + "wrist"], j[p + "hand"], 0.04);
    add(j[p + "hip"], j[p + "knee"], 0.07);
    add(j[p + "knee"], j[p + "ankle"], 0.055);
    add(j[p + "ankle"], j[p + "toe"], 0.04);
  }
  c.height = c.mesh.V.col(1).maxCoeff() - c.mesh.V.col(1).minCoeff();
  return c;
}

/// Mirror-symmetric quadruped, Y up, facing +Z, its left at +X, with a tail.
Character quadruped() {
  Character c;
  auto& j = c.joints;
  j["pelvis"] = {0, 0.5, -0.35};
  j["spine"] = {0, 0.5, 0};
  j["chest"] = {0, 0.5, 0.35};
  j["head"] = {0, 0.7, 0.5};
  j["snout"] = {0, 0.68, 0.75};
  j["tail_tip"] = {0, 0.7, -0.65};
  for (double s : {1.0, -1.0}) {
    const std::string p = s > 0 ? "l_" : "r_";
    j[p + "shoulder"] = {s * 0.12, 0.5, 0.35};
    j[p + "elbow"] = {s * 0.12, 0.3, 0.3};
    j[p + "wrist"] = {s * 0.12, 0.1, 0.33};
    j[p + "front_paw"] = {s * 0.12, 0.04, 0.42};
    j[p + "hip"] = {s * 0.12, 0.5, -0.35};
    j[p + "knee"] = {s * 0.12, 0.3, -0.27};
    j[p + "ankle"] = {s * 0.12, 0.15, -0.4};
    j[p + "hind_paw"] = {s * 0.12, 0.04, -0.32};
  }
  auto add = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r) {
    add_capsule(&c.mesh, a, b, r);
  };
  add(j["pelvis"], j["chest"], 0.16);
  add(j["chest"], j["head"], 0.075);
  add({0, 0.72, 0.56}, {0, 0.72, 0.56}, 0.11);
  add({0, 0.7, 0.6}, j["snout"], 0.05);
  add(j["pelvis"], j["tail_tip"], 0.035);
  for (double s : {1.0, -1.0}) {
    const std::string p = s > 0 ? "l_" : "r_";
    add(j[p + "shoulder"], j[p + "elbow"], 0.055);
    add(j[p + "elbow"], j[p + "wrist"], 0.045);
    add(j[p + "wrist"], j[p + "front_paw"], 0.04);
    add(j[p + "hip"], j[p + "knee"], 0.07);
    add(j[p + "knee"], j[p + "ankle"], 0.05);
    add(j[p + "ankle"], j[p + "hind_paw"], 0.04);
  }
  c.height = c.mesh.V.col(1).maxCoeff() - c.mesh.V.col(1).minCoeff();
  return c;
}

EmbeddingOptions quick() {
  EmbeddingOptions o;
  o.voxel_budget = 1500000;
  return o;
}

Eigen::Vector3d joint(const Embedding& e, const std::string& name) {
  return e.skeleton.joints.row(e.skeleton.layout->joint_index(name)).transpose();
}

/// Largest distance of an embedded joint to the construction's, relative to the height.
double worst_error(const Embedding& e, const Character& c, const Eigen::Matrix3d& R,
                   double scale = 1.0, std::string* which = nullptr) {
  double worst = 0;
  for (const auto& [name, p] : c.joints) {
    const double d = (joint(e, name) - scale * R * p).norm() / (scale * c.height);
    if (d > worst) {
      worst = d;
      if (which) *which = name;
    }
  }
  return worst;
}

test::Mesh transformed(test::Mesh m, const Eigen::Matrix3d& R, double scale = 1.0) {
  for (Eigen::Index i = 0; i < m.V.rows(); ++i)
    m.V.row(i) = (scale * R * m.V.row(i).transpose()).transpose();
  return m;
}

Eigen::Matrix3d axes_to(const Eigen::Vector3d& up, const Eigen::Vector3d& front) {
  Eigen::Matrix3d R;  // maps +X (left), +Y (up), +Z (front) onto the new axes
  R.col(1) = up;
  R.col(2) = front;
  R.col(0) = up.cross(front);
  return R;
}

}  // namespace

TEST(DistanceField, MatchesASphereToACell) {
  const test::Mesh s = test::icosphere(4, 1.0);
  const Eigen::VectorXi component = Eigen::VectorXi::Zero(s.F.rows());
  const double h = 0.04;
  const DistanceField field = signed_distance_field(s.V, s.F, component, h);
  double worst = 0;
  for (double r : {0.0, 0.3, 0.6, 0.9})
    for (const Eigen::Vector3d& d : {Eigen::Vector3d(1, 0, 0), Eigen::Vector3d(0, 0.6, 0.8),
                                     Eigen::Vector3d(0.577, -0.577, 0.577)})
      worst = std::max(worst, std::abs(field.at(r * d.normalized()) - (1.0 - r)));
  EXPECT_LT(worst, h);
  EXPECT_LT(field.at(Eigen::Vector3d(1.2, 0, 0)), 0.0);
}

TEST(DistanceField, MatchesACapsuleAndIgnoresWinding) {
  test::Mesh c = test::capsule(0.3, 2.0, 48, 40, 12);
  const Eigen::VectorXi component = Eigen::VectorXi::Zero(c.F.rows());
  const double h = 0.03;
  const DistanceField field = signed_distance_field(c.V, c.F, component, h);
  double worst = 0;
  for (double z : {0.0, 0.5, 1.0, 1.7})
    for (double r : {0.0, 0.1, 0.2})
      worst = std::max(worst, std::abs(field.at({r, 0, z}) - (0.3 - r)));
  EXPECT_LT(worst, h);
  c.F.col(1).swap(c.F.col(2));
  const DistanceField flipped = signed_distance_field(c.V, c.F, component, h);
  EXPECT_EQ(field.phi, flipped.phi);
}

TEST(DistanceField, IsTheUnionOfOverlappingComponents) {
  const test::Mesh a = test::icosphere(3, 1.0), b = test::icosphere(3, 1.0, {1.2, 0, 0});
  const test::Mesh m = test::merge(a, b);
  Eigen::VectorXi component(m.F.rows());
  component.head(a.F.rows()).setZero();
  component.tail(b.F.rows()).setOnes();
  const DistanceField field = signed_distance_field(m.V, m.F, component, 0.04);
  // Inside both spheres (the overlap) and inside either one alone.
  EXPECT_GT(field.at({0.6, 0, 0}), 0.5);
  EXPECT_GT(field.at({-0.5, 0, 0}), 0.3);
  EXPECT_GT(field.at({1.7, 0, 0}), 0.3);
}

TEST(MedialGraph, SpheresOfACapsuleLieOnItsAxis) {
  const test::Mesh c = test::capsule(0.2, 2.0, 48, 60, 12);
  const double h = 0.02;
  const DistanceField field = signed_distance_field(c.V, c.F, Eigen::VectorXi::Zero(c.F.rows()), h);
  const MedialGraph g = medial_graph(field);
  ASSERT_GT(g.size(), 3);
  for (int i = 0; i < g.size(); ++i) {
    EXPECT_LT(std::hypot(g.centers(i, 0), g.centers(i, 1)), 1.5 * h) << "sphere " << i;
    EXPECT_NEAR(g.radii[i], 0.2, 1.5 * h);
  }
  const std::vector<Extremity> ends = graph_extremities(g, 0.1);
  ASSERT_EQ(ends.size(), 2u);
  EXPECT_NEAR(std::min(g.centers(ends[0].node, 2), g.centers(ends[1].node, 2)), 0.0, 0.25);
  EXPECT_NEAR(std::max(g.centers(ends[0].node, 2), g.centers(ends[1].node, 2)), 2.0, 0.25);
}

TEST(MedialGraph, ThickPathsAvoidAShortThinDetour) {
  // 0 -> 3 directly through a thin link (length 1, waist 0.01), or by 1 and 2 through thick
  // ones (length 3 in all, waist 0.5): shortest paths take the first, thick paths the second.
  MedialGraph g;
  g.centers = Vertices::Zero(4, 3);
  g.radii = Eigen::VectorXd::Constant(4, 0.5);
  g.adjacency.resize(4);
  auto link = [&](int a, int b, double length, double waist) {
    g.adjacency[a].push_back({b, length, waist});
    g.adjacency[b].push_back({a, length, waist});
  };
  link(0, 3, 1.0, 0.01);
  link(0, 1, 1.0, 0.5);
  link(1, 2, 1.0, 0.5);
  link(2, 3, 1.0, 0.5);
  std::vector<double> distance;
  std::vector<int> shortest, thick;
  graph_distances(g, {{0, 0.0}}, &distance, &shortest);
  EXPECT_EQ(shortest[3], 0);
  EXPECT_DOUBLE_EQ(distance[3], 1.0);
  thick_paths(g, 0, 0.001, &thick);
  EXPECT_EQ(thick[3], 2);
  EXPECT_EQ(thick[2], 1);
  EXPECT_EQ(thick[1], 0);
  EXPECT_EQ(thick[0], -1);
  // With a floor above the thin waist, the thin link costs 1 / 0.2 = 5 < 3 / 0.5 = 6.
  thick_paths(g, 0, 0.2, &thick);
  EXPECT_EQ(thick[3], 0);
}

TEST(Axes, ParseAndName) {
  EXPECT_EQ(parse_axis("+Y"), Eigen::Vector3d(0, 1, 0));
  EXPECT_EQ(parse_axis("-z"), Eigen::Vector3d(0, 0, -1));
  EXPECT_EQ(parse_axis("X"), Eigen::Vector3d(1, 0, 0));
  EXPECT_THROW(parse_axis("up"), Error);
  EXPECT_THROW(parse_axis("+W"), Error);
  EXPECT_EQ(axis_name({0.1, -0.9, 0.2}), "-Y");
}

TEST(Mirror, FindsThePlaneOfASymmetricCharacter) {
  const Character c = biped();
  Vertices V = c.mesh.V;
  V.col(0).array() += 0.3;  // the plane x = 0.3
  const PreparedMesh m = prepare_mesh(V, c.mesh.F, 0, 0.0, nullptr);
  const DistanceField field =
      signed_distance_field(m.V, m.F, m.face_component, field_spacing(m.V, 1000000));
  const MirrorPlane plane = best_mirror_plane(field, m.V);
  EXPECT_EQ(plane.normal, Eigen::Vector3d::UnitX());
  EXPECT_NEAR(plane.offset, 0.3, field.spacing);
  EXPECT_GT(plane.score, 0.97);
}

TEST(DiscreteEmbedding, FindsTheBipedsLimbsAndUpAxis) {
  const Character c = biped();
  const PreparedMesh m = prepare_mesh(c.mesh.V, c.mesh.F, 0, 0.0, nullptr);
  const DistanceField field =
      signed_distance_field(m.V, m.F, m.face_component, field_spacing(m.V, 1500000));
  const MedialGraph g = medial_graph(field);
  std::vector<Eigen::Vector3d> ups;
  for (int a = 0; a < 3; ++a)
    ups.push_back(Eigen::Vector3d::Unit(a)), ups.push_back(-Eigen::Vector3d::Unit(a));
  const DiscreteEmbedding d = discrete_embedding(g, biped_template(), ups, m.V, nullptr, {});
  EXPECT_EQ(d.up, Eigen::Vector3d::UnitY());
  EXPECT_LT(d.cost, kImplausibleEmbeddingCost);
  auto at = [&](const std::string& n) { return Eigen::Vector3d(g.centers.row(d.nodes.at(n))); };
  // Extremities at the right ends (sides are decided later): hands, feet, head.
  EXPECT_GT(at("head_top").y(), 1.5);
  for (const char* n : {"l_toe", "r_toe"}) EXPECT_LT(at(n).y(), 0.15) << n;
  for (const char* n : {"l_hand", "r_hand"}) EXPECT_GT(std::abs(at(n).x()), 0.5) << n;
  EXPECT_GT(at("l_hand").x() * at("r_hand").x(), -1.0);
  EXPECT_LT(at("l_hand").x() * at("r_hand").x(), 0.0);
  EXPECT_NEAR(at("pelvis").y(), 0.9, 0.2);
  EXPECT_NEAR(at("neck").y(), 1.38, 0.15);
}

TEST(Embedding, PlacesTheBipedsJointsWhereItWasBuilt) {
  const Character c = biped();
  const Embedding e = embed_skeleton(c.mesh.V, c.mesh.F, quick());
  ASSERT_EQ(e.skeleton.layout, &biped_template());
  EXPECT_EQ(e.up, "+Y");
  EXPECT_EQ(e.facing, "+Z");
  EXPECT_TRUE(e.plausible());
  EXPECT_TRUE(e.symmetric);
  std::string which;
  EXPECT_LT(worst_error(e, c, Eigen::Matrix3d::Identity(), 1.0, &which), 0.06) << which;
  // Symmetric input, mirror-symmetric joints.
  for (const std::string& name : biped_template().joint_names) {
    if (name.rfind("l_", 0) != 0) continue;
    const Eigen::Vector3d l = joint(e, name), r = joint(e, "r_" + name.substr(2));
    EXPECT_NEAR(l.x(), -r.x(), 1e-9) << name;
    EXPECT_NEAR(l.y(), r.y(), 1e-9) << name;
    EXPECT_NEAR(l.z(), r.z(), 1e-9) << name;
  }
  EXPECT_GT(joint(e, "l_hand").x(), 0.0);  // the character's own left
}

TEST(Embedding, PlacesTheQuadrupedsJointsWhereItWasBuilt) {
  const Character c = quadruped();
  const Embedding e = embed_skeleton(c.mesh.V, c.mesh.F, quick());
  ASSERT_EQ(e.skeleton.layout, &quadruped_template());
  EXPECT_EQ(e.up, "+Y");
  EXPECT_EQ(e.facing, "+Z");
  EXPECT_TRUE(e.plausible());
  std::string which;
  EXPECT_LT(worst_error(e, c, Eigen::Matrix3d::Identity(), 1.0, &which), 0.08) << which;
  EXPECT_GT(joint(e, "l_front_paw").x(), 0.0);
}

/// Every up and facing among the coordinate axes: the detected axes follow, and so does the
/// character's own left.
class Orientation : public ::testing::TestWithParam<std::pair<const char*, const char*>> {};

TEST_P(Orientation, IsDetectedWhateverTheAxes) {
  const Character c = biped();
  const Eigen::Vector3d up = parse_axis(GetParam().first), front = parse_axis(GetParam().second);
  const Eigen::Matrix3d R = axes_to(up, front);
  const test::Mesh m = transformed(c.mesh, R);
  const Embedding e = embed_skeleton(m.V, m.F, quick());
  EXPECT_EQ(e.up, GetParam().first);
  EXPECT_EQ(e.facing, GetParam().second);
  std::string which;
  EXPECT_LT(worst_error(e, c, R, 1.0, &which), 0.06) << which;
}

INSTANTIATE_TEST_SUITE_P(Axes, Orientation,
                         ::testing::Values(std::make_pair("+Y", "+Z"), std::make_pair("+Y", "-Z"),
                                           std::make_pair("+Y", "+X"), std::make_pair("+Z", "-Y"),
                                           std::make_pair("-Y", "+X"), std::make_pair("+X", "+Z"),
                                           std::make_pair("-Z", "+Y")));

TEST(Embedding, AMirroredCharacterHasItsOwnLeft) {
  const Character c = biped();
  test::Mesh m = c.mesh;
  m.V.col(0) *= -1;  // its left hand is now at -X, where the original's right one was
  const Embedding e = embed_skeleton(m.V, m.F, quick());
  EXPECT_EQ(e.facing, "+Z");
  // Seen facing +Z with Y up, the character's left is +X whatever the mesh was mirrored from.
  EXPECT_GT(joint(e, "l_hand").x(), 0.0);
  Eigen::Matrix3d M = Eigen::Matrix3d::Identity();
  M(0, 0) = -1;
  // The mirror image's l_ joints are the original's r_ joints, mirrored.
  const Character mirrored_truth = [&] {
    Character t = c;
    for (auto& [name, p] : t.joints) {
      std::string other = name;
      if (name.rfind("l_", 0) == 0) other = "r_" + name.substr(2);
      if (name.rfind("r_", 0) == 0) other = "l_" + name.substr(2);
      p = c.joints.at(other);
    }
    return t;
  }();
  EXPECT_LT(worst_error(e, mirrored_truth, M), 0.06);
}

TEST(Embedding, DoesNotDependOnScaleOrWinding) {
  const Character c = biped();
  const Embedding base = embed_skeleton(c.mesh.V, c.mesh.F, quick());
  for (double scale : {1e-3, 1e3}) {
    const test::Mesh m = transformed(c.mesh, Eigen::Matrix3d::Identity(), scale);
    const Embedding e = embed_skeleton(m.V, m.F, quick());
    EXPECT_LT(worst_error(e, c, Eigen::Matrix3d::Identity(), scale), 0.06) << scale;
  }
  test::Mesh flipped = c.mesh;
  flipped.F.col(1).swap(flipped.F.col(2));
  const Embedding e = embed_skeleton(flipped.V, flipped.F, quick());
  EXPECT_EQ((e.skeleton.joints - base.skeleton.joints).cwiseAbs().maxCoeff(), 0.0);
}

TEST(Embedding, IgnoresSmallPartsAndSurvivesHoles) {
  const Character c = biped();
  // Floating props, eyes inside the head and a few faces missing from the torso.
  test::Mesh m = test::merge(c.mesh, test::icosphere(1, 0.02, {1.5, 1.0, 0.0}));
  m = test::merge(m, test::icosphere(1, 0.02, {0.04, 1.64, 0.07}));
  m = test::merge(m, test::icosphere(1, 0.02, {-0.04, 1.64, 0.07}));
  Faces holed(m.F.rows() - 6, 3);
  holed << m.F.topRows(100), m.F.bottomRows(m.F.rows() - 106);
  const Embedding e = embed_skeleton(m.V, holed, quick());
  ASSERT_EQ(e.skeleton.layout, &biped_template());
  bool noted = false;
  for (const std::string& n : e.notes) noted = noted || n.find("ignored 3") != std::string::npos;
  EXPECT_TRUE(noted);
  std::string which;
  EXPECT_LT(worst_error(e, c, Eigen::Matrix3d::Identity(), 1.0, &which), 0.06) << which;
}

TEST(Embedding, LeavesAHeldStaffOutOfTheFit) {
  // The capsule biped (one component per capsule) holding a staff, a separate capsule through
  // its right hand from near the ground to above its shoulder: a false limb the template has no
  // joint for. The fit without it is the biped's, and the note says so.
  const Character c = biped();
  test::Mesh m = c.mesh;
  const Eigen::Vector3d hand = c.joints.at("r_hand");
  add_capsule(&m, {hand.x(), 0.1, hand.z()}, {hand.x(), 1.7, hand.z()}, 0.03);
  const Embedding e = embed_skeleton(m.V, m.F, quick());
  ASSERT_EQ(e.skeleton.layout, &biped_template());
  EXPECT_TRUE(e.plausible()) << e.cost;
  bool noted = false;
  for (const std::string& n : e.notes) noted = noted || n.find("as a prop") != std::string::npos;
  EXPECT_TRUE(noted);
  std::string which;
  EXPECT_LT(worst_error(e, c, Eigen::Matrix3d::Identity(), 1.0, &which), 0.06) << which;
}

TEST(Embedding, IgnoresDuplicateFaces) {
  // Every face doubled (once reversed): the same surface, the same skeleton, and a note.
  const Character c = biped();
  const Embedding base = embed_skeleton(c.mesh.V, c.mesh.F, quick());
  Faces doubled(2 * c.mesh.F.rows(), 3);
  doubled << c.mesh.F, c.mesh.F.rowwise().reverse();
  const Embedding e = embed_skeleton(c.mesh.V, doubled, quick());
  EXPECT_EQ((e.skeleton.joints - base.skeleton.joints).cwiseAbs().maxCoeff(), 0.0);
  bool noted = false;
  for (const std::string& n : e.notes)
    noted = noted || n.find("ignored " + std::to_string(c.mesh.F.rows()) + " duplicate faces") !=
                         std::string::npos;
  EXPECT_TRUE(noted);
}

TEST(Embedding, ACollapsedSkeletonIsRefusedInTheUsersTerms) {
  const Character c = biped();
  EmbeddingOptions o = quick();
  o.pinned["r_shoulder"] = o.pinned["r_elbow"] = c.joints.at("r_elbow");
  try {
    embed_skeleton(c.mesh.V, c.mesh.F, o);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("the automatic skeleton collapsed: joints "
                                         "\"r_shoulder\" and \"r_elbow\" of the biped came "
                                         "out at the same point"),
              std::string::npos)
        << e.what();
    EXPECT_NE(std::string(e.what()).find("skeleton_hints"), std::string::npos);
  }
}

TEST(Embedding, DecimatesDenseMeshesAndSaysSo) {
  const Character c = biped();
  EmbeddingOptions o = quick();
  o.vertex_budget = static_cast<int>(c.mesh.V.rows() / 3);
  const Embedding e = embed_skeleton(c.mesh.V, c.mesh.F, o);
  bool noted = false;
  for (const std::string& n : e.notes)
    noted = noted || n.find("vertex clustering") != std::string::npos;
  EXPECT_TRUE(noted);
  EXPECT_LT(worst_error(e, c, Eigen::Matrix3d::Identity()), 0.07);
}

TEST(Embedding, FollowsHints) {
  const Character c = biped();
  EmbeddingOptions o = quick();
  o.pinned["l_elbow"] = {0.42, 1.18, 0.05};
  o.skeleton_template = "biped";
  o.up = "+Y";
  o.facing = "+Z";
  const Embedding e = embed_skeleton(c.mesh.V, c.mesh.F, o);
  EXPECT_EQ(joint(e, "l_elbow"), o.pinned["l_elbow"]);
  EXPECT_FALSE(e.symmetric && joint(e, "r_elbow").x() == -0.42);  // the pin is not mirrored
  // Every joint pinned: that skeleton, no search.
  EmbeddingOptions all;
  for (const auto& [name, p] : c.joints) all.pinned[name] = p;
  const Embedding given = embed_skeleton(c.mesh.V, c.mesh.F, all);
  EXPECT_EQ(given.skeleton.layout, &biped_template());
  EXPECT_EQ(worst_error(given, c, Eigen::Matrix3d::Identity()), 0.0);
}

TEST(Embedding, FlagsShapesThatAreNoCharacter) {
  test::Mesh cube;
  cube.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) cube.V.row(i) << (i & 1), (i >> 1 & 1), (i >> 2 & 1);
  cube.F.resize(12, 3);
  cube.F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4,
      6, 1, 3, 5, 3, 7, 5;
  try {
    EXPECT_FALSE(embed_skeleton(cube.V, cube.F, quick()).plausible());
  } catch (const Error&) {
  }
  const test::Mesh limb = test::capsule(0.1, 1.0);
  try {
    EXPECT_FALSE(embed_skeleton(limb.V, limb.F, quick()).plausible());
  } catch (const Error&) {
  }
  const test::Mesh ball = test::icosphere(3);
  EXPECT_THROW(embed_skeleton(ball.V, ball.F, quick()), Error);
}

TEST(Embedding, RefusesWhatItCannotUse) {
  const Character c = biped();
  EXPECT_THROW(embed_skeleton(Vertices(0, 3), Faces(0, 3), quick()), Error);
  Vertices nan = c.mesh.V;
  nan(0, 0) = NAN;
  EXPECT_THROW(embed_skeleton(nan, c.mesh.F, quick()), Error);
  Faces flat(2, 3);
  flat << 0, 1, 2, 0, 2, 3;
  Vertices square(4, 3);
  square << 0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0;
  EXPECT_THROW(embed_skeleton(square, flat, quick()), Error);
  EmbeddingOptions o = quick();
  o.skeleton_template = "spider";
  EXPECT_THROW(embed_skeleton(c.mesh.V, c.mesh.F, o), Error);
  o = quick();
  o.up = "upwards";
  EXPECT_THROW(embed_skeleton(c.mesh.V, c.mesh.F, o), Error);
  o = quick();
  o.up = "+Y";
  o.facing = "-Y";
  EXPECT_THROW(embed_skeleton(c.mesh.V, c.mesh.F, o), Error);
  o = quick();
  o.pinned["tentacle"] = {0, 0, 0};
  EXPECT_THROW(embed_skeleton(c.mesh.V, c.mesh.F, o), Error);
}

// ---------------------------------------------------------------------------------------------
// Block figures
// ---------------------------------------------------------------------------------------------

namespace {

/// An axis-aligned box, outward (inward if `flip`): 8 corners, 12 triangles.
test::Mesh box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi, bool flip = false) {
  test::Mesh m;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i)
    m.V.row(i) << (i & 1 ? hi : lo).x(), (i & 2 ? hi : lo).y(), (i & 4 ? hi : lo).z();
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3, 4, 5, 6, 5, 7, 6, 0, 1, 4, 1, 5, 4, 2, 6, 3, 3, 6, 7, 0, 4, 2, 2, 4, 6,
      1, 3, 5, 3, 7, 5;
  if (flip) m.F.col(1).swap(m.F.col(2));
  return m;
}

/// A Minecraft-style avatar, in its pixels, standing on y = 0 and facing +z: legs 4 x 12 x 4,
/// a torso 8 x 12 x 4, arms 4 x 12 x 4 hanging at its sides (or held out, `t_pose`), a head of
/// 8 x 8 x 8 and, with `hat`, a second skin half a pixel over the head, as avatars have. Every
/// box touches its neighbours; the right arm is mirrored from the left, its winding flipped.
struct BlockFigure {
  test::Mesh mesh;
  std::map<std::string, std::pair<Eigen::Vector3d, Eigen::Vector3d>> boxes;
};
BlockFigure block_figure(bool t_pose = false, bool hat = false) {
  BlockFigure b;
  b.boxes = {{"l_leg", {{0, 0, -2}, {4, 12, 2}}},   {"r_leg", {{-4, 0, -2}, {0, 12, 2}}},
             {"torso", {{-4, 12, -2}, {4, 24, 2}}}, {"head", {{-4, 24, -4}, {4, 32, 4}}},
             {"l_arm", {{4, 12, -2}, {8, 24, 2}}},  {"r_arm", {{-8, 12, -2}, {-4, 24, 2}}}};
  if (t_pose) {
    b.boxes["l_arm"] = {{4, 20, -2}, {16, 24, 2}};
    b.boxes["r_arm"] = {{-16, 20, -2}, {-4, 24, 2}};
  }
  for (const auto& [name, range] : b.boxes) {
    const test::Mesh part = box(range.first, range.second, name == "r_arm");
    b.mesh = b.mesh.V.rows() ? test::merge(b.mesh, part) : part;
  }
  if (hat) b.mesh = test::merge(b.mesh, box({-4.5, 23.5, -4.5}, {4.5, 32.5, 4.5}));
  return b;
}

bool inside(const Eigen::Vector3d& p, const std::pair<Eigen::Vector3d, Eigen::Vector3d>& range) {
  return (p.array() >= range.first.array() - 1e-9).all() &&
         (p.array() <= range.second.array() + 1e-9).all();
}

/// Every joint in the box it belongs to, the head bone up the head, the toes ahead.
void expect_block_biped(const Skeleton& s, const BlockFigure& b, const Eigen::Matrix3d& R) {
  ASSERT_EQ(s.layout, &biped_template());
  auto joint = [&](const char* name) {
    return Eigen::Vector3d(R.transpose() * s.joints.row(s.layout->joint_index(name)).transpose());
  };
  for (const char* j : {"pelvis", "spine", "neck"})
    EXPECT_TRUE(inside(joint(j), b.boxes.at("torso"))) << j;
  for (const char* j : {"head", "head_top"}) EXPECT_TRUE(inside(joint(j), b.boxes.at("head"))) << j;
  for (const std::string side : {"l", "r"}) {
    for (const char* j : {"_shoulder", "_elbow", "_wrist", "_hand"})
      EXPECT_TRUE(inside(joint((side + j).c_str()), b.boxes.at(side + "_arm"))) << side + j;
    for (const char* j : {"_hip", "_knee", "_ankle", "_toe"})
      EXPECT_TRUE(inside(joint((side + j).c_str()), b.boxes.at(side + "_leg"))) << side + j;
    EXPECT_GT(joint((side + "_toe").c_str()).z(), joint((side + "_ankle").c_str()).z());
  }
  EXPECT_GT((joint("head_top") - joint("head")).y(), 0.9 * 8);
  for (int j = 0; j < s.layout->bone_count(); ++j) EXPECT_GT(s.length(j), 0.1) << j;
}

}  // namespace

TEST(BlockFigure, LaysTheBipedOnTheBoxesOfAnAvatar) {
  for (bool t_pose : {false, true})
    for (bool hat : {false, true}) {
      SCOPED_TRACE(testing::Message() << "t_pose " << t_pose << " hat " << hat);
      const BlockFigure b = block_figure(t_pose, hat);
      const std::optional<Skeleton> s = block_figure_skeleton(b.mesh.V, b.mesh.F, "auto", "auto");
      ASSERT_TRUE(s);
      expect_block_biped(*s, b, Eigen::Matrix3d::Identity());
      // Welded, the walls two boxes share are there once: the same boxes.
      const WeldedMesh w = weld_vertices(b.mesh.V, b.mesh.F);
      const std::optional<Skeleton> welded = block_figure_skeleton(w.V, w.F, "auto", "auto");
      ASSERT_TRUE(welded);
      EXPECT_LT((welded->joints - s->joints).cwiseAbs().maxCoeff(), 1e-12);
    }
}

TEST(BlockFigure, FindsItsUpAxisAndTakesTheFacingGiven) {
  // Lying along +z, facing -y: x -> x, y -> z, z -> -y.
  Eigen::Matrix3d R;
  R << 1, 0, 0, 0, 0, -1, 0, 1, 0;
  BlockFigure b = block_figure();
  for (Eigen::Index i = 0; i < b.mesh.V.rows(); ++i)
    b.mesh.V.row(i) = (R * b.mesh.V.row(i).transpose()).transpose();
  const std::optional<Skeleton> s = block_figure_skeleton(b.mesh.V, b.mesh.F, "auto", "-Y");
  ASSERT_TRUE(s);
  expect_block_biped(*s, b, R);
  EXPECT_FALSE(block_figure_skeleton(b.mesh.V, b.mesh.F, "+Y", "auto"));
}

TEST(BlockFigure, IsNoneForOtherShapes) {
  const BlockFigure b = block_figure();
  // A sphere's faces are not axis-aligned; a box alone, or a figure without its head, is no
  // avatar.
  const test::Mesh sphere = test::icosphere(2);
  EXPECT_FALSE(block_figure_skeleton(sphere.V, sphere.F, "auto", "auto"));
  const test::Mesh one = box({0, 0, 0}, {1, 2, 1});
  EXPECT_FALSE(block_figure_skeleton(one.V, one.F, "auto", "auto"));
  test::Mesh headless;
  for (const auto& [name, range] : b.boxes)
    if (name != "head") {
      const test::Mesh part = box(range.first, range.second);
      headless = headless.V.rows() ? test::merge(headless, part) : part;
    }
  EXPECT_FALSE(block_figure_skeleton(headless.V, headless.F, "auto", "auto"));
}

TEST(Embedding, FitsABlockFigureByItsBoxes) {
  // Welded, its touching boxes are one slab, which the search fits badly (the legs fuse):
  // the boxes' layout gives the biped, and the note says so.
  const BlockFigure b = block_figure(false, true);
  const WeldedMesh w = weld_vertices(b.mesh.V, b.mesh.F);
  const Embedding e = embed_skeleton(w.V, w.F, quick());
  expect_block_biped(e.skeleton, b, Eigen::Matrix3d::Identity());
  bool noted = false;
  for (const std::string& n : e.notes) noted = noted || n.find("block figure") != std::string::npos;
  EXPECT_TRUE(noted);
}
