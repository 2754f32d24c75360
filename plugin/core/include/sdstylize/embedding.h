// SPDX-License-Identifier: GPL-3.0-or-later
// Automatic embedding of the biped and quadruped templates into a character mesh, after Baran
// and Popovic, "Automatic rigging and animation of 3D characters" (SIGGRAPH 2007, Pinocchio):
// distance field (their Sec. 3.1), packed medial spheres and their graph (Sec. 3.1), discrete
// embedding by penalized search (Sec. 3.2), then our semantic placement of every joint on the
// limb axes (in place of their continuous refinement, Sec. 3.3).
#pragma once

#include "sdstylize/skeleton.h"
#include "sdstylize/types.h"

#include <map>
#include <optional>
#include <string>
#include <vector>

namespace sds {

struct EmbeddingOptions {
  /// "auto" (embeds both templates and keeps the lower cost), "biped" or "quadruped".
  std::string skeleton_template = "auto";
  /// The character's up axis: "auto" or one of "+X", "-X", "+Y", "-Y", "+Z", "-Z".
  std::string up = "auto";
  /// The axis the character faces: "auto" or an axis perpendicular to the up axis.
  std::string facing = "auto";
  /// User hints, joint name -> position: pinned joints keep their positions and steer the
  /// search for the others. Pinning every joint of a template returns that skeleton.
  std::map<std::string, Eigen::Vector3d> pinned;
  /// Meshes with more vertices are simplified by vertex clustering before the embedding. The
  /// distance field's grid makes the density matter little (26k vertices: 0.5 s, 416k: 2 s,
  /// where clustering to 250k took longer than it saved), so only huge meshes are simplified.
  int vertex_budget = 1000000;
  /// Number of cells of the distance-field grid: its resolution. Measured on the benchmark
  /// characters: 1M, 1.5M, 4M and 8M cells gave mean joint errors of 1.14, 1.2, 1.3, 1.46% of
  /// the height and 0.4, 0.47, 0.72, 1.05 s on the Armadillo (finer grids add medial noise).
  int voxel_budget = 1500000;
};

/// Wall-clock seconds per stage.
struct EmbeddingTimings {
  double preprocess = 0, distance_field = 0, medial_graph = 0, search = 0, placement = 0, total = 0;
};

/// Above this cost no template fits the mesh plausibly. The cost is the discrete search's
/// penalty (a sum of dimensionless terms, each about 1 for one clearly wrong feature, see
/// embedding/search.cpp). Measured: 0.06 to 0.46 on the sample characters (CGAL, procedural,
/// anny; the rearing elephant 0.44), 0.69 for a cube, 0.72 for a 10:1 stick, 1.15 for a torus;
/// the other template of a character costs 0.38 to 1.8. Stubby cylinders (5:1) pass at 0.14.
inline constexpr double kImplausibleEmbeddingCost = 0.6;

/// When no template fits the whole mesh, the quadruped is fitted to its largest component alone
/// if that holds at least this share of the surface (a mount under its rider: 48 to 70%).
inline constexpr double kFigureArea = 0.4;

struct Embedding {
  /// Its layout is &biped_template() or &quadruped_template().
  Skeleton skeleton;
  double cost = 0;
  /// The cost's terms by name (see embedding/search.cpp), for diagnostics.
  std::map<std::string, double> cost_terms;
  /// Detected (or given) axes, named like "+Y".
  std::string up, facing;
  /// The mesh is mirror-symmetric about a plane and the joints were made mirror images.
  bool symmetric = false;
  EmbeddingTimings timings;
  /// What was simplified or ignored, and how the orientation was decided.
  std::vector<std::string> notes;

