// SPDX-License-Identifier: GPL-3.0-or-later
#include "filter_sd_stylization.h"

#include "inspection_layers.h"
#include "mesh_conversion.h"
#include "picked_points.h"

#include <sdstylize/embedding.h>
#include <sdstylize/stylizer.h>
#include <sdstylize/weld.h>

#include <QDir>
#include <QFileInfo>
#include <QSaveFile>

#include <QApplication>

#include <cmath>
#include <memory>
#include <new>

namespace {

const QStringList kTemplates = {"auto", "biped", "quadruped"};
const QStringList kAxes = {"auto", "+X", "-X", "+Y", "-Y", "+Z", "-Z"};

QString enum_value(const RichParameterList& par, const QString& name, const QStringList& values) {
  const int index = par.getEnum(name);
  return index >= 0 && index < values.size() ? values[index] : values[0];
}

/// Writes `text` to `path` atomically (a temporary file renamed into place).
void save_text(const QString& path, const std::string& text) {
  QSaveFile file(path);
  if (!file.open(QIODevice::WriteOnly) ||
      file.write(text.data(), static_cast<qint64>(text.size())) !=
          static_cast<qint64>(text.size()) ||
      !file.commit())
    throw sds::Error("cannot write the skeleton to \"" + path.toStdString() + "\"");
}

/// The bone-weight attributes (NAME -> values per caller vertex) as the welded mesh's weight
/// matrix on `layout`'s bones: a welded vertex takes its first copy's weights, a bone without an
/// attribute weighs 0. The core checks the values.
sds::WeightMatrix weight_matrix(const std::map<std::string, Eigen::VectorXd>& attributes,
                                const sds::WeldedMesh& welded,
                                const sds::SkeletonTemplate& layout) {
  Eigen::MatrixXd caller = Eigen::MatrixXd::Zero(welded.welded_of.size(), layout.bone_count());
  for (const auto& [name, values] : attributes) {
    const int bone = layout.bone_index(name);
    if (bone < 0) {
      std::string bones;
      for (const sds::BoneSpec& b : layout.bones) bones += (bones.empty() ? "" : ", ") + b.name;
      throw sds::Error("the vertex attribute " + sds::meshlab::kBoneWeightPrefix + name +
                       " names no bone of the " + layout.name + " template; its bones are " +
                       bones);
    }
    caller.col(bone) = values;
  }
  // Checked on the caller's vertices, so that a message names the vertex the user sees.
  for (Eigen::Index i = 0; i < caller.rows(); ++i) {
    for (Eigen::Index j = 0; j < caller.cols(); ++j)
      if (!(std::isfinite(caller(i, j)) && caller(i, j) >= 0.0))
        throw sds::Error(sds::meshlab::kBoneWeightPrefix + layout.bones[j].name + " of vertex " +
                         std::to_string(i) + " is " + QString::number(caller(i, j)).toStdString() +
                         ": bone weights must be finite and >= 0");
    if (!(caller.row(i).sum() > 0))
      throw sds::Error("vertex " + std::to_string(i) +
                       " has no bone weight (its bone_weight_ attributes are all 0): give every "
                       "vertex a weight on some bone");
  }
  const Eigen::MatrixXd w = welded.first_copy(caller);
  std::vector<Eigen::Triplet<double>> entries;
  for (Eigen::Index i = 0; i < w.rows(); ++i)
    for (Eigen::Index j = 0; j < w.cols(); ++j)
      if (w(i, j) != 0.0) entries.emplace_back(i, j, w(i, j));
  sds::WeightMatrix matrix(w.rows(), w.cols());
  matrix.setFromTriplets(entries.begin(), entries.end());
  return matrix;
}

/// Bone j's map from the input skeleton to the target one, without the signature stretch:
/// a'_j + k_j (along the bone) + R_j (across it), applied to p - a_j.
Matrix44m bone_transform(const sds::Skeleton& input, const sds::Skeleton& target,
                         const sds::TargetSkeleton& scales, int j) {
  const Eigen::Vector3d a = input.a(j), d = (input.b(j) - input.a(j)).normalized();
  const Eigen::Matrix3d along = d * d.transpose();
  const Eigen::Matrix3d turn =
      scales.rotation.empty() ? Eigen::Matrix3d::Identity() : scales.rotation[j];
  const Eigen::Matrix3d linear =
      turn * (scales.length_scale[j] * along +
              scales.width_scale[j] * (Eigen::Matrix3d::Identity() - along));
  const Eigen::Vector3d offset = target.a(j) - linear * a;
  Matrix44m m;
  m.SetIdentity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m[r][c] = linear(r, c);
    m[r][3] = offset[r];
  }
  return m;
}

