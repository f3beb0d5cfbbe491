// SPDX-License-Identifier: MIT
// The surface spectrum against known answers (flat square: the direct periodogram, the
// blue-noise shape, white noise; maximal dart throwing's relative radius), the SVG writers, and
// `bluenoise analyze` as a user runs it.
#include <gtest/gtest.h>
#include <oneapi/tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "bluenoise/analysis.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh_io.h"
#include "bluenoise/pipeline.h"
#include "bluenoise/shapes.h"
#include "bluenoise/spectrum.h"
#include "bluenoise/svg_plot.h"
#include "cli_runner.h"
#include "test_support.h"

namespace bluenoise {
namespace {

/// The unit square [0, 1]^2 at z = 0 as k x k quads, two triangles each, facing +z.
TriangleMesh make_square(int k) {
  TriangleMesh m;
  for (int j = 0; j <= k; ++j)
    for (int i = 0; i <= k; ++i) m.positions.emplace_back(double(i) / k, double(j) / k, 0.0);
  auto id = [k](int i, int j) { return static_cast<Index>(j * (k + 1) + i); };
  for (int j = 0; j < k; ++j)
    for (int i = 0; i < k; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return m;
}

/// Maximal dart throwing without classification (constant radius) on the square.
SampleSet sample_square(const TriangleMesh& square, std::size_t n, std::uint64_t seed) {
  PipelineOptions options;
  options.features = FeatureMode::Uniform;
  options.sampling.target_samples = n;
  options.sampling.seed = seed;
  return sample_mesh(square, options).samples;
}

double spacing_of(double area, std::size_t n) {
  return 2.0 * std::sqrt(area / (2.0 * std::sqrt(3.0) * static_cast<double>(n)));
}

std::vector<Eigen::Vector2d> planar(const std::vector<Vec3>& p) {
  std::vector<Eigen::Vector2d> out;
  for (const Vec3& x : p) out.emplace_back(x.x(), x.y());
  return out;
}

/// RAPS of `profile` at the bin whose centre is nearest f.
double raps_at(const RadialProfile& profile, double f) {
  std::size_t best = 0;
  for (std::size_t k = 0; k < profile.frequency.size(); ++k)
    if (std::abs(profile.frequency[k] - f) < std::abs(profile.frequency[best] - f)) best = k;
  return profile.raps[best];
}

/// Minimal XML well-formedness: one root, tags nest and close, attribute values quoted.
bool well_formed_xml(const std::string& text, std::string& why) {
  std::vector<std::string> stack;
  bool root_seen = false;
  std::size_t i = 0;
  while ((i = text.find('<', i)) != std::string::npos) {
    const std::size_t end = text.find('>', i);
    if (end == std::string::npos) return why = "unterminated tag", false;
    std::string tag = text.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.starts_with("?") || tag.starts_with("!")) continue;
    if (tag.starts_with("/")) {
      const std::string name = tag.substr(1);
      if (stack.empty() || stack.back() != name) return why = "unbalanced </" + name + ">", false;
      stack.pop_back();
      continue;
    }
    const bool self_closing = tag.ends_with("/");
    if (self_closing) tag.pop_back();
    const std::string name = tag.substr(0, tag.find_first_of(" \n\t"));
    if (name.empty()) return why = "empty tag name", false;
    if (std::count(tag.begin(), tag.end(), '"') % 2 != 0)
      return why = "unbalanced quotes in <" + name + ">", false;
    if (stack.empty()) {
      if (root_seen) return why = "two root elements", false;
      root_seen = true;
    }
    if (!self_closing) stack.push_back(name);
  }
  if (!stack.empty()) return why = "unclosed <" + stack.back() + ">", false;
  if (!root_seen) return why = "no element", false;
  return true;
}

class FlatSquare : public ::testing::Test {
 protected:
  static constexpr std::size_t kN = 1000;
  static void SetUpTestSuite() {
    square_ = new TriangleMesh(make_square(24));
    sets_ = new std::vector<SampleSet>();
    for (std::uint64_t seed : {1, 2, 3}) sets_->push_back(sample_square(*square_, kN, seed));
    std::vector<SurfaceSpectrum> dda;
    for (const SampleSet& s : *sets_) dda.push_back(surface_spectrum(*square_, s.positions));
    mean_ = new SurfaceSpectrum(average_spectra(dda));
  }
  static void TearDownTestSuite() {
    delete square_;
    delete sets_;
    delete mean_;
  }
  static TriangleMesh* square_;
  static std::vector<SampleSet>* sets_;
  static SurfaceSpectrum* mean_;  ///< surface DDA averaged over the three sets
};
SurfaceSpectrum* FlatSquare::mean_ = nullptr;
TriangleMesh* FlatSquare::square_ = nullptr;
std::vector<SampleSet>* FlatSquare::sets_ = nullptr;

// The surface estimator (geodesic lengths, tangent frames, Gaussian window, boundary sources
// left out) and the textbook periodogram (all points, square window, grid on its zeros) are
// different estimators of the same spectrum: averaged over 3 sets, their RAPS agree within
// 0.12 on average over 0.3 <= f < 2.7 and their peaks within one 0.1-wide bin.
TEST_F(FlatSquare, SurfaceDdaAgreesWithTheDirectPeriodogram) {
  SurfaceSpectrum mean = *mean_;
  mean.radial = radial_profile(mean.spectrum, 0.1);
  mean.summary = summarize_spectrum(mean.radial);
  // Mean of the periodogram profiles (counts differ, so each set has its own grid step a / L).
  std::vector<RadialProfile> profiles;
  for (const SampleSet& s : *sets_) {
    const double a = spacing_of(1.0, s.size());
    profiles.push_back(radial_profile(periodogram_2d(planar(s.positions), a, 3.0, a), 0.1));
  }
  double sum_abs = 0.0;
  int bins = 0;
  double peak_p = 0.0, peak_p_f = 0.0;
  for (std::size_t k = 0; k < profiles[0].frequency.size(); ++k) {
    const double f = profiles[0].frequency[k];
    double p = 0.0;
    for (const RadialProfile& r : profiles)
      p += raps_at(r, f) / static_cast<double>(profiles.size());
    if (f >= 0.5 && p > peak_p) peak_p = p, peak_p_f = f;
    if (f < 0.3 || f >= 2.7) continue;
    sum_abs += std::abs(p - raps_at(mean.radial, f));
    ++bins;
  }
  ASSERT_GT(bins, 20);
  std::printf(
      "DDA vs periodogram: mean |difference| %.4f over %d bins; peaks %.3f at %.2f vs "
      "%.3f at %.2f\n",
      sum_abs / bins, bins, mean.summary.peak_value, mean.summary.peak_frequency, peak_p, peak_p_f);
  EXPECT_LT(sum_abs / bins, 0.12);
  EXPECT_NEAR(mean.summary.peak_frequency, peak_p_f, 0.1 + 1e-9);
  EXPECT_NEAR(mean.summary.peak_value, peak_p, 0.25);
  EXPECT_GT(mean.sources, 0u);
  EXPECT_GT(mean.boundary_sources, 0u);  // the square's border is left out as a source
}

TEST_F(FlatSquare, MaximalDartThrowingShowsTheBlueNoiseShape) {
  const SurfaceSpectrum& mean = *mean_;
  const SpectrumSummary& s = mean.summary;
  std::printf(
      "blue noise on the square: low %.3f, peak %.3f at %.2f, high %.3f, anisotropy "
      "%.2f dB\n",
      s.low_frequency_energy, s.peak_value, s.peak_frequency, s.high_frequency_mean,
      s.anisotropy_beyond_cutoff_db);
  EXPECT_LT(s.low_frequency_energy, 0.3);  // little energy below the cut-off
  EXPECT_GT(s.peak_value, 1.15);           // a peak ...
  EXPECT_GT(s.peak_frequency, 0.85);       // ... near the cut-off
  EXPECT_LT(s.peak_frequency, 1.35);
  EXPECT_NEAR(s.high_frequency_mean, 1.0, 0.1);    // flat beyond
  EXPECT_LT(s.anisotropy_beyond_cutoff_db, -8.0);  // isotropic
  // The PCF: empty inside the disk radius, ~1 far away.
  double inside = 0.0, far = 0.0;
  int nf = 0;
  for (std::size_t k = 0; k < mean.pcf.r.size(); ++k) {
    if (mean.pcf.r[k] < 0.6) inside = std::max(inside, mean.pcf.g[k]);
    if (mean.pcf.r[k] > 2.5) far += mean.pcf.g[k], ++nf;
  }
  EXPECT_LT(inside, 0.05);
  ASSERT_GT(nf, 0);
  EXPECT_NEAR(far / nf, 1.0, 0.1);
}

// Lagae & Dutre 2008: maximal Poisson-disk sampling has a relative radius of about 0.75 (on a
// periodic domain). On the square, samples may sit on the border, so n disks of radius d_min / 2
// fill the square dilated by d_min / 2: the relative radius is measured with that area,
// (1 + d_min)^2 for the unit square (the raw value is ~0.02 higher). Tolerance +-0.04; random
// sequential adsorption's jamming limit, sqrt(0.547 / 0.9069) = 0.777, bounds it from above.
TEST_F(FlatSquare, MaximalDartThrowingReachesThePublishedRelativeRadius) {
  for (const SampleSet& s : *sets_) {
    const QualityReport r = analyze_samples(*square_, s.positions, &s.radii);
    const double rho =
        r.d_min_euclidean / spacing_of(std::pow(1.0 + r.d_min_euclidean, 2), s.size());
    std::printf(
        "maximal dart throwing on the square: n = %zu, rho = %.4f (raw %.4f), own-radius "
        "ratio %.3f\n",
        s.size(), rho, r.rho_euclidean, r.radius_ratio_min.value_or(0.0));
    EXPECT_NEAR(rho, 0.75, 0.04);
    EXPECT_LT(rho, 0.777 + 0.01);
    EXPECT_GT(r.radius_ratio_min.value_or(0.0), 0.98);  // a valid Poisson-disk set
    EXPECT_NEAR(static_cast<double>(s.size()), double(kN), 0.1 * double(kN));
  }
}

TEST_F(FlatSquare, WhiteNoiseHasAFlatSpectrum) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<SurfaceSpectrum> dda;
  for (int run = 0; run < 2; ++run) {
    std::vector<Vec3> points(kN);
    for (Vec3& p : points) p = Vec3(u(rng), u(rng), 0.0);
    dda.push_back(surface_spectrum(*square_, points));
  }
  const SurfaceSpectrum mean = average_spectra(dda);
  std::printf("white noise: low %.3f, high %.3f\n", mean.summary.low_frequency_energy,
              mean.summary.high_frequency_mean);
  EXPECT_NEAR(mean.summary.low_frequency_energy, 1.0, 0.2);
  EXPECT_NEAR(mean.summary.high_frequency_mean, 1.0, 0.1);
  double worst = 0.0;
  for (std::size_t k = 0; k < mean.radial.frequency.size(); ++k)
    if (mean.radial.frequency[k] >= 0.3) worst = std::max(worst, std::abs(mean.radial.raps[k] - 1));
  EXPECT_LT(worst, 0.3);
  // The blue-noise sets are far from that.
  EXPECT_LT(mean_->summary.low_frequency_energy, mean.summary.low_frequency_energy - 0.5);
}

TEST_F(FlatSquare, SameSpectrumWhateverTheThreadCount) {
  const std::vector<Vec3> points((*sets_)[0].positions.begin(),
                                 (*sets_)[0].positions.begin() + 500);
  SurfaceSpectrum one, two;
  tbb::task_arena(1).execute([&] { one = surface_spectrum(*square_, points); });
  tbb::task_arena(2).execute([&] { two = surface_spectrum(*square_, points); });
  EXPECT_EQ(one.spectrum.power, two.spectrum.power);
  EXPECT_EQ(one.pcf.g, two.pcf.g);
}

TEST(Spectrum, PeriodogramOfTwoPointsIsACosine) {
  // P(f) = 1 + cos(2 pi fx d) for two points d apart along x (in spacings).
  const double d = 0.8;
  const Spectrum2d p = periodogram_2d({{0.0, 0.0}, {d, 0.0}}, 1.0, 2.0, 0.1);
  for (int j = 0; j < p.size(); j += 3)
    for (int i = 0; i < p.size(); ++i)
      EXPECT_NEAR(p.at(i, j), 1.0 + std::cos(2.0 * std::numbers::pi * p.frequency(i) * d), 1e-9);
}

TEST(Spectrum, RadialProfileOfAConstantSpectrumIsFlatAndIsotropic) {
  Spectrum2d s;
  s.step = 0.1;
  s.half = 20;
  s.power.assign(41 * 41, 2.0);
  s.power[static_cast<std::size_t>(20 * 41 + 25)] = 4.0;  // one outlier at |f| = 0.5
  const RadialProfile r = radial_profile(s, 0.1);
  // Bins [0.1 k, 0.1 (k + 1)) up to 2.0; the first holds only the (excluded) centre.
  ASSERT_EQ(r.frequency.size(), 19u);
  for (std::size_t k = 0; k < r.frequency.size(); ++k) {
    if (std::abs(r.frequency[k] - 0.55) < 1e-9) {
      EXPECT_GT(r.raps[k], 2.0);
      EXPECT_TRUE(std::isfinite(r.anisotropy_db[k]));
    } else {
      EXPECT_DOUBLE_EQ(r.raps[k], 2.0);
      EXPECT_TRUE(std::isnan(r.anisotropy_db[k]));  // zero variance: -infinity dB, reported NaN
    }
  }
}

TEST(Spectrum, RejectsBadInputs) {
  const TriangleMesh cube = make_cube(1.0, 4);
  const std::vector<Vec3> one{Vec3(0.5, 0.0, 0.0)};
  auto code = [](auto&& f) {
    try {
      f();
    } catch (const Error& e) {
      return e.code();
    }
    return ErrorCode::Internal;
  };
  EXPECT_EQ(code([&] { (void)surface_spectrum(cube, one); }), ErrorCode::Usage);
  const std::vector<Vec3> two{Vec3(0.5, 0.0, 0.0), Vec3(0.5, 0.1, 0.0)};
  EXPECT_EQ(code([&] { (void)surface_spectrum(cube, two, {.window_sigma = -1.0}); }),
            ErrorCode::Usage);
  EXPECT_EQ(code([&] { (void)surface_spectrum(cube, two, {.f_max = 1.0, .f_step = 0.5}); }),
            ErrorCode::Usage);
  EXPECT_EQ(code([&] { (void)periodogram_2d({}, 1.0, 2.0, 0.1); }), ErrorCode::Usage);
  EXPECT_EQ(code([&] { (void)average_spectra({}); }), ErrorCode::Usage);
  // Every window on a tiny square reaches the border: nothing to measure.
  const TriangleMesh square = make_square(4);
  EXPECT_EQ(code([&] {
              (void)surface_spectrum(square, {Vec3(0.4, 0.5, 0.0), Vec3(0.6, 0.5, 0.0)});
            }),
            ErrorCode::InvalidInput);
}

TEST(Spectrum, SpectrumOnASphereIsBlueNoise) {
  // A closed curved surface: every sample is a source, and the shape is the plane's.
  const TriangleMesh sphere = make_icosphere(4);
  PipelineOptions options;
  options.features = FeatureMode::Uniform;
  options.sampling.target_samples = 800;
  const SampleSet s = sample_mesh(sphere, options).samples;
  const SurfaceSpectrum spectrum = surface_spectrum(sphere, s.positions);
  EXPECT_EQ(spectrum.sources, s.size());
  EXPECT_EQ(spectrum.boundary_sources, 0u);
  EXPECT_LT(spectrum.summary.low_frequency_energy, 0.3);
  EXPECT_GT(spectrum.summary.peak_value, 1.15);
  EXPECT_NEAR(spectrum.summary.high_frequency_mean, 1.0, 0.12);
}

TEST(SvgPlot, WritersProduceWellFormedSvg) {
  LinePlot plot;
  plot.title = "a < b & c";
  plot.series.push_back({"one", {0.0, 1.0, 2.0}, {0.0, std::nan(""), 2.0}, "#f00", false});
  plot.series.push_back({"two", {0.0, 2.0}, {1.0, 1.5}, "#00f", true});
  plot.reference_y = {1.0};
  std::string why;
  const std::string line = line_plot_svg(plot);
  EXPECT_TRUE(well_formed_xml(line, why)) << why;
  EXPECT_NE(line.find("a &lt; b &amp; c"), std::string::npos);
  EXPECT_EQ(std::count(line.begin(), line.end(), '\n') > 5, true);

  Histogram h;
  h.values = {0.1, 0.2, 0.2, 0.9, 5.0, std::nan("")};
  h.bins = 10;
  const std::string hist = histogram_svg(h);
  EXPECT_TRUE(well_formed_xml(hist, why)) << why;
  // 10 bars plus the background rect and the frame.
  std::size_t rects = 0;
  for (std::size_t i = 0; (i = hist.find("<rect", i)) != std::string::npos; ++i) ++rects;
  EXPECT_EQ(rects, 12u);

  const TriangleMesh cube = make_cube(1.0, 30);  // 10,800 triangles: simplified for the picture
  const std::vector<Vec3> points{Vec3(0.5, 0.5, 0.5), Vec3(0.0, -0.5, 0.0)};
  const std::vector<VertexClass> classes{VertexClass::Corner, VertexClass::Smooth};
  MeshPictureOptions picture;
  picture.max_triangles = 2000;
  const std::string pic = mesh_points_svg(cube, points, &classes, picture);
  EXPECT_TRUE(well_formed_xml(pic, why)) << why;
  std::size_t polygons = 0;
  for (std::size_t i = 0; (i = pic.find("<polygon", i)) != std::string::npos; ++i) ++polygons;
  EXPECT_GT(polygons, 100u);
  EXPECT_LE(polygons, 2200u);  // the budget, up to the clustering's granularity
  EXPECT_NE(pic.find("#d62728"), std::string::npos);  // the corner's colour

  EXPECT_FALSE(well_formed_xml("<svg><g></svg>", why));  // the checker can fail
  h.bins = 0;
  EXPECT_THROW((void)histogram_svg(h), Error);
}

// ---- `bluenoise analyze` ---------------------------------------------------------------------

class AnalyzeCli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::fresh_temp_dir("analyze");
    mesh_ = dir_ / "cube.ply";
    write_mesh(mesh_, make_cube(1.0, 6));
    PipelineOptions options;
    options.sampling.target_samples = 300;
    for (std::uint64_t seed : {1, 2}) {
      options.sampling.seed = seed;
      const auto path = dir_ / (seed == 1 ? "s1.ply" : "s2.ply");
      write_samples_ply(path, sample_mesh(make_cube(1.0, 6), options).samples);
      samples_.push_back(path);
    }
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_, mesh_;
  std::vector<std::filesystem::path> samples_;
};

