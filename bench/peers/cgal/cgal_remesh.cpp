// SPDX-License-Identifier: MIT
// cgal_remesh INPUT.(off|obj|ply|stl) OUT.off TARGET_VERTICES [FEATURE_ANGLE_DEG=25]
//             [ITERATIONS=5] [MODE=constrain|protect]
//
// CGAL 5.5 Polygon_mesh_processing::isotropic_remeshing with the sharp edges kept:
// detect_sharp_edges(angle) marks edges whose dihedral angle exceeds FEATURE_ANGLE_DEG (the same
// angle as bluenoise's TriangulationOptions::feature_angle_deg) and the border edges;
// split_long_edges() cuts those to the target length L. Then
// - constrain (default): isotropic_remeshing(L, edge_is_constrained_map, vertex_is_constrained_map
//   = the feature vertices with other than two feature edges, i.e. corners and crease ends).
//   Constrained edges are never flipped and their vertices never leave the crease polylines;
//   they may be split and collapsed, so the creases are resampled at L.
// - protect: the same with protect_constraints = true: feature edges are neither split nor
//   collapsed (the input's short crease edges all stay, however small L is).
// L is searched so the output has
// TARGET_VERTICES vertices (within 1%, at most 12 tries: L *= sqrt(V / target)); the output of
// the closest try is written. Prints one JSON line: vertices, target, L, tries, ms of the last
// (the kept) remeshing. Exit codes: 65 = cannot read the input, 73 = cannot write the output.
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/IO/polygon_mesh_io.h>
#include <CGAL/Polygon_mesh_processing/detect_features.h>
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Surface_mesh.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;
using Edge = boost::graph_traits<Mesh>::edge_descriptor;
namespace PMP = CGAL::Polygon_mesh_processing;

struct Run {
  Mesh mesh;
  double ms = 0.0;
};

using Vertex = boost::graph_traits<Mesh>::vertex_descriptor;

Run remesh(const Mesh& input, double length, double angle, unsigned iterations, bool protect) {
  Run run;
  run.mesh = input;
  Mesh& m = run.mesh;
  const auto start = std::chrono::steady_clock::now();
  auto is_feature = m.add_property_map<Edge, bool>("e:is_feature", false).first;
  PMP::detect_sharp_edges(m, angle, is_feature);
  for (Edge e : edges(m))
    if (is_border(e, m)) is_feature[e] = true;
  std::vector<Edge> features;
  for (Edge e : edges(m))
    if (is_feature[e]) features.push_back(e);
  PMP::split_long_edges(features, length, m, PMP::parameters::edge_is_constrained_map(is_feature));
  auto is_fixed = m.add_property_map<Vertex, bool>("v:is_fixed", false).first;
  for (Vertex v : vertices(m)) {
    int count = 0;
    for (auto h : halfedges_around_target(halfedge(v, m), m)) count += is_feature[edge(h, m)];
    is_fixed[v] = count != 0 && count != 2;
  }
  PMP::isotropic_remeshing(faces(m), length, m,
                           PMP::parameters::number_of_iterations(iterations)
                               .edge_is_constrained_map(is_feature)
                               .vertex_is_constrained_map(is_fixed)
                               .protect_constraints(protect));
  m.collect_garbage();  // num_vertices() counts removed vertices until then
  run.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return run;
}

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr,
                 "usage: %s INPUT OUT.off TARGET_VERTICES [ANGLE=25] [ITERATIONS=5] "
                 "[MODE=constrain|protect]\n",
                 argv[0]);
    return 64;
  }
  const std::string in = argv[1], out = argv[2];
  const double target = std::atof(argv[3]);
  const double angle = argc > 4 ? std::atof(argv[4]) : 25.0;
  const unsigned iterations = argc > 5 ? static_cast<unsigned>(std::atoi(argv[5])) : 5u;
  const std::string mode = argc > 6 ? argv[6] : "constrain";
  const bool protect = mode == "protect";
  Mesh input;
  if (!PMP::IO::read_polygon_mesh(in, input) || num_faces(input) == 0) {
    std::fprintf(stderr, "cgal_remesh: cannot read %s\n", in.c_str());
    return 65;
  }
  const double area = PMP::area(input);
  double length = std::sqrt(2.0 * area / (std::sqrt(3.0) * target));  // equilateral estimate
  Run best;
  double best_error = 1e300, best_length = length;
  int tries = 0;
  for (; tries < 12; ++tries) {
    Run run = remesh(input, length, angle, iterations, protect);
    const double v = static_cast<double>(num_vertices(run.mesh));
    const double error = std::abs(v - target) / target;
    if (error < best_error) {
      best_error = error;
      best_length = length;
      best = std::move(run);
    }
    if (error < 0.01) {
      ++tries;
      break;
    }
    length *= std::sqrt(v / target);
  }
  if (!CGAL::IO::write_polygon_mesh(out, best.mesh, CGAL::parameters::stream_precision(17))) {
    std::fprintf(stderr, "cgal_remesh: cannot write %s\n", out.c_str());
    return 73;
  }
  std::printf(
      "{\"tool\":\"cgal-isotropic_remeshing\",\"cgal\":\"%s\",\"input\":\"%s\",\"vertices\":%zu,"
      "\"target\":%.0f,\"length\":%.9g,\"tries\":%d,\"ms\":%.3f,\"angle\":%g,\"iterations\":%u,"
      "\"mode\":\"%s\"}\n",
      CGAL_VERSION_STR, in.c_str(), static_cast<std::size_t>(num_vertices(best.mesh)), target,
      best_length, tries, best.ms, angle, iterations, mode.c_str());
  return 0;
}