  bool plausible() const { return cost <= kImplausibleEmbeddingCost; }
};

/// Embeds a skeleton template into the character (V, F). Works on any unit scale, either face
/// winding, several (possibly overlapping) components, small holes and non-manifold edges; the
/// character stands along one of the coordinate axes. Throws Error for input it cannot use
/// (no triangles, no volume, unknown option values, pins of unknown joints). With no joint
/// pinned, separate parts whose absence makes the fit clearly better (props: a staff, a hammer,
/// a rider; see embedding/embed_skeleton.cpp) are left out of it, with a note. When no template
/// fits plausibly even so, the quadruped least badly, a quadruped fitted to the largest
/// component alone (a mount under its rider, kFigureArea) is returned if it is plausible, with
/// a note; failing that, unless the quadruped is asked for, the biped of a block figure
/// (block_figure_skeleton, cost 0), with a note.
Embedding embed_skeleton(const Vertices& V, const Faces& F, const EmbeddingOptions& options = {});

/// The biped of a block figure (Minetest-, Minecraft- and Roblox-style avatars): every face in
/// a coordinate plane, the volume made of boxes (cells of the grid of the vertices'
/// coordinates, joined where no face parts them) of which six are laid out as a head on a
/// torso, two legs under it and two arms against its sides (hanging or held out). The joints
/// lie on the boxes' axes. `up` and `facing` are "auto" or axes like "+Y"; an auto up is the one
/// the layout reads in, an auto facing the positive direction of the axis across the arms and
/// legs. nullopt when the mesh is no such figure.
std::optional<Skeleton> block_figure_skeleton(const Vertices& V, const Faces& F,
                                              const std::string& up, const std::string& facing);

// ---------------------------------------------------------------------------------------------
// Building blocks, in pipeline order.

/// Unit vector of an axis named like "+Y", "-z" or "X"; throws Error otherwise.
Eigen::Vector3d parse_axis(const std::string& name);
/// Name of the coordinate axis closest to `direction`, like "-Z".
std::string axis_name(const Eigen::Vector3d& direction);

/// Mesh reduced to what the embedding uses: duplicate faces and components whose bounding-box
/// diagonal is smaller than `min_fraction` of the whole mesh's are dropped, and meshes over
/// `vertex_budget` vertices are simplified by vertex clustering. `notes` (may be null) receives
/// what was done.
struct PreparedMesh {
  Vertices V;
  Faces F;
  Eigen::VectorXi face_component;  // component id per face, 0..component_count-1
  int component_count = 0;
};
PreparedMesh prepare_mesh(const Vertices& V, const Faces& F, int vertex_budget, double min_fraction,
                          std::vector<std::string>* notes);

/// Grid spacing that puts about `voxel_budget` cells in the bounding box of V.
double field_spacing(const Vertices& V, int voxel_budget);

/// Signed distance to the surface on a regular grid, positive inside (Baran and Popovic sample
/// it on an adaptive octree, Sec. 3.1; a grid is simpler and fast enough here). Outside cells
/// hold -spacing/2: only the inside distances and the zero crossing are used.
struct DistanceField {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // centre of cell (0, 0, 0)
  double spacing = 1.0;
  Eigen::Vector3i size = Eigen::Vector3i::Zero();
  std::vector<float> phi;    // cell (i, j, k) at i + size.x * (j + size.y * k)
  std::vector<int> nearest;  // inside cells: the nearest outside cell; -1 elsewhere

  int index(int i, int j, int k) const { return i + size.x() * (j + size.y() * k); }
  Eigen::Vector3d cell_center(int index) const;
  /// Trilinear interpolation; -spacing/2 outside the grid.
  double at(const Eigen::Vector3d& p) const {
    const double x = (p.x() - origin.x()) / spacing, y = (p.y() - origin.y()) / spacing,
                 z = (p.z() - origin.z()) / spacing;
    if (!(x >= 0 && y >= 0 && z >= 0 && x < size.x() - 1 && y < size.y() - 1 && z < size.z() - 1))
      return -0.5 * spacing;
    const int i = static_cast<int>(x), j = static_cast<int>(y), k = static_cast<int>(z);
    const double u = x - i, v = y - j, w = z - k;
    const int sx = 1, sy = size.x(), sz = size.x() * size.y();
    const float* c = phi.data() + index(i, j, k);
    const double c00 = c[0] + u * (c[sx] - c[0]), c10 = c[sy] + u * (c[sy + sx] - c[sy]);
    const double c01 = c[sz] + u * (c[sz + sx] - c[sz]);
    const double c11 = c[sz + sy] + u * (c[sz + sy + sx] - c[sz + sy]);
    const double c0 = c00 + v * (c10 - c00), c1 = c01 + v * (c11 - c01);
    return c0 + w * (c1 - c0);
  }
};

/// The distance field of the volume inside (V, F): a cell is inside when rays along at least
/// two of the three axes cross the surface of some component an odd number of times, so the
/// volume is the union of the components, whatever their winding, and a small hole or a
/// non-manifold edge spoils one ray, not the result. Only the largest connected inside region
/// is kept (`dropped_fraction` receives the volume fraction of the others). Then the exact
/// Euclidean distance transform (Felzenszwalb and Huttenlocher) of the cells.
DistanceField signed_distance_field(const Vertices& V, const Faces& F,
                                    const Eigen::VectorXi& face_component, double spacing,
                                    double* dropped_fraction = nullptr);

/// The packed medial spheres and the graph over their centres (Sec. 3.1): medial cells are
/// inside cells whose nearest surface points and a neighbour's subtend more than 90 degrees;
/// spheres are taken largest first at medial cells not inside an earlier sphere; two sphere
/// centres are linked when the spheres intersect (give or take 1.5 cells) and the segment
/// between them stays inside.
/// Parts the graph does not reach are linked to it by their closest inside segment.
struct MedialGraph {
  struct Link {
    int node;       // the neighbour
    double length;  // between the centres
    double waist;   // smallest depth along the segment: where a neck or a wrist narrows
    bool operator<(const Link& o) const { return node < o.node; }
  };
  Vertices centers;
  Eigen::VectorXd radii;
  std::vector<std::vector<Link>> adjacency;

