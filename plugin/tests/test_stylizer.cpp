// SPDX-License-Identifier: GPL-3.0-or-later
// The whole solve on small meshes: exact cases, smoothing, determinism, re-solve.
#include "sdstylize/laplacian.h"
#include "sdstylize/stylizer.h"
#include "shapes.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>

using namespace sds;

namespace {

/// The proportions that keep the input: the target skeleton is the input skeleton.
Proportions own_proportions(const Stylizer& st) {
  const SkeletonProportions p = st.stylize({}).input_proportions;
  return {p.head(), p.body_to_feet(), p.body_width_ratio()};
}

double mean_laplacian(const Vertices& V, const Faces& F) {
  const SparseMatrix L = uniform_laplacian(static_cast<int>(V.rows()), F);
  return (L * Eigen::MatrixXd(V)).rowwise().norm().mean();
}

}  // namespace

TEST(Stylizer, KeepsTheMeshWhenTheProportionsAreTheInputsOwn) {
  StylizeSetup setup = test::ellipsoid_setup(3);
  setup.weights = {1.0, 0.0, 0.0, 0.0, 1.0};
  const Stylizer stylizer(setup);
  const StylizeResult r = stylizer.stylize({own_proportions(stylizer), 0.0, 0.0});
  EXPECT_NEAR((r.V - setup.V).cwiseAbs().maxCoeff(), 0.0, 1e-12);
  EXPECT_LT(r.relative_residual, 1e-12);
  EXPECT_EQ(r.inverted_faces, 0);
}

TEST(Stylizer, SmoothingWeightSmooths) {
  double previous = 1e300;
  for (double ws : {0.0, 1.0, 10.0, 100.0}) {
    StylizeSetup setup = test::ellipsoid_setup(3);
    setup.weights.smooth = ws;
    const Stylizer stylizer(setup);
    const StylizeResult r = stylizer.stylize({own_proportions(stylizer), 0.0, 0.0});
    const double lap = mean_laplacian(r.V, setup.F);
    EXPECT_LT(lap, previous) << "w_smooth " << ws;
    previous = lap;
  }
}

TEST(Stylizer, SmoothingDoesNotDependOnResolution) {
  // Uniform-Laplacian smoothing shrinks a sphere; the normalisation makes the shrink the same
  // at every resolution (unnormalised it falls with edge length^4: 16x per 4x split).
  std::vector<double> shrink;
  for (int levels : {3, 4, 5}) {
    StylizeSetup setup;
    const test::Mesh m = test::icosphere(levels, 0.5, Eigen::Vector3d(0, 0.5, 0));
    setup.V = m.V;
    setup.F = m.F;
    setup.skeleton = test::biped_skeleton();
    setup.weights = {1.0, 0.0, 0.0, 2000.0, 1.0};
    const Stylizer stylizer(setup);
    const StylizeResult r = stylizer.stylize({own_proportions(stylizer), 0.0, 0.0});
    shrink.push_back((setup.V - r.V).rowwise().norm().mean());
  }
  EXPECT_GT(shrink[0], 1e-4);
  EXPECT_NEAR(shrink[1] / shrink[0], 1.0, 0.1);
  EXPECT_NEAR(shrink[2] / shrink[0], 1.0, 0.1);
}

TEST(Stylizer, IsDeterministicAndReSolvesExactly) {
  const StylizeSetup setup = test::ellipsoid_setup(3);
  const Stylizer a(setup), b(setup);
  const StylizeParameters p{{2.0, 0.0, 0.5}, 0.0, 0.0};
  const StylizeResult ra = a.stylize(p), rb = b.stylize(p);
  EXPECT_TRUE((ra.V.array() == rb.V.array()).all());
  a.stylize({{3.0, 1.0, 0.8}, 0.0, 0.0});
  EXPECT_TRUE((a.stylize(p).V.array() == ra.V.array()).all());
  EXPECT_LT(ra.relative_residual, 1e-10);
}

