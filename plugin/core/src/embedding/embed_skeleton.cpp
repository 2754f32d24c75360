// SPDX-License-Identifier: GPL-3.0-or-later
// embed_skeleton: the pipeline of Baran and Popovic (Sec. 3) with semantic joint placement.
#include "sdstylize/embedding.h"

#include "sdstylize/mesh_diagnosis.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>
#include <string>

namespace sds {
namespace {

/// Components smaller than this fraction of the mesh's bounding box are floating details.
constexpr double kMinComponentFraction = 0.05;
/// A mirror plane that maps this fraction of the surface onto itself is the character's own:
/// the left/right axis. Above the second threshold the mesh counts as symmetric and the
/// joints are made exact mirror images.
constexpr double kMirrorAxisScore = 0.75;
constexpr double kSymmetricScore = 0.97;

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

std::string format(double x) {
  std::ostringstream s;
  s.precision(3);
  s << x;
  return s.str();
}

std::vector<const SkeletonTemplate*> templates_to_try(const EmbeddingOptions& options) {
  if (options.skeleton_template == "auto") return {&biped_template(), &quadruped_template()};
  const SkeletonTemplate* t = find_template(options.skeleton_template);
  if (!t || (t->name != "biped" && t->name != "quadruped"))
    throw Error("unknown skeleton template \"" + options.skeleton_template +
                "\": use \"auto\", \"biped\" or \"quadruped\"");
  return {t};
}

/// An automatic skeleton gone wrong (on a noisy or broken surface): a bone of no length, or a
/// joint it found far outside the mesh, cannot be stylized. Say what happened to the character
/// and how to help, rather than what the skeleton check says of a skeleton file.
void check_embedded(const Skeleton& skeleton, const Vertices& V,
                    const std::map<std::string, Eigen::Vector3d>& pinned) {
  const std::string help =
      " (a noisy or broken surface there?): smooth or repair the mesh (Filters > Smoothing, "
      "Fairing and Deformation, or Cleaning and Repairing), give some joints as hints (Edit > "
      "PickPoints, saved as a .pp file in skeleton_hints), or give a skeleton_file";
  const SkeletonTemplate& t = *skeleton.layout;
  const Eigen::RowVector3d lo = V.colwise().minCoeff(), hi = V.colwise().maxCoeff();
  const double diagonal = (hi - lo).norm();
  for (int j = 0; j < t.joint_count(); ++j) {
    const Eigen::RowVector3d p = skeleton.joints.row(j);
    if (!pinned.count(t.joint_names[j]) &&
        (p - p.cwiseMax(lo).cwiseMin(hi)).norm() > 0.25 * diagonal)
      throw Error("the automatic skeleton went astray: its joint \"" + t.joint_names[j] +
                  "\" of the " + t.name + " came out far outside the mesh" + help);
  }
  for (int b = 0; b < t.bone_count(); ++b)
    if (!(skeleton.length(b) > 1e-9 * diagonal))
      throw Error("the automatic skeleton collapsed: joints \"" + t.joint_names[t.bones[b].from] +
                  "\" and \"" + t.joint_names[t.bones[b].to] + "\" of the " + t.name +
                  " came out at the same point" + help);
}

}  // namespace

double field_spacing(const Vertices& V, int voxel_budget) {
  const Eigen::Vector3d extent = (V.colwise().maxCoeff() - V.colwise().minCoeff()).transpose();
  // Flat meshes still get a few cells across: no extent below 2% of the diagonal.
  const Eigen::Vector3d padded = extent.cwiseMax(0.02 * extent.norm());
  return std::cbrt(padded.prod() / std::max(voxel_budget, 1000));
}

namespace {

/// The fit to (V, F). Heights (feet at the bottom, the head at the top) and sizes are measured in
/// `frame`'s bounding box when given (the whole character, when parts of it are left out), else
/// in the mesh's.
Embedding embed_figure(const Vertices& V, const Faces& F, const EmbeddingOptions& options,
                       const Vertices* frame = nullptr) {
  const Clock::time_point start = Clock::now();
  Embedding result;
  std::vector<const SkeletonTemplate*> layouts = templates_to_try(options);
  // Pins name joints: they rule out templates without those joints.
  for (const auto& [name, at] : options.pinned) {
    if (!at.allFinite()) throw Error("the hint for joint \"" + name + "\" is not a finite point");
    layouts.erase(
        std::remove_if(layouts.begin(), layouts.end(),
                       [&](const SkeletonTemplate* t) { return t->joint_index(name) < 0; }),
        layouts.end());
    if (layouts.empty())
      throw Error("the hint names joint \"" + name + "\", which the " +
                  (options.skeleton_template == "auto"
                       ? std::string("templates do")
                       : options.skeleton_template + " template does") +
                  " not have");
  }
  const bool up_given = options.up != "auto";
  const Eigen::Vector3d given_up = up_given ? parse_axis(options.up) : Eigen::Vector3d::Zero();
  Eigen::Vector3d facing = Eigen::Vector3d::Zero();
  if (options.facing != "auto") {
    facing = parse_axis(options.facing);
    if (up_given && std::abs(facing.dot(given_up)) > 0.5)
      throw Error("the facing axis " + options.facing + " must be perpendicular to the up axis " +
                  options.up);
  }
  if (options.voxel_budget < 1000 || options.voxel_budget > 100000000)
    throw Error("the voxel budget must be within [1000, 1e8], not " +
                std::to_string(options.voxel_budget));

  // Every joint pinned: that is the skeleton.
  for (const SkeletonTemplate* t : layouts) {
    bool all = true;
    for (const std::string& name : t->joint_names) all = all && options.pinned.count(name);
    if (!all) continue;
    result.skeleton.layout = t;
    result.skeleton.joints.resize(t->joint_count(), 3);
    for (int j = 0; j < t->joint_count(); ++j)
      result.skeleton.joints.row(j) = options.pinned.at(t->joint_names[j]).transpose();
    result.up = up_given ? options.up : "";
    result.facing = options.facing != "auto" ? options.facing : "";
    result.notes.push_back("every joint of the " + t->name + " template is pinned: no search");
    result.timings.total = seconds_since(start);
    return result;
  }

  Clock::time_point t0 = Clock::now();
  const PreparedMesh mesh =
      prepare_mesh(V, F, options.vertex_budget, kMinComponentFraction, &result.notes);
  result.timings.preprocess = seconds_since(t0);

  t0 = Clock::now();
  const double spacing = field_spacing(mesh.V, options.voxel_budget);
  double dropped = 0;
  const DistanceField field =
      signed_distance_field(mesh.V, mesh.F, mesh.face_component, spacing, &dropped);
  if (std::none_of(field.nearest.begin(), field.nearest.end(), [](int s) { return s >= 0; }))
    throw Error(
        "the mesh encloses no volume at the grid's resolution (a flat or open surface?): "
        "a skeleton needs a solid character");
  if (dropped > 0.001)
    result.notes.push_back("ignored parts not connected to the main body (" +
                           format(100 * dropped) + "% of the volume)");
  result.timings.distance_field = seconds_since(t0);

  t0 = Clock::now();
  const MedialGraph graph = medial_graph(field);
  const MirrorPlane mirror = best_mirror_plane(field, mesh.V);
  result.timings.medial_graph = seconds_since(t0);

  t0 = Clock::now();
  std::vector<Eigen::Vector3d> ups;
  if (up_given) {
    ups.push_back(given_up);
  } else {
    for (int a = 0; a < 3; ++a)
      for (double s : {1.0, -1.0}) {
        const Eigen::Vector3d u = s * Eigen::Vector3d::Unit(a);
        // The up axis is not the left/right axis, nor along the facing.
        if (mirror.score >= kMirrorAxisScore && std::abs(u.dot(mirror.normal)) > 0.5) continue;
        if (facing.squaredNorm() > 0 && std::abs(u.dot(facing)) > 0.5) continue;
        ups.push_back(u);
      }
  }
  const MirrorPlane* mirror_hint = mirror.score >= kMirrorAxisScore ? &mirror : nullptr;
  DiscreteEmbedding best;
  best.cost = std::numeric_limits<double>::infinity();
  std::string failures;
  for (const SkeletonTemplate* t : layouts) {
    try {
      DiscreteEmbedding d =
          discrete_embedding(graph, *t, ups, frame ? *frame : mesh.V, mirror_hint, options.pinned,
                             facing.squaredNorm() > 0 ? &facing : nullptr);
      result.notes.push_back(t->name + " fit: cost " + format(d.cost) + " with up " +
                             axis_name(d.up));
      if (d.cost < best.cost) best = std::move(d);
    } catch (const Error& e) {
      if (failures.find(e.what()) == std::string::npos)
        failures += std::string(failures.empty() ? "" : "; ") + e.what();
    }
  }
  if (!best.layout) throw Error("no skeleton could be embedded: " + failures);
  result.timings.search = seconds_since(t0);

  t0 = Clock::now();
  if (facing.squaredNorm() > 0 && std::abs(facing.dot(best.up)) > 0.5)
    throw Error("the facing axis " + options.facing + " is along the detected up axis " +
                axis_name(best.up) + ": give the up axis too");
  result.skeleton =
      place_joints(field, graph, mesh.V, mesh.F, best, mirror_hint, &facing, &result.notes);
  if (mirror.score >= kSymmetricScore && std::abs(mirror.normal.dot(best.up)) < 0.5) {
    result.skeleton = symmetrized(result.skeleton, mirror, options.pinned);
    result.symmetric = true;
    result.notes.push_back("the mesh is mirror-symmetric about " + axis_name(mirror.normal) +
                           " = " + format(mirror.offset) + ": joints made mirror images");
  }
  for (const auto& [name, at] : options.pinned)
    result.skeleton.joints.row(result.skeleton.layout->joint_index(name)) = at.transpose();
  result.timings.placement = seconds_since(t0);

  result.cost = best.cost;
  // An implausible fit without hints is refused by its cost, which says more.
  if (result.plausible() || !options.pinned.empty())
    check_embedded(result.skeleton, V, options.pinned);
  result.cost_terms = best.terms;
  result.up = axis_name(best.up);
  result.facing = axis_name(facing);
  result.timings.total = seconds_since(start);
  return result;
}

}  // namespace

namespace {

/// A separate part of the mesh: its faces and its share of the surface.
struct Part {
  std::vector<Eigen::Index> faces;
  double area = 0, diagonal = 0;
};

/// The mesh's connected parts, largest surface first.
std::vector<Part> mesh_parts(const Vertices& V, const Faces& F) {
  int count = 0;
  const Eigen::VectorXi component = vertex_components(static_cast<int>(V.rows()), F, &count);
  std::vector<Part> parts(count);
  std::vector<Eigen::RowVector3d> lo(count, Eigen::RowVector3d::Constant(INFINITY));
  std::vector<Eigen::RowVector3d> hi(count, Eigen::RowVector3d::Constant(-INFINITY));
  for (Eigen::Index f = 0; f < F.rows(); ++f) {
    const int c = component[F(f, 0)];
    const Eigen::Vector3d a = V.row(F(f, 0)), b = V.row(F(f, 1)), d = V.row(F(f, 2));
    parts[c].faces.push_back(f);
    parts[c].area += 0.5 * (b - a).cross(d - a).norm();
    for (int k = 0; k < 3; ++k) {
      lo[c] = lo[c].cwiseMin(V.row(F(f, k)));
      hi[c] = hi[c].cwiseMax(V.row(F(f, k)));
    }
  }
  for (int c = 0; c < count; ++c) parts[c].diagonal = (hi[c] - lo[c]).norm();
  std::sort(parts.begin(), parts.end(),
            [](const Part& a, const Part& b) { return a.area > b.area; });
  return parts;
}

/// The faces of the parts not in `left_out`.
Faces faces_without(const Faces& F, const std::vector<Part>& parts,
                    const std::vector<char>& left_out) {
  std::vector<char> skip(F.rows(), 0);
  Eigen::Index kept = F.rows();
  for (size_t p = 0; p < parts.size(); ++p)
    if (left_out[p])
      for (Eigen::Index f : parts[p].faces) skip[f] = 1, --kept;
  Faces out(kept, 3);
  for (Eigen::Index f = 0, k = 0; f < F.rows(); ++f)
    if (!skip[f]) out.row(k++) = F.row(f);
  return out;
}

/// A fit costing less than this needs no search for props.
constexpr double kGoodFit = 0.2;
/// Leaving a part out must lower the cost at least this much: then it was a prop in the way.
constexpr double kPropGain = 0.1;
/// The parts tried as props (the largest few by surface, the body among them: the corpus's
/// props rank second to fourth), and how many may be left out: at most 4 + 3 more fits.
constexpr int kPropCandidates = 4;
constexpr int kMaxProps = 2;
/// Props are smaller than the body: together they hold less than this share of the surface (a
/// witch's hat: 45%). Without the body, what is left (a hammer's head and handle) may fit a
/// template by chance.
constexpr double kMaxPropArea = 0.5;

/// A biped's head joint lies at most this fraction of the height off the vertical through its
/// pelvis (the corpus' bipeds: 0.01 to 0.14).
constexpr double kHeadOverBody = 0.15;

/// Whether a fit stands its head over its body (a quadruped's always does).
bool head_over_body(const Embedding& e, const Vertices& frame) {
  if (e.skeleton.layout != &biped_template()) return true;
  const Eigen::Vector3d up = parse_axis(e.up);
  const Eigen::VectorXd along = frame * up;
  const Skeleton& s = e.skeleton;
  const Eigen::Vector3d away =
      (s.joints.row(s.layout->joint_index("head")) - s.joints.row(s.layout->joint_index("pelvis")))
          .transpose();
  return (away - away.dot(up) * up).norm() <= kHeadOverBody * (along.maxCoeff() - along.minCoeff());
}

/// The fit to the mesh without the props that spoil it (a staff, a hammer, a club, a big hat):
/// a separate part held against the body adds volume and branches the template has no joint
/// for, or joins limbs that should stay apart. Each candidate part is left out in turn; the one
/// whose absence lowers the cost most, by at least kPropGain, stays out, and the search goes on
/// from there. A body part left out leaves the template a limb short, which costs more, so it
/// stays in (but for a part the rest of the figure can do without, such as a face inside a
/// helmet).
Embedding without_props(const Vertices& V, const Faces& F, const std::vector<Part>& parts,
                        double total, const EmbeddingOptions& options, Embedding whole) {
  const double D = (V.colwise().maxCoeff() - V.colwise().minCoeff()).norm();
  std::vector<size_t> candidates;
  for (size_t p = 0; p < parts.size() && candidates.size() < kPropCandidates; ++p)
    if (parts[p].diagonal >= kMinComponentFraction * D) candidates.push_back(p);
  // The figure without a prop is still judged as the whole character: the feet at the bottom
  // of all its parts, the head at their top (leaving the legs out does not make the hips feet).
  std::vector<char> in_frame(V.rows(), 0);
  for (const Part& part : parts)
    if (part.diagonal >= kMinComponentFraction * D)
      for (Eigen::Index f : part.faces)
        for (int k = 0; k < 3; ++k) in_frame[F(f, k)] = 1;
  Vertices frame(std::count(in_frame.begin(), in_frame.end(), 1), 3);
  for (Eigen::Index i = 0, k = 0; i < V.rows(); ++i)
    if (in_frame[i]) frame.row(k++) = V.row(i);
  std::vector<char> left_out(parts.size(), 0);
  std::vector<std::string> notes;
  double out_area = 0;
  Embedding best = std::move(whole);
  while (best.cost > kGoodFit && static_cast<int>(notes.size()) < kMaxProps) {
    int chosen = -1;
    Embedding fit;
    for (size_t p : candidates) {
      if (left_out[p] || out_area + parts[p].area > kMaxPropArea * total) continue;
      left_out[p] = 1;
      try {
        Embedding e = embed_figure(V, faces_without(F, parts, left_out), options, &frame);
        // Cheaper but with the head off the body: a prop held up was taken for the head
        // once the part that held the real one on was left out (thor's face, his helmet).
        if (e.cost <= best.cost - kPropGain && head_over_body(e, frame) &&
            (chosen < 0 || e.cost < fit.cost))
          chosen = static_cast<int>(p), fit = std::move(e);
      } catch (const Error&) {
        // Nothing fits without this part: it is part of the body.
      }
      left_out[p] = 0;
    }
    if (chosen < 0) break;
    left_out[chosen] = 1;
    out_area += parts[chosen].area;
    notes.push_back("left a separate part (" + format(100 * parts[chosen].area / total) +
                    "% of the surface) out of the skeleton's fit as a prop: the " +
                    fit.skeleton.layout->name + " fits without it at cost " + format(fit.cost) +
                    " instead of " + format(best.cost));
    best = std::move(fit);
  }
  best.notes.insert(best.notes.begin(), notes.begin(), notes.end());
  return best;
}

}  // namespace

Embedding embed_skeleton(const Vertices& V, const Faces& F, const EmbeddingOptions& options) {
  const Clock::time_point start = Clock::now();
  Embedding whole = embed_figure(V, F, options);
  if (!options.pinned.empty()) return whole;
  const std::vector<Part> parts = mesh_parts(V, F);
  const double total = std::accumulate(parts.begin(), parts.end(), 0.0,
                                       [](double s, const Part& p) { return s + p.area; });
  Embedding best = without_props(V, F, parts, total, options, std::move(whole));
  // A rider on its mount: no template fits the whole, the quadruped least badly, but it may
  // fit the largest part alone (the mount), and the others (the rider, its arms) then ride on
  // it as parts (find_attached_parts). Where the biped fits least badly, the largest part is a
  // hat or a prop as often as a body: no figure of its own.
  if (!best.plausible() && best.skeleton.layout->name == "quadruped" && parts.size() > 1 &&
      parts[0].area >= kFigureArea * total) {
    EmbeddingOptions mount = options;
    mount.skeleton_template = "quadruped";
    std::vector<char> riders(parts.size(), 1);
    riders[0] = 0;
    Embedding alone = embed_figure(V, faces_without(F, parts, riders), mount);
    if (alone.plausible()) {
      alone.notes.insert(alone.notes.begin(),
                         "no template fits the whole mesh (cost " + format(best.cost) +
                             "): the quadruped is fitted to its largest part, a mount (" +
                             format(100 * parts[0].area / total) +
                             "% of the surface), and the other parts ride on it");
      best = std::move(alone);
    }
  }
  // A block figure's touching boxes fuse into one slab that no template fits: its boxes' layout
  // gives the biped instead.
  if (!best.plausible() && options.skeleton_template != "quadruped")
    if (std::optional<Skeleton> blocks = block_figure_skeleton(V, F, options.up, options.facing)) {
      best.notes.insert(best.notes.begin(),
                        "no template fits the whole mesh (cost " + format(best.cost) +
                            "): it is a block figure, and the biped is laid on its boxes (head, "
                            "torso, arms and legs)");
      best.skeleton = std::move(*blocks);
      best.cost = 0;
      best.cost_terms.clear();
      best.symmetric = false;
    }
  best.timings.total = seconds_since(start);
  return best;
}

}  // namespace sds
