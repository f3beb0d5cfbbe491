// SPDX-License-Identifier: MIT
// The cluster tests that tell a crease (two normal groups) and a corner (three or four) from a
// continuous spread of normals (curvature): cluster_spread() and corner_spread().
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "classification_internal.h"

namespace bluenoise {

double cluster_spread(std::vector<std::pair<double, double>>& phi_weight, double off_plane) {
  std::sort(phi_weight.begin(), phi_weight.end());
  double w_all = 0.0, m_all = 0.0, q_all = 0.0;
  for (const auto& [phi, w] : phi_weight) {
    w_all += w;
    m_all += w * phi;
    q_all += w * phi * phi;
  }
  if (!(w_all > 0.0)) return 1.0;
  // Prefix sums over the sorted angles: the cut after element i splits into [0, i] and (i, end).
  double best_sse = std::numeric_limits<double>::infinity(), separation = 0.0;
  double w1 = 0.0, m1 = 0.0, q1 = 0.0;
  for (std::size_t i = 0; i + 1 < phi_weight.size(); ++i) {
    const auto& [phi, w] = phi_weight[i];
    w1 += w;
    m1 += w * phi;
    q1 += w * phi * phi;
    const double w2 = w_all - w1;
    if (!(w1 > 0.0) || !(w2 > 0.0) || phi_weight[i + 1].first == phi) continue;
    const double m2 = m_all - m1, q2 = q_all - q1;
    const double sse = (q1 - m1 * m1 / w1) + (q2 - m2 * m2 / w2);
    if (sse < best_sse) {
      best_sse = sse;
      separation = m2 / w2 - m1 / w1;
    }
  }
  if (!(separation > 0.0)) return 1.0;
  return std::sqrt((std::max(best_sse, 0.0) + off_plane) / w_all) / separation;
}

namespace {

/// K-means of the points xy (weights in normals[i].second; Lloyd, farthest-point seeds:
/// deterministic): the pooled standard deviation over the distance of the closest two means.
/// Tight groups give ~0; a continuous spread of any k gives ~0.3 or more.
template <std::size_t K>
double group_spread(const std::vector<Eigen::Vector2d>& xy,
                    const std::vector<std::pair<Vec3, double>>& normals, double w_all) {
  std::array<Eigen::Vector2d, K> centre;
  centre.fill(xy[0]);
  for (std::size_t k = 1; k < K; ++k) {
    double far = -1.0;
    for (const auto& q : xy) {
      double d = std::numeric_limits<double>::infinity();
      for (std::size_t j = 0; j < k; ++j) d = std::min(d, (q - centre[j]).squaredNorm());
      if (d > far) {
        far = d;
        centre[k] = q;
      }
    }
  }
  double sse = 0.0;
  for (int it = 0; it < 10; ++it) {
    std::array<Eigen::Vector2d, K> sum;
    sum.fill(Eigen::Vector2d::Zero());
    std::array<double, K> weight{};
    sse = 0.0;
    for (std::size_t i = 0; i < xy.size(); ++i) {
      std::size_t best = 0;
      for (std::size_t k = 1; k < K; ++k)
        if ((xy[i] - centre[k]).squaredNorm() < (xy[i] - centre[best]).squaredNorm()) best = k;
      const double w = normals[i].second;
      sum[best] += w * xy[i];
      weight[best] += w;
      sse += w * (xy[i] - centre[best]).squaredNorm();
    }
    for (std::size_t k = 0; k < K; ++k)
      if (weight[k] > 0.0) centre[k] = sum[k] / weight[k];
  }
  double closest = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < K; ++i)
    for (std::size_t j = i + 1; j < K; ++j)
      closest = std::min(closest, (centre[i] - centre[j]).norm());
  return closest > 1e-9 ? std::sqrt(sse / w_all) / closest : 1.0;
}

}  // namespace

double corner_spread(const std::vector<std::pair<Vec3, double>>& normals) {
  // Three faces 120 degrees apart or a cone give 1; a crease 0 (plus noise).
  constexpr double kAroundRatio = 0.3;
  Vec3 mean = Vec3::Zero();
  double w_all = 0.0;
  for (const auto& [n, w] : normals) {
    mean += w * n;
    w_all += w;
  }
  if (!(w_all > 0.0) || mean.norm() < 1e-3 * w_all) return 1.0;
  mean.normalize();
  // Azimuthal equidistant coordinates around the mean normal.
  const Vec3 b1 = mean.unitOrthogonal(), b2 = mean.cross(b1);
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(normals.size());
  double a_sum = 0.0, a2_sum = 0.0;
  for (const auto& [n, w] : normals) {
    const double a = std::acos(std::clamp(n.dot(mean), -1.0, 1.0));
    const Eigen::Vector2d t(n.dot(b1), n.dot(b2));
    const double tn = t.norm();
    xy.push_back(tn > 0.0 ? Eigen::Vector2d(t * (a / tn)) : Eigen::Vector2d::Zero());
    a_sum += w * a;
    a2_sum += w * a * a;
  }
  const double a_mean = a_sum / w_all;
  if (!(a_mean > 1e-9)) return 1.0;
  // The equal-inclination test needs normals all around the mean (a crease's two groups are
  // equally inclined too): the 2D second moment must be near isotropic.
  Eigen::Matrix2d moment = Eigen::Matrix2d::Zero();
  for (std::size_t i = 0; i < xy.size(); ++i)
    moment += normals[i].second * xy[i] * xy[i].transpose();
  const Eigen::Vector2d axes = Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(moment).eigenvalues();
  const double radial = axes[0] >= kAroundRatio * axes[1]
                            ? std::sqrt(std::max(a2_sum / w_all - a_mean * a_mean, 0.0)) / a_mean
                            : 1.0;
  // Three or four faces meet at a corner (four at a chamfered or a saddle-like corner).
  return std::min(
      {radial, group_spread<3>(xy, normals, w_all), group_spread<4>(xy, normals, w_all)});
}

namespace detail {

double crease_spread_at(const FaceData& faces, const std::vector<Index>& around,
                        const Eigen::Matrix3d& large, ClusterScratch& s) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(large);
  const Vec3 e1 = solver.eigenvectors().col(2), e2 = solver.eigenvectors().col(1);
  const Vec3 e3 = solver.eigenvectors().col(0);
  s.phi_weight.clear();
  double off_plane = 0.0;
  for (std::size_t i = 0; i < around.size(); ++i) {
    const Vec3& n = faces.normals[around[i]];
    const double sign = n.dot(e1) < 0.0 ? -1.0 : 1.0;
    const double psi = std::asin(std::clamp(n.dot(e3), -1.0, 1.0));
    off_plane += s.weights[i] * psi * psi;
    s.phi_weight.emplace_back(std::atan2(sign * n.dot(e2), sign * n.dot(e1)), s.weights[i]);
  }
  return cluster_spread(s.phi_weight, off_plane);
}

double corner_spread_at(const FaceData& faces, const std::vector<Index>& around,
                        ClusterScratch& s) {
  s.normal_weight.clear();
  for (std::size_t i = 0; i < around.size(); ++i)
    s.normal_weight.emplace_back(faces.normals[around[i]], s.weights[i]);
  return corner_spread(s.normal_weight);
}

}  // namespace detail
}  // namespace bluenoise
