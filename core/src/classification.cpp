// SPDX-License-Identifier: MIT
#include "bluenoise/classification.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <numeric>
#include <span>
#include <unordered_map>
#include <unordered_set>

#include "bluenoise/errors.h"
#include "bluenoise/subdivision.h"
#include "detail/grid_key.h"

namespace bluenoise {
namespace {

struct FaceData {
  std::vector<Vec3> normals;
  std::vector<Vec3> centroids;
  std::vector<double> areas;
};

/// Without centroids (M_sub: its searches gather vertices only) a third less memory.
FaceData face_data(const TriangleMesh& mesh, bool with_centroids = true) {
  FaceData d;
  const std::size_t nf = mesh.triangles.size();
  d.normals.resize(nf);
  if (with_centroids) d.centroids.resize(nf);
  d.areas.resize(nf);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 4096), [&](const auto& r) {
    for (std::size_t f = r.begin(); f != r.end(); ++f) {
      const auto& [a, b, c] = mesh.triangles[f];
      const Vec3 cross =
          (mesh.positions[b] - mesh.positions[a]).cross(mesh.positions[c] - mesh.positions[a]);
      const double norm = cross.norm();
      d.areas[f] = 0.5 * norm;
      d.normals[f] = norm > 0.0 ? Vec3(cross / norm) : Vec3::Zero();
      if (with_centroids)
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

/// Bilateral normal filter: each face normal becomes the normalised sum of A_g exp(-(1 - n_f.n_g)
/// / (1 - cos angle)) n_g over the faces g sharing a vertex with f (f included), `iterations`
/// times. Faces across a crease much sharper than `angle` barely count, so creases stay sharp
/// while per-face noise averages out. Parallel; each face reads only the previous iteration.
/// The faces are renumbered in Z order (cells of size `cell`) and their neighbour lists built
/// once, so each iteration streams through memory; the sums run in the same order as over the
/// mesh's own numbering, so the result does not depend on it.
void denoise_normals(const TriangleMesh& mesh, const VertexAdjacency& adjacency, FaceData& faces,
                     int iterations, double angle_deg, double cell, const CancelFlag& cancel) {
  if (iterations <= 0) return;
  const double scale = 1.0 - std::cos(angle_deg * std::numbers::pi / 180.0);
  const std::size_t nf = faces.normals.size();
  const std::vector<Index> order = z_order(faces.centroids, cell);
  std::vector<Index> rank(nf);
  for (std::size_t i = 0; i < nf; ++i) rank[order[i]] = static_cast<Index>(i);
  // The faces sharing a vertex with face order[i], each once (first meeting, corner by corner),
  // in rank numbering: CSR. A per-thread stamp per face marks the ones already listed.
  struct Seen {
    std::vector<std::uint32_t> stamp;
    std::uint32_t current = 0;
  };
  tbb::enumerable_thread_specific<Seen> seen_local;
  auto for_each_neighbour = [&](Index f, Seen& seen, auto&& visit) {
    if (seen.stamp.empty()) seen.stamp.assign(nf, 0);
    if (++seen.current == 0) {  // wrapped: reset
      std::fill(seen.stamp.begin(), seen.stamp.end(), 0);
      seen.current = 1;
    }
    for (Index corner : mesh.triangles[f])
      for (Index g : adjacency.triangles(corner))
        if (seen.stamp[g] != seen.current) {
          seen.stamp[g] = seen.current;
          visit(rank[g]);
        }
  };
  // One pass: face i's list starts where the sum of its corners' valences (each neighbour
  // counted at least once, so never fewer) would put it, and `size` says how long it is.
  std::vector<std::size_t> start(nf + 1, 0);
  for (std::size_t i = 0; i < nf; ++i) {
    std::size_t bound = 0;
    for (Index corner : mesh.triangles[order[i]]) bound += adjacency.triangles(corner).size();
    start[i + 1] = start[i] + bound;
  }
  std::vector<Index> ring(start[nf]);
  std::vector<std::uint32_t> size(nf, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 4096), [&](const auto& r) {
    Seen& seen = seen_local.local();
    for (std::size_t i = r.begin(); i != r.end(); ++i) {
      std::size_t k = start[i];
      for_each_neighbour(order[i], seen, [&](Index g) { ring[k++] = g; });
      size[i] = static_cast<std::uint32_t>(k - start[i]);
    }
  });
  seen_local.clear();
  std::vector<Vec3> normals(nf), next(nf);
  std::vector<double> areas(nf);
  for (std::size_t i = 0; i < nf; ++i) {
    normals[i] = faces.normals[order[i]];
    areas[i] = faces.areas[order[i]];
  }
  for (int it = 0; it < iterations; ++it) {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 2048), [&](const auto& r) {
      cancel.check();
      for (std::size_t i = r.begin(); i != r.end(); ++i) {
        const Vec3& n = normals[i];
        Vec3 sum = Vec3::Zero();
        for (std::size_t k = start[i]; k != start[i] + size[i]; ++k) {
          const Vec3& m = normals[ring[k]];
          sum += areas[ring[k]] * std::exp(-(1.0 - n.dot(m)) / scale) * m;
        }
        const double norm = sum.norm();
        next[i] = norm > 0.0 ? Vec3(sum / norm) : n;
      }
    });
    normals.swap(next);
  }
  for (std::size_t i = 0; i < nf; ++i) faces.normals[order[i]] = normals[i];
}

/// A bend vertex has two incident face normals (normal_of(f)) more than ~1e-6 rad apart (up to
/// sign: tensor voting cannot see a fold).
template <class NormalOf>
std::vector<std::uint8_t> bend_vertices_by(const VertexAdjacency& adjacency, NormalOf&& normal_of) {
  std::vector<std::uint8_t> is_bend(adjacency.vertex_count(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, is_bend.size(), 4096), [&](const auto& r) {
    for (std::size_t v = r.begin(); v != r.end(); ++v) {
      const auto around = adjacency.triangles(static_cast<Index>(v));
      if (around.empty()) continue;
      const Vec3 first = normal_of(around[0]);
      is_bend[v] = std::any_of(around.begin(), around.end(), [&](Index f) {
        return normal_of(f).cross(first).squaredNorm() > 1e-12;
      });
    }
  });
  return is_bend;
}

std::vector<std::uint8_t> bend_vertices(const VertexAdjacency& adjacency, const FaceData& faces) {
  return bend_vertices_by(adjacency, [&](Index f) -> const Vec3& { return faces.normals[f]; });
}

/// The same from the mesh's raw face normals, computed where needed instead of stored (M_sub:
/// 32 B per face, ~64 B per vertex at the classification's memory peak).
std::vector<std::uint8_t> bend_vertices(const TriangleMesh& mesh,
                                        const VertexAdjacency& adjacency) {
  return bend_vertices_by(adjacency, [&](Index f) { return triangle_normal(mesh, f); });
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

/// Per-thread scratch for neighbourhood searches: visit stamps instead of clearing arrays.
struct Scratch {
  std::vector<std::uint32_t> vertex_stamp, face_stamp;
  std::uint32_t stamp = 0;
  std::vector<Index> queue, faces;
};

/// Gathers the vertices within Euclidean distance sigma of v that are connected to v through
/// such vertices, and the faces around them whose centroid is within face_radius (default
/// sigma; plus v's own faces, listed first; no faces when `faces` has no centroids).
class Neighbourhood {
 public:
  Neighbourhood(const TriangleMesh& mesh, const VertexAdjacency& adjacency, const FaceData& faces,
                double sigma, double face_radius = 0.0)
      : mesh_(mesh),
        adjacency_(adjacency),
        faces_(faces),
        sigma_(sigma),
        face_radius_(face_radius > 0.0 ? face_radius : sigma),
        scratch_([&] {
          Scratch s;
          s.vertex_stamp.assign(mesh.positions.size(), 0);
          s.face_stamp.assign(faces.centroids.empty() ? 0 : mesh.triangles.size(), 0);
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
    const double sigma2 = sigma_ * sigma_, face2 = face_radius_ * face_radius_;
    s.queue.assign(1, v);
    s.faces.clear();
    s.vertex_stamp[v] = s.stamp;
    for (std::size_t head = 0; head < s.queue.size(); ++head) {
      const Index u = s.queue[head];
      if (!faces_.centroids.empty())
        for (Index f : adjacency_.triangles(u)) {
          if (s.face_stamp[f] == s.stamp) continue;
          if (u == v || (faces_.centroids[f] - p).squaredNorm() <= face2) {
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
  double sigma_, face_radius_;
  tbb::enumerable_thread_specific<Scratch> scratch_;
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

/// Per-thread scratch of the cluster tests: the large-scale weight of each face gathered
/// around a vertex (A_f exp(-3 d / sigma), as in its tensor) and the lists the tests fill.
struct ClusterScratch {
  std::vector<double> weights;
  std::vector<std::pair<double, double>> phi_weight;
  std::vector<std::pair<Vec3, double>> normal_weight;
};

/// cluster_spread() of the faces `around` (weights in s.weights) in the frame of the large
/// tensor: phi in the (e1, e2) plane, the angle to it as off-plane spread.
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

/// corner_spread() of the faces `around`, weighted as in crease_spread_at().
double corner_spread_at(const FaceData& faces, const std::vector<Index>& around,
                        ClusterScratch& s) {
  s.normal_weight.clear();
  for (std::size_t i = 0; i < around.size(); ++i)
    s.normal_weight.emplace_back(faces.normals[around[i]], s.weights[i]);
  return corner_spread(s.normal_weight);
}
}  // namespace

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

namespace {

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

}  // namespace

double vote_edge_length(const ClassificationOptions& options, double sigma) {
  return options.classifier == Classifier::Paper ? sigma : 0.5 * sigma;
}

VoteTensors vote_tensors(const TriangleMesh& vote_mesh, const VertexAdjacency& adjacency,
                         std::size_t count, double sigma, const ClassificationOptions& options,
                         std::span<const std::array<Index, 3>> interpolated) {
  const CancelFlag& cancel = options.cancel;
  const bool two_scales = options.classifier == Classifier::ScaleAware;
  const double sigma_s = options.small_fraction * sigma;
  FaceData faces = face_data(vote_mesh);
  if (two_scales)
    denoise_normals(vote_mesh, adjacency, faces, options.denoise_iterations,
                    options.denoise_angle_deg, sigma, cancel);
  // A neighbourhood without a bend vertex is planar: its tensor is exactly n n^T.
  // Only vertices within sigma of a bend need the sum.
  const NearBend near_bend(vote_mesh.positions, bend_vertices(adjacency, faces), sigma);
  Neighbourhood neighbourhood(vote_mesh, adjacency, faces, sigma);
  // Vertices whose large scale is interpolated (or taken from a representative, below) gather
  // only the small disk: the faces within sigma_s, reached through vertices within sigma_s plus
  // the longest edge (a face's vertices lie within an edge of its centroid). The longest edge is
  // at most vote_edge_length() on a mesh refined to it, and far shorter on a dense input, where
  // the search then stays near the small disk.
  std::vector<std::uint8_t> small_only(interpolated.empty() ? 0 : count, 0);
  for (const auto& step : interpolated) {
    if (step[0] >= count || step[1] >= count || step[2] >= count || !two_scales)
      throw Error(ErrorCode::Internal, "vote_tensors: interpolation outside the vertices voted");
    small_only[step[0]] = 1;
  }
  double longest = 0.0;
  for (const Triangle& tri : vote_mesh.triangles)
    for (int i = 0; i < 3; ++i)
      longest = std::max(
          longest, (vote_mesh.positions[tri[(i + 1) % 3]] - vote_mesh.positions[tri[i]]).norm());
  Neighbourhood small_disk(vote_mesh, adjacency, faces,
                           sigma_s + std::min(vote_edge_length(options, sigma), longest), sigma_s);
  VoteTensors t;
  t.large.resize(count);
  if (two_scales) {
    t.small.resize(count);
    t.spread.assign(count, 1.0f);
    t.corner_spread.assign(count, 1.0f);
  }
  // Where the tensors show a crease (large scale) or a corner (small scale), the cluster tests
  // run; elsewhere the cluster values stay 1.
  auto runs_crease_test = [&](const Eigen::Matrix3d& large) {
    const auto ev = normalised_eigenvalues(large);
    return ev[1] - ev[2] >= options.sharp_threshold * options.concentration;
  };
  auto runs_corner_test = [&](const Eigen::Matrix3d& small) {
    return normalised_eigenvalues(small)[2] >= options.corner_threshold_small;
  };
  // Both scales summed over the sigma disk, and the cluster tests.
  auto integrate = [&](Index v, ClusterScratch& scratch) {
    const Vec3& p = vote_mesh.positions[v];
    // gather() lists v's own faces first; they always count at the small scale.
    const std::size_t own = adjacency.triangles(v).size();
    const std::vector<Index>& around = neighbourhood.gather(v).faces;
    scratch.weights.resize(around.size());
    SymmetricSum large_sum, small_sum;
    for (std::size_t i = 0; i < around.size(); ++i) {
      const Index f = around[i];
      const double d = (p - faces.centroids[f]).norm();
      const Vec3& n = faces.normals[f];
      scratch.weights[i] = faces.areas[f] * std::exp(-d / (sigma / 3.0));
      large_sum.add(scratch.weights[i], n);
      if (two_scales && (d <= sigma_s || i < own))
        small_sum.add(faces.areas[f] * std::exp(-d / (sigma_s / 3.0)), n);
    }
    const Eigen::Matrix3d large = large_sum.normalised();
    t.large[v] = SymmetricTensor::of(large);
    if (!two_scales) return;
    const Eigen::Matrix3d small = small_sum.normalised();
    t.small[v] = SymmetricTensor::of(small);
    t.spread[v] = runs_crease_test(large)
                      ? static_cast<float>(crease_spread_at(faces, around, large, scratch))
                      : 1.0f;
    t.corner_spread[v] = runs_corner_test(small)
                             ? static_cast<float>(corner_spread_at(faces, around, scratch))
                             : 1.0f;
  };
  // Only the small disk, for the vertices whose large scale is interpolated.
  auto integrate_small = [&](Index v) {
    const Vec3& p = vote_mesh.positions[v];
    SymmetricSum small_sum;
    for (Index f : small_disk.gather(v).faces)
      small_sum.add(faces.areas[f] * std::exp(-(p - faces.centroids[f]).norm() / (sigma_s / 3.0)),
                    faces.normals[f]);
    t.small[v] = SymmetricTensor::of(small_sum.normalised());
  };
  // Dense parts of the vote mesh: one representative per cell integrates the large disk.
  std::vector<std::uint8_t> full(two_scales ? count : 0, 0);
  for (std::size_t v = 0; v < full.size(); ++v)
    full[v] = (small_only.empty() || !small_only[v]) && near_bend(vote_mesh.positions[v]);
  const Representatives reps = choose_representatives(vote_mesh.positions, full, 0.25 * sigma);
  std::vector<std::uint8_t>().swap(full);
  auto transferred = [&](Index v) { return !reps.rep.empty() && reps.rep[v] != v; };
  tbb::enumerable_thread_specific<ClusterScratch> cluster_scratch;
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, count, 256), [&](const auto& range) {
    cancel.check();  // thrown out of parallel_for to the caller
    for (std::size_t vi = range.begin(); vi != range.end(); ++vi) {
      const auto v = static_cast<Index>(vi);
      if (!near_bend(vote_mesh.positions[v])) {
        const auto around = adjacency.triangles(v);
        Eigen::Matrix3d large = Eigen::Matrix3d::Zero();
        if (!around.empty())
          large = faces.normals[around[0]] * faces.normals[around[0]].transpose();
        t.large[v] = SymmetricTensor::of(large);
        if (two_scales) t.small[v] = t.large[v];
      } else if ((!small_only.empty() && small_only[v]) || transferred(v)) {
        integrate_small(v);
      } else {
        integrate(v, cluster_scratch.local());
      }
    }
  });
  if (interpolated.empty() && reps.of_cell.empty()) {
    if (!two_scales) t.small = t.large;
    return t;
  }
  // Vertices integrated in full after all: where the values they were given cannot decide a test.
  std::vector<Index> undecided;
  auto straddles = [](float a, float b, double threshold) {
    return std::min(a, b) <= threshold && std::max(a, b) > threshold;
  };
  auto straddle = [&](Index a, Index b) {
    return straddles(t.spread[a], t.spread[b], options.max_cluster_spread) ||
           straddles(t.corner_spread[a], t.corner_spread[b], options.max_corner_spread);
  };
  // The subsampled cells' vertices take their representative's large scale. A cell whose
  // representative and a neighbouring cell's straddle a threshold, and a vertex whose own small
  // tensor shows a corner (the large scale then decides persistence at the corner itself), are
  // integrated in full.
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
  std::vector<Index> given;  // the vertices whose cluster values were given, not integrated
  for (std::size_t vi = 0; vi < count; ++vi) {
    const auto v = static_cast<Index>(vi);
    if (!transferred(v)) continue;
    const Index r = reps.rep[v];
    t.large[v] = t.large[r];
    t.spread[v] = t.spread[r];
    t.corner_spread[v] = t.corner_spread[r];
    given.push_back(v);
    if (straddling.count(r) != 0 || runs_corner_test(t.small[v].matrix())) undecided.push_back(v);
  }
  // The large scale of the small-only vertices, along the edges they split (in split order, so
  // each parent is final before its children). Where the parents' cluster values fall on both
  // sides of a test's threshold the mean cannot decide it (beside a corner the spread rises
  // steeply, and the mean of the two sides lands above the threshold where the vertex's own
  // value is below it): such vertices are integrated in full.
  for (const auto& [child, a, b] : interpolated) {
    if (!near_bend(vote_mesh.positions[child])) continue;  // planar: exact already
    t.large[child] = SymmetricTensor::mean(t.large[a], t.large[b]);
    t.spread[child] = 0.5f * (t.spread[a] + t.spread[b]);
    t.corner_spread[child] = 0.5f * (t.corner_spread[a] + t.corner_spread[b]);
    if (straddle(a, b)) undecided.push_back(child);
  }
  for (const auto& step : interpolated) given.push_back(step[0]);
  // The cluster values count only where the vertex's own tensors would have run the test (as
  // for the integrated vertices): 1 elsewhere. Each vertex writes only its own entries.
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, given.size(), 1024), [&](const auto& range) {
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      const Index v = given[i];
      if (t.spread[v] < 1.0f && !runs_crease_test(t.large[v].matrix())) t.spread[v] = 1.0f;
      if (t.corner_spread[v] < 1.0f && !runs_corner_test(t.small[v].matrix()))
        t.corner_spread[v] = 1.0f;
    }
  });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, undecided.size(), 64),
                    [&](const auto& range) {
                      cancel.check();
                      for (std::size_t i = range.begin(); i != range.end(); ++i)
                        integrate(undecided[i], cluster_scratch.local());
                    });
  return t;
}

