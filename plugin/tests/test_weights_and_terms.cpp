// SPDX-License-Identifier: GPL-3.0-or-later
// Bone heat weights, the rig's fitted primitives and the energy terms' targets.
#include "sdstylize/bone_heat.h"
#include "sdstylize/energy_terms.h"
#include "sdstylize/rig.h"
#include "shapes.h"

#include <gtest/gtest.h>

using namespace sds;

namespace {

/// Two bones along the axis of a capsule of radius 0.3 and the given length.
struct Limb {
  test::Mesh mesh;
  SkeletonTemplate layout = test::chain_template(2);
  Skeleton skeleton;
  explicit Limb(double length = 2.0)
      : mesh(test::capsule(0.3, length, 32, static_cast<int>(20 * length))) {
    skeleton.layout = &layout;
    skeleton.joints.resize(3, 3);
    skeleton.joints << 0, 0, 0, 0, 0, length / 2, 0, 0, length;
  }
};

Eigen::MatrixXd dense(const WeightMatrix& W) {
  return Eigen::MatrixXd(W);
}

/// The limb bound to its skeleton by its own bone heat.
Rig limb_rig(const Limb& limb) {
  const TriangleBVH bvh(limb.mesh.V, limb.mesh.F);
  return bind_rig(limb.mesh.V, limb.skeleton,
                  bone_heat_weights(limb.mesh.V, limb.mesh.F, limb.skeleton, bvh).weights, 0);
}

}  // namespace

TEST(BoneHeat, WeightsArePartitionsOfUnityThatFollowTheBones) {
  Limb limb;
  const TriangleBVH bvh(limb.mesh.V, limb.mesh.F);
  const BoneHeat heat = bone_heat_weights(limb.mesh.V, limb.mesh.F, limb.skeleton, bvh);
  const Eigen::MatrixXd W = dense(heat.weights);
  EXPECT_EQ(heat.hidden_vertices, 0);
  EXPECT_GE(W.minCoeff(), 0.0);
  EXPECT_NEAR((W.rowwise().sum().array() - 1.0).abs().maxCoeff(), 0.0, 1e-12);
  // Bone 0's weight falls monotonically along the limb, from ~1 at its far end through a blend
  // at the joint to ~0 at the other end.
  std::vector<std::pair<double, double>> profile;
  for (Eigen::Index i = 0; i < limb.mesh.V.rows(); ++i)
    profile.emplace_back(limb.mesh.V(i, 2), W(i, 0));
  std::sort(profile.begin(), profile.end());
  for (size_t k = 1; k < profile.size(); ++k) {
    if (profile[k].first > profile[k - 1].first + 1e-9) {
      EXPECT_LE(profile[k].second, profile[k - 1].second + 1e-6) << profile[k].first;
    }
  }
  for (const auto& [z, w] : profile) {
    if (z < 0.2) {
      EXPECT_GT(w, 0.95) << z;
    }
    if (z > 1.8) {
      EXPECT_LT(w, 0.05) << z;
    }
    if (std::abs(z - 1.0) < 1e-9) {  // both bones share the joint's ring
      EXPECT_GT(w, 0.25);
      EXPECT_LT(w, 0.75);
    }
  }
}

TEST(BoneHeat, DoesNotDependOnScaleOrWinding) {
  Limb limb;
  const TriangleBVH bvh(limb.mesh.V, limb.mesh.F);
  const Eigen::MatrixXd W =
      dense(bone_heat_weights(limb.mesh.V, limb.mesh.F, limb.skeleton, bvh).weights);

  Limb big;
  big.mesh.V *= 150.0;
  big.skeleton.joints *= 150.0;
  const TriangleBVH big_bvh(big.mesh.V, big.mesh.F);
  const Eigen::MatrixXd Wb =
      dense(bone_heat_weights(big.mesh.V, big.mesh.F, big.skeleton, big_bvh).weights);
  EXPECT_NEAR((W - Wb).cwiseAbs().maxCoeff(), 0.0, 1e-9);

  Limb inward;
  inward.mesh.F.col(1).swap(inward.mesh.F.col(2));
  const TriangleBVH in_bvh(inward.mesh.V, inward.mesh.F);
  const Eigen::MatrixXd Wi =
      dense(bone_heat_weights(inward.mesh.V, inward.mesh.F, inward.skeleton, in_bvh).weights);
  EXPECT_NEAR((W - Wi).cwiseAbs().maxCoeff(), 0.0, 1e-9);
}