QString html_paper() {
  return "<br><br>Shen, Lo, Huang, Chen, <i>SD-style conversion of 3D character models</i> "
         "(National Taiwan University); bone weights: Baran, Popovi&#263;, <i>Automatic rigging "
         "and animation of 3D characters</i>, SIGGRAPH 2007.";
}

void progress(vcg::CallBackPos* cb, int percent, const char* what) {
  if (cb) cb(percent, what);
}

/// A proportion or factor with a range. In the GUI it is a slider; elsewhere (pymeshlab, .mlx
/// runs) a plain float, because pymeshlab silently clamps a slider's value to its range (a
/// head_proportion of 7 would become 5) where the filter must refuse it and say why. Values are
/// read by name, so scripts saved in either form run in both.
std::unique_ptr<RichParameter> ranged_float(const QString& name, Scalarm value, Scalarm lo,
                                            Scalarm hi, const QString& label,
                                            const QString& tooltip) {
  if (qobject_cast<QApplication*>(QCoreApplication::instance()))
    return std::make_unique<RichDynamicFloat>(name, value, lo, hi, label, tooltip);
  return std::make_unique<RichFloat>(name, value, label, tooltip);
}

}  // namespace

FilterSDStylizationPlugin::FilterSDStylizationPlugin() {
  typeList = {FP_SD_STYLIZATION};
  for (ActionIDType t : types()) actionList.push_back(new QAction(filterName(t), this));
}

FilterSDStylizationPlugin::~FilterSDStylizationPlugin() = default;

QString FilterSDStylizationPlugin::pluginName() const {
  return "FilterSDStylization";
}

QString FilterSDStylizationPlugin::vendor() const {
  return "SD Stylize developers";
}

QString FilterSDStylizationPlugin::filterName(ActionIDType filter) const {
  return filter == FP_SD_STYLIZATION ? "SD Stylization" : QString();
}

QString FilterSDStylizationPlugin::pythonFilterName(ActionIDType filter) const {
  return filter == FP_SD_STYLIZATION ? "apply_coord_sd_stylization" : QString();
}

QString FilterSDStylizationPlugin::filterInfo(ActionIDType filter) const {
  if (filter != FP_SD_STYLIZATION) return QString();
  return "Turns a character mesh into its <b>SD (super-deformed, chibi) version</b>: a big "
         "round head, a short chubby body and stubby limbs; only vertex positions change. The "
         "character's skeleton is embedded automatically (a biped or a quadruped, standing "
         "along any axis); when no template fits plausibly the filter stops and says how to "
         "help it: <i>skeleton hints</i> (picked points naming joints) or a <i>skeleton "
         "file</i>. The <b>selected faces</b> mark signature features that the stretch and "
         "enlarge factors exaggerate. Changing only proportions or factors re-solves in "
         "milliseconds (live preview). The filter reports the proportions reached on the "
         "skeleton and measured on the mesh, and any folded faces. Each parameter's tooltip "
         "gives its meaning and range." +
         html_paper();
}

FilterPlugin::FilterClass FilterSDStylizationPlugin::getClass(const QAction*) const {
  return FilterPlugin::Smoothing;
}

FilterPlugin::FilterArity FilterSDStylizationPlugin::filterArity(const QAction*) const {
  return SINGLE_MESH;
}

int FilterSDStylizationPlugin::getPreConditions(const QAction*) const {
  return MeshModel::MM_FACENUMBER;
}

int FilterSDStylizationPlugin::postCondition(const QAction*) const {
  return MeshModel::MM_VERTCOORD | MeshModel::MM_VERTNORMAL | MeshModel::MM_FACENORMAL;
}

