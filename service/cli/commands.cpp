// SPDX-License-Identifier: MIT
#include "bluenoise/service/commands.h"

#include <oneapi/tbb/global_control.h>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <new>
#include <optional>
#include <string>

#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/service/analyze_command.h"
#include "bluenoise/service/config.h"
#include "bluenoise/service/job_runner.h"
#include "bluenoise/service/pipeline_options.h"
#include "bluenoise/service/process_resources.h"
#include "bluenoise/service/report_json.h"
#include "bluenoise/service/run_one.h"
#include "bluenoise/service/server.h"
#include "bluenoise/shapes.h"

namespace bluenoise {
namespace {

struct SampleArgs {
  std::string input;
  std::size_t target = 1000;
  std::string output;
  std::string mesh_out;  ///< --mesh-out: the triangulation of the samples (docs/design.md §2.7)
  int relax = 0;         ///< --relax: relaxation passes of the remesh (0: vertices = samples)
  std::string remesh = "exact";  ///< --remesh: exact or quality
  std::uint64_t seed = 0;
  bool exact = false;
  bool uniform = false;
  std::string classifier = "scale-aware";
  std::string report;
  std::string geodesic = "fmm";
  std::string conflict = "chord";
  std::string subdivision = "auto";
  double alpha = 0.0;  // 0: the calibrated default for the mode
  int threads = 0;
  bool ascii = false;
  std::uint64_t max_memory = 0;  ///< --max-memory: 0 = default_max_memory_bytes()
};

/// "auto" (nullopt) or a non-negative integer K.
std::optional<int> parse_subdivision(const std::string& text) {
  if (text == "auto") return std::nullopt;
  int levels = -1;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), levels);
  if (ec != std::errc{} || end != text.data() + text.size() || levels < 0 || levels > 12)
    throw Error(ErrorCode::Usage,
                "--subdivision must be 'auto' or an integer 0..12, not '" + text + "'");
  return levels;
}

/// The arguments as a request; refuses (before any work) outputs that cannot be written.
service::SamplingRequest sampling_request(const SampleArgs& args) {
  service::SamplingRequest request;
  request.target_samples = args.target;
  request.seed = args.seed;
  request.exact = args.exact;
  request.features = !args.uniform;
  request.geodesic = args.geodesic == "dijkstra" ? Geodesic::Dijkstra : Geodesic::Fmm;
  request.conflict = args.conflict == "search" ? ConflictMetric::Search : ConflictMetric::Chord;
  request.paper_classifier = args.classifier == "paper";
  request.subdivision_levels = parse_subdivision(args.subdivision);
  request.alpha = args.alpha;
  request.samples_out = args.output;
  request.mesh_out = args.mesh_out;
  request.mesh_relax = args.relax;
  request.mesh_quality = args.remesh == "quality";
  switch (service::output_problem(request)) {
    case service::OutputProblem::None:
      break;
    case service::OutputProblem::MeshFormat:
      throw Error(ErrorCode::Usage, "--mesh-out '" + args.mesh_out +
                                        "': the remesh is written as .ply, .obj or .off");
    case service::OutputProblem::MeshIsSamples:
      throw Error(ErrorCode::Usage, "--mesh-out must differ from -o ('" + args.output + "')");
    case service::OutputProblem::RelaxWithoutMesh:
      throw Error(ErrorCode::Usage, "--relax shapes the remesh: it needs --mesh-out");
    case service::OutputProblem::ModeWithoutMesh:
      throw Error(ErrorCode::Usage, "--remesh quality shapes the remesh: it needs --mesh-out");
  }
  return request;
}

void write_text_file(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw Error(ErrorCode::CannotCreateOutput, "cannot create '" + path + "'");
  out << text;
  out.close();
  if (!out) throw Error(ErrorCode::Io, "cannot write '" + path + "'");
}

