// SPDX-License-Identifier: MIT
#include "bluenoise/radius.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <unordered_map>

#include "bluenoise/errors.h"
#include "detail/grid_key.h"

namespace bluenoise {

double minimum_radius(double area, std::size_t n, double alpha) {
  return alpha * std::sqrt(area / (std::numbers::pi * static_cast<double>(n)));
}

std::vector<double> vertex_radii(const Classification& classification, double r_min,
                                 const std::array<double, 3>& c) {
  std::vector<double> radii(classification.classes.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, radii.size(), 8192), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      const double cv = c[static_cast<std::size_t>(classification.classes[v])];
      const auto& ev = classification.eigenvalues[v];
      radii[v] = r_min * (std::exp(cv * ev[1]) + std::exp(cv * ev[2]));
    }
  });
  return radii;
}

namespace {

/// Sample positions hashed into cubes of side `cell`: every sample within `cell` of a point is
/// in the 27 cubes around the point's.
class SampleGrid {
 public:
  explicit SampleGrid(double cell) : inverse_(1.0 / cell) {}
  void insert(const Vec3& p, Index v) { cells_[key(p, 0, 0, 0)].push_back(v); }
  /// True when pred(s) holds for a sample s in the 27 cubes around p.
  template <class Pred>
  bool any_near(const Vec3& p, Pred&& pred) const {
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = cells_.find(key(p, dx, dy, dz));
          if (it != cells_.end() && std::any_of(it->second.begin(), it->second.end(), pred))
            return true;
        }
    return false;
  }

 private:
  [[nodiscard]] std::uint64_t key(const Vec3& p, int dx, int dy, int dz) const {
    auto c = [&](double x, int d) {
      const auto i = static_cast<std::int64_t>(std::floor(x * inverse_)) + d;
      return std::clamp<std::int64_t>(i, -detail::kCellBias, detail::kCellBias - 1);
    };
    return detail::pack_cell({c(p.x(), dx), c(p.y(), dy), c(p.z(), dz)});
  }
  double inverse_;
  std::unordered_map<std::uint64_t, std::vector<Index>> cells_;
};

/// Smooth vertices probed for the area the crease samples take (every k-th in index order,
/// which after the Z-order renumbering is spread evenly over the surface).
constexpr std::size_t kExclusionProbes = 40000;

}  // namespace

CountModel count_model(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                       const Classification& classification, const std::vector<double>& radii,
                       const std::vector<Index>& order) {
  const auto& classes = classification.classes;
  if (radii.size() != classes.size() || order.size() != classes.size())
    throw Error(ErrorCode::Internal, "count_model: one radius per vertex expected");
  const auto& p = mesh.positions;
  auto vertex_area = [&](Index v) {
    double a = 0.0;
    for (Index f : adjacency.triangles(v)) a += triangle_area(mesh, f) / 3.0;
    return a;
  };
  CountModel model;
  // The feature phase, simulated: corners, then sharp vertices in the pass's order, each kept
  // unless a kept one lies within max of their radii (chord). Its count at alpha = 1 is the
  // crease term (the count of a crease scales as 1 / alpha).
  SampleGrid grid(*std::max_element(radii.begin(), radii.end()));
  auto near_feature_sample = [&](Index v) {
    return grid.any_near(p[v], [&](Index s) {
      return (p[s] - p[v]).squaredNorm() < std::pow(std::max(radii[s], radii[v]), 2);
    });
  };
  double crease_samples = 0.0;
  for (Index v : order) {
    if (classes[v] == VertexClass::Smooth) break;  // the order: corners, sharp, smooth
    if (classes[v] == VertexClass::Corner) {
      model.corners += 1.0;
    } else if (near_feature_sample(v)) {
      continue;
    } else {
      crease_samples += 1.0;
    }
    grid.insert(p[v], v);
  }
  // Smooth vertices: their area at kAreaPacking / R^2, less the strip the crease samples take
  // (smooth vertices within max(R) of one: a width that scales as alpha, so that part of the
  // area term moves to the 1 / alpha term).
  // In parallel over fixed blocks of vertices, summed block by block in order: the same
  // doubles for any thread count. A block's first probe index comes from the smooth vertices
  // before it (every stride-th smooth vertex in index order is probed).
  constexpr std::size_t kBlock = 1 << 15;
  const std::size_t blocks = (classes.size() + kBlock - 1) / kBlock;
  std::vector<std::size_t> smooth_before(blocks + 1, 0);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
    const std::size_t end = std::min(classes.size(), (b + 1) * kBlock);
    for (std::size_t v = b * kBlock; v < end; ++v)
      smooth_before[b + 1] += classes[v] == VertexClass::Smooth;
  });
  for (std::size_t b = 0; b < blocks; ++b) smooth_before[b + 1] += smooth_before[b];
  const std::size_t stride = std::max<std::size_t>(1, smooth_before[blocks] / kExclusionProbes);
  std::vector<double> area_part(blocks, 0.0), taken_part(blocks, 0.0);
  tbb::parallel_for(std::size_t{0}, blocks, [&](std::size_t b) {
    std::size_t seen = smooth_before[b];
    const std::size_t end = std::min(classes.size(), (b + 1) * kBlock);
    for (std::size_t v = b * kBlock; v < end; ++v) {
      if (classes[v] != VertexClass::Smooth) continue;
      const auto vi = static_cast<Index>(v);
      const double term = kAreaPacking * vertex_area(vi) / (radii[v] * radii[v]);
      area_part[b] += term;
      if (seen++ % stride == 0 && near_feature_sample(vi))
        taken_part[b] += term * static_cast<double>(stride);
    }
  });
  double taken_by_creases = 0.0;
  for (std::size_t b = 0; b < blocks; ++b) {
    model.area_term += area_part[b];
    taken_by_creases += taken_part[b];
  }
  model.length_term = crease_samples - taken_by_creases;
  return model;
}

double alpha_for_count(const CountModel& model, double target) {
  const double rest = target - model.corners;
  const double a = model.area_term, b = model.length_term;
  if (!(rest > 0.0)) return alpha_for_count({a, b, 0.0}, 1.0);
  if (!(a > 0.0)) return b > 0.0 ? b / rest : 1.0;
  // a x^2 + b x - rest = 0 with x = 1 / alpha
  const double x = (-b + std::sqrt(b * b + 4.0 * a * rest)) / (2.0 * a);
  return 1.0 / x;
}

}  // namespace bluenoise