RichParameterList FilterSDStylizationPlugin::initParameterList(const QAction*, const MeshModel&) {
  const sds::Proportions p;
  const sds::TermWeights w;
  RichParameterList list;
  list.addParam(*ranged_float(
      "head_proportion", p.head, 0.0, 5.0, "Head proportion (height / head)",
      "rho_H: the character's height divided by its head length, in [1.5, 5]. Lower gives a "
      "bigger head: 2 to 3 is classic SD, 1.5 extreme (an adult is about 7). 0 means an SD "
      "head on any character (the default): 2.5, or the character's own proportion divided by "
      "2 when it is already near 2.5 (long-snouted animals, big-headed cartoons)."));
  list.addParam(*ranged_float(
      "body_to_feet_proportion", p.body_to_feet, 0.0, 5.0, "Body-to-feet proportion",
      "rho_BF: body (torso and neck) length divided by leg length, in [0.3, 5]. Higher gives a "
      "longer body on shorter legs. 0 keeps the input's own ratio."));
  list.addParam(*ranged_float(
      "body_width_proportion", p.body_width, 0.2, 1.0, "Body width proportion (body / head)",
      "delta_WB: the body's width (the torso, measured on the mesh) divided by the head length, "
      "in [0.2, 1] (the paper's range is [0.3, 1]; its Fig. 8 uses 0.2). Lower gives a "
      "narrower, smaller body under the head."));
  list.addParam(*ranged_float(
      "stretch_factor", 0.0, 0.0, 10.0, "Stretch factor (selected part, along its bone)",
      "S: the selected faces' part of each bone becomes (1 + S) times as long as without "
      "emphasis; the rest of the bone keeps its SD length and its children follow. In [0, 10]; "
      "0 = no emphasis. The paper's giraffe neck uses 1."));
  list.addParam(*ranged_float(
      "enlarge_factor", 0.0, 0.0, 10.0, "Enlarge factor (selected part, across its bone)",
      "S_E: the selected faces move away from their bone by up to (1 + S_E) times their "
      "distance, most where they are farthest from it (a camel's hump grows). In [0, 10]; 0 = "
      "no emphasis. The paper's camel uses 0.5."));
  list.addParam(RichFloat(
      "head_radius", 0.0, "Head sphere radius",
      "Radius r of the sphere the head is fitted to (Eq. 6), in mesh units, >= 0. 0 fits it to "
      "the head by least squares."));
  list.addParam(RichFloat("w_proportion", w.proportion, "Weight: body proportion",
                          "w_p of Eq. 14: follow the target skeleton (Eq. 3-5). Must be > 0."));
  list.addParam(RichFloat("w_head_sphere", w.head_sphere, "Weight: round head",
                          "w_fH of Eq. 14: pull the head onto a sphere (Eq. 6-7). >= 0."));
  list.addParam(RichFloat("w_limb_capsule", w.limb_capsule, "Weight: capsule limbs",
                          "w_fL of Eq. 14: pull arms and legs onto capsules (Eq. 8-9). >= 0."));
  list.addParam(
      RichFloat("w_smooth", w.smooth, "Weight: detail smoothing",
                "w_s of Eq. 14: remove surface detail (Eq. 10). >= 0. It means the same at every "
                "resolution: it is calibrated to meshes of 25,000 vertices like the paper's."));
  list.addParam(RichFloat("w_signature", w.signature, "Weight: signature emphasis",
                          "w_a of Eq. 14: follow the emphasized selection (Eq. 12-13). >= 0."));
  list.addParam(RichFileOpen(
      "skeleton_file", "", QStringList{"*.json"}, "Skeleton file",
      "The character's skeleton, JSON: {\"format\": \"sdstylize-skeleton\", \"version\": 1, "
      "\"template\": \"biped\", \"joints\": {\"pelvis\": [x, y, z], ...}}. Empty: the "
      "skeleton is embedded automatically."));
  list.addParam(RichEnum(
      "template", 0, kTemplates, "Skeleton template",
      "auto tries both templates and keeps the better fit; biped (humans and humanoids, T-pose, "
      "A-pose or arms down) or quadruped (standing four-legged animals). With a skeleton file: "
      "auto, or the file's template."));
  list.addParam(RichEnum(
      "up_axis", 0, kAxes, "Up axis",
      "The axis the character stands along, for the automatic skeleton: auto detects it (and "
      "the facing); check it in the inspection layers."));
  list.addParam(RichFileOpen(
      "skeleton_hints", "", QStringList{"*.pp"}, "Skeleton hints (.pp)",
      "Optional MeshLab picked-points file (Edit > PickPoints, then save): each point named "
      "after a template joint (pelvis, head, l_hand, ...) pins that joint and the automatic "
      "embedding finds the rest; all joints named: that skeleton."));
  list.addParam(RichBool(
      "use_weight_attributes", false, "Bone weights from vertex attributes",
      "Take the bone weights from per-vertex scalar attributes named bone_weight_ and a bone of "
      "the template (bone_weight_l_thigh, bone_weight_head, ...; a bone without one weighs 0), "
      "for example a rig's skin weights summed per template bone, instead of computing them by "
      "heat diffusion (that phase is skipped). Weights must be >= 0 and each vertex's must sum "
      "to more than 0; they are normalised to sum 1."));
  list.addParam(RichBool(
      "inspection_layers", false, "Add inspection layers",
      "Add layers showing the input and target skeletons (edge meshes) and the bone weights "
      "(colours on a copy of the input)."));
  list.addParam(RichFileSave(
      "save_skeleton_file", "", "*.json", "Save the skeleton to",
      "Optional: write the skeleton used (embedded or given) as a skeleton file, to fix by hand "
      "and reuse as skeleton_file."));
  list.addParam(RichBool(
      "use_quality_as_importance", false, "Vertex quality keeps details",
      "Use per-vertex quality as the smoothing weight w_i of Eq. 10: 0 keeps a detail (paint "
      "it with quality 0), 1 smooths it as usual. Needs per-vertex quality."));
  return list;
}