int run_sample(const SampleArgs& args) {
  PipelineOptions options = service::pipeline_options(sampling_request(args));
  options.hooks.on_progress = [](std::string_view line) { spdlog::info("{}", line); };

  std::optional<tbb::global_control> threads;
  if (args.threads > 0)
    threads.emplace(tbb::global_control::max_allowed_parallelism,
                    static_cast<std::size_t>(args.threads));

  // The memory estimate before any work, as in the service (job_runner.h).
  const auto load_start = std::chrono::steady_clock::now();
  const LoadedMesh loaded = read_mesh(args.input);
  service::check_memory_limit(loaded.mesh, options, args.max_memory, args.input);
  PipelineResult result = sample_loaded(
      loaded, args.input,
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - load_start)
          .count(),
      options);
  SamplingReport& report = result.report;
  const auto& t = report.timings;
  spdlog::info(
      "{}: {} vertices, {} triangles -> M_sub {} vertices (load {:.1f} ms, repair {:.1f} "
      "ms, subdivide {:.1f} ms)",
      args.input, report.input_vertices, report.input_triangles, report.subdivided_vertices, t.load,
      t.repair, t.subdivide);
  spdlog::info("classified {} corner / {} sharp / {} smooth vertices in {:.1f} ms",
               report.vertex_classes[0], report.vertex_classes[1], report.vertex_classes[2],
               t.classify);
  spdlog::info("{} samples ({} corner, {} sharp, {} smooth) in {:.1f} ms", report.samples,
               report.sample_classes[0], report.sample_classes[1], report.sample_classes[2],
               t.sample);

  if (report.remesh) {
    const RemeshQuality& q = *report.remesh;
    spdlog::info(
        "triangulated: {} vertices, {} triangles, genus {} (input {}), {} boundary loops; Q mean "
        "{:.3f}, smallest angle {:.1f} deg, Hausdorff {:.3f}% of the diagonal, in {:.1f} ms",
        q.output.vertices, q.output.faces, q.output.genus, q.input.genus, q.output.boundary_loops,
        q.quality_mean, q.angle_min_deg, q.hausdorff_percent, t.triangulate);
  }

  const auto start = std::chrono::steady_clock::now();
  const PlyEncoding encoding = args.ascii ? PlyEncoding::Ascii : PlyEncoding::BinaryLittleEndian;
  write_samples_ply(args.output, result.samples, encoding);
  if (result.remesh) write_mesh(args.mesh_out, *result.remesh, &result.remesh_vertices, encoding);
  report.timings.write =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  report.peak_rss_bytes = peak_rss_bytes();
  if (!args.report.empty()) write_text_file(args.report, report_to_json(report).dump(2) + "\n");
  spdlog::info("wrote {}{}{} ({:.1f} ms); total {:.1f} ms", args.output,
               args.mesh_out.empty() ? "" : " and ", args.mesh_out, report.timings.write,
               report.timings.total());
  return 0;
}

int run_generate(const std::string& shape, const std::string& output) {
  write_mesh(output, make_shape(shape), nullptr, PlyEncoding::BinaryLittleEndian);
  spdlog::info("wrote {} to {}", shape, output);
  return 0;
}

/// Flags shared by `serve` and `run-one` (docs/design.md §4): a config file and the two roots.
struct ServiceFlags {
  std::string config;
  std::string input_root;
  std::string output_root;

  void add_to(CLI::App& cmd) {
    cmd.add_option("--config", config, "Service configuration JSON (config/service.json)");
    cmd.add_option("--input-root", input_root, "Job input paths resolve inside this folder");
    cmd.add_option("--output-root", output_root, "Job output paths resolve inside this folder");
  }
  [[nodiscard]] service::ServiceConfig resolve() const {
    service::ServiceConfig c =
        config.empty() ? service::ServiceConfig{} : service::load_config_file(config);
    if (!input_root.empty()) c.input_root = input_root;
    if (!output_root.empty()) c.output_root = output_root;
    return c;
  }
};

}  // namespace

