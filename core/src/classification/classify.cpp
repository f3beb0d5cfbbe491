// SPDX-License-Identifier: MIT
// The classes from the tensors: candidates, crease thinning and corner suppression
// (classify_vertices()), and the classifier's options.
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <span>

#include "bluenoise/errors.h"
#include "classification_internal.h"

namespace bluenoise {

ClassificationOptions paper_classification() {
  ClassificationOptions o;
  o.classifier = Classifier::Paper;
  return o;
}

double resolve_sigma(const ClassificationOptions& options, double bbox_diagonal) {
  double sigma = options.sigma;
  if (!(sigma > 0.0))
    sigma = options.classifier == Classifier::ScaleAware && options.r_min > 0.0
                ? options.sigma_per_r_min * options.r_min
                : options.sigma_fraction * bbox_diagonal;
  if (!(sigma > 0.0) || !std::isfinite(sigma))
    throw Error(ErrorCode::Usage, "classification: sigma must be a positive length");
  return sigma;
}

namespace {

using detail::FaceData;
using detail::field_at;
using detail::Neighbourhood;
using detail::normalised_eigenvalues;
using detail::Scratch;

/// Values known only at the vertices where `where` is set, in vertex order: the saliencies the
/// candidates are compared by, without a double per M_sub vertex at the classification's memory
/// peak. value(v) is computed in parallel, once per such vertex.
class SparseValues {
 public:
  template <class Value>
  SparseValues(const std::vector<std::uint8_t>& where, Value value) {
    for (std::size_t v = 0; v < where.size(); ++v)
      if (where[v]) vertices_.push_back(static_cast<Index>(v));
    values_.resize(vertices_.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, vertices_.size(), 256),
                      [&](const auto& r) {
                        for (std::size_t i = r.begin(); i != r.end(); ++i)
                          values_[i] = value(vertices_[i]);
                      });
  }
  /// v must be one of the vertices.
  [[nodiscard]] double operator[](Index v) const {
    return values_[static_cast<std::size_t>(
        std::lower_bound(vertices_.begin(), vertices_.end(), v) - vertices_.begin())];
  }
  [[nodiscard]] const std::vector<Index>& vertices() const { return vertices_; }

 private:
  std::vector<Index> vertices_;
  std::vector<double> values_;
};

/// Non-maximum suppression: a corner is the strongest candidate (by `strength`) within `sigma`;
/// the others keep the class given before (sharp: they sit on the creases meeting there).
void keep_strongest_corners(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                            const FaceData& faces, double sigma,
                            const std::vector<std::uint8_t>& candidate,
                            const SparseValues& strength, Classification& result) {
  const std::vector<Index>& candidates = strength.vertices();
  Neighbourhood neighbourhood(mesh, adjacency, faces, sigma);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, candidates.size(), 16), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Index v = candidates[i];
      const Scratch& s = neighbourhood.gather(v);
      const bool is_max = std::none_of(s.queue.begin(), s.queue.end(), [&](Index u) {
        if (u == v || !candidate[u]) return false;
        return strength[u] > strength[v] || (strength[u] == strength[v] && u < v);
      });
      if (is_max) result.classes[v] = VertexClass::Corner;
    }
  });
}

/// Within sigma of a corner the creases meeting there show three or more normal groups, so
/// cluster_spread() fails on them: salient vertices there (`unseparated`) are crease candidates
/// too. Sequential over the (few) corner candidates; the marks do not depend on the order.
void mark_creases_at_corners(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                             const FaceData& faces, double sigma,
                             const std::vector<std::uint8_t>& corner_candidate,
                             const std::vector<std::uint8_t>& unseparated,
                             std::vector<std::uint8_t>& sharp_candidate) {
  Neighbourhood neighbourhood(mesh, adjacency, faces, sigma);
  for (std::size_t v = 0; v < corner_candidate.size(); ++v) {
    if (!corner_candidate[v]) continue;
    for (Index u : neighbourhood.gather(static_cast<Index>(v)).queue)
      if (unseparated[u]) sharp_candidate[u] = 1;
  }
}

/// The M_sub one-ring tensor's eigenvalues (raw face normals).
std::array<double, 3> ring_eigenvalues(const VertexAdjacency& adjacency, const FaceData& faces,
                                       Index v) {
  Eigen::Matrix3d ring = Eigen::Matrix3d::Zero();
  for (Index f : adjacency.triangles(v))
    ring += faces.areas[f] * faces.normals[f] * faces.normals[f].transpose();
  return normalised_eigenvalues(ring);
}

