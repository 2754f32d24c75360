// SPDX-License-Identifier: GPL-3.0-or-later
// Laplacians, mesh diagnosis, welding, subdivision and the BVH against exact identities and brute
// force.
#include "sdstylize/bvh.h"
#include "sdstylize/laplacian.h"
#include "sdstylize/measure.h"
#include "sdstylize/mesh_diagnosis.h"
#include "sdstylize/subdivision.h"
#include "sdstylize/weld.h"
#include "shapes.h"

#include <gtest/gtest.h>
#include <Eigen/Dense>

#include <algorithm>
#include <numeric>
#include <random>

using namespace sds;

namespace {

/// Flat n x n grid of unit squares split into triangles, in the z = 0 plane.
test::Mesh grid(int n) {
  test::Mesh m;
  m.V.resize((n + 1) * (n + 1), 3);
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) m.V.row(y * (n + 1) + x) << x, y, 0;
  m.F.resize(2 * n * n, 3);
  int f = 0;
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      const int a = y * (n + 1) + x, b = a + 1, c = a + n + 1, d = c + 1;
      m.F.row(f++) << a, b, d;
      m.F.row(f++) << a, d, c;
    }
  return m;
}

}  // namespace

TEST(Laplacian, CotangentStiffnessIsTheDirichletEnergy) {
  const test::Mesh m = grid(6);
  const SparseMatrix C = cotangent_stiffness(m.V, m.F);
  EXPECT_NEAR((C * Eigen::VectorXd::Ones(C.rows())).norm(), 0.0, 1e-12);
  EXPECT_NEAR((SparseMatrix(C.transpose()) - C).norm(), 0.0, 1e-12);
  // f = 2x + 3y has |grad f|^2 = 13 over an area of 36: f^T C f = 13 * 36 exactly.
  const Eigen::VectorXd f = 2 * m.V.col(0) + 3 * m.V.col(1);
  EXPECT_NEAR(f.dot(C * f), 13.0 * 36.0, 1e-9);
}

TEST(Laplacian, CotangentStiffnessSkipsDegenerateFaces) {
  test::Mesh m = grid(2);
  m.F.conservativeResize(m.F.rows() + 1, 3);
  m.F.row(m.F.rows() - 1) << 0, 1, 2;  // collinear: zero area
  const SparseMatrix C = cotangent_stiffness(m.V, m.F);
  EXPECT_TRUE(Eigen::MatrixXd(C).allFinite());
  const SparseMatrix C0 = cotangent_stiffness(m.V, m.F.topRows(m.F.rows() - 1));
  EXPECT_NEAR((C - C0).norm(), 0.0, 1e-12);
}

TEST(Laplacian, AreasAndUniformLaplacian) {
  const test::Mesh s = test::icosphere(3);
  EXPECT_NEAR(barycentric_areas(s.V, s.F).sum(), surface_area(s.V, s.F), 1e-12);
  EXPECT_NEAR(surface_area(s.V, s.F), 4 * M_PI, 0.05 * 4 * M_PI);
  const SparseMatrix L = uniform_laplacian(static_cast<int>(s.V.rows()), s.F);
  EXPECT_NEAR((L * Eigen::VectorXd::Ones(L.rows())).norm(), 0.0, 1e-12);
  // Vertex 0 of the icosahedron keeps valence 5.
  EXPECT_DOUBLE_EQ(L.coeff(0, 0), 1.0);
  int neighbours = 0;
  for (int j = 1; j < L.cols(); ++j)
    if (L.coeff(0, j) != 0) {
      EXPECT_DOUBLE_EQ(L.coeff(0, j), -0.2);
      ++neighbours;
    }
  EXPECT_EQ(neighbours, 5);
  // One unit square split by a diagonal: edges 1, 1, 1, 1 and sqrt(2).
  EXPECT_NEAR(mean_edge_length(grid(1).V, grid(1).F), (4 + std::sqrt(2.0)) / 5, 1e-12);
}

