// SPDX-License-Identifier: GPL-3.0-or-later
// Skeleton templates, the JSON file, and Eq. 1's target skeleton.
#include "sdstylize/skeleton.h"
#include "sdstylize/target_skeleton.h"
#include "shapes.h"

#include <gtest/gtest.h>

using namespace sds;

namespace {

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

class Templates : public ::testing::TestWithParam<const SkeletonTemplate*> {};

TEST_P(Templates, AreTreesWithMirroredPairs) {
  const SkeletonTemplate& t = *GetParam();
  std::vector<char> reached(t.joint_count(), 0);
  reached[0] = 1;
  for (const BoneSpec& b : t.bones) {
    ASSERT_GE(b.from, 0);
    ASSERT_GE(b.to, 0);
    EXPECT_TRUE(reached[b.from]) << b.name << ": parents come before children";
    EXPECT_FALSE(reached[b.to]) << b.name << ": each joint ends one bone";
    reached[b.to] = 1;
    if (b.mirror >= 0) {
      const BoneSpec& m = t.bones[b.mirror];
      EXPECT_EQ(m.mirror, t.bone_index(b.name));
      EXPECT_EQ(m.label, b.label);
      EXPECT_EQ(m.height_related, b.height_related);
    }
  }
  EXPECT_EQ(t.bone_count(), t.joint_count() - 1);
  EXPECT_EQ(t.bones[t.head_bone].label, BoneLabel::Head);
  EXPECT_LE(t.bone_count(), 32);
}

INSTANTIATE_TEST_SUITE_P(BipedAndQuadruped, Templates,
                         ::testing::Values(&biped_template(), &quadruped_template()));

TEST(SkeletonFile, RoundTripsAndNamesItsErrors) {
  const Skeleton s = test::biped_skeleton();
  const Skeleton back = parse_skeleton_json(skeleton_to_json(s), "test");
  EXPECT_EQ(back.layout, s.layout);
  EXPECT_EQ(back.joints, s.joints);

  const std::string good = skeleton_to_json(s);
  auto replaced = [&](const std::string& from, const std::string& to) {
    std::string t = good;
    t.replace(t.find(from), from.size(), to);
    return t;
  };
  EXPECT_TRUE(contains(error_of([&] { parse_skeleton_json("{", "f"); }), "not valid JSON"));
  EXPECT_TRUE(
      contains(error_of([&] { parse_skeleton_json(replaced("\"pelvis\"", "\"pelvsi\""), "f"); }),
               "unknown joint \"pelvsi\""));
  EXPECT_TRUE(
      contains(error_of([&] { parse_skeleton_json(replaced("\"biped\"", "\"bird\""), "f"); }),
               "unknown template"));
  EXPECT_TRUE(contains(
      error_of([&] { parse_skeleton_json(replaced("\"version\": 1", "\"version\": 2"), "f"); }),
      "version"));
  EXPECT_TRUE(
      contains(error_of([&] { parse_skeleton_json(replaced("\"joints\"", "\"jionts\""), "f"); }),
               "unknown key"));
  // Drop the pelvis: "missing".
  std::string missing = good;
  const size_t a = missing.find("\"pelvis\""), b = missing.find("\"spine\"");
  missing.erase(a, b - a);
  EXPECT_TRUE(contains(error_of([&] { parse_skeleton_json(missing, "f"); }),
                       "joint \"pelvis\" of the biped template is missing"));
  EXPECT_TRUE(
      contains(error_of([&] { read_skeleton_file("/nonexistent/skeleton.json"); }), "cannot read"));
}

TEST(SkeletonFile, RefusesSkeletonsOfOtherMeshes) {
  const test::Mesh box = test::translated(test::icosphere(1, 0.5), Eigen::Vector3d(0, 0.5, 0));
  Skeleton s = test::biped_skeleton();
  EXPECT_NO_THROW(check_skeleton_fits_mesh(s, box.V));
  s.joints.row(biped_template().joint_index("l_hand")) << 40, 0, 0;
  EXPECT_TRUE(contains(error_of([&] { check_skeleton_fits_mesh(s, box.V); }), "\"l_hand\""));
  s = test::biped_skeleton();
  s.joints.row(biped_template().joint_index("head_top")) =
      s.joints.row(biped_template().joint_index("head"));
  EXPECT_TRUE(contains(error_of([&] { check_skeleton_fits_mesh(s, box.V); }), "zero length"));
}

TEST(TargetSkeleton, MeetsEquationOneExactly) {
  const Skeleton s = test::biped_skeleton();
  const double width = 0.3;
  const SkeletonProportions in = skeleton_proportions(s, width);
  for (double rho_h : {1.5, 2.0, 2.5, 3.7, 5.0})
    for (double rho_bf : {0.0, 0.3, 1.0, 5.0})
      for (double delta : {0.2, 0.55, 1.0}) {
        const TargetSkeleton t = target_skeleton(s, {rho_h, rho_bf, delta}, width);
        const SkeletonProportions& p = t.proportions;
        const double bf = rho_bf == 0.0 ? in.body_to_feet() : rho_bf;
        EXPECT_NEAR(p.head() / rho_h, 1.0, 1e-12);
        EXPECT_NEAR(p.body_to_feet() / bf, 1.0, 1e-12);
        EXPECT_NEAR(p.body_width_ratio() / delta, 1.0, 1e-12);
        EXPECT_NEAR(p.head_length, in.head_length, 1e-15);
        // Bones keep their directions; left and right end equally long.
        const SkeletonTemplate& tl = *s.layout;
        for (int j = 0; j < tl.bone_count(); ++j) {
          const Eigen::Vector3d d0 = (s.b(j) - s.a(j)).normalized();
          const Eigen::Vector3d d1 = (t.skeleton.b(j) - t.skeleton.a(j)).normalized();
          EXPECT_NEAR((d0 - d1).norm(), 0.0, 1e-12) << tl.bones[j].name;
          if (tl.bones[j].mirror >= 0) {
            EXPECT_NEAR(t.skeleton.length(j), t.skeleton.length(tl.bones[j].mirror), 1e-12);
          }
          // R_j = delta_WB L_H / W, at most kMaxWidthToLength times the bone's own k_j, and a
          // limb's at least min(1, kStubbyLimb k_j): stubby limbs.
          const double k = t.length_scale[j];
          const BoneLabel label = tl.bones[j].label;
          const bool limb = label == BoneLabel::Hand || label == BoneLabel::Feet;
          const double across = std::min(p.body_width / width, kMaxWidthToLength * k);
          EXPECT_DOUBLE_EQ(t.width_scale[j], j == tl.head_bone ? 1.0
                                             : limb
                                                 ? std::max(across, std::min(1.0, kStubbyLimb * k))
                                                 : across);
        }
        EXPECT_EQ(t.skeleton.joints.row(0), s.joints.row(0));  // the root stays
      }
}

TEST(TargetSkeleton, TheSdHeadGrowsEveryHead) {
  // Long heads: the classic 2.5 where it makes the head 2 times bigger relative to the
  // height, the input's own / 2 where the input is already near 2.5, never below 1.2.
  EXPECT_DOUBLE_EQ(sd_head_proportion(7.0), 2.5);
  EXPECT_DOUBLE_EQ(sd_head_proportion(5.0), 2.5);
  EXPECT_DOUBLE_EQ(sd_head_proportion(3.6), 1.8);
  EXPECT_DOUBLE_EQ(sd_head_proportion(2.0), 1.2);
  const Skeleton s = test::biped_skeleton();
  const double input = skeleton_proportions(s, 0.3).head();
  const TargetSkeleton t = target_skeleton(s, {0.0, 0.0, 0.8}, 0.3);
  EXPECT_DOUBLE_EQ(t.head_proportion, sd_head_proportion(input));
  EXPECT_NEAR(t.proportions.head(), sd_head_proportion(input), 1e-12);
  EXPECT_LE(t.proportions.head(), input / kSdHeadGrowth + 1e-12);
}

TEST(TargetSkeleton, ChildrenFollowTheirParents) {
  const Skeleton s = test::biped_skeleton();
  const TargetSkeleton t = target_skeleton(s, {2.0, 0.0, 0.5}, 0.3);
  const SkeletonTemplate& tl = *s.layout;
  for (int j = 0; j < tl.bone_count(); ++j) {
    const Eigen::Vector3d expected = t.skeleton.a(j) + t.length_scale[j] * (s.b(j) - s.a(j));
    EXPECT_NEAR((t.skeleton.b(j) - expected).norm(), 0.0, 1e-12);
  }
  // Lower rho_H shortens the body (and so the character) around a fixed head.
  const TargetSkeleton t3 = target_skeleton(s, {3.0, 0.0, 0.5}, 0.3);
  const int top = tl.joint_index("head_top");
  EXPECT_LT(t.skeleton.joints(top, 1), t3.skeleton.joints(top, 1));
}

TEST(TargetSkeleton, RefusesOutOfRangeProportions) {
  const Skeleton s = test::biped_skeleton();
  EXPECT_TRUE(contains(error_of([&] {
                         target_skeleton(s, {7.0, 0.0, 0.5}, 0.3);
                       }),
                       "head_proportion = 7 is outside its range [1.5, 5]"));
  EXPECT_TRUE(contains(error_of([&] {
                         target_skeleton(s, {2.0, 0.1, 0.5}, 0.3);
                       }),
                       "body_to_feet_proportion"));
  EXPECT_TRUE(contains(error_of([&] {
                         target_skeleton(s, {2.0, 0.0, 1.5}, 0.3);
                       }),
                       "body_width_proportion"));
  EXPECT_THROW(target_skeleton(s, {std::nan(""), 0.0, 0.5}, 0.3), Error);
}

namespace {

/// A dog-like quadruped (y up, facing +z), its head bone from the skull back to the snout,
/// `head_length` times as long as the dog's.
Skeleton quadruped_skeleton(const Eigen::Vector3d& head_drop, double head_length = 1.0) {
  const SkeletonTemplate& t = quadruped_template();
  std::map<std::string, Eigen::Vector3d> p = {
      {"pelvis", {0, 0.6, -0.4}},        {"spine", {0, 0.62, 0}},
      {"chest", {0, 0.62, 0.35}},        {"head", {0, 0.8, 0.5}},
      {"snout", {0, 0.7, 0.8}},          {"tail_tip", {0, 0.5, -0.8}},
      {"l_shoulder", {0.1, 0.55, 0.35}}, {"l_elbow", {0.1, 0.35, 0.36}},
      {"l_wrist", {0.1, 0.12, 0.34}},    {"l_front_paw", {0.1, 0.0, 0.38}},
      {"l_hip", {0.1, 0.55, -0.4}},      {"l_knee", {0.1, 0.35, -0.36}},
      {"l_ankle", {0.1, 0.12, -0.42}},   {"l_hind_paw", {0.1, 0.0, -0.38}}};
  for (const char* side :
       {"shoulder", "elbow", "wrist", "front_paw", "hip", "knee", "ankle", "hind_paw"}) {
    Eigen::Vector3d left = p.at(std::string("l_") + side);
    p[std::string("r_") + side] = {-left.x(), left.y(), left.z()};
  }
  p["snout"] = p["head"] + head_length * (p["snout"] - p["head"]);
  p["head"] += head_drop;
  p["snout"] += head_drop;
  Skeleton s;
  s.layout = &t;
  s.joints.resize(t.joint_count(), 3);
  for (int j = 0; j < t.joint_count(); ++j) s.joints.row(j) = p.at(t.joint_names[j]);
  return s;
}

/// The corners of a box around the head bone, and a point on the ground.
Vertices head_box(const Skeleton& s) {
  const int H = s.layout->head_bone;
  Vertices V(9, 3);
  for (int i = 0; i < 8; ++i)
    V.row(i) = (i % 2 ? s.a(H) : s.b(H)) + Eigen::Vector3d(0, i & 2 ? 0.1 : -0.2, i & 4 ? 0.05 : 0);
  V.row(8) << 0, 0, 0;  // the ground
  return V;
}

/// The lowest point along up of the head box's corners (the head vertices of head_box),
/// carried by the target skeleton: moved with the head joint and turned with the neck.
double lowest_head_point(const Skeleton& in, const TargetSkeleton& t, const Vertices& V) {
  const int H = in.layout->head_bone;
  double low = 1e9;
  for (int i = 0; i < 8; ++i)
    low = std::min(low, (t.skeleton.a(H) + t.rotation[H] * (V.row(i).transpose() - in.a(H))).y());
  return low;
}

/// The lowest paw's rise.
double ground_rise(const Skeleton& in, const TargetSkeleton& t) {
  double rise = 1e9;
  for (const char* paw : {"l_front_paw", "l_hind_paw"}) {
    const int j = in.layout->joint_index(paw);
    rise = std::min(rise, t.skeleton.joints(j, 1) - in.joints(j, 1));
  }
  return rise;
}

double wanted_clearance(const Vertices& V) {
  const double low = V.topRows(8).col(1).minCoeff(), high = V.topRows(8).col(1).maxCoeff();
  return std::min(kQuadrupedHeadClearance * (high - low), 0.5 * low);  // the ground is y = 0
}

/// The lift is one of the 8 angles up to kMaxNeckLift, the smallest that clears the head box
/// on its legs; returns the angle.
double expect_smallest_lift(const Skeleton& low, const Proportions& p, const Vertices& V,
                            const GroundedHead& lifted) {
  const double angle = lifted.neck_lift.norm(), step = kMaxNeckLift / 8;
  EXPECT_GT(angle, 0.0);
  EXPECT_NEAR(std::remainder(angle, step), 0.0, 1e-12);
  auto clearance = [&](double a) {
    const TargetSkeleton t =
        target_skeleton(low, p, 0.2, lifted.proportion, a / angle * lifted.neck_lift);
    return lowest_head_point(low, t, V) - ground_rise(low, t);
  };
  EXPECT_GE(clearance(angle), wanted_clearance(V) - 1e-12);
  EXPECT_LT(clearance(angle - step), wanted_clearance(V));
  EXPECT_LT(clearance(0.0), wanted_clearance(V));
  return angle;
}

}  // namespace

TEST(TargetSkeleton, AQuadrupedsSdHeadStaysOffTheGround) {
  const Eigen::Vector3d up(0, 1, 0);
  const std::vector<int> head = {0, 1, 2, 3, 4, 5, 6, 7};
  const Proportions p{0.0, 0.0, 0.8};
  // Held high, the head clears the ground at the plain SD head.
  const Skeleton high = quadruped_skeleton({0, 0.5, 0});
  const double plain = sd_head_proportion(skeleton_proportions(high, 0.2).head());
  const GroundedHead held = grounded_sd_head(high, p, 0.2, head_box(high), head, up);
  EXPECT_DOUBLE_EQ(held.proportion, plain);
  EXPECT_EQ(held.neck_lift.norm(), 0.0);
  // Hung low, shorter legs would sink it. With a long head (rho_H 3.0) the plain SD head's
  // legs keep 0.25 of their length, too short to hold up a body: the legs keep 0.3, the neck
  // is lifted by the smallest angle that holds the head up on them (on those legs the neck as
  // it is would not), and the trunk still shrinks as the plain SD head asks.
  const Skeleton low = quadruped_skeleton({0, -0.35, 0}, 1.25);
  const Vertices V = head_box(low);
  const double in = skeleton_proportions(low, 0.2).head();
  ASSERT_NEAR(in, 3.0, 0.05);
  const double sd = sd_head_proportion(in);
  const GroundedHead lifted = grounded_sd_head(low, p, 0.2, V, head, up);
  const double feet = skeleton_proportions(low, 0.2).feet_sum;
  const TargetSkeleton plain_low = target_skeleton(low, p, 0.2);
  ASSERT_LT(plain_low.proportions.feet_sum / feet, kMinLiftedLegs);
  const TargetSkeleton t = target_skeleton(low, p, 0.2, lifted.proportion, lifted.neck_lift);
  EXPECT_NEAR(t.proportions.feet_sum / feet, kMinLiftedLegs, 1e-12);
  expect_smallest_lift(low, p, V, lifted);
  EXPECT_GT(lifted.proportion, sd);
  const int spine = low.layout->bone_index("spine_lower");
  const int thigh = low.layout->bone_index("l_thigh");
  EXPECT_NEAR(t.length_scale[spine], plain_low.length_scale[spine], 1e-12);
  EXPECT_GT(t.length_scale[thigh], plain_low.length_scale[thigh]);
}

TEST(TargetSkeleton, ANeckLongerThanTheHeadIsNotLifted) {
  // The skull then lies in the neck bone (the embedding's head bone is the snout, a boar's):
  // turning the neck up would tilt the forequarters. Longer legs hold the head up instead.
  const Eigen::Vector3d up(0, 1, 0);
  const std::vector<int> head = {0, 1, 2, 3, 4, 5, 6, 7};
  const Proportions p{0.0, 0.0, 0.8};
  const Skeleton low = quadruped_skeleton({0, -0.35, 0}, 0.6);
  ASSERT_GT(low.length(low.layout->bone_index("neck")), low.length(low.layout->head_bone));
  const GroundedHead g = grounded_sd_head(low, p, 0.2, head_box(low), head, up);
  EXPECT_EQ(g.neck_lift.norm(), 0.0);
  EXPECT_GT(g.proportion, sd_head_proportion(skeleton_proportions(low, 0.2).head()));
}

TEST(TargetSkeleton, AQuadrupedsLowHeadIsLiftedAtTheNeckOnShortLegs) {
  const Eigen::Vector3d up(0, 1, 0);
  const std::vector<int> head = {0, 1, 2, 3, 4, 5, 6, 7};
  const Proportions p{0.0, 0.0, 0.8};
  // A shorter head (rho_H 4.14): the plain SD head's legs keep 0.34 of their length, and the
  // neck, turned up, holds the head off the ground on them.
  const Skeleton low = quadruped_skeleton({0, -0.35, 0}, 0.8);
  const Vertices V = head_box(low);
  const double in = skeleton_proportions(low, 0.2).head();
  ASSERT_NEAR(in, 4.14, 0.01);
  const int neck = low.layout->bone_index("neck");
  ASSERT_LT(low.length(neck), 0.9 * low.length(low.layout->head_bone));
  const GroundedHead lifted = grounded_sd_head(low, p, 0.2, V, head, up);
  EXPECT_DOUBLE_EQ(lifted.proportion, sd_head_proportion(in));
  expect_smallest_lift(low, p, V, lifted);
  // About the body's lateral axis (x), turning the snout up.
  EXPECT_NEAR(std::abs(lifted.neck_lift.normalized().x()), 1.0, 1e-12);
  const TargetSkeleton t = target_skeleton(low, p, 0.2, lifted.proportion, lifted.neck_lift);
  const int snout = low.layout->joint_index("snout");
  EXPECT_GT(t.skeleton.joints(snout, 1) - t.skeleton.a(neck).y(),
            low.joints(snout, 1) - low.a(neck).y());
  // The neck and head turn; no other bone does, and every bone keeps its length scale.
  const TargetSkeleton straight = target_skeleton(low, p, 0.2, lifted.proportion);
  for (int j = 0; j < low.layout->bone_count(); ++j) {
    const bool turns = j == neck || j == low.layout->head_bone;
    EXPECT_EQ(t.rotation[j].isIdentity(1e-12), !turns) << low.layout->bones[j].name;
    EXPECT_NEAR(t.length_scale[j], straight.length_scale[j], 1e-12);
    EXPECT_NEAR((t.skeleton.b(j) - t.skeleton.a(j)).norm(),
                (straight.skeleton.b(j) - straight.skeleton.a(j)).norm(), 1e-12);
  }
}
