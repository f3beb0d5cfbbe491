// SPDX-License-Identifier: MIT
// bluenoise-classification INPUT N... [--uniform] [--classifier paper] [--seed S]: samples INPUT
// (a mesh file or a generated shape name, e.g. cube, cube-noise:0.001) at each N with the
// pipeline's defaults and prints one tab-separated row per N: count error, class shares (open-
// boundary samples counted apart), and the samples against the input's dihedral creases (edges
// whose faces meet at >= 30 degrees): corners hit, precision, recall and the largest crease gap
// (twice the largest distance from a crease point to the nearest corner or sharp sample, in
// spacings; exact up to 10, and 10 means "no feature sample within 5 spacings").
// "spacing" is sqrt(|M| / N). Used by run_classification.sh; see docs/classification.md.
#include <oneapi/tbb/global_control.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <numbers>
#include <unordered_map>

#include "bench_main.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/shapes.h"

namespace bluenoise {
namespace {

/// Points hashed into cubic cells of size `cell`: "is there a point within `cell` of p?" and
/// "the nearest point within `cell`".
class PointGrid {
 public:
  explicit PointGrid(double cell) : cell_(cell) {}
  void add(const Vec3& p) { cells_[key(p, 0, 0, 0)].push_back(p); }
  /// Distance to the nearest point within one cell of p's cell; infinity when none.
  [[nodiscard]] double nearest(const Vec3& p) const {
    double best = std::numeric_limits<double>::infinity();
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(key(p, dx, dy, dz));
          if (it == cells_.end()) continue;
          for (const Vec3& q : it->second) best = std::min(best, (p - q).norm());
        }
    return best;
  }

 private:
  [[nodiscard]] std::int64_t key(const Vec3& p, int dx, int dy, int dz) const {
    auto c = [&](double x, int d) {
      return static_cast<std::int64_t>(std::floor(x / cell_)) + d + (1 << 20);
    };
    return c(p.x(), dx) | c(p.y(), dy) << 21 | c(p.z(), dz) << 42;
  }
  double cell_;
  std::unordered_map<std::int64_t, std::vector<Vec3>> cells_;
};

struct Edges {
  std::vector<std::array<Index, 2>> crease, boundary;
  std::vector<Vec3> corners;
};

Edges dihedral_edges(const TriangleMesh& mesh) {
  std::map<std::pair<Index, Index>, std::vector<std::size_t>> faces;
  for (std::size_t t = 0; t < mesh.triangles.size(); ++t)
    for (int i = 0; i < 3; ++i) {
      const auto e = std::minmax(mesh.triangles[t][i], mesh.triangles[t][(i + 1) % 3]);
      faces[{e.first, e.second}].push_back(t);
    }
  Edges edges;
  std::vector<int> degree(mesh.positions.size(), 0);
  const double limit = std::cos(30.0 * std::numbers::pi / 180.0);
  for (const auto& [e, f] : faces) {
    if (f.size() == 1) edges.boundary.push_back({e.first, e.second});
    if (f.size() != 2) continue;
    if (triangle_normal(mesh, f[0]).dot(triangle_normal(mesh, f[1])) < limit) {
      edges.crease.push_back({e.first, e.second});
      ++degree[e.first];
      ++degree[e.second];
    }
  }
  for (std::size_t v = 0; v < degree.size(); ++v)
    if (degree[v] >= 3) edges.corners.push_back(mesh.positions[v]);
  return edges;
}

/// Points along the edges every `step` (end points included).
PointGrid edge_points(const TriangleMesh& mesh, const std::vector<std::array<Index, 2>>& edges,
                      double step, double cell, std::vector<Vec3>* out = nullptr) {
  PointGrid grid(cell);
  for (const auto& [a, b] : edges) {
    const Vec3 &p = mesh.positions[a], &q = mesh.positions[b];
    const int k = std::max(1, static_cast<int>(std::ceil((q - p).norm() / step)));
    for (int i = 0; i <= k; ++i) {
      const Vec3 x = p + (q - p) * (static_cast<double>(i) / k);
      grid.add(x);
      if (out) out->push_back(x);
    }
  }
  return grid;
}

TriangleMesh load(const std::string& input) {
  if (!std::filesystem::exists(input)) return make_shape(input);
  return repair_mesh(read_mesh(input).mesh, input, {}).mesh;
}

int run(int argc, char** argv) {
  CLI::App app{"bluenoise-classification: class shares and crease precision per N"};
  std::string input, classifier = "scale-aware";
  std::vector<std::size_t> counts;
  bool uniform = false, header = false, list_missed = false;
  std::uint64_t seed = 0;
  int threads = 2;
  double concentration = -1, sharp = -1, corner = -1;
  app.add_option("--concentration", concentration);
  app.add_option("--sharp-threshold", sharp);
  app.add_option("--corner-threshold", corner);
  app.add_option("input", input)->required();
  app.add_option("n", counts)->required();
  app.add_flag("--uniform", uniform);
  app.add_flag("--header", header);
  app.add_flag("--list-missed", list_missed, "print each truth corner without a sample (stderr)");
  app.add_option("--classifier", classifier)->check(CLI::IsMember({"scale-aware", "paper"}));
  app.add_option("--seed", seed);
  app.add_option("--threads", threads);
  CLI11_PARSE(app, argc, argv);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(threads));

