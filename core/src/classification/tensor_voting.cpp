// SPDX-License-Identifier: MIT
// The vote mesh and its normal voting tensors (vote_tensors(), build_vote_mesh()).
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>
#include <unordered_set>

#include "../detail/grid_key.h"
#include "bluenoise/errors.h"
#include "bluenoise/subdivision.h"
#include "classification_internal.h"

namespace bluenoise {
namespace {

using detail::ClusterScratch;
using detail::FaceData;
using detail::Neighbourhood;
using detail::normalised_eigenvalues;

/// Answers "is there a bend vertex within sigma of p?" conservatively (it may say yes when the
/// nearest bend is up to 2 sqrt(3) sigma away, never no when one is within sigma): a hash set of
/// the grid cells (size sigma) next to a cell holding a bend vertex.
class NearBend {
 public:
  NearBend(const std::vector<Vec3>& positions, const std::vector<std::uint8_t>& is_bend,
           double sigma)
      : inverse_cell_(1.0 / sigma) {
    std::vector<std::uint64_t> occupied;
    for (std::size_t v = 0; v < positions.size(); ++v)
      if (is_bend[v]) occupied.push_back(detail::pack_cell(cell(positions[v])));
    std::sort(occupied.begin(), occupied.end());
    occupied.erase(std::unique(occupied.begin(), occupied.end()), occupied.end());
    for (std::uint64_t k : occupied) {
      const Cell c = detail::unpack_cell(k);
      for (std::int64_t dx = -1; dx <= 1; ++dx)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dz = -1; dz <= 1; ++dz)
            cells_.insert(detail::pack_cell({c[0] + dx, c[1] + dy, c[2] + dz}));
    }
  }
  bool operator()(const Vec3& p) const { return cells_.count(detail::pack_cell(cell(p))) != 0; }