std::map<std::string, QVariant> FilterSDStylizationPlugin::applyFilter(
    const QAction* action, const RichParameterList& parameters, MeshDocument& md, unsigned int&,
    vcg::CallBackPos* cb) {
  if (ID(action) != FP_SD_STYLIZATION) wrongActionCalled(action);
  // A crash here would take the user's MeshLab session with it: everything becomes an
  // MLException, and the mesh is written only after the whole solve succeeded.
  try {
    return stylize(parameters, md, cb);
  } catch (const MLException&) {
    throw;
  } catch (const sds::Error& e) {
    throw MLException(QString("SD Stylization: ") + e.what());
  } catch (const std::bad_alloc&) {
    throw MLException(
        "SD Stylization: out of memory; decimate the mesh first "
        "(Filters > Remeshing > Simplification)");
  } catch (const std::exception& e) {
    throw MLException(QString("SD Stylization: internal error: ") + e.what());
  }
}

std::map<std::string, QVariant> FilterSDStylizationPlugin::stylize(const RichParameterList& par,
                                                                   MeshDocument& md,
                                                                   vcg::CallBackPos* cb) {
  MeshModel& mesh = *md.mm();
  sds::StylizeParameters p;
  p.proportions.head = par.getFloat("head_proportion");
  p.proportions.body_to_feet = par.getFloat("body_to_feet_proportion");
  p.proportions.body_width = par.getFloat("body_width_proportion");
  p.stretch = par.getFloat("stretch_factor");
  p.enlarge = par.getFloat("enlarge_factor");
  sds::check_proportions(p.proportions);
  sds::check_emphasis(p.stretch, p.enlarge);

  sds::StylizeSetup setup;
  setup.weights.proportion = par.getFloat("w_proportion");
  setup.weights.head_sphere = par.getFloat("w_head_sphere");
  setup.weights.limb_capsule = par.getFloat("w_limb_capsule");
  setup.weights.smooth = par.getFloat("w_smooth");
  setup.weights.signature = par.getFloat("w_signature");
  sds::check_term_weights(setup.weights);
  setup.head_radius = par.getFloat("head_radius");
  // Refusals that need no work on the mesh come before any: a run must not embed and factor
  // for seconds and then find that it cannot save the skeleton or has no quality to use.
  const bool use_quality = par.getBool("use_quality_as_importance");
  if (use_quality && !mesh.hasDataMask(MeshModel::MM_VERTQUALITY))
    throw MLException(
        "SD Stylization: use_quality_as_importance needs per-vertex quality, "
        "and the mesh has none (compute or paint one first)");
  const bool use_attributes = par.getBool("use_weight_attributes");
  const QString save_path = par.getSaveFileName("save_skeleton_file");
  if (!save_path.isEmpty() && !QFileInfo(save_path).absoluteDir().exists())
    throw sds::Error("cannot write the skeleton to \"" + save_path.toStdString() +
                     "\": its folder does not exist");

  // The skeleton comes from its file, or is embedded (then the options say how).
  const QString skeleton_path = par.getOpenFileName("skeleton_file");
  const QString hints_path = par.getOpenFileName("skeleton_hints");
  const QString wanted = enum_value(par, "template", kTemplates);
  sds::EmbeddingOptions embedding;
  embedding.skeleton_template = wanted.toStdString();
  embedding.up = enum_value(par, "up_axis", kAxes).toStdString();
  if (!skeleton_path.isEmpty()) {
    setup.skeleton = sds::read_skeleton_file(skeleton_path.toStdString());
    const QString file_template = QString::fromStdString(setup.skeleton.layout->name);
    if (wanted != "auto" && file_template != wanted)
      throw MLException("SD Stylization: the skeleton file is a " + file_template +
                        " skeleton but template is " + wanted + "; set template to auto or " +
                        file_template);
  } else if (!hints_path.isEmpty()) {
    embedding.pinned = sds::meshlab::read_picked_points(hints_path);
  }
  const sds::meshlab::MeshMatrices mm = sds::meshlab::to_matrices(mesh.cm);
  Eigen::VectorXd quality;
  if (use_quality) quality = sds::meshlab::vertex_quality(mesh.cm, mm);
  std::map<std::string, Eigen::VectorXd> bone_weights;
  if (use_attributes) {
    bone_weights = sds::meshlab::bone_weight_attributes(mesh.cm, mm);
    if (bone_weights.empty())
      throw MLException(
          "SD Stylization: use_weight_attributes needs per-vertex scalar attributes named "
          "bone_weight_ and a template bone (bone_weight_l_thigh, ...), and the mesh has none: "
          "add them or turn use_weight_attributes off for the heat weights");
  }

  sds::meshlab::Digest digest;
  digest.add(mm.V.data(), sizeof(double) * mm.V.size());
  digest.add(mm.F.data(), sizeof(int) * mm.F.size());
  digest.add(mm.marked.data(), mm.marked.size());
  digest.add(quality.data(), sizeof(double) * quality.size());
  digest.add_value(setup.weights);
  digest.add_value(setup.head_radius);
  digest.add_value(use_attributes);
  for (const auto& [name, values] : bone_weights) {
    digest.add(name.data(), name.size() + 1);
    digest.add(values.data(), sizeof(double) * values.size());
  }
  const bool embed = skeleton_path.isEmpty();
  if (embed) {
    for (const std::string& option : {embedding.skeleton_template, embedding.up})
      digest.add(option.data(), option.size() + 1);
    for (const auto& [name, at] : embedding.pinned) {
      digest.add(name.data(), name.size() + 1);
      digest.add(at.data(), sizeof(double) * 3);
    }
  } else {
    digest.add(setup.skeleton.joints.data(), sizeof(double) * setup.skeleton.joints.size());
    digest.add(setup.skeleton.layout->name.data(), setup.skeleton.layout->name.size());
  }
  // MeshLab's progress callback runs the GUI's event loop, so a preview can start another run
  // of this filter inside this one: this run owns its Stylizer (a nested run may replace the
  // cached one), and a re-solve reports no progress at all, so it cannot be re-entered.
  const bool reuse = cached_stylizer_ && cached_setup_ == digest.value();
  if (!reuse) {
    cached_stylizer_.reset();  // free the old factorization before building a new one
    cached_embedding_.reset();
    cached_weld_.reset();
    // Everything works on the mesh with its seams closed: one vertex per position.
    auto welded = std::make_shared<const sds::WeldedMesh>(sds::weld_vertices(mm.V, mm.F));
    setup.V = welded->V;
    setup.F = welded->F;
    setup.marked = welded->any_copy(mm.marked);
    if (use_quality) setup.smoothing_weight = welded->least_copy(quality);
    cached_weld_ = welded;
    if (embed) {
      progress(cb, 5, "SD Stylization: embedding the skeleton");
      auto found =
          std::make_shared<sds::Embedding>(sds::embed_skeleton(setup.V, setup.F, embedding));
      // With hints the user has said where joints are: a costly fit is theirs to judge (in
      // the inspection layers), not refused; without, it is almost surely wrong.
      if (!found->plausible() && embedding.pinned.empty()) {
        const bool biped = found->skeleton.layout->name == "biped";
        throw MLException(
            QString("SD Stylization: no plausible %1 skeleton fits this mesh (embedding cost %2, "
                    "above %3): give some joints as hints (Edit > PickPoints, points named after "
                    "the template's joints such as %4, saved as a .pp file in skeleton_hints), "
                    "set template or up_axis, or give a skeleton_file")
                .arg(QString::fromStdString(found->skeleton.layout->name))
                .arg(found->cost, 0, 'g', 3)
                .arg(sds::kImplausibleEmbeddingCost)
                .arg(biped ? "pelvis, head, l_hand, r_toe" : "pelvis, chest, snout, l_front_paw"));
      }
      if (!found->plausible())
        found->notes.push_back("the skeleton fitted to the hints costs " +
                               QString::number(found->cost, 'g', 3).toStdString() + ", above the " +
                               QString::number(sds::kImplausibleEmbeddingCost).toStdString() +
                               " of a plausible one: check it (inspection_layers)");
      setup.skeleton = found->skeleton;
      cached_embedding_ = found;
    }
    if (use_attributes)
      setup.bone_weights = weight_matrix(bone_weights, *welded, *setup.skeleton.layout);
    progress(cb, 10, "SD Stylization: bone weights and factorization");
    cached_stylizer_ = std::make_shared<const sds::Stylizer>(std::move(setup));
    cached_setup_ = digest.value();
  }
  const std::shared_ptr<const sds::Stylizer> owner = cached_stylizer_;
  const std::shared_ptr<const sds::Embedding> embedded = cached_embedding_;
  const std::shared_ptr<const sds::WeldedMesh> welded = cached_weld_;
  const sds::Stylizer& stylizer = *owner;

  if (!reuse) progress(cb, 80, "SD Stylization: solving");
  const sds::StylizeResult r = stylizer.stylize(p);
  QStringList warnings;
  if (embedded)
    for (const std::string& n : embedded->notes) warnings << QString::fromStdString(n);
  if (!skeleton_path.isEmpty() && !hints_path.isEmpty())
    warnings << "skeleton_hints are ignored: skeleton_file gives the whole skeleton";
  for (const std::string& w : stylizer.warnings()) warnings << QString::fromStdString(w);
  for (const std::string& w : r.warnings) warnings << QString::fromStdString(w);
  for (const QString& w : warnings) log("SD Stylization: %s", qUtf8Printable(w));
  if (!save_path.isEmpty()) save_text(save_path, sds::skeleton_to_json(stylizer.setup().skeleton));
  if (par.getBool("inspection_layers")) {
    sds::meshlab::show_bone_weights(md, mesh.cm, mm, *welded, stylizer.rig());
    sds::meshlab::show_skeleton(md, sds::meshlab::kEmbeddedSkeletonLayer, stylizer.setup().skeleton,
                                vcg::Color4b(255, 120, 0, 255));
    sds::meshlab::show_skeleton(md, sds::meshlab::kTargetSkeletonLayer, r.posed,
                                vcg::Color4b(0, 160, 255, 255));
  }
  sds::meshlab::write_positions(mesh.cm, mm, welded->unweld(r.V));
  if (!reuse) progress(cb, 100, "SD Stylization: done");

  const sds::SkeletonProportions& a = r.target.proportions;
  const sds::MeshDiagnosis& d = stylizer.diagnosis();
  log("SD Stylization: head proportion %.3f on the skeleton, %.3f measured on the mesh "
      "(input %.3f); %d marked vertices; %d inverted faces; %s in %.3f s",
      a.head(), r.measured_output.head(), r.measured_input.head(), stylizer.marked_vertex_count(),
      r.inverted_faces, reuse ? "re-solved" : "solved",
      reuse ? r.times.solve : r.times.weights + r.times.assembly + r.times.factor + r.times.solve);
  if (r.neck_lift > 0)
    log("SD Stylization: the head hangs low: its neck is lifted by %.0f degrees to hold it off "
        "the ground on short legs",
        r.neck_lift * 180.0 / M_PI);
  std::map<std::string, QVariant> report = {
      {"head_proportion", a.head()},
      {"neck_lift_degrees", r.neck_lift * 180.0 / M_PI},
      {"body_to_feet_proportion", a.body_to_feet()},
      {"body_width_proportion", a.body_width_ratio()},
      {"input_head_proportion", r.input_proportions.head()},
      // The head's share of the figure (bbox diagonals), output over input; below 1.5 at
      // head 0 the log says so.
      {"head_share_growth", r.head_share_growth},
      // An explicit head_proportion at or above the input's own: the head does not grow.
      {"head_proportion_looser_than_input",
       p.proportions.head != 0.0 && p.proportions.head >= r.input_proportions.head()},
      {"input_body_to_feet_proportion", r.input_proportions.body_to_feet()},
      {"input_body_width_proportion", r.input_proportions.body_width_ratio()},
      {"measured_head_proportion", r.measured_output.head()},
      {"measured_body_width_proportion", r.measured_output.body_width_ratio()},
      {"measured_height", r.measured_output.height},
      {"measured_head_height", r.measured_output.head_length},
      {"measured_body_width", r.measured_output.body_width},
      {"input_measured_head_proportion", r.measured_input.head()},
      {"input_measured_height", r.measured_input.height},
      {"input_measured_head_height", r.measured_input.head_length},
      {"input_measured_body_width", r.measured_input.body_width},
      {"input_measured_body_width_proportion", r.measured_input.body_width_ratio()},
      {"marked_vertices", stylizer.marked_vertex_count()},
      {"inverted_faces", r.inverted_faces},
      {"repaired_faces", r.repaired_faces},
      {"relative_residual", r.relative_residual},
      {"cg_iterations", r.cg_iterations},  // 0: the direct solve (up to 150,000 vertices)
      {"reused_factorization", reuse},
      {"time_weights", reuse ? 0.0 : r.times.weights},
      {"time_assembly", reuse ? 0.0 : r.times.assembly},
      {"time_factor", reuse ? 0.0 : r.times.factor},
      {"time_solve", r.times.solve},
      {"time_embedding", embedded && !reuse ? embedded->timings.total : 0.0},
      // The skeleton used: its template as the `template` parameter's index, and whether it
      // was embedded (with its cost, 0 to about 0.3 on characters) or read from its file.
      {"skeleton_template", static_cast<int>(kTemplates.indexOf(
                                QString::fromStdString(stylizer.setup().skeleton.layout->name)))},
      {"skeleton_embedded", static_cast<bool>(embedded)},
      {"embedding_cost", embedded ? embedded->cost : 0.0},
      {"up_axis",
       embedded ? static_cast<int>(kAxes.indexOf(QString::fromStdString(embedded->up))) : 0},
      // The problems worked around, as numbers (pymeshlab drops strings from the dict).
      {"welded_vertices", welded->merged_vertices},  // seam copies merged (one per position)
      {"attached_parts", stylizer.attached_part_count()},
      {"connected_components", d.component_count},
      {"non_manifold_edges", d.non_manifold_edge_count},
      {"boundary_edges", d.boundary_edge_count},
      // Faces with a repeated corner (once welded) are left out; so are repeats of a triangle.
      {"degenerate_faces", d.degenerate_face_count + welded->collapsed_faces},
      {"repeated_faces", welded->repeated_faces},
      {"unreferenced_vertices", d.unreferenced_vertex_count},
      {"hidden_vertices", stylizer.hidden_vertex_count()},
      {"emphasis_without_selection",
       stylizer.marked_vertex_count() == 0 && (p.stretch > 0 || p.enlarge > 0)},
  };
  // The target skeleton, and each bone's map to it (a 4x4 matrix): what a rig needs to move its
  // joints to the SD mesh's rest pose.
  const sds::Skeleton& input = stylizer.setup().skeleton;
  const sds::SkeletonTemplate& layout = *input.layout;
  for (int joint = 0; joint < layout.joint_count(); ++joint) {
    const Eigen::Vector3d at = r.posed.joints.row(joint);
    report["target_joint_" + layout.joint_names[joint]] =
        QVariant::fromValue(Point3m(at.x(), at.y(), at.z()));
  }
  for (int bone = 0; bone < layout.bone_count(); ++bone)
    report["bone_transform_" + layout.bones[bone].name] =
        QVariant::fromValue(bone_transform(input, r.posed, r.target, bone));
  return report;
}

MESHLAB_PLUGIN_NAME_EXPORTER(FilterSDStylizationPlugin)
