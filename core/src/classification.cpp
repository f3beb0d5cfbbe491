// SPDX-License-Identifier: MIT
#include "bluenoise/classification.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <unordered_set>

#include "bluenoise/errors.h"
#include "bluenoise/subdivision.h"

namespace bluenoise {
namespace {

struct FaceData {
  std::vector<Vec3> normals;
  std::vector<Vec3> centroids;
  std::vector<double> areas;
};

FaceData face_data(const TriangleMesh& mesh) {
  FaceData d;
  const std::size_t nf = mesh.triangles.size();
  d.normals.resize(nf);
  d.centroids.resize(nf);
  d.areas.resize(nf);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 4096), [&](const auto& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const auto& [a, b, c] = mesh.triangles[f];
      const Vec3 cross =
          (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]);
      const double norm = cross.norm();
      d.areas[f] = 0.5 * norm;
      d.normals[f] = norm > 0.0 ? Vec3(cross / norm) : Vec3::Zero();
      d.centroids[f] = (mesh.positions[a] + mesh.positions[b] + mesh.positions[c]) / 3.0;
    }
  });
  return d;
}

/// Eigenvalues of a symmetric positive semi-definite tensor, normalised to sum 1, descending.
std::array<double, 3> normalised_eigenvalues(const Eigen::Matrix3d& tensor) {
  const double trace = tensor.trace();
  if (!(trace > 0.0)) return {1.0, 0.0, 0.0};
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(tensor / trace, Eigen::EigenvaluesOnly);
  const Vec3 ev = solver.eigenvalues().cwiseMax(0.0);  // ascending
  const double sum = ev.sum();
  return {ev[2] / sum, ev[1] / sum, ev[0] / sum};
}

/// A bend vertex has two incident face normals more than ~1e-6 rad apart (up to sign: tensor
/// voting cannot see a fold).
std::vector<std::uint8_t> bend_vertices(const VertexAdjacency& adjacency, const FaceData& faces) {
  std::vector<std::uint8_t> is_bend(adjacency.vertex_count(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, is_bend.size(), 4096), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      const auto around = adjacency.triangles(static_cast<Index>(v));
      if (around.empty()) continue;
      const Vec3& first = faces.normals[around[0]];
      is_bend[v] = std::any_of(around.begin(), around.end(), [&](Index f) {
        return faces.normals[f].cross(first).squaredNorm() > 1e-12;
      });
    }
  });
  return is_bend;
}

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
      if (is_bend[v]) occupied.push_back(key(cell(positions[v])));
    std::sort(occupied.begin(), occupied.end());
    occupied.erase(std::unique(occupied.begin(), occupied.end()), occupied.end());
    for (std::uint64_t k : occupied) {
      const Cell c = unpack(k);
      for (std::int64_t dx = -1; dx <= 1; ++dx)
        for (std::int64_t dy = -1; dy <= 1; ++dy)
          for (std::int64_t dz = -1; dz <= 1; ++dz)
            cells_.insert(key({c[0] + dx, c[1] + dy, c[2] + dz}));
    }
  }
  bool operator()(const Vec3& p) const { return cells_.count(key(cell(p))) != 0; }

 private:
  using Cell = std::array<std::int64_t, 3>;
  static constexpr std::int64_t kBias = 1 << 20;  // cells in [-2^20, 2^20) per axis
  [[nodiscard]] Cell cell(const Vec3& p) const {
    auto c = [&](double x) {
      return std::clamp(static_cast<std::int64_t>(std::floor(x * inverse_cell_)), -kBias + 1,
                        kBias - 2);
    };
    return {c(p.x()), c(p.y()), c(p.z())};
  }
  static std::uint64_t key(const Cell& c) {
    auto part = [](std::int64_t x) { return static_cast<std::uint64_t>(x + kBias); };
    return part(c[0]) | part(c[1]) << 21 | part(c[2]) << 42;
  }
  static Cell unpack(std::uint64_t k) {
    auto part = [&](int shift) {
      return static_cast<std::int64_t>((k >> shift) & 0x1FFFFF) - kBias;
    };
    return {part(0), part(21), part(42)};
  }
  double inverse_cell_;
  std::unordered_set<std::uint64_t> cells_;
};