SymmetricTensor SymmetricTensor::of(const Eigen::Matrix3d& m) {
  auto f = [](double x) { return static_cast<float>(x); };
  return {{f(m(0, 0)), f(m(1, 1)), f(m(2, 2)), f(m(0, 1)), f(m(0, 2)), f(m(1, 2))}};
}

Eigen::Matrix3d SymmetricTensor::matrix() const {
  const auto& e = entries;
  Eigen::Matrix3d m;
  m << e[0], e[3], e[4], e[3], e[1], e[5], e[4], e[5], e[2];
  return m;
}

SymmetricTensor SymmetricTensor::mean(const SymmetricTensor& a, const SymmetricTensor& b) {
  SymmetricTensor m;
  for (std::size_t i = 0; i < 6; ++i) m.entries[i] = 0.5f * (a.entries[i] + b.entries[i]);
  return m;
}

namespace {

float mean(float a, float b) { return 0.5f * (a + b); }
SymmetricTensor mean(const SymmetricTensor& a, const SymmetricTensor& b) {
  return SymmetricTensor::mean(a, b);
}

/// Vertex v's value of one TensorField field: stored, or the mean at its two sources.
template <class T>
T field_at(const std::vector<T>& field, std::span<const std::array<Index, 2>> sources,
           std::size_t v) {
  if (sources.empty()) return field[v];
  const auto [a, b] = sources[v];
  return a == b ? field[a] : mean(field[a], field[b]);
}

/// new[i] = field[order[i]], in parallel.
template <class T>
void permute_vector(std::vector<T>& field, const std::vector<Index>& order) {
  if (field.empty()) return;
  std::vector<T> moved(order.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, order.size(), 8192), [&](const auto& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) moved[i] = field[order[i]];
  });
  field = std::move(moved);
}

}  // namespace