TEST(MeshDiagnosis, CountsWhatItFinds) {
  const test::Mesh a = test::icosphere(1);
  const MeshDiagnosis d = diagnose_mesh(a.V, a.F);
  EXPECT_EQ(d.component_count, 1);
  EXPECT_EQ(d.boundary_edge_count, 0);
  EXPECT_EQ(d.non_manifold_edge_count, 0);
  EXPECT_EQ(d.degenerate_face_count, 0);

  test::Mesh two = test::merge(a, test::translated(a, Eigen::Vector3d(3, 0, 0)));
  two.V.conservativeResize(two.V.rows() + 1, 3);
  two.V.row(two.V.rows() - 1) << 9, 9, 9;
  const MeshDiagnosis d2 = diagnose_mesh(two.V, two.F);
  EXPECT_EQ(d2.component_count, 2);
  EXPECT_EQ(d2.unreferenced_vertex_count, 1);
  EXPECT_EQ(d2.vertex_component[two.V.rows() - 1], -1);

  test::Mesh open = a;
  open.F.conservativeResize(open.F.rows() - 1, 3);
  EXPECT_EQ(diagnose_mesh(open.V, open.F).boundary_edge_count, 3);

  test::Mesh fin = test::icosphere(0);  // a third face on edge (0, 11): non-manifold
  fin.V.conservativeResize(fin.V.rows() + 1, 3);
  fin.V.row(fin.V.rows() - 1) << 5, 5, 5;
  fin.F.conservativeResize(fin.F.rows() + 1, 3);
  fin.F.row(fin.F.rows() - 1) << 0, 11, static_cast<int>(fin.V.rows()) - 1;
  EXPECT_EQ(diagnose_mesh(fin.V, fin.F).non_manifold_edge_count, 1);
}

TEST(MeshDiagnosis, RefusesWhatNothingCanUse) {
  const test::Mesh a = test::icosphere(1);
  EXPECT_THROW(diagnose_mesh(a.V, Faces(0, 3)), Error);
  Vertices nan = a.V;
  nan(3, 1) = std::numeric_limits<double>::quiet_NaN();
  try {
    diagnose_mesh(nan, a.F);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("non-finite"), std::string::npos);
  }
  Faces bad = a.F;
  bad(0, 0) = 999;
  EXPECT_THROW(diagnose_mesh(a.V, bad), Error);
}

TEST(InvertedFaces, CountFoldsButNotSlivers) {
  // Two faces across an edge; moving the far vertex over the edge flips the second one.
  Vertices V(4, 3);
  V << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0;
  Faces F(2, 3);
  F << 0, 1, 2, 1, 3, 2;
  Vertices moved = V;
  EXPECT_EQ(count_inverted_faces(V, moved, F), 0);
  moved.row(3) << 0.2, 0.2, 0.1;
  EXPECT_EQ(count_inverted_faces(V, moved, F), 1);
  // A sliver, 1% as high as long, flipped: no fold; at 3% it is one.
  for (const auto& [height, folds] : {std::pair{0.01, 0}, std::pair{0.03, 1}}) {
    Vertices sliver(3, 3);
    sliver << 0, 0, 0, 1, 0, 0, 0.5, height, 0;
    Vertices flipped = sliver;
    flipped(2, 1) = -height;
    const Faces one = (Faces(1, 3) << 0, 1, 2).finished();
    EXPECT_EQ(is_sliver_face(sliver, one, 0), folds == 0);
    EXPECT_EQ(count_inverted_faces(sliver, flipped, one), folds) << height;
  }
}

