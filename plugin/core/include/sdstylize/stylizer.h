// SPDX-License-Identifier: GPL-3.0-or-later
// SD stylization of a character mesh: Shen, Lo, Huang and Chen, "SD-style conversion of 3D
// character models" (National Taiwan University). The whole pipeline, MeshLab-free.
#pragma once

#include "sdstylize/energy_terms.h"
#include "sdstylize/measure.h"
#include "sdstylize/mesh_diagnosis.h"
#include "sdstylize/parts.h"
#include "sdstylize/sparse_cholesky.h"

#include <string>
#include <vector>

namespace sds {

/// Weights of the energy terms, Eq. 14 (defaults: the paper's).
struct TermWeights {
  double proportion = 1.0;    // w_p,  Eq. 5
  double head_sphere = 0.3;   // w_fH, Eq. 7
  double limb_capsule = 0.2;  // w_fL, Eq. 9
  double smooth = 10.0;       // w_s,  Eq. 10 (at the reference resolution, see kSmoothingVertices)
  double signature = 1.0;     // w_a,  Eq. 13
};

/// Eq. 10 with the uniform Laplacian scales as (edge length)^4, so the same w_s smooths a dense
/// mesh far less than a coarse one. w_s means what it means on the paper's meshes at this many
/// vertices: the smoothing weight is scaled by (l / h)^4, h the mesh's mean edge length and l the
/// edge length of the same surface evenly meshed with kSmoothingVertices vertices. One scale
/// for the whole mesh: where a modeller meshed densely (a face), details are smoothed less.
constexpr double kSmoothingVertices = 25000.0;

/// Separate parts smaller than this share of the surface (eyes, teeth) follow their bones only.
constexpr double kSmallPart = 0.01;

/// Folds on fewer than this share of the faces are specks (the corpus check's "no folds"): a
/// dense mesh's fold repair stops short of reshaping most of its body for them.
constexpr double kFoldShare = 0.001;

/// Above this many vertices the energy is solved by preconditioned CG (EnergySolve::Iterative),
/// below it by a direct factorization of A.
constexpr int kIterativeSolveVertices = 150000;

/// CG stops at this relative residual |A x - b| / |b| per coordinate: the positions are then
/// within 4e-9 of the bounding-box diagonal of the direct solve's (104k vertices; 0.4 times the
/// residual), far below anything visible. Each decade costs about 1.5 iterations.
constexpr double kCgTolerance = 1e-8;
constexpr int kCgMaxIterations = 300;

/// How the normal equations of Eq. 14 are solved (docs/algorithm.md, section 7).
enum class EnergySolve {
  Automatic,  // Direct up to kIterativeSolveVertices, Iterative above
  Direct,     // supernodal Cholesky of A (two-ring): a re-solve is two triangular solves
  Iterative,  // CG preconditioned by a one-ring factorization: cheaper to set up, and in
              // memory, on large meshes; a re-solve costs the iterations
};

/// Everything the factorization depends on. Changing any of it means a new Stylizer.
struct StylizeSetup {
  Vertices V;
  Faces F;
  Skeleton skeleton;
  std::vector<char> marked;          // signature marks per vertex (empty: none)
  Eigen::VectorXd smoothing_weight;  // w_i of Eq. 10, >= 0 (empty: all 1)
  TermWeights weights;
  double head_radius = 0.0;  // > 0 replaces the fitted head sphere radius
  /// Bone weights from outside (n x bones of the skeleton's template, e.g. a rig's skin weights
  /// summed per template bone): they replace the heat weights, and the bone-heat phase is
  /// skipped. Non-negative, every row with a positive sum (rows are normalised to sum 1).
  /// Empty: the heat weights.
  WeightMatrix bone_weights;
  EnergySolve energy_solve = EnergySolve::Automatic;
};

/// What a re-solve may change: the factorization is reused.
struct StylizeParameters {
  Proportions proportions;
  double stretch = 0.0;  // S, Eq. 11: lengthens the marked part along its bone
  double enlarge = 0.0;  // S_E, Eq. 12: pushes the marked part away from its bone
};

/// Seconds spent per phase.
struct PhaseTimes {
  double weights = 0;   // visibility + bone heat + binding
  double assembly = 0;  // Laplacians and the normal matrix (and the CG preconditioner)
  double factor = 0;    // Cholesky factorization (of A, or of the CG preconditioner)
  double solve = 0;     // targets, right-hand sides and the three solves
};

struct StylizeResult {
  Vertices V;                             // the SD mesh, same connectivity
  TargetSkeleton target;                  // Eq. 1 target skeleton S'
  Skeleton posed;                         // S' with the signature stretch
  SkeletonProportions input_proportions;  // Eq. 1 sums of the input skeleton
  MeshProportions measured_input, measured_output;
  int inverted_faces = 0;        // folds left in the output (faces turned by over 90 degrees)
  int repaired_faces = 0;        // folds of the solve that the local repair removed
  double neck_lift = 0;          // radians: a quadruped's low head lifted (grounded_sd_head)
  double head_share_growth = 0;  // head_share of the output over the input's
  double relative_residual = 0;  // |A x - b| / |b| of the solve
  int cg_iterations = 0;         // iterations of the iterative solve (0: direct)
  PhaseTimes times;              // weights/assembly/factor of the setup, solve of this call
  std::vector<std::string> warnings;
};

/// What SD means at head_proportion 0: the head's share of the figure (head_share) grows at
/// least this many times. Where it does not, the result says so (a warning).
constexpr double kSdHeadShareGrowth = 1.5;

class Stylizer {
 public:
  /// Binds the skeleton and factors the energy's normal matrix (the expensive part). Throws
  /// Error for input it cannot work with; the message names the problem and the fix.
  explicit Stylizer(StylizeSetup setup);