TEST(BoneHeat, OnlyVisibleBonesAttract) {
  // A fat capsule (bone 0 on its axis) and, 0.1 beside it, a thin one (bone 1 inside). The
  // fat capsule's near side is closer to bone 1, but bone 1 is hidden behind the thin skin.
  SkeletonTemplate layout;
  layout.name = "pair";
  layout.joint_names = {"a0", "a1", "b0", "b1"};
  layout.bones = {{"fat", 0, 1, BoneLabel::Body, false, -1},
                  {"thin", 2, 3, BoneLabel::Body, false, -1}};
  // Joint "b0" must be reached from the root: model the pair as root -> a1, a1 -> b0 is not a
  // bone; bone heat does not need a tree, only segments.
  Skeleton s;
  s.layout = &layout;
  s.joints.resize(4, 3);
  s.joints << 0, 0, 0.2, 0, 0, 1.8, 1.25, 0, 0.2, 1.25, 0, 1.8;
  const test::Mesh fat = test::capsule(1.0, 2.0, 48, 40, 12);
  const test::Mesh thin =
      test::translated(test::capsule(0.15, 2.0, 16, 40, 6), Eigen::Vector3d(1.25, 0, 0));
  const test::Mesh both = test::merge(fat, thin);
  const TriangleBVH bvh(both.V, both.F);
  const Eigen::MatrixXd W = dense(bone_heat_weights(both.V, both.F, s, bvh).weights);
  int checked = 0;
  for (Eigen::Index i = 0; i < fat.V.rows(); ++i)
    if (fat.V(i, 0) > 0.95 && std::abs(fat.V(i, 2) - 1.0) < 0.5) {
      EXPECT_GT(W(i, 0), 0.99) << "fat-capsule vertex " << i << " bound to the hidden bone";
      ++checked;
    }
  EXPECT_GT(checked, 3);
  for (Eigen::Index i = fat.V.rows(); i < both.V.rows(); ++i) EXPECT_GT(W(i, 1), 0.99);
}

TEST(BoneHeat, LooseComponentsTakeTheirNearestBone) {
  // A small sphere floating outside a capsule sees no bone through its own skin.
  Limb limb;
  const test::Mesh eye = test::icosphere(2, 0.05, Eigen::Vector3d(0.6, 0, 1.7));
  const test::Mesh both = test::merge(limb.mesh, eye);
  const TriangleBVH bvh(both.V, both.F);
  const BoneHeat heat = bone_heat_weights(both.V, both.F, limb.skeleton, bvh);
  const Eigen::MatrixXd W = dense(heat.weights);
  EXPECT_EQ(heat.fallback_components, 1);
  for (Eigen::Index i = limb.mesh.V.rows(); i < both.V.rows(); ++i) EXPECT_NEAR(W(i, 1), 1.0, 1e-9);
}

TEST(Rig, FitsTheHeadSphereAndLimbCapsules) {
  Limb limb;
  const Rig rig = limb_rig(limb);
  // chain_template labels bones as hand (limbs): true radius 0.3, from the cylinder part.
  EXPECT_NEAR(rig.limb_radius[0] / 0.3, 1.0, 0.01);
  EXPECT_NEAR(rig.limb_radius[1] / 0.3, 1.0, 0.01);
  EXPECT_DOUBLE_EQ(bind_rig(limb.mesh.V, limb.skeleton, rig.weights, 0.7).head_radius, 0.7);

  const test::Mesh head = test::icosphere(3, 0.4, Eigen::Vector3d(0.05, 0.02, 1.0));
  SkeletonTemplate one = test::chain_template(1);
  Skeleton s;
  s.layout = &one;
  s.joints.resize(2, 3);
  s.joints << 0, 0, 0.7, 0, 0, 1.3;
  const TriangleBVH hb(head.V, head.F);
  const Rig r = bind_rig(head.V, s, bone_heat_weights(head.V, head.F, s, hb).weights, 0);
  EXPECT_NEAR((r.head_center - Eigen::Vector3d(0.05, 0.02, 1.0)).norm(), 0.0, 1e-6);
  EXPECT_NEAR(r.head_radius, 0.4, 1e-6);
}

TEST(EnergyTerms, IdentityTargetSkeletonGivesBackTheMesh) {
  Limb limb;
  const Rig rig = limb_rig(limb);
  TargetSkeleton same{
      limb.skeleton, Eigen::VectorXd::Ones(2), Eigen::VectorXd::Ones(2), {}, 0.0, {}};
  const std::vector<char> none(limb.mesh.V.rows(), 0);
  const MarkedBones marks = marked_bones(rig, none);
  const PosedBones pose = pose_bones(rig, same, marks, 1.0);
  EXPECT_NEAR((body_proportion_targets(rig, pose) - limb.mesh.V).cwiseAbs().maxCoeff(), 0, 1e-12);
  // The mesh already is the capsule of radius 0.3 that the limb term fits, in its middle.
  const Vertices capsule = limb_capsule_targets(rig, pose);
  for (Eigen::Index i = 0; i < limb.mesh.V.rows(); ++i)
    if (std::abs(limb.mesh.V(i, 2) - 0.5) < 0.2 || std::abs(limb.mesh.V(i, 2) - 1.5) < 0.2) {
      EXPECT_NEAR((capsule.row(i) - limb.mesh.V.row(i)).norm(), 0.0, 0.01);
    }
}

