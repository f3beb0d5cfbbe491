// SPDX-License-Identifier: MIT
// The approximate count through the whole pipeline (radius.h: the radius field normalised to an
// expected count of N, a pass more than 3% off redone): within 5% of N on shapes the packing
// constant was not measured on (bench/run_count_calibration.sh uses the sphere and the cube),
// for several N and seeds, with and without classification.
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "bluenoise/pipeline.h"
#include "bluenoise/shapes.h"

namespace bluenoise {
namespace {

TEST(Count, ApproximateCountWithinFivePercentOnShapesTheCalibrationDidNotSee) {
  for (const std::string shape : {"torus", "plate5", "bracket", "cylinder", "coarse-torus"}) {
    const TriangleMesh mesh = make_shape(shape);
    for (std::size_t n : {1000u, 3000u})
      for (std::uint64_t seed : {1u, 2u})
        for (FeatureMode features : {FeatureMode::Classify, FeatureMode::Uniform}) {
          PipelineOptions options;
          options.sampling.target_samples = n;
          options.sampling.seed = seed;
          options.features = features;
          const PipelineResult r = sample_mesh(mesh, options);
          const double error = static_cast<double>(r.samples.size()) / static_cast<double>(n) - 1.0;
          EXPECT_LE(std::abs(error), 0.05)
              << shape << " N " << n << " seed " << seed << " " << to_string(features) << ": "
              << r.samples.size() << " samples";
        }
  }
}

TEST(Count, AnExplicitAlphaSamplesOnceAtThatAlpha) {
  // The normalisation is for the default alpha only: an explicit one is the paper's experiment.
  PipelineOptions options;
  options.sampling.target_samples = 1000;
  options.sampling.alpha = kPaperAlpha;
  const PipelineResult r = sample_mesh(make_shape("torus"), options);
  EXPECT_EQ(r.report.passes, 1u);
  EXPECT_DOUBLE_EQ(r.report.options.sampling.alpha, kPaperAlpha);
}

}  // namespace
}  // namespace bluenoise