  /// Solves for the SD mesh. Milliseconds: only the right-hand sides change.
  StylizeResult stylize(const StylizeParameters& parameters) const;

  const StylizeSetup& setup() const { return setup_; }
  const Rig& rig() const { return rig_; }
  const MeshDiagnosis& diagnosis() const { return diagnosis_; }
  int marked_vertex_count() const { return marked_count_; }
  /// Vertices that see no bone (their weights diffuse in from their neighbours).
  int hidden_vertex_count() const { return hidden_count_; }
  /// Separate parts that follow the body surface under them (eyes, a hat, hair cards...).
  int attached_part_count() const { return static_cast<int>(parts_.size()); }
  /// Problems with the input that the stylization works around (holes, several parts, ...).
  const std::vector<std::string>& warnings() const { return warnings_; }
  const PhaseTimes& setup_times() const { return times_; }

 private:
  /// Where the solve leaves folds (smoothing collapses slits thinner than its length, such as a
  /// camel's closed mouth), cuts the smoothing around them by 4x and solves that region again
  /// with the rest fixed, until it is fold-free or the smoothing is nearly gone there. Folds
  /// that outlast the cut are in the targets themselves (two bones' maps blended too steeply,
  /// on coarse meshes whose smoothing is all but gone): then the region is stiffened instead,
  /// by 4x more each round, toward smoothness; where that leaves folds that untangling cannot
  /// remove, again from the cut's best, toward the input's shape at the solution's local scale
  /// (local_scale; on a dense mesh only where over kFoldShare of its faces fold). Folds left
  /// after that are untangled vertex by vertex (untangle_folds), and where some stay, their region
  /// is flattened (flatten) 1, 2, 4 ... rings wide and untangled again. The global
  /// factorization is untouched, so a re-solve stays fast. Returns the faces repaired.
  int repair_folds(Eigen::MatrixXd& X, const Eigen::MatrixXd& b) const;
  /// One pass of repair_folds from X; `around_head`: the regions do not grow into the vertices
  /// bound to the head unless a fold is there. Returns the folds left.
  int repair_pass(Eigen::MatrixXd& X, const Eigen::MatrixXd& b, bool around_head) const;
  /// Whether face f of X turned by more than 90 degrees from the input's (slivers never fold).
  bool is_folded(const Eigen::MatrixXd& X, Eigen::Index f) const;
  /// Faces of X that is_folded.
  std::vector<int> folded_faces(const Eigen::MatrixXd& X) const;
  /// measure_proportions of X (V or an output), on the weights' subdivision for a coarse mesh:
  /// the extents of its bones' regions, not of where its few vertices happen to lie.
  MeshProportions measure(const Vertices& X) const;
  /// One vertex at a time: each vertex of a folded face moves toward its neighbours' mean
  /// where that leaves fewer folded faces around it. Returns the folded faces left.
  int relax_folds(Eigen::MatrixXd& X) const;
  /// The vertices of `faces` and `rings` rings of neighbours around them (with `around_head`, not
  /// into the vertices bound to the head unless one of `faces` touches them).
  std::vector<int> fold_region(const std::vector<int>& faces, int rings, bool around_head) const;
  /// Moves the region's vertices to the input's shape at the region's scale (region_scale)
  /// laid into the membrane spanned by the vertices around it: the displacement from that
  /// shape is at each vertex its neighbours' mean (uniform weights, Tutte). False, X
  /// unchanged, when it has no boundary.
  bool flatten(const std::vector<int>& region, Eigen::MatrixXd& X) const;
  /// How much X has grown around vertex i against the input: the RMS length of its one-ring
  /// edges in X over the same in V.
  double local_scale(int i, const Eigen::MatrixXd& X) const;
  /// The same over a region: its RMS distance to its centroid in X over the same in V.
  double region_scale(const std::vector<int>& region, const Eigen::MatrixXd& X) const;

