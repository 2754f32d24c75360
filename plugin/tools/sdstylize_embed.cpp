// SPDX-License-Identifier: GPL-3.0-or-later
// sdstylize_embed: embeds the biped or quadruped template into a mesh file and reports how.
//
//   sdstylize_embed MESH [--out SKELETON.json] [--template auto|biped|quadruped]
//                   [--up auto|AXIS] [--facing auto|AXIS] [--pin JOINT=X,Y,Z]...
//                   [--vertex-budget N] [--voxel-budget N] [--repeat N] [--graph GRAPH.json]
//
// The mesh is welded first (coincident vertices merged), as the filter does, so the embedding is
// the one the filter gets. Prints a JSON report (template, cost, plausible, up, facing,
// symmetric, timings, notes) on standard output. --repeat runs the embedding N times and reports
// the median timings; --graph writes the medial graph (sphere centres, radii, edges, extremities)
// for inspection.
#include "mesh_reader.h"
#include "sdstylize/embedding.h"
#include "sdstylize/skeleton.h"
#include "sdstylize/weld.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

namespace {

int usage(const std::string& message) {
  std::cerr << "sdstylize_embed: " << message << "\n"
            << "usage: sdstylize_embed MESH [--out SKELETON.json] [--template auto|biped|quadruped]"
               " [--up auto|AXIS] [--facing auto|AXIS] [--pin JOINT=X,Y,Z]... [--vertex-budget N]"
               " [--voxel-budget N] [--repeat N] [--graph GRAPH.json]\n";
  return 2;
}

Eigen::Vector3d parse_point(const std::string& text) {
  Eigen::Vector3d p;
  std::string rest = text;
  for (int c = 0; c < 3; ++c) {
    const size_t comma = rest.find(',');
    if ((c < 2) != (comma != std::string::npos)) throw sds::Error("bad point \"" + text + "\"");
    try {
      p[c] = std::stod(rest.substr(0, comma));
    } catch (const std::exception&) {
      throw sds::Error("bad point \"" + text + "\"");
    }
    rest = comma == std::string::npos ? "" : rest.substr(comma + 1);
  }
  return p;
}

void write_graph(const std::string& path, const sds::Vertices& V, const sds::Faces& F,
                 const sds::EmbeddingOptions& options) {
  std::vector<std::string> notes;
  const sds::PreparedMesh mesh = sds::prepare_mesh(V, F, options.vertex_budget, 0.05, &notes);
  const sds::DistanceField field = sds::signed_distance_field(
      mesh.V, mesh.F, mesh.face_component, sds::field_spacing(mesh.V, options.voxel_budget));
  const sds::MedialGraph graph = sds::medial_graph(field);
  nlohmann::json doc;
  doc["spacing"] = field.spacing;
  for (int i = 0; i < graph.size(); ++i) {
    doc["centers"].push_back({graph.centers(i, 0), graph.centers(i, 1), graph.centers(i, 2)});
    doc["radii"].push_back(graph.radii[i]);
    for (const sds::MedialGraph::Link& l : graph.adjacency[i])
      if (l.node > i) doc["edges"].push_back({i, l.node});
  }
  for (const sds::Extremity& e : sds::graph_extremities(graph, 0.0))
    doc["extremities"].push_back({{"node", e.node}, {"persistence", e.persistence}});
  std::ofstream(path) << doc.dump() << "\n";
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  std::string mesh_path, out_path, graph_path;
  int repeat = 1;
  sds::EmbeddingOptions options;
  try {
    for (size_t i = 0; i < args.size(); ++i) {
      const std::string& a = args[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= args.size()) throw sds::Error("option " + a + " needs a value");
        return args[++i];
      };
      if (a == "--out")
        out_path = value();
      else if (a == "--template")
        options.skeleton_template = value();
      else if (a == "--up")
        options.up = value();
      else if (a == "--facing")
        options.facing = value();
      else if (a == "--vertex-budget")
        options.vertex_budget = std::stoi(value());
      else if (a == "--voxel-budget")
        options.voxel_budget = std::stoi(value());
      else if (a == "--repeat")
        repeat = std::max(1, std::stoi(value()));
      else if (a == "--graph")
        graph_path = value();
      else if (a == "--pin") {
        const std::string pin = value();
        const size_t eq = pin.find('=');
        if (eq == std::string::npos) throw sds::Error("--pin needs JOINT=X,Y,Z");
        options.pinned[pin.substr(0, eq)] = parse_point(pin.substr(eq + 1));
      } else if (!a.empty() && a[0] == '-')
        return usage("unknown option " + a);
      else if (mesh_path.empty())
        mesh_path = a;
      else
        return usage("more than one mesh given");
    }
  } catch (const std::exception& e) {
    return usage(e.what());
  }
  if (mesh_path.empty()) return usage("no mesh given");

  try {
    sds::Vertices V;
    sds::Faces F;
    sds::tools::read_mesh(mesh_path, &V, &F);
    const sds::WeldedMesh welded = sds::weld_vertices(V, F);
    V = welded.V;
    F = welded.F;
    if (!graph_path.empty()) write_graph(graph_path, V, F, options);
    std::vector<sds::Embedding> runs;
    for (int r = 0; r < repeat; ++r) runs.push_back(sds::embed_skeleton(V, F, options));
    auto median = [&](auto field) {
      std::vector<double> x;
      for (const sds::Embedding& e : runs) x.push_back(field(e.timings));
      std::sort(x.begin(), x.end());
      return x[x.size() / 2];
    };
    const sds::Embedding& e = runs.front();
    if (!out_path.empty()) {
      std::ofstream out(out_path);
      out << sds::skeleton_to_json(e.skeleton);
      if (!out) throw sds::Error("cannot write \"" + out_path + "\"");
    }
    nlohmann::ordered_json report;
    report["mesh"] = mesh_path;
    report["vertices"] = V.rows();
    report["faces"] = F.rows();
    report["merged_vertices"] = welded.merged_vertices;
    report["template"] = e.skeleton.layout->name;
    report["cost"] = e.cost;
    report["plausible"] = e.plausible();
    report["cost_threshold"] = sds::kImplausibleEmbeddingCost;
    report["cost_terms"] = e.cost_terms;
    report["up"] = e.up;
    report["facing"] = e.facing;
    report["symmetric"] = e.symmetric;
    report["timings"] = {
        {"preprocess", median([](const sds::EmbeddingTimings& t) { return t.preprocess; })},
        {"distance_field", median([](const sds::EmbeddingTimings& t) { return t.distance_field; })},
        {"medial_graph", median([](const sds::EmbeddingTimings& t) { return t.medial_graph; })},
        {"search", median([](const sds::EmbeddingTimings& t) { return t.search; })},
        {"placement", median([](const sds::EmbeddingTimings& t) { return t.placement; })},
        {"total", median([](const sds::EmbeddingTimings& t) { return t.total; })},
        {"runs", repeat}};
    report["notes"] = e.notes;
    std::cout << report.dump(2) << "\n";
  } catch (const std::exception& e) {
    std::cerr << "sdstylize_embed: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