TEST(Stylizer, LowerHeadProportionGivesABiggerHead) {
  const StylizeSetup setup = test::ellipsoid_setup(3);
  const Stylizer stylizer(setup);
  double previous = 0;
  for (double rho : {3.5, 3.0, 2.5, 2.0, 1.5}) {
    const StylizeResult r = stylizer.stylize({{rho, 0.0, 0.5}, 0.0, 0.0});
    EXPECT_NEAR(r.target.proportions.head(), rho, 1e-9 * rho);
    const double head_share = 1.0 / r.measured_output.head();
    EXPECT_GT(head_share, previous) << rho;
    previous = head_share;
  }
}

TEST(Stylizer, ReportsHowMuchTheHeadsShareOfTheFigureGrew) {
  const StylizeSetup setup = test::ellipsoid_setup(3);
  const Stylizer stylizer(setup);
  const Rig& rig = stylizer.rig();
  auto share = [&](const Vertices& V) {  // bbox diagonal of the head's vertices over the whole's
    std::vector<Eigen::Index> head;
    for (Eigen::Index i = 0; i < V.rows(); ++i)
      if (rig.dominant_bone[i] == rig.skeleton.layout->head_bone) head.push_back(i);
    const Vertices H = V(head, Eigen::all);
    return (H.colwise().maxCoeff() - H.colwise().minCoeff()).norm() /
           (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  };
  auto warned = [](const StylizeResult& r) {
    return std::any_of(r.warnings.begin(), r.warnings.end(), [](const std::string& w) {
      return w.find("the head grows only") != std::string::npos;
    });
  };
  double previous = 0;
  for (double rho : {3.0, 2.0, 1.5}) {
    const StylizeResult r = stylizer.stylize({{rho, 0.0, 0.5}, 0.0, 0.0});
    EXPECT_NEAR(r.head_share_growth, share(r.V) / share(setup.V), 1e-12);
    EXPECT_GT(r.head_share_growth, previous);
    EXPECT_FALSE(warned(r)) << "an explicit head_proportion is what the user asked for";
    previous = r.head_share_growth;
  }
  // At the defaults, a head that grows less than kSdHeadShareGrowth times is reported.
  const StylizeResult sd = stylizer.stylize({});
  EXPECT_EQ(warned(sd), sd.head_share_growth < kSdHeadShareGrowth) << sd.head_share_growth;
}

TEST(Stylizer, RefusesBadParameters) {
  StylizeSetup setup = test::ellipsoid_setup(2);
  setup.weights.smooth = -1;
  EXPECT_THROW(Stylizer{setup}, Error);
  setup = test::ellipsoid_setup(2);
  setup.weights.proportion = 0;
  EXPECT_THROW(Stylizer{setup}, Error);
  setup = test::ellipsoid_setup(2);
  setup.smoothing_weight = Eigen::VectorXd::Constant(setup.V.rows(), -1.0);
  EXPECT_THROW(Stylizer{setup}, Error);
  const Stylizer ok(test::ellipsoid_setup(2));
  EXPECT_THROW(ok.stylize({{2.0, 0.0, 0.5}, -1.0, 0.0}), Error);
  EXPECT_THROW(ok.stylize({{2.0, 0.0, 0.5}, 0.0, 11.0}), Error);
  EXPECT_THROW(ok.stylize({{9.0, 0.0, 0.5}, 0.0, 0.0}), Error);
}

TEST(Stylizer, GivenBoneWeightsReplaceTheHeatWeights) {
  const StylizeSetup heat_setup = test::ellipsoid_setup(3);
  const Stylizer heat(heat_setup);
  // The heat weights themselves, scaled (they are normalised): the same result.
  StylizeSetup given = heat_setup;
  given.bone_weights = heat.rig().weights * 3.0;
  const Stylizer same(given);
  const StylizeParameters p{{2.5, 0.0, 0.8}, 0.0, 0.0};
  EXPECT_LT((same.stylize(p).V - heat.stylize(p).V).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_TRUE(same.rig().weights.isApprox(heat.rig().weights, 1e-15));
  // Every vertex on the first bone alone: the rig binds exactly that.
  const int n = static_cast<int>(given.V.rows());
  given.bone_weights = WeightMatrix(n, given.skeleton.layout->bone_count());
  for (int i = 0; i < n; ++i) given.bone_weights.insert(i, 0) = 1.0;
  const Stylizer one_bone(given);
  EXPECT_EQ(one_bone.rig().weights.nonZeros(), n);
  EXPECT_EQ(one_bone.rig().dominant_bone.maxCoeff(), 0);
}

TEST(Stylizer, RefusesBadBoneWeights) {
  StylizeSetup setup = test::ellipsoid_setup(3);
  const int n = static_cast<int>(setup.V.rows());
  const int bones = setup.skeleton.layout->bone_count();
  auto refused = [&](const WeightMatrix& w, const std::string& words) {
    StylizeSetup s = setup;
    s.bone_weights = w;
    try {
      const Stylizer stylizer(s);
      ADD_FAILURE() << "accepted: " << words;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    }
  };
  WeightMatrix w(n, bones);
  for (int i = 0; i < n; ++i) w.insert(i, 1) = 1.0;
  WeightMatrix negative = w;
  negative.coeffRef(5, 1) = -1.0;
  refused(negative, "the bone weight of vertex 5 on bone");
  WeightMatrix empty = w;
  empty.coeffRef(7, 1) = 0.0;
  refused(empty, "vertex 7 has no bone weight");
  refused(WeightMatrix(n, bones + 1), "one column per biped bone");
}

namespace {

/// Two meshes as one, `part`'s vertices after `body`'s.
struct Joined {
  Vertices V;
  Faces F;
};
Joined joined(const test::Mesh& body, const test::Mesh& part) {
  Vertices V(body.V.rows() + part.V.rows(), 3);
  V << body.V, part.V;
  Faces F(body.F.rows() + part.F.rows(), 3);
  F << body.F, part.F.array() + static_cast<int>(body.V.rows());
  return {V, F};
}

}  // namespace

TEST(AttachedParts, FollowTheAffineDeformationOfTheBodyUnderThem) {
  // A ball (the body) and a small ball touching it (an eye): under any affine map of the body
  // the eye moves with exactly that map.
  const test::Mesh body = test::icosphere(2, 1.0);
  const test::Mesh eye = test::icosphere(1, 0.2, Eigen::Vector3d(0, 0, 1.15));
  const Joined mesh = joined(body, eye);
  const Vertices& V = mesh.V;
  const Faces& F = mesh.F;
  int count = 0;
  const Eigen::VectorXi component = vertex_components(static_cast<int>(V.rows()), F, &count);
  ASSERT_EQ(count, 2);
  Skeleton elsewhere = test::biped_skeleton();  // no bone through the eye
  elsewhere.joints.col(0).array() += 10.0;
  const std::vector<AttachedPart> parts = find_attached_parts(V, F, component, count, elsewhere);
  ASSERT_EQ(parts.size(), 1u);
  EXPECT_EQ(parts[0].vertices.size(), static_cast<size_t>(eye.V.rows()));
  const Eigen::Vector3d shift(0.3, -0.2, 0.1);
  auto moved = [&](const Eigen::Matrix3d& map) {
    Eigen::MatrixXd X = (V * map.transpose()).rowwise() + shift.transpose();
    Eigen::MatrixXd solved = X;
    solved.bottomRows(eye.V.rows()).setZero();  // wherever the solve left the eye
    attach_parts(parts, V, F, solved);
    EXPECT_TRUE(solved.topRows(body.V.rows()) == X.topRows(body.V.rows()));
    return std::pair{X, solved};
  };
  // A rotation and uniform scale of the body: the eye follows it exactly.
  const Eigen::Matrix3d similarity =
      0.6 * Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const auto [X, solved] = moved(similarity);
  EXPECT_LT((solved - X).cwiseAbs().maxCoeff(), 1e-9);
  // Squashed and sheared: the eye moves with the surface under it (its thickness across that
  // nearly flat patch is the similarity's), and stays an unfolded ball on it.
  Eigen::Matrix3d squash;
  squash << 0.7, 0.1, 0.0, 0.0, 0.5, 0.0, 0.0, 0.2, 1.3;
  const auto [Y, attached] = moved(squash);
  const Eigen::RowVector3d centre = attached.bottomRows(eye.V.rows()).colwise().mean();
  const Eigen::RowVector3d expected = Y.bottomRows(eye.V.rows()).colwise().mean();
  EXPECT_LT((centre - expected).norm(), 0.15);  // the ball's radius is 0.2, its centre 0.15 out
  const Vertices after = attached;
  EXPECT_EQ(count_inverted_faces(V, after, F), 0);
}

TEST(AttachedParts, ARiderOfAnySizeRidesWithoutTurningAFace) {
  // A ball nearly as big as the body, sitting in it (a rider on its mount): a part, whatever its
  // size. Under a shear that turns faces of a ball by more than a right angle, the rider moves
  // with the nearest similarity instead, and no face of it turns its back on its input side.
  const test::Mesh body = test::icosphere(2, 1.0);
  const test::Mesh rider = test::icosphere(2, 0.9, Eigen::Vector3d(0, 0, 1.85));
  const Joined mesh = joined(body, rider);
  const Vertices& V = mesh.V;
  const Faces& F = mesh.F;
  int count = 0;
  const Eigen::VectorXi component = vertex_components(static_cast<int>(V.rows()), F, &count);
  Skeleton elsewhere = test::biped_skeleton();
  elsewhere.joints.col(0).array() += 10.0;
  const std::vector<AttachedPart> parts = find_attached_parts(V, F, component, count, elsewhere);
  ASSERT_EQ(parts.size(), 1u);
  Eigen::Matrix3d shear;
  shear << 1.0, 2.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0;
  const Faces rider_faces = F.bottomRows(rider.F.rows());
  const Vertices sheared = V * shear.transpose();
  ASSERT_GT(count_inverted_faces(V, sheared, rider_faces), 0);  // the shear itself turns faces
  Eigen::MatrixXd X = sheared;
  attach_parts(parts, V, F, X);
  const Vertices after = X;
  EXPECT_EQ(count_inverted_faces(V, after, rider_faces), 0);
  // Still on the body: its lowest point near the sheared body's top.
  EXPECT_LT(std::abs(after.bottomRows(rider.V.rows()).col(2).minCoeff() - 0.95), 0.2);
}

TEST(AttachedParts, LimbsAndFarPartsAreNotParts) {
  // A part holding a bone (a limb modelled apart) and a part too far from the body stay with
  // the energy.
  const Skeleton s = test::biped_skeleton();
  const int forearm = s.layout->bone_index("l_forearm");
  const Eigen::Vector3d mid = 0.5 * (s.a(forearm) + s.b(forearm));
  // The limb's ball touches the body's (centred on the elbow), around the forearm's middle.
  const test::Mesh body = test::icosphere(2, 0.5 * s.length(forearm), s.a(forearm));
  const test::Mesh limb = test::icosphere(1, 0.05, mid);
  const test::Mesh far = test::icosphere(1, 0.05, s.a(forearm) + Eigen::Vector3d(0, 0, 2.0));
  Vertices V(body.V.rows() + limb.V.rows() + far.V.rows(), 3);
  V << body.V, limb.V, far.V;
  Faces F(body.F.rows() + limb.F.rows() + far.F.rows(), 3);
  F << body.F, limb.F.array() + static_cast<int>(body.V.rows()),
      far.F.array() + static_cast<int>(body.V.rows() + limb.V.rows());
  int count = 0;
  const Eigen::VectorXi component = vertex_components(static_cast<int>(V.rows()), F, &count);
  EXPECT_TRUE(find_attached_parts(V, F, component, count, s).empty());
}