/// The unit eigenvector of the smallest eigenvalue: the crease direction.
Vec3 crease_direction(const Eigen::Matrix3d& tensor) {
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver;
  solver.computeDirect(tensor);
  return solver.eigenvectors().col(0).normalized();
}

/// The per-vertex candidates of classify_vertices().
struct Candidates {
  std::vector<std::uint8_t> corner, sharp, unseparated;
};

void check_field(const TensorField& field, std::size_t n) {
  const VoteTensors& tensors = field.vote;
  const std::size_t stored = field.sources.empty() ? n : tensors.large.size();
  if ((!field.sources.empty() && field.sources.size() != n) || tensors.large.size() != stored ||
      tensors.small.size() != stored ||
      (!tensors.spread.empty() && tensors.spread.size() != stored) ||
      tensors.corner_spread.size() != tensors.spread.size())
    throw Error(ErrorCode::Internal, "classify_vertices: one tensor per vertex expected");
}

/// The large tensors' eigenvalues into result.eigenvalues, and the candidates. Paper: the
/// thresholds on the one tensor, sharp classes set here. ScaleAware: crease and corner
/// candidates from both scales and the cluster values; only bend vertices become candidates.
Candidates find_candidates(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                           const TensorField& field, const FaceData& faces,
                           const ClassificationOptions& options, Classification& result) {
  const std::size_t n = mesh.positions.size();
  const VoteTensors& tensors = field.vote;
  const std::span<const std::array<Index, 2>> sources = field.sources;
  const bool scale_aware = options.classifier == Classifier::ScaleAware;
  const std::vector<std::uint8_t> is_bend = detail::bend_vertices(mesh, adjacency);
  Candidates c{std::vector<std::uint8_t>(n, 0), std::vector<std::uint8_t>(n, 0),
               std::vector<std::uint8_t>(n, 0)};
  const double ring_sharp = options.ring_fraction * options.sharp_threshold;
  const double ring_corner = options.ring_fraction * options.corner_threshold;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 1024), [&](const auto& range) {
    options.cancel.check();
    for (std::size_t v = range.begin(); v != range.end(); ++v) {
      const auto ev = normalised_eigenvalues(field_at(tensors.large, sources, v).matrix());
      result.eigenvalues[v] = {static_cast<float>(ev[0]), static_cast<float>(ev[1]),
                               static_cast<float>(ev[2])};
      if (!scale_aware) {  // the paper's thresholds on the one tensor
        if (!is_bend[v] || ev[1] < ring_sharp) continue;
        const auto ring_ev = ring_eigenvalues(adjacency, faces, static_cast<Index>(v));
        if (ev[1] >= options.sharp_threshold && ring_ev[1] >= ring_sharp)
          result.classes[v] = VertexClass::Sharp;
        if (ev[2] >= options.corner_threshold && ring_ev[2] >= ring_corner) c.corner[v] = 1;
        continue;
      }
      if (!is_bend[v]) continue;
      const auto small = normalised_eigenvalues(field_at(tensors.small, sources, v).matrix());
      const double crease_small = small[1] - small[2];
      const double crease_large = ev[1] - ev[2];
      const bool separated = tensors.spread.empty() ||
                             field_at(tensors.spread, sources, v) <= options.max_cluster_spread;
      const bool salient = crease_small >= options.sharp_threshold &&
                           crease_small >= options.concentration * crease_large;
      // A corner persists across the scales: concentrated (not curvature, which grows with
      // the scale) and still there at sigma (not noise, which the larger disk averages out).
      const bool corner =
          small[2] >= options.corner_threshold_small && small[2] >= options.concentration * ev[2] &&
          ev[2] >= options.persistence * small[2] &&
          (tensors.corner_spread.empty() ||
           field_at(tensors.corner_spread, sources, v) <= options.max_corner_spread);
      c.sharp[v] = salient && separated;
      c.unseparated[v] = salient && !separated;
      c.corner[v] = corner;
    }
  });
  return c;
}

