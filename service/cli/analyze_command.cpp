// SPDX-License-Identifier: MIT
#include "bluenoise/service/analyze_command.h"

#include <oneapi/tbb/global_control.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "bluenoise/analysis.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/mesh_repair.h"
#include "bluenoise/service/report_json.h"
#include "bluenoise/spectrum.h"
#include "bluenoise/svg_plot.h"
#include "bluenoise/triangulation.h"

namespace bluenoise {

struct AnalyzeArgs {
  std::string input;
  std::vector<std::string> samples;  ///< the first is described in full; all feed the spectrum
  std::string json;
  std::string plots;
  std::string remesh;  ///< --mesh: a triangulation of the samples, pictured and described
  std::string label = "samples";
  std::vector<std::string> overlays;  ///< LABEL=ANALYSIS.json: curves of an earlier analysis
  double feature_angle = 30.0;
  std::string geodesic = "fmm";
  double window_sigma = 1.5;
  double f_max = 3.0;
  int threads = 0;
};

namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

/// JSON has no infinity or NaN: undefined values are written as null.
json numbers(const std::vector<double>& xs) {
  json out = json::array();
  for (double x : xs) out.push_back(json_number(x));
  return out;
}

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

json summary_json(const SpectrumSummary& s) {
  return {{"peak_frequency", json_number(s.peak_frequency)},
          {"peak_value", json_number(s.peak_value)},
          {"low_frequency_energy", json_number(s.low_frequency_energy)},
          {"high_frequency_mean", json_number(s.high_frequency_mean)},
          {"anisotropy_beyond_cutoff_db", json_number(s.anisotropy_beyond_cutoff_db)},
          {"low_band", SpectrumSummary::kLowBand},
          {"cutoff", SpectrumSummary::kCutoff}};
}

json class_counts(const PointCloud& cloud) {
  if (!cloud.classes) return json();
  std::array<std::size_t, 3> c{};
  for (VertexClass v : *cloud.classes) ++c[static_cast<std::size_t>(v)];
  return {{"corner", c[0]}, {"sharp", c[1]}, {"smooth", c[2]}};
}

/// One sample file: its quality, its spectrum and the points (kept for the pictures).
struct RunResult {
  std::string file;
  PointCloud cloud;
  QualityReport quality;
  SurfaceSpectrum spectrum;
  double quality_ms = 0.0;
  double spectrum_ms = 0.0;
};

json run_json(const RunResult& r) {
  json j = {{"file", r.file},
            {"count", r.quality.count},
            {"classes", class_counts(r.cloud)},
            {"rho_euclidean", json_number(r.quality.rho_euclidean)},
            {"rho_geodesic", json_number(r.quality.rho_geodesic)},
            {"mean_nn_geodesic", json_number(r.quality.mean_nn_geodesic)},
            {"coverage", json_number(r.quality.coverage)},
            {"corners", r.quality.corners},
            {"corners_hit", r.quality.corners_hit},
            {"feature_gap_max", json_number(r.quality.feature_gap_max)},
            {"feature_gap_mean", json_number(r.quality.feature_gap_mean)},
            {"radius_ratio_min",
             r.quality.radius_ratio_min ? json_number(*r.quality.radius_ratio_min) : json()},
            {"spectrum", summary_json(r.spectrum.summary)},
            {"quality_ms", r.quality_ms},
            {"spectrum_ms", r.spectrum_ms}};
  return j;
}

/// Mean over runs of every numeric field of run_json (nested "spectrum" too).
json runs_mean(const json& runs) {
  json mean = json::object();
  std::map<std::string, std::pair<double, int>> acc;
  auto add = [&](const std::string& key, const json& v) {
    if (!v.is_number()) return;
    auto& [sum, n] = acc[key];
    sum += v.get<double>();
    ++n;
  };
  for (const json& r : runs)
    for (const auto& [key, value] : r.items()) {
      if (key == "spectrum") {
        for (const auto& [k2, v2] : value.items()) add("spectrum_" + k2, v2);
      } else {
        add(key, value);
      }
    }
  for (const auto& [key, sn] : acc) mean[key] = sn.first / sn.second;
  return mean;
}

/// Curves from an earlier `analyze --json` output, for --overlay LABEL=FILE.
struct Overlay {
  std::string label;
  std::vector<double> frequency, raps, anisotropy, r, g;
};

std::vector<double> doubles(const json& j) {
  std::vector<double> out;
  for (const json& x : j)
    out.push_back(x.is_number() ? x.get<double>() : std::numeric_limits<double>::quiet_NaN());
  return out;
}

Overlay read_overlay(const std::string& spec) {
  const auto eq = spec.find('=');
  if (eq == std::string::npos || eq == 0 || eq + 1 == spec.size())
    throw Error(ErrorCode::Usage, "--overlay must be LABEL=ANALYSIS.json, not '" + spec + "'");
  Overlay o;
  o.label = spec.substr(0, eq);
  const std::string path = spec.substr(eq + 1);
  std::ifstream in(path);
  if (!in) throw Error(ErrorCode::InputMissing, path + ": cannot open the overlay analysis");
  try {
    const json j = json::parse(in);
    const json& s = j.at("spectrum");
    o.frequency = doubles(s.at("frequency"));
    o.raps = doubles(s.at("raps"));
    o.anisotropy = doubles(s.at("anisotropy_db"));
    o.r = doubles(j.at("pcf").at("r"));
    o.g = doubles(j.at("pcf").at("g"));
  } catch (const json::exception& e) {
    throw Error(ErrorCode::InvalidInput,
                path + ": not an `analyze --json` output (" + std::string(e.what()) + ")");
  }
  if (o.frequency.size() != o.raps.size() || o.frequency.size() != o.anisotropy.size() ||
      o.r.size() != o.g.size())
    throw Error(ErrorCode::InvalidInput, path + ": spectrum arrays of different lengths");
  return o;
}

const char* kColors[] = {"#d62728", "#1f77b4", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b"};

void write_plots(const std::filesystem::path& dir, const AnalyzeArgs& args,
                 const TriangleMesh& mesh, const RunResult& first, const SurfaceSpectrum& mean,
                 const std::vector<Overlay>& overlays) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir))
    throw Error(ErrorCode::CannotCreateOutput,
                dir.string() + ": cannot create the plots folder (" + ec.message() + ")");
  const std::string name = std::filesystem::path(args.input).filename().string();
  const std::string runs = mean.runs > 1 ? " (mean of " + std::to_string(mean.runs) + " sets)" : "";
  auto series = [&](const std::vector<double>& x, const std::vector<double>& y) {
    std::vector<PlotSeries> out{{args.label, x, y, kColors[0], false}};
    return out;
  };

  auto plot = [&](const std::string& title, const std::string& x_label, const std::string& y_label,
                  const std::vector<double>& x, const std::vector<double>& y, double reference) {
    LinePlot p;
    p.title = title + ", " + name + runs;
    p.x_label = x_label;
    p.y_label = y_label;
    p.series = series(x, y);
    p.x_min = 0.0;
    p.reference_y = {reference};
    return p;
  };
  LinePlot raps =
      plot("RAPS", "frequency x spacing", "power", mean.radial.frequency, mean.radial.raps, 1.0);
  raps.y_min = 0.0;
  LinePlot aniso = plot("Anisotropy", "frequency x spacing", "anisotropy (dB)",
                        mean.radial.frequency, mean.radial.anisotropy_db, 0.0);
  aniso.y_min = -40.0;
  aniso.y_max = 10.0;
  LinePlot pcf =
      plot("Pair correlation", "distance / spacing", "g(r)", mean.pcf.r, mean.pcf.g, 1.0);
  pcf.y_min = 0.0;
  for (std::size_t k = 0; k < overlays.size(); ++k) {
    const Overlay& o = overlays[k];
    const char* color = kColors[(k + 1) % std::size(kColors)];
    raps.series.push_back({o.label, o.frequency, o.raps, color, true});
    aniso.series.push_back({o.label, o.frequency, o.anisotropy, color, true});
    pcf.series.push_back({o.label, o.r, o.g, color, true});
  }
  write_svg_file(dir / "raps.svg", line_plot_svg(raps));
  write_svg_file(dir / "anisotropy.svg", line_plot_svg(aniso));
  write_svg_file(dir / "pcf.svg", line_plot_svg(pcf));
  Histogram nn;
  nn.title = "Nearest-neighbour distance, " + name;
  nn.x_label = "geodesic distance / spacing";
  nn.values = first.quality.nn_geodesic;
  nn.lo = 0.0;
  nn.hi = 1.6;
  nn.bins = 48;
  write_svg_file(dir / "nn_histogram.svg", histogram_svg(nn));
  const auto* classes = first.cloud.classes ? &*first.cloud.classes : nullptr;
  write_svg_file(
      dir / "samples.svg",
      mesh_points_svg(mesh, first.cloud.positions, classes,
                      {.title = name + ": " + std::to_string(first.quality.count) + " samples"}));
}