  const TriangleMesh mesh = load(input);
  const double area = surface_area(mesh);
  const double tiny = 1e-9 * bounding_box(mesh.positions).diagonal();
  const Edges edges = dihedral_edges(mesh);
  if (header)
    std::printf(
        "mesh\tN\tsamples\tcount_err_pct\tcorner\tsharp\tsmooth\tboundary\tcorner_pct\tsharp_"
        "pct\ttruth_corners\tcorners_hit\tprecision_pct\trecall_pct\tmax_gap\tsubdivide_ms\t"
        "classify_ms\tsample_ms\tpasses\n");
  for (std::size_t n : counts) {
    PipelineOptions options;
    options.sampling.target_samples = n;
    options.sampling.seed = seed;
    options.features = uniform ? FeatureMode::Uniform : FeatureMode::Classify;
    if (classifier == "paper") options.classification = paper_classification();
    ClassificationOptions& co = options.classification;
    if (concentration >= 0) co.concentration = concentration;
    if (sharp >= 0) co.sharp_threshold = sharp;
    if (corner >= 0) co.corner_threshold_small = corner;
    const PipelineResult result = sample_mesh(mesh, options);
    const SampleSet& s = result.samples;
    const double spacing = std::sqrt(area / static_cast<double>(n));
    const PointGrid crease = edge_points(mesh, edges.crease, 0.05 * spacing, 0.1 * spacing);
    const PointGrid boundary = edge_points(mesh, edges.boundary, tiny * 1e3, tiny * 1e4);
    // features: cells of 5 spacings, so that its nearest() is exact up to 5 spacings.
    PointGrid exact(tiny * 10), features(5.0 * spacing);
    std::array<std::size_t, 3> classes{};
    std::size_t on_boundary = 0, sharp_inner = 0, precise = 0;
    for (std::size_t i = 0; i < s.size(); ++i) {
      exact.add(s.positions[i]);
      const bool b = boundary.nearest(s.positions[i]) < tiny * 1e3;
      if (b) {
        ++on_boundary;
        continue;
      }
      ++classes[static_cast<std::size_t>(s.classes[i])];
      if (s.classes[i] == VertexClass::Smooth) continue;
      features.add(s.positions[i]);
      ++sharp_inner;
      precise += crease.nearest(s.positions[i]) <= 0.1 * spacing;
    }
    std::size_t hit = 0;
    for (const Vec3& c : edges.corners) {
      const bool on = exact.nearest(c) < tiny * 10;
      hit += on;
      if (!on && list_missed)
        std::fprintf(stderr, "N=%zu: no sample on the corner at (%g, %g, %g)\n", n, c.x(), c.y(),
                     c.z());
    }
    std::vector<Vec3> along;
    static_cast<void>(edge_points(mesh, edges.crease, 0.05 * spacing, spacing, &along));
    std::size_t covered = 0;
    double gap = 0.0;
    for (const Vec3& p : along) {
      const double d = features.nearest(p);
      covered += d <= 0.5 * spacing;
      gap = std::max(gap, std::min(2.0 * d / spacing, 10.0));
    }
    const double inner = static_cast<double>(s.size() - on_boundary);
    const auto pct = [&](double a, double b) { return b > 0 ? 100.0 * a / b : 0.0; };
    const SamplingReport& r = result.report;
    std::printf(
        "%s\t%zu\t%zu\t%+.1f\t%zu\t%zu\t%zu\t%zu\t%.2f\t%.2f\t%zu\t%zu\t%.1f\t%.1f\t%.2f\t%.0f\t%"
        ".0f\t%.0f\t%zu\n",
        std::filesystem::path(input).filename().c_str(), n, s.size(),
        pct(static_cast<double>(s.size()) - static_cast<double>(n), static_cast<double>(n)),
        classes[0], classes[1], classes[2], on_boundary,
        pct(static_cast<double>(classes[0]), inner), pct(static_cast<double>(classes[1]), inner),
        edges.corners.size(), hit,
        pct(static_cast<double>(precise), static_cast<double>(sharp_inner)),
        pct(static_cast<double>(covered), static_cast<double>(along.size())), gap,
        r.timings.subdivide, r.timings.classify, r.timings.sample, r.passes);
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace
}  // namespace bluenoise

int main(int argc, char** argv) {
  return bluenoise::bench::guarded_main("bluenoise-classification", bluenoise::run, argc, argv);
}