TEST(TriangleBVH, AgreesWithBruteForce) {
  const test::Mesh s = test::icosphere(3);
  const TriangleBVH bvh(s.V, s.F);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.5, 1.5);
  int hits = 0;
  for (int k = 0; k < 2000; ++k) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng)), q(u(rng), u(rng), u(rng));
    int brute = 0;
    for (Eigen::Index f = 0; f < s.F.rows(); ++f) {
      const Eigen::Vector3d a = s.V.row(s.F(f, 0)), b = s.V.row(s.F(f, 1)), c = s.V.row(s.F(f, 2));
      // Solve p + t (q - p) = a + u (b - a) + v (c - a) directly.
      Eigen::Matrix3d M;
      M << p - q, b - a, c - a;
      const Eigen::Vector3d x = M.colPivHouseholderQr().solve(p - a);
      if (x[0] > 1e-9 && x[0] < 1 - 1e-9 && x[1] >= 0 && x[2] >= 0 && x[1] + x[2] <= 1) ++brute;
    }
    EXPECT_EQ(bvh.count_crossings(p, q), brute);
    EXPECT_EQ(bvh.segment_hits(p, q, -1), brute > 0);
    hits += brute > 0;
  }
  EXPECT_GT(hits, 500);
}

TEST(TriangleBVH, SkipsTheStartVertexFaces) {
  const test::Mesh s = test::icosphere(2);
  const TriangleBVH bvh(s.V, s.F);
  const Eigen::Vector3d v = s.V.row(0);
  EXPECT_FALSE(bvh.segment_hits(v, Eigen::Vector3d::Zero(), 0));  // inward: sees the centre
  EXPECT_TRUE(bvh.segment_hits(v, -2 * v, 0));                    // through the far side
  EXPECT_EQ(bvh.count_crossings(Eigen::Vector3d(0.1, 0.2, 0.05), Eigen::Vector3d(5, 0.3, 0.2)), 1);
}

namespace {

/// Every face with its own three vertices, in a shuffled order: an STL-like export.
test::Mesh triangle_soup(const test::Mesh& m, unsigned seed) {
  std::vector<int> order(3 * m.F.rows());
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937(seed));
  test::Mesh soup;
  soup.V.resize(static_cast<Eigen::Index>(order.size()), 3);
  soup.F.resize(m.F.rows(), 3);
  for (size_t s = 0; s < order.size(); ++s) {
    const int corner = order[s];
    soup.V.row(static_cast<Eigen::Index>(s)) = m.V.row(m.F(corner / 3, corner % 3));
    soup.F(corner / 3, corner % 3) = static_cast<int>(s);
  }
  return soup;
}

}  // namespace

TEST(WeldVertices, KeepsAMeshWithoutCopiesAsItIs) {
  const test::Mesh m = test::icosphere(2);
  const WeldedMesh w = weld_vertices(m.V, m.F);
  EXPECT_EQ(w.merged_vertices, 0);
  EXPECT_EQ(w.collapsed_faces + w.repeated_faces, 0);
  EXPECT_TRUE(w.V == m.V);
  EXPECT_TRUE(w.F == m.F);
  for (Eigen::Index i = 0; i < m.V.rows(); ++i) EXPECT_EQ(w.welded_of[i], i);
}

TEST(WeldVertices, ATriangleSoupBecomesTheMeshAgain) {
  const test::Mesh m = test::icosphere(2);
  const test::Mesh soup = triangle_soup(m, 7);
  const WeldedMesh w = weld_vertices(soup.V, soup.F);
  ASSERT_EQ(w.V.rows(), m.V.rows());
  EXPECT_EQ(w.merged_vertices, soup.V.rows() - m.V.rows());
  ASSERT_EQ(w.F.rows(), m.F.rows());
  // The same surface: each welded face is a soup face on the copies' shared rows.
  for (Eigen::Index f = 0; f < w.F.rows(); ++f)
    for (int c = 0; c < 3; ++c) EXPECT_TRUE(w.V.row(w.F(f, c)) == soup.V.row(soup.F(f, c)));
  const MeshDiagnosis d = diagnose_mesh(w.V, w.F);
  EXPECT_EQ(d.component_count, 1);
  EXPECT_EQ(d.boundary_edge_count, 0);
  // Copies get bit-identical values back.
  const Vertices moved = w.unweld(Vertices(w.V * 2.0));
  for (Eigen::Index i = 0; i < soup.V.rows(); ++i) EXPECT_TRUE(moved.row(i) == 2.0 * soup.V.row(i));
}