TEST_F(AnalyzeCli, WritesJsonAndPlots) {
  using testing::quoted;
  const auto json_path = dir_ / "a.json";
  const auto plots = dir_ / "plots";
  const auto r = testing::run_bluenoise("analyze " + quoted(mesh_) + " " + quoted(samples_[0]) +
                                        " " + quoted(samples_[1]) + " --json " + quoted(json_path) +
                                        " --plots " + quoted(plots));
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  EXPECT_NE(r.stderr_text.find("RAPS peak"), std::string::npos);
  const auto j = nlohmann::json::parse(testing::read_file(json_path));
  for (const char* key : {"input", "samples", "counts", "quality", "runs", "runs_mean", "spectrum",
                          "pcf", "timings_ms", "options"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["spectrum"]["runs"], 2);
  EXPECT_EQ(j["quality"]["corners"], 8);
  EXPECT_EQ(j["quality"]["corners_hit"], 8);
  EXPECT_EQ(j["counts"]["classes"]["corner"], 8);
  EXPECT_EQ(j["spectrum"]["frequency"].size(), j["spectrum"]["raps"].size());
  EXPECT_GT(j["spectrum"]["summary"]["peak_value"].get<double>(), 1.0);
  for (const char* f :
       {"raps.svg", "anisotropy.svg", "pcf.svg", "nn_histogram.svg", "samples.svg"}) {
    const std::string svg = testing::read_file(plots / f);
    std::string why;
    EXPECT_TRUE(well_formed_xml(svg, why)) << f << ": " << why;
  }
  // An overlay of the analysis just written appears in the legend.
  const auto plots2 = dir_ / "plots2";
  const auto r2 = testing::run_bluenoise(
      "analyze " + quoted(mesh_) + " " + quoted(samples_[0]) + " --overlay " +
      quoted(std::filesystem::path("earlier=" + json_path.string())) + " --plots " +
      quoted(plots2));
  ASSERT_EQ(r2.exit_code, 0) << r2.stderr_text;
  EXPECT_NE(testing::read_file(plots2 / "raps.svg").find(">earlier<"), std::string::npos);
}

TEST_F(AnalyzeCli, ExitCodesNameTheProblem) {
  using testing::quoted;
  const std::string mesh = quoted(mesh_), s = quoted(samples_[0]);
  auto r = testing::run_bluenoise("analyze " + mesh);
  EXPECT_EQ(r.exit_code, 64);  // samples missing from the command line
  r = testing::run_bluenoise("analyze " + mesh + " " + quoted(dir_ / "none.ply"));
  EXPECT_EQ(r.exit_code, 66);
  EXPECT_NE(r.stderr_text.find("none.ply"), std::string::npos);
  r = testing::run_bluenoise("analyze " + quoted(dir_ / "none.off") + " " + s);
  EXPECT_EQ(r.exit_code, 66);
  const auto garbage = dir_ / "garbage.ply";
  std::ofstream(garbage) << "ply\nformat ascii 1.0\nelement vertex 2\nend_header\n1 2\n";
  r = testing::run_bluenoise("analyze " + mesh + " " + quoted(garbage));
  EXPECT_EQ(r.exit_code, 65);
  EXPECT_NE(r.stderr_text.find("garbage.ply"), std::string::npos);
  r = testing::run_bluenoise("analyze " + mesh + " " + s + " --overlay nolabel");
  EXPECT_EQ(r.exit_code, 64);
  r = testing::run_bluenoise("analyze " + mesh + " " + s +
                             " --overlay x=" + quoted(dir_ / "none.json"));
  EXPECT_EQ(r.exit_code, 66);
  const auto file = dir_ / "file";
  std::ofstream(file) << "x";
  r = testing::run_bluenoise("analyze " + mesh + " " + s + " --plots " + quoted(file / "sub"));
  EXPECT_EQ(r.exit_code, 73);
  r = testing::run_bluenoise("analyze " + mesh + " " + s + " --json " + quoted(file / "a.json"));
  EXPECT_EQ(r.exit_code, 73);
  r = testing::run_bluenoise("analyze " + mesh + " " + s + " --mesh " + quoted(dir_ / "none.off"));
  EXPECT_EQ(r.exit_code, 66);
}

TEST_F(AnalyzeCli, DescribesARemesh) {
  using testing::quoted;
  // The input itself as the "remesh": same topology, zero distance, its picture drawn.
  const auto json_path = dir_ / "a.json";
  const auto r = testing::run_bluenoise("analyze " + quoted(mesh_) + " " + quoted(samples_[0]) +
                                        " --mesh " + quoted(mesh_) + " --json " +
                                        quoted(json_path) + " --plots " + quoted(dir_ / "p"));
  ASSERT_EQ(r.exit_code, 0) << r.stderr_text;
  const auto j = nlohmann::json::parse(testing::read_file(json_path));
  ASSERT_TRUE(j["remesh"].is_object());
  EXPECT_EQ(j["remesh"]["output"]["genus"], 0);
  EXPECT_EQ(j["remesh"]["output"]["triangles"], 6 * 6 * 6 * 2);
  EXPECT_EQ(j["remesh"]["input"]["euler_characteristic"], 2);
  EXPECT_EQ(j["remesh"]["meets_guarantees"], true);
  EXPECT_LT(j["remesh"]["hausdorff_percent"].get<double>(), 1e-6);
  std::string why;
  EXPECT_TRUE(well_formed_xml(testing::read_file(dir_ / "p" / "remesh.svg"), why)) << why;
}

}  // namespace
}  // namespace bluenoise