/// Per-thread scratch for neighbourhood searches: visit stamps instead of clearing arrays.
struct Scratch {
  std::vector<std::uint32_t> vertex_stamp, face_stamp;
  std::uint32_t stamp = 0;
  std::vector<Index> queue, faces;
};

/// Gathers the vertices within Euclidean distance sigma of v that are connected to v through
/// such vertices, and the faces around them whose centroid is within sigma (plus v's own faces).
class Neighbourhood {
 public:
  Neighbourhood(const TriangleMesh& mesh, const VertexAdjacency& adjacency, const FaceData& faces,
                double sigma)
      : mesh_(mesh), adjacency_(adjacency), faces_(faces), sigma_(sigma), scratch_([&] {
          Scratch s;
          s.vertex_stamp.assign(mesh.positions.size(), 0);
          s.face_stamp.assign(mesh.triangles.size(), 0);
          return s;
        }) {}

  /// Returns the vertices reached (in queue) and the faces (in faces).
  const Scratch& gather(Index v) {
    Scratch& s = scratch_.local();
    if (++s.stamp == 0) {  // wrapped: reset
      std::fill(s.vertex_stamp.begin(), s.vertex_stamp.end(), 0);
      std::fill(s.face_stamp.begin(), s.face_stamp.end(), 0);
      s.stamp = 1;
    }
    const Vec3& p = mesh_.positions[v];
    const double sigma2 = sigma_ * sigma_;
    s.queue.assign(1, v);
    s.faces.clear();
    s.vertex_stamp[v] = s.stamp;
    for (std::size_t head = 0; head < s.queue.size(); ++head) {
      const Index u = s.queue[head];
      for (Index f : adjacency_.triangles(u)) {
        if (s.face_stamp[f] == s.stamp) continue;
        if (u == v || (faces_.centroids[f] - p).squaredNorm() <= sigma2) {
          s.face_stamp[f] = s.stamp;
          s.faces.push_back(f);
        }
      }
      for (Index w : adjacency_.neighbors(u)) {
        if (s.vertex_stamp[w] == s.stamp) continue;
        if ((mesh_.positions[w] - p).squaredNorm() > sigma2) continue;
        s.vertex_stamp[w] = s.stamp;
        s.queue.push_back(w);
      }
    }
    return s;
  }

 private:
  const TriangleMesh& mesh_;
  const VertexAdjacency& adjacency_;
  const FaceData& faces_;
  double sigma_;
  tbb::enumerable_thread_specific<Scratch> scratch_;
};

}  // namespace

double resolve_sigma(const ClassificationOptions& options, double bbox_diagonal) {
  const double sigma = options.sigma > 0.0 ? options.sigma : options.sigma_fraction * bbox_diagonal;
  if (!(sigma > 0.0) || !std::isfinite(sigma))
    throw Error(ErrorCode::Usage, "classification: sigma must be a positive length");
  return sigma;
}

std::vector<Eigen::Matrix3d> vote_tensors(const TriangleMesh& vote_mesh,
                                          const VertexAdjacency& adjacency, std::size_t count,
                                          double sigma, const CancelFlag& cancel) {
  const FaceData faces = face_data(vote_mesh);
  // A neighbourhood without a bend vertex is planar: its tensor is exactly n n^T.
  // Only vertices within sigma of a bend need the sum.
  const NearBend near_bend(vote_mesh.positions, bend_vertices(adjacency, faces), sigma);
  Neighbourhood neighbourhood(vote_mesh, adjacency, faces, sigma);
  std::vector<Eigen::Matrix3d> tensors(count, Eigen::Matrix3d::Zero());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 256), [&](const auto& range) {
    cancel.check();  // thrown out of parallel_for to the caller
    for (std::size_t vi = range.begin(); vi != range.end(); ++vi) {
      const auto v = static_cast<Index>(vi);
      const Vec3& p = vote_mesh.positions[v];
      Eigen::Matrix3d& tensor = tensors[v];
      if (!near_bend(p)) {
        const auto around = adjacency.triangles(v);
        if (!around.empty())
          tensor = faces.normals[around[0]] * faces.normals[around[0]].transpose();
        continue;
      }
      for (Index f : neighbourhood.gather(v).faces) {
        const double w =
            faces.areas[f] * std::exp(-(p - faces.centroids[f]).norm() / (sigma / 3.0));
        tensor += w * faces.normals[f] * faces.normals[f].transpose();
      }
      const double trace = tensor.trace();
      if (trace > 0.0) tensor /= trace;
    }
  });
  return tensors;
}