/// The quality measure's options from the command line.
QualityOptions quality_options_of(const AnalyzeArgs& args) {
  QualityOptions quality_options;
  quality_options.feature_angle_deg = args.feature_angle;
  quality_options.geodesic = args.geodesic == "dijkstra" ? Geodesic::Dijkstra : Geodesic::Fmm;
  return quality_options;
}

/// The spectrum's options from the command line (same geodesic as the quality measure).
SpectrumOptions spectrum_options_of(const AnalyzeArgs& args, const QualityOptions& quality) {
  SpectrumOptions spectrum_options;
  spectrum_options.window_sigma = args.window_sigma;
  spectrum_options.f_max = args.f_max;
  spectrum_options.geodesic = quality.geodesic;
  return spectrum_options;
}

/// Reads one sample file and measures its quality and spectrum on `mesh`, logging a summary.
RunResult analyze_run(const std::string& file, const TriangleMesh& mesh,
                      const QualityOptions& quality_options,
                      const SpectrumOptions& spectrum_options) {
  RunResult r;
  r.file = file;
  r.cloud = read_point_cloud_ply(file);
  if (r.cloud.positions.size() < 2)
    throw Error(ErrorCode::InvalidInput, file + ": needs at least two points, has " +
                                             std::to_string(r.cloud.positions.size()));
  auto t = Clock::now();
  const std::vector<double>* radii = r.cloud.radii ? &*r.cloud.radii : nullptr;
  r.quality = analyze_samples(mesh, r.cloud.positions, radii, quality_options);
  r.quality_ms = ms_since(t);
  t = Clock::now();
  r.spectrum = surface_spectrum(mesh, r.cloud.positions, spectrum_options);
  r.spectrum_ms = ms_since(t);
  spdlog::info(
      "{}: {} points, rho geodesic {:.3f}, coverage {:.3f}, corners {}/{}, spectrum "
      "peak {:.3f} at f = {:.2f} ({:.0f} + {:.0f} ms)",
      file, r.quality.count, r.quality.rho_geodesic, r.quality.coverage, r.quality.corners_hit,
      r.quality.corners, r.spectrum.summary.peak_value, r.spectrum.summary.peak_frequency,
      r.quality_ms, r.spectrum_ms);
  return r;
}