TEST(EnergyTerms, TurningEveryBoneTurnsTheLimbRigidly) {
  // Q on both bones, lengths and widths kept: Eq. 3's targets are the mesh turned by Q about
  // the root, whatever the weights, and the limb term's capsule turns with it.
  Limb limb;
  const Rig rig = limb_rig(limb);
  const Eigen::Matrix3d Q = Eigen::AngleAxisd(0.6, Eigen::Vector3d(1, 2, 0).normalized()).matrix();
  TargetSkeleton turned{limb.skeleton, Eigen::VectorXd::Ones(2), Eigen::VectorXd::Ones(2), {}, 0.0,
                        {Q, Q}};
  turned.skeleton.joints = (limb.skeleton.joints * Q.transpose()).eval();
  const std::vector<char> none(limb.mesh.V.rows(), 0);
  const PosedBones pose = pose_bones(rig, turned, marked_bones(rig, none), 0.0);
  const Vertices expected = limb.mesh.V * Q.transpose();
  EXPECT_NEAR((pose.skeleton.joints - turned.skeleton.joints).cwiseAbs().maxCoeff(), 0, 1e-12);
  EXPECT_NEAR((body_proportion_targets(rig, pose) - expected).cwiseAbs().maxCoeff(), 0, 1e-12);
  const Vertices capsule = limb_capsule_targets(rig, pose);
  for (Eigen::Index i = 0; i < limb.mesh.V.rows(); ++i)
    if (std::abs(limb.mesh.V(i, 2) - 0.5) < 0.2 || std::abs(limb.mesh.V(i, 2) - 1.5) < 0.2) {
      EXPECT_NEAR((capsule.row(i) - expected.row(i)).norm(), 0.0, 0.01);
    }
}

TEST(EnergyTerms, ScalingTheBonesScalesTheLimb) {
  Limb limb(6.0);
  const Rig rig = limb_rig(limb);
  const std::vector<char> none(limb.mesh.V.rows(), 0);
  // Same length and width scale 0.5: Eq. 3 is the uniform scaling about the root, everywhere.
  TargetSkeleton half{limb.skeleton,
                      Eigen::VectorXd::Constant(2, 0.5),
                      Eigen::VectorXd::Constant(2, 0.5),
                      {},
                      0.0,
                      {}};
  half.skeleton.joints *= 0.5;
  const Vertices T =
      body_proportion_targets(rig, pose_bones(rig, half, marked_bones(rig, none), 0.0));
  EXPECT_NEAR((T - 0.5 * limb.mesh.V).cwiseAbs().maxCoeff(), 0.0, 1e-12);
  // Length 0.5, width 0.8: (x, y, z) -> (0.8x, 0.8y, z/2) where a vertex is bound to one bone
  // and projects inside it.
  TargetSkeleton thin{limb.skeleton,
                      Eigen::VectorXd::Constant(2, 0.5),
                      Eigen::VectorXd::Constant(2, 0.8),
                      {},
                      0.0,
                      {}};
  thin.skeleton.joints *= 0.5;
  const Vertices U =
      body_proportion_targets(rig, pose_bones(rig, thin, marked_bones(rig, none), 0.0));
  int checked = 0;
  for (Eigen::Index i = 0; i < limb.mesh.V.rows(); ++i) {
    const Eigen::RowVector3d v = limb.mesh.V.row(i);
    if (v.z() > 0 && v.z() < 6 && rig.weights.row(i).nonZeros() == 1) {
      const Eigen::RowVector3d expected(0.8 * v.x(), 0.8 * v.y(), 0.5 * v.z());
      EXPECT_NEAR((U.row(i) - expected).norm(), 0.0, 1e-12) << v;
      ++checked;
    }
  }
  EXPECT_GT(checked, 100);
}