TensorField extend_to_midpoints(VoteTensors vote, std::size_t vote_count,
                                const std::vector<std::array<Index, 2>>& parents) {
  TensorField field{std::move(vote), {}};
  VoteTensors& t = field.vote;
  const bool one_level = std::all_of(parents.begin(), parents.end(), [&](const auto& p) {
    return p[0] < vote_count && p[1] < vote_count;
  });
  if (one_level) {
    field.sources.reserve(vote_count + parents.size());
    for (std::size_t v = 0; v < vote_count; ++v)
      field.sources.push_back({static_cast<Index>(v), static_cast<Index>(v)});
    field.sources.insert(field.sources.end(), parents.begin(), parents.end());
    return field;
  }
  auto extend = [&](auto& values) {  // level by level: a parent may be a midpoint itself
    if (values.empty()) return;
    values.reserve(values.size() + parents.size());
    for (const auto& [a, b] : parents) values.push_back(mean(values[a], values[b]));
  };
  extend(t.large);
  extend(t.small);
  extend(t.spread);
  extend(t.corner_spread);
  return field;
}

void permute(TensorField& field, const std::vector<Index>& order) {
  if (!field.sources.empty()) {
    permute_vector(field.sources, order);
    return;
  }
  permute_vector(field.vote.large, order);
  permute_vector(field.vote.small, order);
  permute_vector(field.vote.spread, order);
  permute_vector(field.vote.corner_spread, order);
}