/// The spectra of all runs averaged, with the mean's summary logged.
SurfaceSpectrum mean_spectrum(const AnalyzeArgs& args, const std::vector<RunResult>& runs) {
  std::vector<SurfaceSpectrum> spectra;
  for (const RunResult& r : runs) spectra.push_back(r.spectrum);
  const SurfaceSpectrum mean = average_spectra(spectra);
  const SpectrumSummary& s = mean.summary;
  spdlog::info(
      "{}: mean of {} set(s): RAPS peak {:.3f} at f = {:.2f}, low-frequency energy "
      "{:.3f}, anisotropy beyond the cut-off {:.2f} dB",
      args.input, mean.runs, s.peak_value, s.peak_frequency, s.low_frequency_energy,
      s.anisotropy_beyond_cutoff_db);
  return mean;
}

/// Reads the --mesh remesh into `remesh` and returns its measures against `mesh` as JSON.
json measure_remesh_file(const AnalyzeArgs& args, const TriangleMesh& mesh,
                         std::optional<TriangleMesh>& remesh) {
  remesh = read_mesh(args.remesh).mesh;
  const auto t = Clock::now();
  const RemeshQuality q = measure_remesh(mesh, *remesh);
  json remesh_json = remesh_quality_to_json(q);
  remesh_json["file"] = args.remesh;
  remesh_json["measure_ms"] = ms_since(t);
  spdlog::info(
      "{}: {} vertices, {} triangles, genus {} (input {}), Q min {:.3f}, Hausdorff "
      "{:.3f} % of the diagonal, guarantees {}",
      args.remesh, q.output.vertices, q.output.faces, q.output.genus, q.input.genus, q.quality_min,
      q.hausdorff_percent, q.meets_guarantees() ? "met" : "NOT met");
  return remesh_json;
}