/// Thinning across the crease (non-maximum suppression among the candidates): a sharp vertex
/// has the largest small-scale crease saliency among the candidate M_sub neighbours lying
/// across the crease direction (more than 60 degrees off it). Only candidates compete, so a
/// maximum inside a flat facet of a fillet (not a bend of M_sub) does not suppress the bend
/// vertices beside it.
void thin_creases(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                  const TensorField& field, const std::vector<std::uint8_t>& sharp_candidate,
                  Classification& result) {
  const std::span<const std::array<Index, 2>> sources = field.sources;
  const SparseValues crease_saliency(sharp_candidate, [&](Index v) {
    const auto small = normalised_eigenvalues(field_at(field.vote.small, sources, v).matrix());
    return small[1] - small[2];
  });
  const std::vector<Index>& candidates = crease_saliency.vertices();
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, candidates.size(), 256), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      const Index v = candidates[i];
      const Vec3 along = crease_direction(field_at(field.vote.small, sources, v).matrix());
      const Vec3& p = mesh.positions[v];
      const bool keep =
          std::none_of(adjacency.neighbors(v).begin(), adjacency.neighbors(v).end(), [&](Index u) {
            const Vec3 d = mesh.positions[u] - p;
            return sharp_candidate[u] && std::abs(d.dot(along)) < 0.5 * d.norm() &&
                   crease_saliency[u] > crease_saliency[v];
          });
      if (keep) result.classes[v] = VertexClass::Sharp;
    }
  });
}

}  // namespace

Classification classify_vertices(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                                 TensorField field, double sigma,
                                 const ClassificationOptions& options) {
  const std::size_t n = mesh.positions.size();
  check_field(field, n);
  const bool scale_aware = options.classifier == Classifier::ScaleAware;
  Classification result;
  result.sigma = sigma;
  result.sigma_small = scale_aware ? options.small_fraction * sigma : 0.0;
  result.eigenvalues.resize(n);
  result.classes.assign(n, VertexClass::Smooth);
  // Face normals and areas only for the paper's one-ring tensors; the neighbourhood searches
  // below gather vertices only (no centroids).
  const FaceData faces = scale_aware ? FaceData{} : detail::face_data(mesh, false);
  Candidates candidates = find_candidates(mesh, adjacency, field, faces, options, result);
  // The large tensors are in result.eigenvalues now; the thinning reads only the small ones.
  VoteTensors& tensors = field.vote;
  std::vector<SymmetricTensor>().swap(tensors.large);
  std::vector<float>().swap(tensors.spread);
  std::vector<float>().swap(tensors.corner_spread);
  if (scale_aware) {
    mark_creases_at_corners(mesh, adjacency, faces, sigma, candidates.corner,
                            candidates.unseparated, candidates.sharp);
    thin_creases(mesh, adjacency, field, candidates.sharp, result);
  }
  const double separation = scale_aware ? options.corner_separation * sigma : sigma;
  const SparseValues corner_strength(candidates.corner, [&](Index v) {
    return scale_aware
               ? normalised_eigenvalues(field_at(tensors.small, field.sources, v).matrix())[2]
               : result.eigenvalues[v][2];
  });
  keep_strongest_corners(mesh, adjacency, faces, separation, candidates.corner, corner_strength,
                         result);
  for (VertexClass c : result.classes) ++result.counts[static_cast<std::size_t>(c)];
  return result;
}

Classification classify_vertices(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                                 const ClassificationOptions& options) {
  const double sigma = resolve_sigma(options, bounding_box(mesh.positions).diagonal());
  // Not renumbered: mesh's vertices stay the vote mesh's first, and only they need tensors
  // (they are all integrated: the interpolated vertices come after them).
  const VoteMesh vote =
      build_vote_mesh(mesh, sigma, options, SubdivisionOptions{}.max_vertices, false);
  const VertexAdjacency vote_adjacency(vote.refined.mesh);
  Classification c = classify_vertices(
      mesh, adjacency,
      {vote_tensors(vote.refined.mesh, vote_adjacency, mesh.positions.size(), sigma, options), {}},
      sigma, options);
  c.vote_vertices = vote.refined.mesh.positions.size();
  return c;
}

Classification uniform_classification(std::size_t vertex_count) {
  Classification result;
  result.classes.assign(vertex_count, VertexClass::Smooth);
  result.eigenvalues.assign(vertex_count, {1.0f, 0.0f, 0.0f});
  result.counts = {0, 0, vertex_count};
  return result;
}

}  // namespace bluenoise