namespace {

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

}  // namespace

Classification classify_vertices(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                                 TensorField field, double sigma,
                                 const ClassificationOptions& options) {
  const std::size_t n = mesh.positions.size();
  VoteTensors& tensors = field.vote;
  const std::span<const std::array<Index, 2>> sources = field.sources;
  const std::size_t stored = sources.empty() ? n : tensors.large.size();
  if ((!sources.empty() && sources.size() != n) || tensors.large.size() != stored ||
      tensors.small.size() != stored ||
      (!tensors.spread.empty() && tensors.spread.size() != stored) ||
      tensors.corner_spread.size() != tensors.spread.size())
    throw Error(ErrorCode::Internal, "classify_vertices: one tensor per vertex expected");
  const bool scale_aware = options.classifier == Classifier::ScaleAware;
  Classification result;
  result.sigma = sigma;
  result.sigma_small = scale_aware ? options.small_fraction * sigma : 0.0;
  result.eigenvalues.resize(n);
  result.classes.assign(n, VertexClass::Smooth);
  // Face normals and areas only for the paper's one-ring tensors; the neighbourhood searches
  // below gather vertices only (no centroids).
  const FaceData faces = scale_aware ? FaceData{} : face_data(mesh, false);
  const std::vector<std::uint8_t> is_bend = bend_vertices(mesh, adjacency);
  std::vector<std::uint8_t> corner_candidate(n, 0), sharp_candidate(n, 0), unseparated(n, 0);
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
        if (ev[2] >= options.corner_threshold && ring_ev[2] >= ring_corner) corner_candidate[v] = 1;
        continue;
      }
      // Only bend vertices become candidates, and the saliencies are compared among candidates.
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
      sharp_candidate[v] = salient && separated;
      unseparated[v] = salient && !separated;
      corner_candidate[v] = corner;
    }
  });
  // The large tensors are in result.eigenvalues now; the thinning reads only the small ones.
  std::vector<SymmetricTensor>().swap(tensors.large);
  std::vector<float>().swap(tensors.spread);
  std::vector<float>().swap(tensors.corner_spread);
  auto small_eigenvalues = [&](Index v) {
    return normalised_eigenvalues(field_at(tensors.small, sources, v).matrix());
  };
  if (scale_aware) {
    mark_creases_at_corners(mesh, adjacency, faces, sigma, corner_candidate, unseparated,
                            sharp_candidate);
    const SparseValues crease_saliency(sharp_candidate, [&](Index v) {
      const auto small = small_eigenvalues(v);
      return small[1] - small[2];
    });
    // Thinning across the crease (non-maximum suppression among the candidates): a sharp vertex
    // has the largest small-scale crease saliency among the candidate M_sub neighbours lying
    // across the crease direction (more than 60 degrees off it). Only candidates compete, so a
    // maximum inside a flat facet of a fillet (not a bend of M_sub) does not suppress the bend
    // vertices beside it.
    const std::vector<Index>& candidates = crease_saliency.vertices();
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, candidates.size(), 256), [&](const auto& r) {
          for (std::size_t i = r.begin(); i != r.end(); ++i) {
            const Index v = candidates[i];
            const Vec3 along = crease_direction(field_at(tensors.small, sources, v).matrix());
            const Vec3& p = mesh.positions[v];
            const bool keep = std::none_of(
                adjacency.neighbors(v).begin(), adjacency.neighbors(v).end(), [&](Index u) {
                  const Vec3 d = mesh.positions[u] - p;
                  return sharp_candidate[u] && std::abs(d.dot(along)) < 0.5 * d.norm() &&
                         crease_saliency[u] > crease_saliency[v];
                });
            if (keep) result.classes[v] = VertexClass::Sharp;
          }
        });
  }
  const double separation = scale_aware ? options.corner_separation * sigma : sigma;
  const SparseValues corner_strength(corner_candidate, [&](Index v) {
    return scale_aware ? small_eigenvalues(v)[2] : result.eigenvalues[v][2];
  });
  keep_strongest_corners(mesh, adjacency, faces, separation, corner_candidate, corner_strength,
                         result);
  for (VertexClass c : result.classes) ++result.counts[static_cast<std::size_t>(c)];
  return result;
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