  StylizeSetup setup_;
  MeshDiagnosis diagnosis_;
  Rig rig_;
  MarkedBones marks_;
  BodyAxes axes_;
  MeshProportions measured_input_;
  std::vector<int> head_bound_;  // vertices whose dominant bone is the head
  double head_share_ = 0;        // head_share of the input
  // A coarse mesh is measured on the subdivision its weights were solved on, with its bones.
  int measure_levels_ = 0;
  Eigen::VectorXi fine_dominant_;
  double body_width_ = 0;   // Eq. 1's body width: the torso's on the mesh, at least the shoulders'
  SparseMatrix L_, Lt_;     // uniform Laplacian of Eq. 10, and its transpose
  Eigen::VectorXd smooth_;  // per-vertex weight of Eq. 10 (w_s w_i (l / h)^4)
  std::vector<char> slivers_;  // input faces too flat to fold (is_sliver_face)
  std::vector<AttachedPart> parts_;
  Eigen::VectorXd data_;  // per-vertex weight of the position terms
  SparseMatrix A_;
  bool iterative_ = false;
  SparseCholesky solver_;  // direct: A's factorization
  // Iterative: the CG preconditioner M^-1 = C^-1 diag(scale) C^-1 (energy_solve.h).
  FloatCholeskyFactor preconditioner_;
  Eigen::VectorXd preconditioner_scale_;
  int marked_count_ = 0;
  int hidden_count_ = 0;
  std::vector<std::string> warnings_;
  PhaseTimes times_;
};

/// Throws Error naming the vertex and bone when `weights` (n x bone_count) has a negative or
/// non-finite entry or a row summing to 0; returns it with every row summing to 1.
WeightMatrix normalized_bone_weights(const WeightMatrix& weights, int vertex_count,
                                     const SkeletonTemplate& layout);

/// Throws Error naming the weight when a term weight is negative or not finite, or w_p is 0.
void check_term_weights(const TermWeights& w);

/// Throws Error naming the parameter when S or S_E is outside [0, 10].
void check_emphasis(double stretch, double enlarge);

}  // namespace sds