TEST(EnergyTerms, StretchLengthensTheMarkedIntervalMonotonically) {
  Limb limb;
  const Rig rig = limb_rig(limb);
  std::vector<char> marked(limb.mesh.V.rows(), 0);
  for (Eigen::Index i = 0; i < limb.mesh.V.rows(); ++i)
    marked[i] = limb.mesh.V(i, 2) > 1.3 && limb.mesh.V(i, 2) < 1.7;
  const MarkedBones marks = marked_bones(rig, marked);
  ASSERT_TRUE(marks.touched[1]);
  EXPECT_FALSE(marks.touched[0]);
  EXPECT_NEAR(marks.t_begin[1], 0.3, 0.06);
  EXPECT_NEAR(marks.t_end[1], 0.7, 0.06);

  // The usual SD case: the bone shrinks (k = 0.257, the prototype's camel neck).
  TargetSkeleton shrink{
      limb.skeleton, Eigen::VectorXd::Constant(2, 0.257), Eigen::VectorXd::Ones(2), {}, 0.0, {}};
  double previous_ratio = 0;
  for (double S : {0.0, 0.5, 1.0, 2.0}) {
    const PosedBones pose = pose_bones(rig, shrink, marks, S);
    const double ta = marks.t_begin[1], tb = marks.t_end[1];
    const double marked_length = pose.along(1, tb) - pose.along(1, ta);
    const double rest_length = pose.along(1, 1.0) - marked_length;
    const double ratio = marked_length / rest_length;
    EXPECT_GT(marked_length, 0.0);
    EXPECT_NEAR(marked_length, 0.257 * (1 + S) * (tb - ta), 1e-12);
    EXPECT_NEAR(rest_length, 0.257 * (1 - (tb - ta)), 1e-12);  // the rest keeps k
    if (S > 0) {
      EXPECT_GT(ratio, previous_ratio);
    }
    previous_ratio = ratio;
    // The bone's child joint follows the stretched bone.
    EXPECT_NEAR((pose.skeleton.b(1) - pose.skeleton.a(1)).norm(), 0.257 * (1 + S * (tb - ta)),
                1e-12);
  }
  // Unmarked bones and unmarked meshes do not move.
  const PosedBones pose = pose_bones(rig, shrink, marks, 2.0);
  EXPECT_DOUBLE_EQ(pose.along(0, 0.6), 0.257 * 0.6);
  const std::vector<char> none(limb.mesh.V.rows(), 0);
  const PosedBones plain = pose_bones(rig, shrink, marked_bones(rig, none), 2.0);
  EXPECT_DOUBLE_EQ(plain.along(1, 0.6), 0.257 * 0.6);
}

TEST(EnergyTerms, EnlargePushesMarksAwayFromTheirBone) {
  // An elliptic limb: marked vertices lie 0.3 to 0.45 from the bone. Eq. 12 with R = k = 1 moves
  // each by (S_E d + 1), d = 0 at the nearest marked vertex and 1 at the farthest.
  Limb limb;
  limb.mesh.V.col(0) *= 1.5;
  const Rig rig = limb_rig(limb);
  std::vector<char> marked(limb.mesh.V.rows(), 0);
  for (Eigen::Index i = 0; i < limb.mesh.V.rows(); ++i)
    marked[i] = limb.mesh.V(i, 2) > 1.4 && limb.mesh.V(i, 2) < 1.6;
  const MarkedBones marks = marked_bones(rig, marked);
  EXPECT_NEAR(marks.d_min[1], 0.3, 1e-3);
  EXPECT_NEAR(marks.d_max[1], 0.45, 1e-3);
  TargetSkeleton same{
      limb.skeleton, Eigen::VectorXd::Ones(2), Eigen::VectorXd::Ones(2), {}, 0.0, {}};
  const PosedBones pose = pose_bones(rig, same, marks, 0.0);
  const Vertices base = signature_targets(rig, pose, marks, marked, 0.0);
  const Vertices big = signature_targets(rig, pose, marks, marked, 0.5);
  const Vertices bigger = signature_targets(rig, pose, marks, marked, 1.0);
  for (Eigen::Index i = 0; i < limb.mesh.V.rows(); ++i) {
    if (!marked[i]) {
      EXPECT_EQ(big.row(i).norm(), 0.0);
      continue;
    }
    const Eigen::Vector3d v = limb.mesh.V.row(i);
    EXPECT_NEAR((base.row(i) - v.transpose()).norm(), 0.0, 1e-12);
    auto radial = [](const Eigen::RowVector3d& p) { return Eigen::Vector2d(p.x(), p.y()).norm(); };
    const double r = radial(v.transpose());
    const double d = (r - marks.d_min[1]) / (marks.d_max[1] - marks.d_min[1]);
    if (rig.weights.row(i).nonZeros() == 1) {
      EXPECT_NEAR(radial(big.row(i)), r * (1 + 0.5 * d), 1e-9);
    }
    EXPECT_NEAR(big(i, 2), v.z(), 1e-12);  // across the bone only
    EXPECT_GE(radial(bigger.row(i)), radial(big.row(i)) - 1e-12);
  }
}