/// Writes the --plots pictures (remesh.svg too when there is a remesh); returns the time taken.
double write_all_plots(const AnalyzeArgs& args, const TriangleMesh& mesh, const RunResult& first,
                       const SurfaceSpectrum& mean, const std::vector<Overlay>& overlays,
                       const std::optional<TriangleMesh>& remesh) {
  const auto t = Clock::now();
  write_plots(args.plots, args, mesh, first, mean, overlays);
  if (remesh) {
    MeshPictureOptions picture;
    picture.draw_edges = true;
    picture.point_radius = 0.0;
    picture.title = std::filesystem::path(args.remesh).filename().string() + ": " +
                    std::to_string(remesh->triangles.size()) + " triangles";
    write_svg_file(std::filesystem::path(args.plots) / "remesh.svg",
                   mesh_points_svg(*remesh, {}, nullptr, picture));
  }
  const double plots_ms = ms_since(t);
  spdlog::info("plots written to {}", args.plots);
  return plots_ms;
}

/// What the analysis measured and how, gathered for the --json output.
struct AnalysisOutput {
  const TriangleMesh& mesh;
  const SpectrumOptions& spectrum_options;
  const std::vector<RunResult>& runs;
  const SurfaceSpectrum& mean;
  const json& remesh_json;
  double load_ms = 0.0;
  double plots_ms = 0.0;
  double total_ms = 0.0;
};

/// The --json document: one flat JSON literal, a field a line.
json analysis_json(const AnalyzeArgs& args, const AnalysisOutput& a) {
  const RunResult& first = a.runs.front();
  const SpectrumOptions& so = a.spectrum_options;
  json runs_json = json::array();
  for (const RunResult& r : a.runs) runs_json.push_back(run_json(r));
  return {
      {"input", args.input},
      {"samples", args.samples},
      {"mesh_vertices", a.mesh.positions.size()},
      {"mesh_triangles", a.mesh.triangles.size()},
      {"options",
       {{"feature_angle_deg", args.feature_angle},
        {"geodesic", args.geodesic},
        {"window_sigma", so.window_sigma},
        {"window_extent", so.window_extent},
        {"f_max", so.f_max},
        {"f_step", so.f_step},
        {"bin_width", so.bin_width},
        {"geodesic_edge_fraction", so.geodesic_edge_fraction}}},
      {"counts", {{"total", first.quality.count}, {"classes", class_counts(first.cloud)}}},
      {"quality", quality_report_to_json(first.quality)},
      {"runs", runs_json},
      {"runs_mean", runs_mean(runs_json)},
      {"spectrum",
       {{"runs", a.mean.runs},
        {"sources", a.mean.sources},
        {"boundary_sources", a.mean.boundary_sources},
        {"mean_neighbours", json_number(a.mean.mean_neighbours)},
        {"reference_vertices", first.spectrum.reference_vertices},
        {"summary", summary_json(a.mean.summary)},
        {"frequency", numbers(a.mean.radial.frequency)},
        {"raps", numbers(a.mean.radial.raps)},
        {"anisotropy_db", numbers(a.mean.radial.anisotropy_db)}}},
      {"pcf", {{"r", numbers(a.mean.pcf.r)}, {"g", numbers(a.mean.pcf.g)}}},
      {"remesh", a.remesh_json},
      {"timings_ms", {{"load", a.load_ms}, {"plots", a.plots_ms}, {"total", a.total_ms}}},
  };
}