 private:
  using Cell = detail::GridCell;
  [[nodiscard]] Cell cell(const Vec3& p) const {
    return detail::clamped_cell(p.x() * inverse_cell_, p.y() * inverse_cell_,
                                p.z() * inverse_cell_);
  }
  double inverse_cell_;
  std::unordered_set<std::uint64_t> cells_;
};

/// Sum of w n n^T over faces, the six distinct entries only (each the same product w (n_i n_j)
/// as in the full matrix, so the result is that of summing the full matrices).
struct SymmetricSum {
  double xx = 0, yy = 0, zz = 0, xy = 0, xz = 0, yz = 0;
  void add(double w, const Vec3& n) {
    xx += w * (n.x() * n.x());
    yy += w * (n.y() * n.y());
    zz += w * (n.z() * n.z());
    xy += w * (n.x() * n.y());
    xz += w * (n.x() * n.z());
    yz += w * (n.y() * n.z());
  }
  [[nodiscard]] Eigen::Matrix3d matrix() const {
    Eigen::Matrix3d m;
    m << xx, xy, xz, xy, yy, yz, xz, yz, zz;
    return m;
  }
  /// matrix() scaled to trace 1 (unchanged when the trace is 0).
  [[nodiscard]] Eigen::Matrix3d normalised() const {
    Eigen::Matrix3d m = matrix();
    if (const double trace = m.trace(); trace > 0.0) m /= trace;
    return m;
  }
};

/// Where the vote mesh is much finer than the voting scale (a dense input), integrating the
/// large disk at every vertex costs O((sigma / edge)^2) per vertex, so the classification grew
/// with the square of the input's density. Among the vertices to be integrated in full, those in
/// one cell (side sigma / 4, bounding-box aligned) of at least kMinToSubsample of them share one
/// representative, the one nearest the cell's centre; the others sum only the small disk and
/// take the representative's large tensor and cluster values. rep[v] is v's representative (v
/// itself where it is integrated).
constexpr std::size_t kMinToSubsample = 4;

struct Representatives {
  std::vector<Index> rep;
  std::unordered_map<std::uint64_t, Index> of_cell;  ///< subsampled cells only
  double cell_size = 0.0;
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  [[nodiscard]] detail::GridCell cell_of(const Vec3& p) const {
    const Vec3 q = p - origin;
    return detail::clamped_cell(q.x() / cell_size, q.y() / cell_size, q.z() / cell_size);
  }
};

Representatives choose_representatives(const std::vector<Vec3>& positions,
                                       const std::vector<std::uint8_t>& full, double cell_size) {
  Representatives r;
  r.rep.resize(full.size());
  std::iota(r.rep.begin(), r.rep.end(), Index{0});
  r.cell_size = cell_size;
  r.origin = bounding_box(positions).min;
  std::vector<std::pair<std::uint64_t, Index>> keyed;
  for (std::size_t v = 0; v < full.size(); ++v)
    if (full[v])
      keyed.emplace_back(detail::pack_cell(r.cell_of(positions[v])), static_cast<Index>(v));
  std::sort(keyed.begin(), keyed.end());
  for (std::size_t first = 0; first < keyed.size();) {
    std::size_t last = first;
    while (last < keyed.size() && keyed[last].first == keyed[first].first) ++last;
    if (last - first >= kMinToSubsample) {
      const detail::GridCell c = detail::unpack_cell(keyed[first].first);
      const Vec3 centre = r.origin + cell_size * Vec3(static_cast<double>(c[0]) + 0.5,
                                                      static_cast<double>(c[1]) + 0.5,
                                                      static_cast<double>(c[2]) + 0.5);
      Index best = keyed[first].second;
      for (std::size_t i = first; i < last; ++i) {
        const Index v = keyed[i].second;
        if ((positions[v] - centre).squaredNorm() < (positions[best] - centre).squaredNorm())
          best = v;
      }
      r.of_cell.emplace(keyed[first].first, best);
      for (std::size_t i = first; i < last; ++i) r.rep[keyed[i].second] = best;
    }
    first = last;
  }
  return r;
}

FaceData filtered_faces(const TriangleMesh& mesh, const VertexAdjacency& adjacency, double sigma,
                        const ClassificationOptions& options) {
  FaceData faces = detail::face_data(mesh);
  if (options.classifier == Classifier::ScaleAware)
    detail::denoise_normals(mesh, adjacency, faces, options.denoise_iterations,
                            options.denoise_angle_deg, sigma, options.cancel);
  return faces;
}

double longest_edge(const TriangleMesh& mesh) {
  double longest = 0.0;
  for (const Triangle& tri : mesh.triangles)
    for (int i = 0; i < 3; ++i)
      longest =
          std::max(longest, (mesh.positions[tri[(i + 1) % 3]] - mesh.positions[tri[i]]).norm());
  return longest;
}

/// vote_tensors(), its steps as methods: construction sets up the face data and the searches,
/// run() integrates and then fills in the vertices whose values are given (interpolated or
/// taken from a representative).
class TensorVoter {
 public:
  TensorVoter(const TriangleMesh& mesh, const VertexAdjacency& adjacency, std::size_t count,
              double sigma, const ClassificationOptions& options,
              std::span<const std::array<Index, 3>> interpolated)
      : mesh_(mesh),
        adjacency_(adjacency),
        count_(count),
        sigma_(sigma),
        sigma_s_(options.small_fraction * sigma),
        two_scales_(options.classifier == Classifier::ScaleAware),
        options_(options),
        interpolated_(interpolated),
        faces_(filtered_faces(mesh, adjacency, sigma, options)),
        // A neighbourhood without a bend vertex is planar: its tensor is exactly n n^T.
        // Only vertices within sigma of a bend need the sum.
        near_bend_(mesh.positions, detail::bend_vertices(adjacency, faces_), sigma),
        neighbourhood_(mesh, adjacency, faces_, sigma),
        small_only_(small_only_vertices()),
        // Vertices whose large scale is interpolated (or taken from a representative) gather
        // only the small disk: the faces within sigma_s, reached through vertices within
        // sigma_s plus the longest edge (a face's vertices lie within an edge of its centroid).
        // The longest edge is at most vote_edge_length() on a mesh refined to it, and far
        // shorter on a dense input, where the search then stays near the small disk.
        small_disk_(mesh, adjacency, faces_,
                    sigma_s_ + std::min(vote_edge_length(options, sigma), longest_edge(mesh)),
                    sigma_s_) {
    t_.large.resize(count);
    if (two_scales_) {
      t_.small.resize(count);
      t_.spread.assign(count, 1.0f);
      t_.corner_spread.assign(count, 1.0f);
    }
  }