// Long by design: the declaration of every subcommand and option, in the order --help prints
// them; the work is in the run_* functions.
int run_command_line(int argc, char** argv) {
  auto logger = spdlog::stderr_color_mt("bluenoise");
  spdlog::set_default_logger(logger);
  spdlog::set_pattern("%^[%l]%$ %v");

  CLI::App app{"bluenoise: feature-preserving blue-noise sampling of surface meshes"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string(BLUENOISE_VERSION));

  SampleArgs sample;
  CLI::App* sample_cmd = app.add_subcommand("sample", "Sample one mesh to a PLY point set");
  sample_cmd->add_option("input", sample.input, "Input mesh (OFF, OBJ, PLY, STL)")->required();
  sample_cmd->add_option("-n,--samples", sample.target, "Target sample count N")
      ->required()
      ->check(CLI::Range(std::size_t{1}, std::size_t{100'000'000}));
  sample_cmd->add_option("-o,--output", sample.output, "Output samples PLY")->required();
  sample_cmd->add_option("--max-memory", sample.max_memory,
                         "Refuse (exit 64) when the estimated peak memory is above this many "
                         "bytes (default 0: half of the machine's memory)");
  sample_cmd->add_option("--seed", sample.seed, "Random seed (same seed: same bytes)");
  sample_cmd->add_flag("--exact", sample.exact, "Exactly N samples");
  sample_cmd->add_flag("--uniform", sample.uniform, "No classification: constant radius");
  sample_cmd
      ->add_option("--classifier", sample.classifier,
                   "scale-aware (default: voting scales tied to R_min) or paper (sigma = 1% of "
                   "the diagonal, the paper's thresholds); docs/classification.md")
      ->check(CLI::IsMember({"scale-aware", "paper"}));
  sample_cmd->add_option("--mesh-out", sample.mesh_out,
                         "Also triangulate the samples into this mesh (.ply, .obj or .off)");
  sample_cmd
      ->add_option("--relax", sample.relax,
                   "Relax the remesh K times along the surface (0: its vertices are the samples; "
                   "creases, boundaries and corners never move)")
      ->check(CLI::Range(0, kMaxRelaxIterations));
  sample_cmd
      ->add_option("--remesh", sample.remesh,
                   "With --mesh-out: exact (default: every vertex a sample) or quality (creases "
                   "sampled at the smooth spacing, feature samples on the crease line, relaxed "
                   "5 times unless --relax K; docs/remesh.md)")
      ->check(CLI::IsMember({"exact", "quality"}));
  sample_cmd->add_option("--report", sample.report, "Write a JSON report here");
  sample_cmd->add_option("--geodesic", sample.geodesic, "Geodesic distance")
      ->check(CLI::IsMember({"dijkstra", "fmm"}));
  sample_cmd
      ->add_option("--conflict", sample.conflict,
                   "Conflict test: chord (certified: samples max(R) apart along the surface) or "
                   "search (the --geodesic distance on M_sub, as in the paper)")
      ->check(CLI::IsMember({"chord", "search"}));
  sample_cmd->add_option("--subdivision", sample.subdivision, "auto or K uniform 1-to-4 splits");
  sample_cmd
      ->add_option("--alpha", sample.alpha,
                   "Radius factor alpha (default 0.77, 0.72 with --uniform; paper 0.65)")
      ->check(CLI::Range(1e-3, 10.0));
  sample_cmd->add_option("--threads", sample.threads, "oneTBB threads (0: all cores)")
      ->check(CLI::Range(0, 1024));
  sample_cmd->add_flag("--ascii", sample.ascii, "ASCII PLY instead of binary");

  std::string shape, shape_out;
  CLI::App* generate_cmd =
      app.add_subcommand("generate", "Write a generated test shape (cube, sphere, ...)");
  generate_cmd->add_option("shape", shape, "Shape name")->required();
  generate_cmd->add_option("-o,--output", shape_out, "Output mesh (.ply, .obj, .off)")->required();

  ServiceFlags serve_flags;
  service::ServeOptions serve_options;
  CLI::App* serve_cmd =
      app.add_subcommand("serve", "Process the job files dropped into a spool directory");
  serve_cmd->add_option("--spool", serve_options.spool, "Spool directory (docs/design.md §5)")
      ->required();
  serve_flags.add_to(*serve_cmd);
  serve_cmd->add_flag("--poll", serve_options.poll, "Discover jobs by rescanning, not inotify");
  serve_cmd->add_flag("--allow-root", serve_options.allow_root,
                      "Run even as root (refused by default)");

  ServiceFlags run_one_flags;
  service::RunOneOptions run_one_options;
  long index = -1;
  CLI::App* run_one_cmd =
      app.add_subcommand("run-one", "Run one job file (for Kubernetes Indexed Jobs, Slurm arrays)");
  run_one_cmd->add_option("job", run_one_options.job, "Job JSON file");
  run_one_cmd->add_option("--manifest", run_one_options.manifest,
                          "Text file listing job files, one per line");
  run_one_cmd->add_option("--index", index,
                          "0-based manifest line (default: JOB_COMPLETION_INDEX or "
                          "SLURM_ARRAY_TASK_ID)");
  run_one_cmd->add_option("--result", run_one_options.result,
                          "Result JSON path (default: <output-root>/<job_id>.result.json)");
  run_one_flags.add_to(*run_one_cmd);

  std::shared_ptr<AnalyzeArgs> analyze;
  CLI::App* analyze_cmd = add_analyze_command(app, analyze);

  std::string health_spool;
  CLI::App* health_cmd =
      app.add_subcommand("healthcheck", "Exit 0 if the service on this spool is healthy");
  health_cmd->add_option("--spool", health_spool, "Spool directory")->required();
  std::string health_instance;
  health_cmd->add_option("--instance", health_instance,
                         "Check this instance only (default: every instance not stopped)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : static_cast<int>(ErrorCode::Usage);
  }
  try {
    if (*sample_cmd) return run_sample(sample);
    if (*generate_cmd) return run_generate(shape, shape_out);
    if (*serve_cmd) {
      serve_options.config = serve_flags.resolve();
      return service::serve(serve_options);
    }
    if (*run_one_cmd) {
      if (run_one_cmd->count("--index") > 0) run_one_options.index = index;
      return service::run_one_command(run_one_options, [&] { return run_one_flags.resolve(); });
    }
    if (*health_cmd) return service::healthcheck(health_spool, health_instance);
    if (*analyze_cmd) return run_analyze(*analyze);
  } catch (const Error& e) {
    spdlog::error("{}", e.what());
    return e.exit_code();
  } catch (const std::bad_alloc&) {
    spdlog::error("out of memory");
    return static_cast<int>(ErrorCode::Internal);
  } catch (const std::exception& e) {
    spdlog::error("internal error: {}", e.what());
    return static_cast<int>(ErrorCode::Internal);
  }
  return static_cast<int>(ErrorCode::Usage);
}

}  // namespace bluenoise