TEST(WeldVertices, MergesWithinTheToleranceAsBruteForceDoes) {
  // Points on a coarse lattice, each with copies jittered by up to 0.9 tolerance radius, some
  // straddling the lattice's (and the buckets') sides; pairs farther than the radius stay apart.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  std::vector<Eigen::RowVector3d> points;
  for (int i = 0; i < 300; ++i) {
    const Eigen::RowVector3d base(unit(rng), unit(rng), unit(rng));
    const int copies = 1 + static_cast<int>(rng() % 3);
    for (int c = 0; c < copies; ++c) points.push_back(base);
  }
  Vertices V(static_cast<Eigen::Index>(points.size()), 3);
  for (size_t i = 0; i < points.size(); ++i) V.row(static_cast<Eigen::Index>(i)) = points[i];
  const double diagonal = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  const double tolerance = 1e-3, radius = tolerance * diagonal;
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    for (int a = 0; a < 3; ++a) V(i, a) += 0.3 * radius * unit(rng);
  Faces F(1, 3);
  F << 0, 1, 2;
  const WeldedMesh w = weld_vertices(V, F, tolerance);
  // Brute force: the transitive closure of "within the radius".
  const Eigen::Index n = V.rows();
  std::vector<int> label(n);
  std::iota(label.begin(), label.end(), 0);
  for (bool changed = true; changed;) {
    changed = false;
    for (Eigen::Index i = 0; i < n; ++i)
      for (Eigen::Index j = 0; j < n; ++j)
        if ((V.row(i) - V.row(j)).norm() <= radius && label[j] < label[i]) {
          label[i] = label[j];
          changed = true;
        }
  }
  for (Eigen::Index i = 0; i < n; ++i)
    for (Eigen::Index j = 0; j < i; ++j)
      EXPECT_EQ(w.welded_of[i] == w.welded_of[j], label[i] == label[j]) << i << " " << j;
}

TEST(WeldVertices, DropsCollapsedAndRepeatedFaces) {
  const test::Mesh m = test::icosphere(1);
  test::Mesh doubled;
  doubled.V = m.V;
  doubled.F.resize(2 * m.F.rows() + 1, 3);
  doubled.F.topRows(m.F.rows()) = m.F;
  // The same faces again, reversed (the back of a two-sided card), and one face on one vertex.
  doubled.F.middleRows(m.F.rows(), m.F.rows()) = m.F.rowwise().reverse();
  doubled.F.bottomRows(1) << 0, 0, 1;
  const WeldedMesh w = weld_vertices(doubled.V, doubled.F);
  EXPECT_TRUE(w.F == m.F);
  EXPECT_EQ(w.repeated_faces, m.F.rows());
  EXPECT_EQ(w.collapsed_faces, 1);
}

TEST(WeldVertices, MergesMarksAndImportanceOverCopies) {
  const test::Mesh soup = triangle_soup(test::icosphere(1), 11);
  const WeldedMesh w = weld_vertices(soup.V, soup.F);
  std::vector<char> marked(soup.V.rows(), 0);
  marked[5] = 1;
  Eigen::VectorXd importance = Eigen::VectorXd::Ones(soup.V.rows());
  importance[9] = 0.0;
  const std::vector<char> m = w.any_copy(marked);
  const Eigen::VectorXd q = w.least_copy(importance);
  for (Eigen::Index i = 0; i < w.V.rows(); ++i) {
    EXPECT_EQ(m[i] != 0, i == w.welded_of[5]);
    EXPECT_EQ(q[i], i == w.welded_of[9] ? 0.0 : 1.0);
  }
}