  VoteTensors run() {
    const Representatives reps = representatives();
    integrate_all(reps);
    if (interpolated_.empty() && reps.of_cell.empty()) {
      if (!two_scales_) t_.small = t_.large;
      return std::move(t_);
    }
    // Vertices integrated in full after all: where the values they were given cannot decide a
    // test.
    std::vector<Index> given, undecided;
    take_representatives_values(reps, given, undecided);
    interpolate(given, undecided);
    keep_cluster_values_where_tested(given);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, undecided.size(), 64),
                      [&](const auto& range) {
                        options_.cancel.check();
                        for (std::size_t i = range.begin(); i != range.end(); ++i)
                          integrate(undecided[i], cluster_scratch_.local());
                      });
    return std::move(t_);
  }

 private:
  [[nodiscard]] std::vector<std::uint8_t> small_only_vertices() const {
    std::vector<std::uint8_t> small_only(interpolated_.empty() ? 0 : count_, 0);
    for (const auto& step : interpolated_) {
      if (step[0] >= count_ || step[1] >= count_ || step[2] >= count_ || !two_scales_)
        throw Error(ErrorCode::Internal, "vote_tensors: interpolation outside the vertices voted");
      small_only[step[0]] = 1;
    }
    return small_only;
  }
  [[nodiscard]] bool is_small_only(Index v) const { return !small_only_.empty() && small_only_[v]; }

  // Where the tensors show a crease (large scale) or a corner (small scale), the cluster tests
  // run; elsewhere the cluster values stay 1.
  [[nodiscard]] bool runs_crease_test(const Eigen::Matrix3d& large) const {
    const auto ev = normalised_eigenvalues(large);
    return ev[1] - ev[2] >= options_.sharp_threshold * options_.concentration;
  }
  [[nodiscard]] bool runs_corner_test(const Eigen::Matrix3d& small) const {
    return normalised_eigenvalues(small)[2] >= options_.corner_threshold_small;
  }

  /// Both scales summed over the sigma disk, and the cluster tests.
  void integrate(Index v, ClusterScratch& scratch) {
    const Vec3& p = mesh_.positions[v];
    // gather() lists v's own faces first; they always count at the small scale.
    const std::size_t own = adjacency_.triangles(v).size();
    const std::vector<Index>& around = neighbourhood_.gather(v).faces;
    scratch.weights.resize(around.size());
    SymmetricSum large_sum, small_sum;
    for (std::size_t i = 0; i < around.size(); ++i) {
      const Index f = around[i];
      const double d = (p - faces_.centroids[f]).norm();
      const Vec3& n = faces_.normals[f];
      scratch.weights[i] = faces_.areas[f] * std::exp(-d / (sigma_ / 3.0));
      large_sum.add(scratch.weights[i], n);
      if (two_scales_ && (d <= sigma_s_ || i < own))
        small_sum.add(faces_.areas[f] * std::exp(-d / (sigma_s_ / 3.0)), n);
    }
    const Eigen::Matrix3d large = large_sum.normalised();
    t_.large[v] = SymmetricTensor::of(large);
    if (!two_scales_) return;
    const Eigen::Matrix3d small = small_sum.normalised();
    t_.small[v] = SymmetricTensor::of(small);
    t_.spread[v] =
        runs_crease_test(large)
            ? static_cast<float>(detail::crease_spread_at(faces_, around, large, scratch))
            : 1.0f;
    t_.corner_spread[v] =
        runs_corner_test(small)
            ? static_cast<float>(detail::corner_spread_at(faces_, around, scratch))
            : 1.0f;
  }

  /// Only the small disk, for the vertices whose large scale is given.
  void integrate_small(Index v) {
    const Vec3& p = mesh_.positions[v];
    SymmetricSum small_sum;
    for (Index f : small_disk_.gather(v).faces)
      small_sum.add(
          faces_.areas[f] * std::exp(-(p - faces_.centroids[f]).norm() / (sigma_s_ / 3.0)),
          faces_.normals[f]);
    t_.small[v] = SymmetricTensor::of(small_sum.normalised());
  }

  /// Dense parts of the vote mesh: one representative per cell integrates the large disk.
  [[nodiscard]] Representatives representatives() const {
    std::vector<std::uint8_t> full(two_scales_ ? count_ : 0, 0);
    for (std::size_t v = 0; v < full.size(); ++v)
      full[v] = !is_small_only(static_cast<Index>(v)) && near_bend_(mesh_.positions[v]);
    return choose_representatives(mesh_.positions, full, 0.25 * sigma_);
  }

  void integrate_all(const Representatives& reps) {
    auto transferred = [&](Index v) { return !reps.rep.empty() && reps.rep[v] != v; };
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count_, 256), [&](const auto& range) {
      options_.cancel.check();  // thrown out of parallel_for to the caller
      for (std::size_t vi = range.begin(); vi != range.end(); ++vi) {
        const auto v = static_cast<Index>(vi);
        if (!near_bend_(mesh_.positions[v])) {
          const auto around = adjacency_.triangles(v);
          Eigen::Matrix3d large = Eigen::Matrix3d::Zero();
          if (!around.empty())
            large = faces_.normals[around[0]] * faces_.normals[around[0]].transpose();
          t_.large[v] = SymmetricTensor::of(large);
          if (two_scales_) t_.small[v] = t_.large[v];
        } else if (is_small_only(v) || transferred(v)) {
          integrate_small(v);
        } else {
          integrate(v, cluster_scratch_.local());
        }
      }
    });
  }

  [[nodiscard]] bool straddle(Index a, Index b) const {
    auto straddles = [](float x, float y, double threshold) {
      return std::min(x, y) <= threshold && std::max(x, y) > threshold;
    };
    return straddles(t_.spread[a], t_.spread[b], options_.max_cluster_spread) ||
           straddles(t_.corner_spread[a], t_.corner_spread[b], options_.max_corner_spread);
  }

  /// The subsampled cells' vertices take their representative's large scale (into `given`). A
  /// cell whose representative and a neighbouring cell's straddle a threshold, and a vertex
  /// whose own small tensor shows a corner (the large scale then decides persistence at the
  /// corner itself), are integrated in full (into `undecided`).
  void take_representatives_values(const Representatives& reps, std::vector<Index>& given,
                                   std::vector<Index>& undecided) {
    std::unordered_set<Index> straddling;  // representatives, one per subsampled cell
    for (const auto& [key, r] : reps.of_cell) {
      const detail::GridCell c = detail::unpack_cell(key);
      for (std::int64_t dx = -1; dx <= 1; ++dx)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dz = -1; dz <= 1; ++dz) {
            const auto other =
                reps.of_cell.find(detail::pack_cell({c[0] + dx, c[1] + dy, c[2] + dz}));
            if (other != reps.of_cell.end() && straddle(r, other->second)) straddling.insert(r);
          }
    }
    if (reps.rep.empty()) return;
    for (std::size_t vi = 0; vi < count_; ++vi) {
      const auto v = static_cast<Index>(vi);
      const Index r = reps.rep[v];
      if (r == v) continue;
      t_.large[v] = t_.large[r];
      t_.spread[v] = t_.spread[r];
      t_.corner_spread[v] = t_.corner_spread[r];
      given.push_back(v);
      if (straddling.count(r) != 0 || runs_corner_test(t_.small[v].matrix()))
        undecided.push_back(v);
    }
  }

  /// The large scale of the small-only vertices, along the edges they split (in split order, so
  /// each parent is final before its children). Where the parents' cluster values fall on both
  /// sides of a test's threshold the mean cannot decide it (beside a corner the spread rises
  /// steeply, and the mean of the two sides lands above the threshold where the vertex's own
  /// value is below it): such vertices are integrated in full.
  void interpolate(std::vector<Index>& given, std::vector<Index>& undecided) {
    for (const auto& [child, a, b] : interpolated_) {
      if (!near_bend_(mesh_.positions[child])) continue;  // planar: exact already
      t_.large[child] = SymmetricTensor::mean(t_.large[a], t_.large[b]);
      t_.spread[child] = 0.5f * (t_.spread[a] + t_.spread[b]);
      t_.corner_spread[child] = 0.5f * (t_.corner_spread[a] + t_.corner_spread[b]);
      if (straddle(a, b)) undecided.push_back(child);
    }
    for (const auto& step : interpolated_) given.push_back(step[0]);
  }

  /// The cluster values count only where the vertex's own tensors would have run the test (as
  /// for the integrated vertices): 1 elsewhere. Each vertex writes only its own entries.
  void keep_cluster_values_where_tested(const std::vector<Index>& given) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, given.size(), 1024),
                      [&](const auto& range) {
                        for (std::size_t i = range.begin(); i != range.end(); ++i) {
                          const Index v = given[i];
                          if (t_.spread[v] < 1.0f && !runs_crease_test(t_.large[v].matrix()))
                            t_.spread[v] = 1.0f;
                          if (t_.corner_spread[v] < 1.0f && !runs_corner_test(t_.small[v].matrix()))
                            t_.corner_spread[v] = 1.0f;
                        }
                      });
  }

  const TriangleMesh& mesh_;
  const VertexAdjacency& adjacency_;
  std::size_t count_;
  double sigma_, sigma_s_;
  bool two_scales_;
  const ClassificationOptions& options_;
  std::span<const std::array<Index, 3>> interpolated_;
  FaceData faces_;
  NearBend near_bend_;
  Neighbourhood neighbourhood_;
  std::vector<std::uint8_t> small_only_;
  Neighbourhood small_disk_;
  tbb::enumerable_thread_specific<ClusterScratch> cluster_scratch_;
  VoteTensors t_;
};

}  // namespace

