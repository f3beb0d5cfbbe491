// SPDX-License-Identifier: MIT
// Small SVG writers for the analysis: line plots (RAPS, anisotropy, PCF), histograms, and an
// orthographic shaded picture of points on a mesh coloured by class.
#pragma once

#include <cstddef>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "bluenoise/mesh.h"

namespace bluenoise {

/// One curve. Points with a non-finite y are gaps in the line.
struct PlotSeries {
  std::string label;
  std::vector<double> x;
  std::vector<double> y;
  std::string color = "#1f77b4";  ///< any SVG colour
  bool dashed = false;
};

struct LinePlot {
  std::string title;
  std::string x_label;
  std::string y_label;
  std::vector<PlotSeries> series;
  std::optional<double> x_min, x_max, y_min, y_max;  ///< default: the data's range
  std::vector<double> reference_y;                   ///< thin grey horizontal lines (e.g. y = 1)
  int width = 640;
  int height = 400;
};

/// The plot as a complete SVG document (axes with ticks, a legend when a series has a label).
/// Throws Error(Usage) when a series' x and y differ in length.
[[nodiscard]] std::string line_plot_svg(const LinePlot& plot);

struct Histogram {
  std::string title;
  std::string x_label;
  std::string y_label = "count";
  std::vector<double> values;  ///< non-finite values are ignored
  double lo = 0.0;
  double hi = 1.0;  ///< values outside [lo, hi) are counted in the first / last bin
  int bins = 40;    ///< >= 1
  std::string color = "#1f77b4";
  int width = 640;
  int height = 400;
};

/// The histogram as a complete SVG document. Throws Error(Usage) for bins < 1 or hi <= lo.
[[nodiscard]] std::string histogram_svg(const Histogram& histogram);

struct MeshPictureOptions {
  Vec3 view = Vec3(-1.0, -0.6, 0.8);  ///< direction from the object towards the viewer
  int width = 800;                    ///< pixels; the height follows the aspect ratio
  /// Meshes that would draw more triangles (front-facing ones, on a closed mesh) are simplified
  /// by vertex clustering, for the picture only. ~90 bytes of SVG per triangle.
  std::size_t max_triangles = 4000;
  double point_radius = 2.5;  ///< pixels
  bool draw_edges = false;    ///< dark triangle edges (for remeshes)
  std::string title;
};

/// Orthographic view of `mesh` (Lambert-shaded, painter's algorithm, back faces culled) with
/// `points` as dots: red corners, blue sharp, dark grey smooth (black when `classes` is null or
/// shorter). Dots behind the surface are painted over. Throws Error(Usage) for an empty mesh.
[[nodiscard]] std::string mesh_points_svg(const TriangleMesh& mesh, const std::vector<Vec3>& points,
                                          const std::vector<VertexClass>* classes,
                                          const MeshPictureOptions& options = {});

/// Writes an SVG document to `path`. Throws Error(CannotCreateOutput) / Error(Io) naming the file.
void write_svg_file(const std::filesystem::path& path, const std::string& svg);

}  // namespace bluenoise