TEST(TriangleBVH, NearestPointAgreesWithBruteForce) {
  const test::Mesh m = test::icosphere(2);
  const TriangleBVH bvh(m.V, m.F);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> unit(-1.5, 1.5);
  for (int s = 0; s < 200; ++s) {
    const Eigen::Vector3d p(unit(rng), unit(rng), unit(rng));
    // Only the faces of the upper half count.
    auto upper = [&](int f) { return m.V(m.F(f, 0), 1) > 0; };
    const TriangleBVH::Nearest n = bvh.nearest(p, upper);
    double best = std::numeric_limits<double>::infinity();
    for (int f = 0; f < m.F.rows(); ++f) {
      if (!upper(f)) continue;
      // Brute force over a fine barycentric grid, and the corners and edges exactly.
      for (int i = 0; i <= 40; ++i)
        for (int j = 0; i + j <= 40; ++j) {
          const double u = i / 40.0, v = j / 40.0;
          const Eigen::Vector3d q = (1 - u - v) * Eigen::Vector3d(m.V.row(m.F(f, 0))) +
                                    u * Eigen::Vector3d(m.V.row(m.F(f, 1))) +
                                    v * Eigen::Vector3d(m.V.row(m.F(f, 2)));
          best = std::min(best, (q - p).norm());
        }
    }
    ASSERT_GE(n.face, 0);
    EXPECT_TRUE(upper(n.face));
    EXPECT_LE(n.distance, best + 1e-12);
    EXPECT_GE(n.distance, best - 2e-3);  // the grid's resolution
    const Eigen::Vector3d q = n.barycentric[0] * Eigen::Vector3d(m.V.row(m.F(n.face, 0))) +
                              n.barycentric[1] * Eigen::Vector3d(m.V.row(m.F(n.face, 1))) +
                              n.barycentric[2] * Eigen::Vector3d(m.V.row(m.F(n.face, 2)));
    EXPECT_NEAR((q - p).norm(), n.distance, 1e-12);
  }
}

TEST(MidpointSubdivision, SamplesTheSameSurfaceFiner) {
  const test::Mesh m = test::icosphere(1);
  Vertices V2;
  Faces F2;
  midpoint_subdivision(m.V, m.F, 2, V2, F2);
  // Euler: a closed genus-0 mesh of 16x the faces has 8 F + 2 vertices, each level adding one
  // vertex per edge; the input's come first, unchanged.
  EXPECT_EQ(F2.rows(), 16 * m.F.rows());
  EXPECT_EQ(V2.rows(), F2.rows() / 2 + 2);
  EXPECT_TRUE(V2.topRows(m.V.rows()) == m.V);
  auto area = [](const Vertices& V, const Faces& F) {
    double sum = 0;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), c = V.row(F(f, 2));
      sum += (b - a).cross(c - a).norm();
    }
    return sum;
  };
  // The same flat triangles: the area is kept, and every small face turns the way its parent
  // does (so the windings agree).
  EXPECT_NEAR(area(V2, F2), area(m.V, m.F), 1e-12);
  for (Eigen::Index f = 0; f < m.F.rows(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)), b = m.V.row(m.F(f, 1)), c = m.V.row(m.F(f, 2));
    const Eigen::Vector3d n = (b - a).cross(c - a);
    for (Eigen::Index g = 16 * f; g < 16 * (f + 1); ++g) {  // face f's children, in order
      const Eigen::Vector3d p = V2.row(F2(g, 0)), q = V2.row(F2(g, 1)), r = V2.row(F2(g, 2));
      const Eigen::Vector3d child = (q - p).cross(r - p);
      EXPECT_NEAR(child.cross(n).norm(), 0.0, 1e-12);
      EXPECT_GT(child.dot(n), 0.0);
    }
  }
  int count = 0;
  EXPECT_EQ(vertex_components(static_cast<int>(V2.rows()), F2, &count).size(), V2.rows());
  EXPECT_EQ(count, 1);  // midpoints are shared across edges: no cracks
}