double vote_edge_length(const ClassificationOptions& options, double sigma) {
  return options.classifier == Classifier::Paper ? sigma : 0.5 * sigma;
}

VoteTensors vote_tensors(const TriangleMesh& vote_mesh, const VertexAdjacency& adjacency,
                         std::size_t count, double sigma, const ClassificationOptions& options,
                         std::span<const std::array<Index, 3>> interpolated) {
  return TensorVoter(vote_mesh, adjacency, count, sigma, options, interpolated).run();
}

VoteMesh build_vote_mesh(const TriangleMesh& mesh, double sigma,
                         const ClassificationOptions& options, std::size_t max_vertices,
                         bool renumber) {
  const double h = vote_edge_length(options, sigma);
  auto refine = [&](const TriangleMesh& source, double edge, bool from_bisection) {
    return subdivide_midpoint(source, {.mode = SubdivisionMode::Auto,
                                       .max_edge_length = edge,
                                       .max_vertices = max_vertices,
                                       .cancel = options.cancel,
                                       .source_from_bisection = from_bisection});
  };
  VoteMesh vote;
  if (options.classifier != Classifier::ScaleAware) {
    vote.refined = refine(mesh, h, false);
    if (renumber) static_cast<void>(reorder_along_z_curve(vote.refined.mesh, h));
    return vote;
  }
  const SubdividedMesh coarse = refine(mesh, 2.0 * h, false);
  vote.refined = refine(coarse.mesh, h, coarse.from_bisection);
  SubdividedMesh& fine = vote.refined;
  std::vector<Index> rank(fine.mesh.positions.size());
  std::iota(rank.begin(), rank.end(), Index{0});
  if (renumber) {
    const std::vector<Index> order = reorder_along_z_curve(fine.mesh, h);
    for (std::size_t i = 0; i < order.size(); ++i) rank[order[i]] = static_cast<Index>(i);
  }
  vote.interpolated.reserve(fine.parents.size());
  for (std::size_t i = 0; i < fine.parents.size(); ++i) {
    const auto [a, b] = fine.parents[i];
    vote.interpolated.push_back({rank[fine.input_vertices + i], rank[a], rank[b]});
  }
  std::vector<std::array<Index, 2>>().swap(fine.parents);
  return vote;
}

}  // namespace bluenoise