void interpolate_tensors(std::vector<Eigen::Matrix3d>& tensors,
                         const std::vector<std::array<Index, 2>>& parents) {
  for (const auto& [a, b] : parents) tensors.push_back(0.5 * (tensors[a] + tensors[b]));
}

Classification classify_vertices(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                                 const std::vector<Eigen::Matrix3d>& tensors, double sigma,
                                 const ClassificationOptions& options) {
  const std::size_t n = mesh.positions.size();
  if (tensors.size() != n)
    throw Error(ErrorCode::Internal, "classify_vertices: one tensor per vertex expected");
  Classification result;
  result.sigma = sigma;
  result.eigenvalues.resize(n);
  result.classes.assign(n, VertexClass::Smooth);
  const FaceData faces = face_data(mesh);
  const std::vector<std::uint8_t> is_bend = bend_vertices(adjacency, faces);
  std::vector<std::uint8_t> corner_candidate(n, 0);
  const double ring_sharp = options.ring_fraction * options.sharp_threshold;
  const double ring_corner = options.ring_fraction * options.corner_threshold;

  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
    options.cancel.check();
    for (std::size_t v = range.begin(); v != range.end(); ++v) {
      const auto ev = normalised_eigenvalues(tensors[v]);
      result.eigenvalues[v] = ev;
      if (!is_bend[v] || ev[1] < ring_sharp) continue;
      // One-ring tensor: a feature vertex must lie on a bend of M_sub itself, which keeps the
      // feature classes one vertex thin, on the input's creases.
      Eigen::Matrix3d ring = Eigen::Matrix3d::Zero();
      for (Index f : adjacency.triangles(static_cast<Index>(v)))
        ring += faces.areas[f] * faces.normals[f] * faces.normals[f].transpose();
      const auto ring_ev = normalised_eigenvalues(ring);
      if (ev[1] >= options.sharp_threshold && ring_ev[1] >= ring_sharp)
        result.classes[v] = VertexClass::Sharp;
      if (ev[2] >= options.corner_threshold && ring_ev[2] >= ring_corner) corner_candidate[v] = 1;
    }
  });

  // Non-maximum suppression: a corner is the strongest candidate within sigma; the others keep
  // the class given above (sharp: they sit on the creases that meet at the corner).
  std::vector<Index> candidates;
  for (std::size_t v = 0; v < n; ++v)
    if (corner_candidate[v]) candidates.push_back(static_cast<Index>(v));
  Neighbourhood neighbourhood(mesh, adjacency, faces, sigma);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, candidates.size(), 16), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Index v = candidates[i];
      const double strength = result.eigenvalues[v][2];
      const Scratch& s = neighbourhood.gather(v);
      const bool is_max = std::none_of(s.queue.begin(), s.queue.end(), [&](Index u) {
        if (u == v || !corner_candidate[u]) return false;
        const double other = result.eigenvalues[u][2];
        return other > strength || (other == strength && u < v);
      });
      if (is_max) result.classes[v] = VertexClass::Corner;
    }
  });

  for (VertexClass c : result.classes) ++result.counts[static_cast<std::size_t>(c)];
  return result;
}

Classification classify_vertices(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                                 const ClassificationOptions& options) {
  const double sigma = resolve_sigma(options, bounding_box(mesh.positions).diagonal());
  const SubdividedMesh vote =
      subdivide_midpoint(mesh, {.mode = SubdivisionMode::Auto,
                                .max_edge_length = kVoteEdgeFraction * sigma,
                                .cancel = options.cancel});
  const VertexAdjacency vote_adjacency(vote.mesh);
  Classification c = classify_vertices(
      mesh, adjacency,
      vote_tensors(vote.mesh, vote_adjacency, mesh.positions.size(), sigma, options.cancel), sigma,
      options);
  c.vote_vertices = vote.mesh.positions.size();
  return c;
}

Classification uniform_classification(std::size_t vertex_count) {
  Classification result;
  result.classes.assign(vertex_count, VertexClass::Smooth);
  result.eigenvalues.assign(vertex_count, {1.0, 0.0, 0.0});
  result.counts = {0, 0, vertex_count};
  return result;
}

}  // namespace bluenoise