  int size() const { return static_cast<int>(radii.size()); }
  /// The link from a to b, or nullptr.
  const Link* link(int a, int b) const;
};
MedialGraph medial_graph(const DistanceField& field);

/// Shortest-path distances from `sources` (each starting at its given offset) and the
/// predecessor of each node on its path (-1 at sources and unreachable nodes).
void graph_distances(const MedialGraph& graph, const std::vector<std::pair<int, double>>& sources,
                     std::vector<double>* distance, std::vector<int>* predecessor);
/// Predecessors of the paths from `source` that stay thick: each link costs its length over
/// its waist (at least `floor`), so a path through a skull beats a shorter one along a dewlap.
void thick_paths(const MedialGraph& graph, int source, double floor, std::vector<int>* predecessor);

/// The middle of a longest shortest path of the graph (found by a double sweep): a node in
/// the middle of the body, whatever the character's proportions.
int graph_center(const MedialGraph& graph);

/// The graph's extremities: maxima of the distance from graph_center whose branch reaches
/// farther than `min_persistence` beyond the sphere where it merges into a longer branch (the
/// maximum's persistence in the merge tree, less that sphere's radius). Sorted by persistence,
/// longest branch first.
struct Extremity {
  int node = -1;
  double persistence = 0;
  int saddle = -1;  // where the branch merges into a longer one
};
std::vector<Extremity> graph_extremities(const MedialGraph& graph, double min_persistence);

/// A mirror plane n.x = offset with the fraction of the surface it maps onto the surface.
struct MirrorPlane {
  Eigen::Vector3d normal = Eigen::Vector3d::UnitX();
  double offset = 0;
  double score = 0;
};
/// The coordinate plane about which the character is most nearly mirror-symmetric: each axis's
/// plane through the mean vertex, its offset refined, scored by the fraction of the surface
/// vertices (those within a cell of the surface: not the inner parts of overlapping
/// components) whose mirror image lies within about a cell of the surface too (the cells
/// around it are neither all inside nor all outside).
MirrorPlane best_mirror_plane(const DistanceField& field, const Vertices& V);

/// The discrete embedding (Sec. 3.2): template extremities (hands, feet, head; paws, snout,
/// tail) on graph extremities and the two junctions (pelvis and neck; pelvis and chest) on
/// graph nodes, chosen among the candidate up axes to minimize the penalty documented in
/// embedding/search.cpp. A quadruped's pelvis-to-chest direction is held to `forward` when it
/// is given. Left and right are not decided here.
struct DiscreteEmbedding {
  const SkeletonTemplate* layout = nullptr;
  double cost = 0;
  Eigen::Vector3d up = Eigen::Vector3d::UnitY();
  /// Graph node per reduced joint, by template joint name (extremities and junctions); the
  /// tail tip is absent when the quadruped has no tail branch.
  std::map<std::string, int> nodes;
  /// The penalty's terms by name, for diagnostics.
  std::map<std::string, double> terms;
};
DiscreteEmbedding discrete_embedding(const MedialGraph& graph, const SkeletonTemplate& layout,
                                     const std::vector<Eigen::Vector3d>& up_candidates,
                                     const Vertices& V, const MirrorPlane* mirror,
                                     const std::map<std::string, Eigen::Vector3d>& pinned,
                                     const Eigen::Vector3d* forward = nullptr);

/// Places every template joint from the discrete embedding by local geometric rules on the
/// limb axes (cross-sections of the distance field along each chain), so that the joints mean
/// what the template says (head at chin level, tips at the extremities...); also decides the
/// facing (`facing` in: zero for automatic; out: the facing used; it lies in the `mirror` plane
/// when one is given) and left/right.
Skeleton place_joints(const DistanceField& field, const MedialGraph& graph, const Vertices& V,
                      const Faces& F, const DiscreteEmbedding& discrete, const MirrorPlane* mirror,
                      Eigen::Vector3d* facing, std::vector<std::string>* notes);

/// Makes the joints mirror images about `plane`: mirrored pairs are averaged, mid-plane joints
/// projected onto it. Joints named in `keep` are left where they are.
Skeleton symmetrized(const Skeleton& skeleton, const MirrorPlane& plane,
                     const std::map<std::string, Eigen::Vector3d>& keep);

}  // namespace sds
