// SPDX-License-Identifier: GPL-3.0-or-later
#include "sdstylize/stylizer.h"

#include "sdstylize/bvh.h"
#include "sdstylize/energy_solve.h"
#include "sdstylize/folds.h"
#include "sdstylize/laplacian.h"
#include "sdstylize/parts.h"
#include "sdstylize/subdivision.h"

#include <Eigen/SparseCholesky>

#include <chrono>
#include <cmath>
#include <future>
#include <sstream>

namespace sds {
namespace {

class Stopwatch {
 public:
  double lap() {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - start_).count();
    start_ = now;
    return s;
  }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

void check_weight(const char* name, double value) {
  if (std::isfinite(value) && value >= 0.0 && value <= 1e6) return;
  std::ostringstream s;
  s << name << " = " << value << " is outside its range [0, 1e6]";
  throw Error(s.str());
}

Eigen::VectorXd mask_vector(const std::vector<char>& mask) {
  Eigen::VectorXd v(mask.size());
  for (size_t i = 0; i < mask.size(); ++i) v[i] = mask[i] ? 1.0 : 0.0;
  return v;
}

std::string count_text(int count, const char* what) {
  return std::to_string(count) + " " + what;
}

}  // namespace

WeightMatrix normalized_bone_weights(const WeightMatrix& weights, int vertex_count,
                                     const SkeletonTemplate& layout) {
  if (weights.rows() != vertex_count || weights.cols() != layout.bone_count())
    throw Error("the bone weights are " + std::to_string(weights.rows()) + " x " +
                std::to_string(weights.cols()) + ", not one row per vertex (" +
                std::to_string(vertex_count) + ") and one column per " + layout.name + " bone (" +
                std::to_string(layout.bone_count()) + ")");
  WeightMatrix out = weights;
  out.makeCompressed();
  for (int i = 0; i < vertex_count; ++i) {
    double sum = 0;
    for (WeightMatrix::InnerIterator it(out, i); it; ++it) {
      if (!(std::isfinite(it.value()) && it.value() >= 0.0)) {
        std::ostringstream s;
        s << "the bone weight of vertex " << i << " on bone \"" << layout.bones[it.col()].name
          << "\" is " << it.value() << ": bone weights must be finite and >= 0";
        throw Error(s.str());
      }
      sum += it.value();
    }
    if (!(sum > 0))
      throw Error("vertex " + std::to_string(i) +
                  " has no bone weight (all its weights are 0): give every vertex a weight on "
                  "some bone");
    for (WeightMatrix::InnerIterator it(out, i); it; ++it) it.valueRef() /= sum;
  }
  out.prune(0.0);
  return out;
}

void check_term_weights(const TermWeights& w) {
  check_weight("w_proportion", w.proportion);
  check_weight("w_head_sphere", w.head_sphere);
  check_weight("w_limb_capsule", w.limb_capsule);
  check_weight("w_smooth", w.smooth);
  check_weight("w_signature", w.signature);
  if (!(w.proportion > 0.0))
    throw Error(
        "w_proportion must be positive: the body proportion term (Eq. 5) is the only "
        "one that holds every vertex");
}

void check_emphasis(double stretch, double enlarge) {
  for (const auto& [name, value] :
       {std::pair{"stretch_factor", stretch}, {"enlarge_factor", enlarge}})
    if (!(std::isfinite(value) && value >= 0.0 && value <= 10.0)) {
      std::ostringstream s;
      s << name << " = " << value << " is outside its range [0, 10]";
      throw Error(s.str());
    }
}

Stylizer::Stylizer(StylizeSetup setup) : setup_(std::move(setup)) {
  Stopwatch clock;
  const Vertices& V = setup_.V;
  const Faces& F = setup_.F;
  const int n = static_cast<int>(V.rows());
  check_term_weights(setup_.weights);
  if (!(std::isfinite(setup_.head_radius) && setup_.head_radius >= 0.0))
    throw Error("head_radius must be 0 (fit it) or a positive length");
  iterative_ = setup_.energy_solve == EnergySolve::Iterative ||
               (setup_.energy_solve == EnergySolve::Automatic && n > kIterativeSolveVertices);

  // What needs only the connectivity runs beside the diagnosis and the visibility: the
  // one-ring pattern and its symbolic analysis (the bone heat's, and the preconditioner's of
  // the iterative solve), the two-ring pattern of A and its analysis for the direct solve, and
  // the BVH. Faces with bad indices are left to diagnose_mesh to report.
  SparseCholesky one_ring;
  std::shared_future<SparseMatrix> star;
  std::future<void> one_ring_analysis, energy_analysis;
  std::future<TriangleBVH> bvh_build;
  if (n > 0 && F.size() > 0 && F.minCoeff() >= 0 && F.maxCoeff() < n) {
    star = std::async(std::launch::async, [&] { return vertex_star(n, F); }).share();
    one_ring_analysis = std::async(std::launch::async, [&, star] { one_ring.analyze(star.get()); });
    if (!iterative_)
      energy_analysis = std::async(std::launch::async, [&, star] {
        A_ = two_ring_pattern(star.get());
        solver_.analyze(A_);
      });
    if (setup_.bone_weights.rows() == 0)
      bvh_build = std::async(std::launch::async, [&] { return TriangleBVH(V, F); });
  }
  diagnosis_ = diagnose_mesh(V, F);
  slivers_.resize(F.rows());
  for (Eigen::Index f = 0; f < F.rows(); ++f) slivers_[f] = is_sliver_face(V, F, f);
  if (!setup_.skeleton.layout) throw Error("internal: no skeleton");
  check_skeleton_fits_mesh(setup_.skeleton, V);
  if (setup_.marked.empty()) setup_.marked.assign(n, 0);
  if (static_cast<int>(setup_.marked.size()) != n) throw Error("internal: marks per vertex");
  if (setup_.smoothing_weight.size() == 0) setup_.smoothing_weight.setOnes(n);
  if (setup_.smoothing_weight.size() != n) throw Error("internal: smoothing weight per vertex");
  if (!setup_.smoothing_weight.allFinite() || setup_.smoothing_weight.minCoeff() < 0.0)
    throw Error(
        "the per-vertex importance (vertex quality) must be finite and >= 0: 0 keeps a "
        "detail, 1 smooths it as usual");

  const MeshDiagnosis& d = diagnosis_;
  if (d.component_count > 1)
    warnings_.push_back(count_text(d.component_count, "connected components") +
                        ": parts that see no bone are bound to their nearest bone");
  if (d.non_manifold_edge_count > 0)
    warnings_.push_back(count_text(d.non_manifold_edge_count, "non-manifold edges") +
                        " (Filters > Cleaning and Repairing can fix them)");
  if (d.boundary_edge_count > 0)
    warnings_.push_back(count_text(d.boundary_edge_count, "boundary edges") +
                        ": the mesh has holes; visibility of the bones may leak through them");
  if (d.degenerate_face_count > 0)
    warnings_.push_back(count_text(d.degenerate_face_count, "degenerate faces") +
                        " are ignored by the bone weights");
  if (d.unreferenced_vertex_count > 0)
    warnings_.push_back(count_text(d.unreferenced_vertex_count, "unreferenced vertices") +
                        " follow their nearest bone");

  // Given weights skip the bone heat, and with it the visibility that only the heat needs:
  // only unreferenced vertices are then detached by it. A coarse mesh's heat weights are those
  // of a finer sampling of its surface.
  const bool given_weights = setup_.bone_weights.rows() > 0;
  const bool coarse = !given_weights && n < kWeightVertices;
  WeightMatrix weights;
  BoneVisibility visibility;
  BoneHeat heat;
  if (given_weights) {
    weights = normalized_bone_weights(setup_.bone_weights, n, *setup_.skeleton.layout);
    visibility.detached.assign(n, 0);
    for (int i = 0; i < n; ++i) visibility.detached[i] = diagnosis_.vertex_component[i] < 0;
  } else if (coarse) {
    heat = surface_bone_heat_weights(V, F, setup_.skeleton);
    visibility.detached = heat.detached;
  } else {
    visibility = bone_visibility(V, F, setup_.skeleton, bvh_build.get());
  }
  // Detached parts follow their bones: components that see no bone, and small separate parts
  // (eyes, teeth: under kSmallPart of the area). No sphere, capsule or smoothing term reshapes
  // them sensibly: the head sphere would flatten an eyeball onto the skull, smoothing shrink it.
  const Eigen::VectorXd area = barycentric_areas(V, F);
  Eigen::VectorXd part_area = Eigen::VectorXd::Zero(std::max(1, diagnosis_.component_count));
  for (int i = 0; i < n; ++i)
    if (diagnosis_.vertex_component[i] >= 0) part_area[diagnosis_.vertex_component[i]] += area[i];
  // Parts that sit on the body follow the surface under them (attach_parts, after the solve).
  parts_ = find_attached_parts(V, F, diagnosis_.vertex_component, diagnosis_.component_count,
                               setup_.skeleton);
  std::vector<char> detached(n, 0);
  for (const AttachedPart& part : parts_)
    for (int i : part.vertices) detached[i] = 1;
  for (int i = 0; i < n; ++i) {
    const int c = diagnosis_.vertex_component[i];
    const bool small =
        c >= 0 && diagnosis_.component_count > 1 && part_area[c] < kSmallPart * part_area.sum();
    detached[i] = detached[i] || visibility.detached[i] || small;
    if (detached[i]) setup_.smoothing_weight[i] = 0;
  }
  const TermWeights& w = setup_.weights;
  const double reference_edge = std::sqrt(2.0 * area.sum() / (std::sqrt(3.0) * kSmoothingVertices));
  const double scale = std::pow(reference_edge / mean_edge_length(V, star.get()), 4);
  smooth_ = w.smooth * scale * setup_.smoothing_weight;
  one_ring_analysis.get();

  if (!given_weights) {
    if (!coarse) heat = bone_heat_weights(V, F, star.get(), visibility, one_ring);
    measure_levels_ = heat.subdivision_levels;
    fine_dominant_ = std::move(heat.fine_dominant);
    hidden_count_ = heat.hidden_vertices;
    if (heat.hidden_vertices > 0)
      warnings_.push_back(count_text(heat.hidden_vertices, "vertices") +
                          " see no bone; their weights come from their neighbours");
    weights = std::move(heat.weights);
  }
  rig_ = bind_rig(V, setup_.skeleton, std::move(weights), setup_.head_radius);
  for (int i = 0; i < n; ++i)
    if (detached[i]) rig_.head_vertices[i] = rig_.limb_vertices[i] = 0;
  marks_ = marked_bones(rig_, setup_.marked);
  for (char m : setup_.marked) marked_count_ += m ? 1 : 0;
  axes_ = body_axes(setup_.skeleton);
  measured_input_ = measure(V);
  body_width_ = std::max(measured_input_.body_width, shoulder_width(setup_.skeleton));
  for (Eigen::Index i = 0; i < V.rows(); ++i)
    if (rig_.dominant_bone[i] == setup_.skeleton.layout->head_bone)
      head_bound_.push_back(static_cast<int>(i));
  head_share_ = head_share(V, head_bound_);
  times_.weights = clock.lap();

  // A = w_p I + w_fH D_H + w_fL D_L + w_a D_a + w_s L^T W L (normal equations of Eq. 14).
  L_ = uniform_laplacian(star.get());
  Lt_ = L_.transpose();
  data_ =
      w.proportion * Eigen::VectorXd::Ones(n) + w.head_sphere * mask_vector(rig_.head_vertices) +
      w.limb_capsule * mask_vector(rig_.limb_vertices) + w.signature * mask_vector(setup_.marked);
  if (iterative_) {
    // A itself is still needed, for CG's products and the fold repair: assemble it while the
    // preconditioner's C is factored (on the bone heat's analysis: same one-ring pattern).
    // Not beside the bone heat's factorization with the masks guessed: two factorizations at
    // once, each with its BLAS threads, take longer than one after the other.
    auto assembly = std::async(std::launch::async, [&] {
      A_ = two_ring_pattern(star.get());
      fill_smoothing_matrix(L_, Lt_, smooth_, data_, A_);
    });
    EnergyPreconditioner M = energy_preconditioner(star.get(), smooth_, data_);
    preconditioner_scale_ = std::move(M.scale);
    times_.assembly = clock.lap();
    one_ring.factor(M.C, "energy preconditioner (Eq. 14)");
    preconditioner_ = one_ring.float_factor();
    assembly.get();
    times_.factor = clock.lap();
  } else {
    energy_analysis.get();
    fill_smoothing_matrix(L_, Lt_, smooth_, data_, A_);
    times_.assembly = clock.lap();
    solver_.factor(A_, "energy (Eq. 14)");
    solver_.make_simplicial();  // re-solves: 9.6 ms against 12 ms at 26k vertices
    times_.factor = clock.lap();
  }
}

StylizeResult Stylizer::stylize(const StylizeParameters& p) const {
  Stopwatch clock;
  check_emphasis(p.stretch, p.enlarge);
  StylizeResult r;
  const GroundedHead grounded =
      setup_.skeleton.layout->name == "quadruped" && p.proportions.head == 0.0
          ? grounded_sd_head(setup_.skeleton, p.proportions, body_width_, setup_.V, head_bound_,
                             axes_.up)
          : GroundedHead{};
  r.target = target_skeleton(setup_.skeleton, p.proportions, body_width_, grounded.proportion,
                             grounded.neck_lift);
  r.neck_lift = grounded.neck_lift.norm();
  r.input_proportions = skeleton_proportions(setup_.skeleton, body_width_);
  const PosedBones pose = pose_bones(rig_, r.target, marks_, p.stretch);
  r.posed = pose.skeleton;
  if (p.proportions.head != 0.0 && p.proportions.head >= r.input_proportions.head()) {
    std::ostringstream s;
    s.precision(3);
    s << "head_proportion " << p.proportions.head << " is looser than the character's own "
      << r.input_proportions.head()
      << ": the head does not grow; set a lower one, or 0 for an SD head on any character";
    r.warnings.push_back(s.str());
  }
  if (marked_count_ == 0 && (p.stretch > 0 || p.enlarge > 0))
    r.warnings.push_back(
        "stretch_factor / enlarge_factor have no effect: no faces are selected "
        "(select the signature feature's faces first)");

  const TermWeights& w = setup_.weights;
  const int n = static_cast<int>(setup_.V.rows());
  Eigen::MatrixXd b = w.proportion * body_proportion_targets(rig_, pose);
  const Vertices head = head_sphere_targets(setup_.V, rig_, pose);
  const Vertices limb = limb_capsule_targets(rig_, pose);
  const Vertices signature = signature_targets(rig_, pose, marks_, setup_.marked, p.enlarge);
  for (int i = 0; i < n; ++i) {
    if (rig_.head_vertices[i]) b.row(i) += w.head_sphere * head.row(i);
    if (rig_.limb_vertices[i]) b.row(i) += w.limb_capsule * limb.row(i);
    if (setup_.marked[i]) b.row(i) += w.signature * signature.row(i);
  }
  Eigen::MatrixXd X;
  if (iterative_) {
    // Start from the targets' own weighted mean, A's solution without the smoothing.
    X = data_.cwiseInverse().asDiagonal() * b;
    const CgReport cg = preconditioned_cg(A_, preconditioner_, preconditioner_scale_, b, X,
                                          kCgTolerance, kCgMaxIterations);
    r.cg_iterations = cg.iterations;
    if (!cg.converged)
      r.warnings.push_back("the iterative solve stopped at a relative residual of " +
                           std::to_string(cg.residual));
  } else {
    X = solver_.solve(b);
  }
  Eigen::MatrixXd AX;
  symmetric_product(A_, X, AX);
  r.relative_residual = (AX - b).norm() / std::max(b.norm(), 1e-300);
  r.repaired_faces = repair_folds(X, b);
  attach_parts(parts_, setup_.V, setup_.F, X);
  r.V = X;
  r.times = times_;
  r.times.solve = clock.lap();

  r.measured_input = measured_input_;
  r.measured_output = measure(r.V);
  r.inverted_faces = count_inverted_faces(setup_.V, r.V, setup_.F);
  r.head_share_growth = head_share_ > 0 ? head_share(r.V, head_bound_) / head_share_ : 0.0;
  if (p.proportions.head == 0.0 && head_share_ > 0 && r.head_share_growth < kSdHeadShareGrowth) {
    std::ostringstream s;
    s.precision(3);
    s << "the head grows only " << r.head_share_growth
      << " times against the figure (a hat, a held prop or a long snout bound to the head keeps "
         "it from growing more); a lower head_proportion makes it bigger";
    r.warnings.push_back(s.str());
  }
  return r;
}

MeshProportions Stylizer::measure(const Vertices& X) const {
  if (measure_levels_ == 0) return measure_proportions(X, rig_, axes_);
  Vertices X_fine;
  Faces F_fine;
  midpoint_subdivision(X, setup_.F, measure_levels_, X_fine, F_fine);
  return measure_proportions(X_fine, fine_dominant_, *setup_.skeleton.layout, axes_);
}

bool Stylizer::is_folded(const Eigen::MatrixXd& X, Eigen::Index f) const {
  return sds::is_folded(setup_.V, X, setup_.F, slivers_, f);
}

std::vector<int> Stylizer::folded_faces(const Eigen::MatrixXd& X) const {
  const int m = static_cast<int>(setup_.F.rows());
  std::vector<char> flipped(m);
#pragma omp parallel for schedule(static)
  for (int f = 0; f < m; ++f) flipped[f] = is_folded(X, f);
  std::vector<int> faces;
  for (int f = 0; f < m; ++f)
    if (flipped[f]) faces.push_back(f);
  return faces;
}

int Stylizer::repair_folds(Eigen::MatrixXd& X, const Eigen::MatrixXd& b) const {
  const int initially = static_cast<int>(folded_faces(X).size());
  if (initially == 0) return 0;
  // The head's target is rigid and does not fold: folds elsewhere are repaired around it, not
  // through it (grown into the head, the region took the neck's smaller scale, and a pig's head
  // shrank to 0.81 of its size). Through it only where that leaves fewer folds.
  Eigen::MatrixXd through = X;
  int left = repair_pass(X, b, true);
  if (left > 0) {
    const int through_left = repair_pass(through, b, false);
    if (through_left < left) {
      X = std::move(through);
      left = through_left;
    }
  }
  return initially - left;
}

int Stylizer::repair_pass(Eigen::MatrixXd& X, const Eigen::MatrixXd& b, bool around_head) const {
  constexpr int kRounds = 8;  // smoothing cut to 4^-8 of its weight at most, or stiffened
  const int n = static_cast<int>(X.rows());
  // Stiffened toward the input's shape, to 4^11 times the data, where the rounds before leave
  // folds: on a coarse mesh always, on a dense one where they are more than specks (over
  // kFoldShare of the faces). There the region grows over most of the body and then shows
  // the input's own detail at the solution's scale (the CGAL bull's facets at rho_H 1.5), but
  // the surface is no longer turned inside out: with the automatic skeletons the folds left
  // went from 564 / 1496 / 575 (bull, diplodocus, Armadillo) to 13 / 61 / 33.
  const bool coarse = n < kWeightVertices;
  constexpr int shape_rounds = 12;
  auto inverted = [&] { return folded_faces(X); };
  std::vector<int> faces = inverted();
  // A round can trade folds for others elsewhere (when the targets themselves fold, at
  // extreme proportions): keep the best solution seen.
  Eigen::MatrixXd best = X, best_cut;
  int fewest = static_cast<int>(faces.size());
  Eigen::VectorXd cut = Eigen::VectorXd::Zero(n);  // smoothing weight removed (< 0: added)
  std::vector<int> local(n, -1), members;
  for (int round = 0; round < 2 * kRounds + shape_rounds && !faces.empty(); ++round) {
    // Where cutting the smoothing leaves folds, the targets themselves fold (two bones' maps
    // blended too steeply, on coarse meshes whose smoothing is all but gone): start again
    // from the best solution and stiffen the region instead, by 4^step times its data weight.
    // First toward smoothness, as Eq. 10 does; where that leaves folds, again from the cut's
    // best, toward the input's own shape at the solution's local scale (the Laplacian of the
    // displacement: the region keeps its form where the targets fold, where toward smoothness
    // a coarse leg collapses into a spike).
    const bool stiffen = round >= kRounds;
    const bool shape = round >= 2 * kRounds;
    const int step = shape ? round - 2 * kRounds : stiffen ? round - kRounds : round;
    if (round == kRounds) best_cut = best;
    if (round == 2 * kRounds) {
      // The least change first: where moving a few vertices toward their neighbours' mean
      // unfolds the best solution, keep that rather than reshape a region.
      Eigen::MatrixXd untangled = best;
      if (relax_folds(untangled) == 0) {
        best = std::move(untangled);
        fewest = 0;
        break;
      }
      if (!coarse && fewest <= kFoldShare * static_cast<double>(setup_.F.rows())) break;
    }
    if (round == kRounds || round == 2 * kRounds) {
      X = shape ? best_cut : best;
      faces = inverted();
      cut.setZero();
      for (int i : members) local[i] = -1;
      members.clear();
    }
    // Grow a region around the folds, two rings farther each round (on a dense mesh the
    // smoothing spans more rings), and cut (or stiffen) the smoothing there by 4x.
    const std::vector<int> all = fold_region(faces, 2 * (step + 1), around_head);
    for (int i : all) {
      if (stiffen)
        cut[i] = -data_[i] * std::pow(4.0, step);
      else
        cut[i] += 0.75 * (smooth_[i] - cut[i]);
      if (local[i] < 0) {
        local[i] = static_cast<int>(members.size());
        members.push_back(i);
      }
    }
    // Rows of the region in A' = A - L^T diag(cut) L, then A'_RR x_R = b_R - A'_RF x_F.
    const int k = static_cast<int>(members.size());
    std::vector<Eigen::Triplet<double>> t;
    for (int r = 0; r < k; ++r)
      for (SparseMatrix::InnerIterator it(A_, members[r]); it; ++it)  // A is symmetric
        t.emplace_back(r, static_cast<int>(it.row()), it.value());
    // Stiffening toward the input's shape adds -cut_q |(L X)_q - s_q (L V)_q|^2: its part of
    // the right-hand side is -L^T diag(cut) s (L V).
    Eigen::MatrixXd rhs = b(members, Eigen::all);
    for (int q : members) {
      if (cut[q] == 0) continue;
      Eigen::RowVector3d detail = Eigen::RowVector3d::Zero();
      if (shape) {
        const double s = local_scale(q, X);
        for (SparseMatrix::InnerIterator j(Lt_, q); j; ++j)
          detail += s * j.value() * setup_.V.row(j.row());
      }
      for (SparseMatrix::InnerIterator i(Lt_, q); i; ++i) {  // row q of L
        const int r = local[i.row()];
        if (r < 0) continue;
        if (shape) rhs.row(r) -= i.value() * cut[q] * detail;
        for (SparseMatrix::InnerIterator j(Lt_, q); j; ++j)
          t.emplace_back(r, static_cast<int>(j.row()), -i.value() * cut[q] * j.value());
      }
    }
    SparseMatrix rows(k, n);
    rows.setFromTriplets(t.begin(), t.end());
    const SparseMatrix rows_t = rows.transpose();  // column r: row r of A'
    std::vector<Eigen::Triplet<double>> inner;
    for (int r = 0; r < k; ++r)
      for (SparseMatrix::InnerIterator it(rows_t, r); it; ++it) {
        const int c = static_cast<int>(it.row());
        if (local[c] >= 0)
          inner.emplace_back(r, local[c], it.value());
        else
          rhs.row(r) -= it.value() * X.row(c);
      }
    SparseMatrix A_RR(k, k);
    A_RR.setFromTriplets(inner.begin(), inner.end());
    Eigen::SimplicialLDLT<SparseMatrix> local_solver(A_RR);
    if (local_solver.info() != Eigen::Success) break;
    const Eigen::MatrixXd x = local_solver.solve(rhs);
    for (int r = 0; r < k; ++r) X.row(members[r]) = x.row(r);
    faces = inverted();
    if (static_cast<int>(faces.size()) < fewest) {
      fewest = static_cast<int>(faces.size());
      best = X;
    }
  }
  X = best;
  if (fewest > 0) {
    fewest = untangle_folds(setup_.V, setup_.F, slivers_, X);
    best = X;
  }
  // Where that leaves some, the targets fold the region outright: replace it by the input's
  // shape at the region's scale laid into the membrane its boundary spans (the displacement
  // harmonic, as in Tutte's embedding), twice as many rings wide each round, and untangle that.
  for (int round = 0; round < kRounds && fewest > 0; ++round) {
    X = best;
    if (!flatten(fold_region(inverted(), 1 << round, around_head), X)) continue;
    const int left = untangle_folds(setup_.V, setup_.F, slivers_, X);
    if (left < fewest) {
      fewest = left;
      best = X;
    }
  }
  X = best;
  return fewest;
}

int Stylizer::relax_folds(Eigen::MatrixXd& X) const {
  const Faces& F = setup_.F;
  const std::vector<std::vector<int>> star = face_stars(F, X.rows());
  auto folded = [&](int f) { return is_folded(X, f); };
  auto folds_around = [&](int i) {
    int count = 0;
    for (int f : star[i]) count += folded(f);
    return count;
  };
  constexpr int kSweeps = 16;
  for (int sweep = 0; sweep < kSweeps; ++sweep) {
    bool moved = false;
    for (Eigen::Index f = 0; f < F.rows(); ++f) {
      if (!folded(static_cast<int>(f))) continue;
      for (int c = 0; c < 3; ++c) {
        const int i = F(f, c);
        Eigen::Vector3d mean = Eigen::Vector3d::Zero();
        int degree = 0;
        for (SparseMatrix::InnerIterator it(L_, i); it; ++it)
          if (it.row() != i) {
            mean += X.row(it.row()).transpose();
            ++degree;
          }
        if (degree == 0) continue;
        mean /= degree;
        const Eigen::Vector3d start = X.row(i).transpose();
        int fewest = folds_around(i);
        Eigen::Vector3d chosen = start;
        for (double t : {0.25, 0.5, 0.75, 1.0}) {
          X.row(i) = ((1 - t) * start + t * mean).transpose();
          const int count = folds_around(i);
          if (count < fewest) {
            fewest = count;
            chosen = X.row(i).transpose();
          }
        }
        X.row(i) = chosen.transpose();
        moved = moved || chosen != start;
      }
    }
    if (!moved) break;
  }
  int count = 0;
  for (Eigen::Index f = 0; f < F.rows(); ++f) count += folded(static_cast<int>(f));
  return count;
}

std::vector<int> Stylizer::fold_region(const std::vector<int>& faces, int rings,
                                       bool around_head) const {
  const Faces& F = setup_.F;
  std::vector<char> in(setup_.V.rows(), 0);
  std::vector<int> region, frontier;
  for (int f : faces)
    for (int c = 0; c < 3; ++c)
      if (!in[F(f, c)]) {
        in[F(f, c)] = 1;
        frontier.push_back(F(f, c));
      }
  region = frontier;
  const int head = setup_.skeleton.layout->head_bone;
  auto head_bound = [&](Eigen::Index i) { return rig_.dominant_bone[i] == head; };
  // Folds in the head itself are repaired through it.
  const bool fence = around_head && std::none_of(region.begin(), region.end(), head_bound);
  for (int ring = 0; ring < rings; ++ring) {
    std::vector<int> next;
    for (int i : frontier)
      for (SparseMatrix::InnerIterator it(L_, i); it; ++it)
        if (!in[it.row()] && !(fence && head_bound(it.row()))) {
          in[it.row()] = 1;
          next.push_back(static_cast<int>(it.row()));
        }
    region.insert(region.end(), next.begin(), next.end());
    frontier.swap(next);
  }
  return region;
}

namespace {

/// sqrt(sum |X_j - X_c|^2 / sum |V_j - V_c|^2) over pairs (j, centre c) of `pairs`.
template <class Pairs>
double spread_ratio(const Vertices& V, const Eigen::MatrixXd& X, Pairs&& pairs) {
  double x = 0, v = 0;
  pairs([&](int j, const Eigen::RowVector3d& xc, const Eigen::RowVector3d& vc) {
    x += (X.row(j) - xc).squaredNorm();
    v += (V.row(j) - vc).squaredNorm();
  });
  return v > 0 ? std::sqrt(x / v) : 1.0;
}

}  // namespace

double Stylizer::local_scale(int i, const Eigen::MatrixXd& X) const {
  return spread_ratio(setup_.V, X, [&](auto&& add) {
    for (SparseMatrix::InnerIterator it(L_, i); it; ++it)
      add(static_cast<int>(it.row()), X.row(i), setup_.V.row(i));
  });
}

double Stylizer::region_scale(const std::vector<int>& region, const Eigen::MatrixXd& X) const {
  const Eigen::RowVector3d x_mean = X(region, Eigen::all).colwise().mean();
  const Eigen::RowVector3d v_mean = setup_.V(region, Eigen::all).colwise().mean();
  return spread_ratio(setup_.V, X, [&](auto&& add) {
    for (int i : region) add(i, x_mean, v_mean);
  });
}

bool Stylizer::flatten(const std::vector<int>& region, Eigen::MatrixXd& X) const {
  const int k = static_cast<int>(region.size());
  std::vector<int> local(X.rows(), -1);
  for (int r = 0; r < k; ++r) local[region[r]] = r;
  const Vertices& V = setup_.V;
  const double s = region_scale(region, X);
  std::vector<Eigen::Triplet<double>> t;
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(k, 3);
  bool bounded = false;
  for (int r = 0; r < k; ++r) {
    double degree = 0;
    for (SparseMatrix::InnerIterator it(L_, region[r]); it; ++it) {
      const int j = static_cast<int>(it.row());
      if (j == region[r]) continue;
      degree += 1;
      rhs.row(r) -= s * V.row(j);  // s (L_c V): the input's detail, scaled
      if (local[j] >= 0) {
        t.emplace_back(r, local[j], -1.0);
      } else {
        rhs.row(r) += X.row(j);
        bounded = true;
      }
    }
    rhs.row(r) += s * degree * V.row(region[r]);
    t.emplace_back(r, r, degree);
  }
  if (!bounded) return false;  // a whole component: no boundary to span
  SparseMatrix M(k, k);
  M.setFromTriplets(t.begin(), t.end());
  Eigen::SimplicialLDLT<SparseMatrix> solver(M);
  if (solver.info() != Eigen::Success) return false;
  const Eigen::MatrixXd x = solver.solve(rhs);
  if (!x.allFinite()) return false;
  for (int r = 0; r < k; ++r) X.row(region[r]) = x.row(r);
  return true;
}

}  // namespace sds
