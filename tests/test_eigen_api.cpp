// SPDX-License-Identifier: MIT
// The libigl-style entry point (core/include/bluenoise/eigen_api.h) on a cube given as V/F:
// every sample where the cube's geometry says it must be, the remesh a closed genus-0 surface
// by its own V - E + F, and bad matrices refused with Usage / InvalidInput.
#include <gtest/gtest.h>

#include <map>
#include <set>
#include <utility>

#include "bluenoise/eigen_api.h"
#include "bluenoise/errors.h"
#include "unit_cube.h"

namespace bluenoise {
namespace {

void cube_vf(Eigen::MatrixXd& V, Eigen::MatrixXi& F) {
  V.resize(8, 3);
  F.resize(12, 3);
  for (int i = 0; i < 8; ++i)
    for (int k = 0; k < 3; ++k) V(i, k) = testing::kCubeVertices[i][k];
  for (int t = 0; t < 12; ++t)
    for (int k = 0; k < 3; ++k) F(t, k) = testing::kCubeFaces[t][k];
}

PipelineOptions options_for(std::size_t n, bool triangulate) {
  PipelineOptions o;
  o.sampling.target_samples = n;
  o.sampling.seed = 3;
  o.triangulate = triangulate;
  return o;
}

TEST(EigenApi, CubeSamplesLieWhereTheGeometrySays) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  cube_vf(V, F);
  const EigenSamples s = sample_eigen(V, F, options_for(400, true));
  const Eigen::Index n = s.P.rows();
  ASSERT_GT(n, 200);
  ASSERT_LT(n, 600);
  ASSERT_EQ(s.P.cols(), 3);
  ASSERT_EQ(s.N.rows(), n);
  ASSERT_EQ(s.C.size(), n);
  ASSERT_EQ(s.R.size(), n);
  std::set<std::array<long, 3>> corners;
  for (Eigen::Index i = 0; i < n; ++i)
    testing::expect_cube_sample({s.P(i, 0), s.P(i, 1), s.P(i, 2)},
                                {s.N(i, 0), s.N(i, 1), s.N(i, 2)}, s.C(i), s.R(i), corners);
  EXPECT_EQ(corners.size(), 8u) << "every corner of the cube is a sample";
  EXPECT_EQ((s.C.array() == 0).count(), 8);
  EXPECT_GT((s.C.array() == 1).count(), 12) << "samples along the 12 edges";

  // The remesh: vertex i is sample i; closed and genus 0 by V - E + F = 2, counted here.
  ASSERT_EQ(s.V_remesh.rows(), n);
  ASSERT_EQ(s.F_remesh.cols(), 3);
  EXPECT_EQ(s.V_remesh, s.P);
  std::map<std::pair<int, int>, int> edges;
  for (Eigen::Index t = 0; t < s.F_remesh.rows(); ++t)
    for (int k = 0; k < 3; ++k) {
      const int a = s.F_remesh(t, k), b = s.F_remesh(t, (k + 1) % 3);
      ASSERT_TRUE(a >= 0 && a < n && b >= 0 && b < n);
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  for (const auto& [edge, faces] : edges) EXPECT_EQ(faces, 2) << edge.first << "-" << edge.second;
  EXPECT_EQ(n - static_cast<Eigen::Index>(edges.size()) + s.F_remesh.rows(), 2);
}

TEST(EigenApi, OutputArgumentFormGivesTheSameSamplesAndNoRemeshIsEmpty) {
  Eigen::MatrixXd V, P, N;
  Eigen::MatrixXi F;
  Eigen::VectorXi C;
  Eigen::VectorXd R;
  cube_vf(V, F);
  sample_eigen(V, F, options_for(300, false), P, N, C, R);
  const EigenSamples s = sample_eigen(V, F, options_for(300, false));
  EXPECT_EQ(P, s.P);
  EXPECT_EQ(N, s.N);
  EXPECT_EQ(C, s.C);
  EXPECT_EQ(R, s.R);
  EXPECT_EQ(s.V_remesh.rows(), 0);
  EXPECT_EQ(s.F_remesh.rows(), 0);
  EXPECT_EQ(s.report.samples, static_cast<std::size_t>(P.rows()));
}

TEST(EigenApi, BadMatricesAreRefusedWithTheirCodes) {
  Eigen::MatrixXd V;
  Eigen::MatrixXi F;
  cube_vf(V, F);
  const auto code_of = [](const Eigen::MatrixXd& v, const Eigen::MatrixXi& f) {
    try {
      (void)sample_eigen(v, f, options_for(100, false));
    } catch (const Error& e) {
      return e.code();
    }
    return ErrorCode::Internal;  // not thrown: the test fails on the expectation
  };
  EXPECT_EQ(code_of(V.leftCols(2), F), ErrorCode::Usage);
  EXPECT_EQ(code_of(V, F.leftCols(2)), ErrorCode::Usage);
  Eigen::MatrixXi out_of_range = F;
  out_of_range(5, 1) = 8;
  EXPECT_EQ(code_of(V, out_of_range), ErrorCode::InvalidInput);
  out_of_range(5, 1) = -1;
  EXPECT_EQ(code_of(V, out_of_range), ErrorCode::InvalidInput);
  Eigen::MatrixXd nan = V;
  nan(3, 2) = std::nan("");
  EXPECT_EQ(code_of(nan, F), ErrorCode::InvalidInput);
}

}  // namespace
}  // namespace bluenoise