/// Writes the --json document to `path`, one space of indent, a newline at the end.
void write_json_file(const std::string& path, const json& out) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  if (!f) throw Error(ErrorCode::CannotCreateOutput, path + ": cannot create the file");
  f << out.dump(1) << '\n';
  f.close();
  if (!f) throw Error(ErrorCode::Io, path + ": write error");
}

}  // namespace

CLI::App* add_analyze_command(CLI::App& app, std::shared_ptr<AnalyzeArgs>& args) {
  args = std::make_shared<AnalyzeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "analyze",
      "Blue-noise statistics, surface DDA spectrum (RAPS, anisotropy), PCF and SVG plots of "
      "sample sets");
  cmd->add_option("input", args->input, "Input mesh the samples were drawn on")->required();
  cmd->add_option("samples", args->samples,
                  "Sample PLY files; the first is described in full, the spectrum and PCF are "
                  "averaged over all of them (e.g. several seeds)")
      ->required();
  cmd->add_option("--json", args->json, "Write the analysis as JSON here");
  cmd->add_option("--plots", args->plots,
                  "Write raps.svg, anisotropy.svg, pcf.svg, nn_histogram.svg, samples.svg here");
  cmd->add_option("--mesh", args->remesh,
                  "A remesh of the samples (bluenoise sample --mesh-out): its topology, triangle "
                  "quality and Hausdorff distance to INPUT in the JSON, remesh.svg in the plots");
  cmd->add_option("--label", args->label, "Legend label of these samples in the plots");
  cmd->add_option("--overlay", args->overlays,
                  "LABEL=ANALYSIS.json: add the curves of an earlier --json output to the plots");
  cmd->add_option("--feature-angle", args->feature_angle,
                  "Dihedral angle (degrees) above which an input edge is a crease")
      ->check(CLI::Range(0.1, 179.9));
  cmd->add_option("--geodesic", args->geodesic, "Geodesic distance on the reference mesh")
      ->check(CLI::IsMember({"dijkstra", "fmm"}));
  cmd->add_option("--window", args->window_sigma,
                  "DDA window sigma in spacings (neighbourhood = 3 sigma)")
      ->check(CLI::Range(0.5, 5.0));
  cmd->add_option("--f-max", args->f_max, "Highest frequency x spacing of the spectrum")
      ->check(CLI::Range(1.0, 8.0));
  cmd->add_option("--threads", args->threads, "oneTBB threads (0: all cores)")
      ->check(CLI::Range(0, 1024));
  return cmd;
}

int run_analyze(const AnalyzeArgs& args) {
  std::optional<tbb::global_control> threads;
  if (args.threads > 0)
    threads.emplace(tbb::global_control::max_allowed_parallelism,
                    static_cast<std::size_t>(args.threads));
  const auto start = Clock::now();
  std::vector<Overlay> overlays;
  for (const std::string& spec : args.overlays) overlays.push_back(read_overlay(spec));
  const LoadedMesh loaded = read_mesh(args.input);
  const RepairResult repaired = repair_mesh(loaded.mesh, args.input);
  const TriangleMesh& mesh = repaired.mesh;
  const double load_ms = ms_since(start);

  const QualityOptions quality_options = quality_options_of(args);
  const SpectrumOptions spectrum_options = spectrum_options_of(args, quality_options);
  std::vector<RunResult> runs;
  for (const std::string& file : args.samples)
    runs.push_back(analyze_run(file, mesh, quality_options, spectrum_options));
  const SurfaceSpectrum mean = mean_spectrum(args, runs);

  std::optional<TriangleMesh> remesh;
  json remesh_json;
  if (!args.remesh.empty()) remesh_json = measure_remesh_file(args, mesh, remesh);
  double plots_ms = 0.0;
  if (!args.plots.empty())
    plots_ms = write_all_plots(args, mesh, runs.front(), mean, overlays, remesh);
  if (!args.json.empty()) {
    const AnalysisOutput output{.mesh = mesh,
                                .spectrum_options = spectrum_options,
                                .runs = runs,
                                .mean = mean,
                                .remesh_json = remesh_json,
                                .load_ms = load_ms,
                                .plots_ms = plots_ms,
                                .total_ms = ms_since(start)};
    write_json_file(args.json, analysis_json(args, output));
  }
  return 0;
}

}  // namespace bluenoise
