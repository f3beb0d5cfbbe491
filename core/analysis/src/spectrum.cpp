// SPDX-License-Identifier: MIT
#include "bluenoise/spectrum.h"

#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/enumerable_thread_specific.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <utility>

#include "bluenoise/analysis.h"
#include "bluenoise/errors.h"
#include "bluenoise/mesh_topology.h"
#include "spacing.h"

namespace bluenoise {
namespace {

constexpr double kPi = std::numbers::pi;
/// Density of n points per |M| in units of the hexagonal spacing: n a^2 / |M| = 2 / sqrt(3).
const double kDensity = 2.0 / std::sqrt(3.0);
/// A tangent frame takes the x axis unless the normal is within this angle of it (then y).
const double kAxisCos = std::cos(25.0 * kPi / 180.0);
/// Relative error allowed to M_ref's geodesic distances (FMM on a refined mesh) before a pair's
/// geodesic is taken as longer than its chord.
constexpr double kGeodesicSlack = 0.03;
/// Pairs per block of the spectrum accumulation (blocks are summed in a fixed order).
constexpr std::size_t kPairBlock = 2048;

[[noreturn]] void usage(const std::string& why) {
  throw Error(ErrorCode::Usage, "spectrum: " + why);
}

void check_grid(double f_max, double f_step) {
  if (!(f_max > 0.0 && f_max <= 100.0)) usage("f_max must be in (0, 100]");
  if (!(f_step > 0.0 && f_step <= f_max / 4.0)) usage("f_step must be in (0, f_max / 4]");
  if (f_max / f_step > 2000.0) usage("the frequency grid is too fine (f_max / f_step > 2000)");
}

Spectrum2d empty_grid(double f_max, double f_step) {
  Spectrum2d s;
  s.step = f_step;
  s.half = static_cast<int>(std::floor(f_max / f_step + 1e-9));
  s.power.assign(static_cast<std::size_t>(s.size()) * static_cast<std::size_t>(s.size()), 0.0);
  return s;
}

/// A differential in a source's tangent frame, in spacings.
struct Differential {
  double x, y;
};

/// Sum over `pairs` of w(d) cos(2 pi f . d) on the half grid fy >= 0 (rows half..2 half),
/// mirrored to the other half (the sum is even in f). Blocks of pairs are accumulated in
/// parallel and added in block order, so the result does not depend on the thread count.
std::vector<double> cosine_sums(const std::vector<Differential>& pairs, const Spectrum2d& grid,
                                double sigma) {
  const int m = grid.size();
  const auto mu = static_cast<std::size_t>(m);
  const auto rows = static_cast<std::size_t>(grid.half + 1);
  const std::size_t blocks = (pairs.size() + kPairBlock - 1) / kPairBlock;
  std::vector<std::vector<double>> partial(blocks);
  const double inv2s2 = 1.0 / (2.0 * sigma * sigma);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
    std::vector<double> cx(mu), sx(mu), cy(rows), sy(rows);
    for (std::size_t b = range.begin(); b != range.end(); ++b) {
      std::vector<double>& acc = partial[b];
      acc.assign(rows * mu, 0.0);
      const std::size_t end = std::min(pairs.size(), (b + 1) * kPairBlock);
      for (std::size_t p = b * kPairBlock; p < end; ++p) {
        const Differential& d = pairs[p];
        const double w = std::exp(-(d.x * d.x + d.y * d.y) * inv2s2);
        for (int i = 0; i < m; ++i) {
          const double phase = 2.0 * kPi * grid.frequency(i) * d.x;
          cx[static_cast<std::size_t>(i)] = w * std::cos(phase);
          sx[static_cast<std::size_t>(i)] = w * std::sin(phase);
        }
        for (std::size_t j = 0; j < rows; ++j) {
          const double phase = 2.0 * kPi * grid.frequency(grid.half + static_cast<int>(j)) * d.y;
          cy[j] = std::cos(phase);
          sy[j] = std::sin(phase);
        }
        for (std::size_t j = 0; j < rows; ++j) {
          double* row = acc.data() + j * mu;
          const double c = cy[j], s = sy[j];
          for (std::size_t i = 0; i < mu; ++i) row[i] += cx[i] * c - sx[i] * s;
        }
      }
    }
  });
  std::vector<double> half(rows * mu, 0.0);
  for (const auto& acc : partial)
    for (std::size_t k = 0; k < half.size(); ++k) half[k] += acc[k];
  std::vector<double> full(mu * mu, 0.0);
  for (std::size_t j = 0; j < rows; ++j)
    for (std::size_t i = 0; i < mu; ++i) {
      const double v = half[j * mu + i];
      full[(static_cast<std::size_t>(grid.half) + j) * mu + i] = v;
      full[(static_cast<std::size_t>(grid.half) - j) * mu + (mu - 1 - i)] = v;
    }
  return full;
}

/// W(f) = 2 pi int_0^R exp(-r^2 / (2 sigma^2)) J0(2 pi f r) r dr (composite Simpson).
double window_transform(double f, double sigma, double extent) {
  constexpr int kSteps = 600;  // even
  const double radius = extent * sigma;
  const double h = radius / kSteps;
  double sum = 0.0;
  for (int k = 0; k <= kSteps; ++k) {
    const double r = k * h;
    const double value =
        std::exp(-r * r / (2.0 * sigma * sigma)) * std::cyl_bessel_j(0.0, 2.0 * kPi * f * r) * r;
    const double weight = (k == 0 || k == kSteps) ? 1.0 : (k % 2 == 1 ? 4.0 : 2.0);
    sum += weight * value;
  }
  return 2.0 * kPi * sum * h / 3.0;
}

/// Boundary vertices of a mesh: endpoints of edges with one incident triangle.
std::vector<std::uint8_t> boundary_vertices(const TriangleMesh& mesh) {
  std::vector<std::pair<Index, Index>> edges;
  edges.reserve(mesh.triangles.size() * 3);
  for (const Triangle& t : mesh.triangles)
    for (int i = 0; i < 3; ++i) {
      const Index u = t[static_cast<std::size_t>(i)], v = t[static_cast<std::size_t>((i + 1) % 3)];
      edges.emplace_back(std::min(u, v), std::max(u, v));
    }
  std::sort(edges.begin(), edges.end());
  std::vector<std::uint8_t> mask(mesh.positions.size(), 0);
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i + 1;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if (j - i == 1) mask[edges[i].first] = mask[edges[i].second] = 1;
    i = j;
  }
  return mask;
}

/// Tangent frame (e1, e2) at a point with unit normal n (see the header).
std::pair<Vec3, Vec3> tangent_frame(const Vec3& n) {
  const Vec3 axis = std::abs(n.x()) < kAxisCos ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 e1 = (axis - axis.dot(n) * n).normalized();
  return {e1, n.cross(e1)};
}

void check_options(const SpectrumOptions& o) {
  if (!(o.window_sigma > 0.0 && o.window_sigma <= 20.0)) usage("window_sigma must be in (0, 20]");
  if (!(o.window_extent >= 1.0 && o.window_extent <= 6.0)) usage("window_extent must be in [1, 6]");
  check_grid(o.f_max, o.f_step);
  if (!(o.bin_width >= o.f_step && o.bin_width <= o.f_max)) usage("bin_width must be >= f_step");
  if (!(o.pcf_step > 0.0 && o.pcf_bandwidth > 0.0)) usage("pcf_step and pcf_bandwidth must be > 0");
  if (!(o.geodesic_edge_fraction > 0.0 && o.geodesic_edge_fraction <= 1.0))
    usage("geodesic_edge_fraction must be in (0, 1]");
}

/// g(r) from the pair distances (spacings), for r < R_w - 3 h.
PairCorrelation pair_correlation(const std::vector<Differential>& pairs, std::size_t sources,
                                 const SpectrumOptions& o) {
  PairCorrelation pcf;
  const double h = o.pcf_bandwidth;
  const double r_max = o.window_extent * o.window_sigma - 3.0 * h;
  for (double r = o.pcf_step / 2.0; r < r_max; r += o.pcf_step) pcf.r.push_back(r);
  pcf.g.assign(pcf.r.size(), 0.0);
  if (pcf.r.empty()) return pcf;
  const double norm = 1.0 / (std::sqrt(2.0 * kPi) * h);
  for (const Differential& d : pairs) {
    const double len = std::hypot(d.x, d.y);
    const auto lo = static_cast<long>(std::max(0.0, std::floor((len - 4.0 * h) / o.pcf_step)));
    const auto hi = static_cast<long>(std::ceil((len + 4.0 * h) / o.pcf_step));
    for (long k = lo; k <= hi && k < static_cast<long>(pcf.r.size()); ++k) {
      const double u = (pcf.r[static_cast<std::size_t>(k)] - len) / h;
      pcf.g[static_cast<std::size_t>(k)] += norm * std::exp(-0.5 * u * u);
    }
  }
  for (std::size_t k = 0; k < pcf.r.size(); ++k)
    pcf.g[k] /= static_cast<double>(sources) * kDensity * 2.0 * kPi * pcf.r[k];
  return pcf;
}

/// The spectrum, profile and summary from the summed cosines and the pair count.
void finish_spectrum(SurfaceSpectrum& out, const std::vector<double>& sums,
                     const SpectrumOptions& o) {
  Spectrum2d& s = out.spectrum;
  const int m = s.size();
  // W(|f|) tabulated finely and interpolated linearly (it is smooth on the grid's scale).
  const double table_step = s.step / 8.0;
  const double f_top = std::sqrt(2.0) * s.half * s.step + 2.0 * table_step;
  std::vector<double> table(static_cast<std::size_t>(std::ceil(f_top / table_step)) + 2);
  tbb::parallel_for(std::size_t{0}, table.size(), [&](std::size_t k) {
    table[k] =
        window_transform(static_cast<double>(k) * table_step, o.window_sigma, o.window_extent);
  });
  const double inv_sources = 1.0 / static_cast<double>(out.sources);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      const double f = std::hypot(s.frequency(i), s.frequency(j)) / table_step;
      const auto k = static_cast<std::size_t>(f);
      const double t = f - static_cast<double>(k);
      const double w = (1.0 - t) * table[k] + t * table[k + 1];
      const std::size_t at =
          static_cast<std::size_t>(j) * static_cast<std::size_t>(m) + static_cast<std::size_t>(i);
      s.power[at] = 1.0 + sums[at] * inv_sources - kDensity * w;
    }
  out.radial = radial_profile(s, o.bin_width);
  out.summary = summarize_spectrum(out.radial);
}

/// The samples snapped to each M_ref vertex, in CSR form: samples[first[v] .. first[v + 1]).
struct SamplesPerVertex {
  std::vector<std::uint32_t> first;
  std::vector<Index> samples;
  SamplesPerVertex(std::size_t vertex_count, const std::vector<Index>& snapped)
      : first(vertex_count + 1, 0), samples(snapped.size()) {
    for (Index v : snapped) ++first[v + 1];
    for (std::size_t v = 0; v < vertex_count; ++v) first[v + 1] += first[v];
    std::vector<std::uint32_t> fill(first.begin(), first.end() - 1);
    for (std::size_t i = 0; i < snapped.size(); ++i)
      samples[fill[snapped[i]]++] = static_cast<Index>(i);
  }
};

}  // namespace

SurfaceSpectrum surface_spectrum(const TriangleMesh& mesh, const std::vector<Vec3>& points,
                                 const SpectrumOptions& options) {
  check_options(options);
  if (points.size() < 2) usage("needs at least two points");
  if (mesh.triangles.empty()) usage("empty mesh");
  const std::size_t n = points.size();
  SurfaceSpectrum out;
  out.points = n;
  out.bin_width = options.bin_width;
  const double area = surface_area(mesh);
  const double a = detail::hexagonal_spacing(area, n);
  out.spacing = a;
  const double window = options.window_extent * options.window_sigma;  // spacings

  const ReferenceMesh ref = build_reference_mesh(mesh, points, options.geodesic_edge_fraction * a,
                                                 options.max_reference_vertices);
  const TriangleMesh& m = ref.refined.mesh;
  out.reference_vertices = m.positions.size();
  const VertexAdjacency adjacency(m);
  const std::vector<Vec3> normals = vertex_normals(m);
  const std::vector<std::uint8_t> boundary = boundary_vertices(m);

  const SamplesPerVertex samples_at(m.positions.size(), ref.snapped);
  const std::vector<std::uint32_t>& first = samples_at.first;
  const std::vector<Index>& at = samples_at.samples;

  // Differentials per source (empty for sources whose window reaches a boundary).
  std::vector<std::vector<Differential>> per_source(n);
  std::vector<std::uint8_t> is_source(n, 0);
  tbb::enumerable_thread_specific<GeodesicSearch> searches(
      [&] { return GeodesicSearch(m, adjacency, options.geodesic); });
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 8), [&](const auto& range) {
    GeodesicSearch& search = searches.local();
    for (std::size_t s = range.begin(); s != range.end(); ++s) {
      const Index v = ref.snapped[s];
      if (!search.grow(v, window * a, boundary.data())) continue;
      is_source[s] = 1;
      Vec3 normal = normals[v];
      if (!(normal.squaredNorm() > 0.5)) normal = Vec3::UnitZ();
      const auto [e1, e2] = tangent_frame(normal);
      auto& list = per_source[s];
      for (const auto& visit : search.visited()) {
        for (std::uint32_t k = first[visit.vertex]; k < first[visit.vertex + 1]; ++k) {
          const Index t = at[k];
          if (t == s) continue;
          const Vec3 chord = points[t] - points[s];
          const double c = chord.norm();
          // The chord unless M_ref shows the geodesic is measurably longer (see the header).
          const double band =
              ref.snap_distance[s] + ref.snap_distance[t] + kGeodesicSlack * visit.distance;
          const double length = (visit.distance <= c + band ? c : visit.distance) / a;
          if (!(length < window)) continue;
          const Vec3 tangent = chord - chord.dot(normal) * normal;
          const double tn = tangent.norm();
          if (!(tn > 0.0)) {
            list.push_back({length, 0.0});
            continue;
          }
          list.push_back({length * tangent.dot(e1) / tn, length * tangent.dot(e2) / tn});
        }
      }
    }
  });
  std::vector<Differential> pairs;
  for (std::size_t s = 0; s < n; ++s) {
    if (is_source[s]) ++out.sources;
    pairs.insert(pairs.end(), per_source[s].begin(), per_source[s].end());
  }
  out.boundary_sources = n - out.sources;
  if (out.sources == 0)
    throw Error(ErrorCode::InvalidInput,
                "spectrum: every sample's window reaches a mesh boundary (the surface is "
                "too small for the window; use fewer spacings or more samples)");
  out.mean_neighbours = static_cast<double>(pairs.size()) / static_cast<double>(out.sources);

  out.spectrum = empty_grid(options.f_max, options.f_step);
  finish_spectrum(out, cosine_sums(pairs, out.spectrum, options.window_sigma), options);
  out.pcf = pair_correlation(pairs, out.sources, options);
  return out;
}

SurfaceSpectrum average_spectra(const std::vector<SurfaceSpectrum>& spectra) {
  if (spectra.empty()) usage("nothing to average");
  SurfaceSpectrum out = spectra.front();
  const double k = static_cast<double>(spectra.size());
  for (std::size_t r = 1; r < spectra.size(); ++r) {
    const SurfaceSpectrum& s = spectra[r];
    if (s.spectrum.half != out.spectrum.half || s.spectrum.step != out.spectrum.step ||
        s.pcf.r.size() != out.pcf.r.size() || s.bin_width != out.bin_width)
      usage("spectra to average have different grids");
    for (std::size_t i = 0; i < out.spectrum.power.size(); ++i)
      out.spectrum.power[i] += s.spectrum.power[i];
    for (std::size_t i = 0; i < out.pcf.g.size(); ++i) out.pcf.g[i] += s.pcf.g[i];
    out.points += s.points;
    out.sources += s.sources;
    out.boundary_sources += s.boundary_sources;
    out.mean_neighbours += s.mean_neighbours;
    out.spacing += s.spacing;
  }
  for (double& p : out.spectrum.power) p /= k;
  for (double& g : out.pcf.g) g /= k;
  out.mean_neighbours /= k;
  out.spacing /= k;
  out.runs = spectra.size();
  out.radial = radial_profile(out.spectrum, out.bin_width);
  out.summary = summarize_spectrum(out.radial);
  return out;
}

Spectrum2d periodogram_2d(const std::vector<Eigen::Vector2d>& points, double spacing, double f_max,
                          double f_step) {
  if (points.empty()) usage("periodogram of an empty point set");
  if (!(spacing > 0.0)) usage("spacing must be positive");
  check_grid(f_max, f_step);
  Spectrum2d out = empty_grid(f_max, f_step);
  const int m = out.size();
  const auto mu = static_cast<std::size_t>(m);
  const std::size_t blocks = (points.size() + kPairBlock - 1) / kPairBlock;
  struct Sums {
    std::vector<double> re, im;
  };
  std::vector<Sums> partial(blocks);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, blocks, 1), [&](const auto& range) {
    std::vector<double> cx(mu), sx(mu), cy(mu), sy(mu);
    for (std::size_t b = range.begin(); b != range.end(); ++b) {
      Sums& acc = partial[b];
      acc.re.assign(mu * mu, 0.0);
      acc.im.assign(mu * mu, 0.0);
      const std::size_t end = std::min(points.size(), (b + 1) * kPairBlock);
      for (std::size_t p = b * kPairBlock; p < end; ++p) {
        const Eigen::Vector2d x = points[p] / spacing;
        for (int i = 0; i < m; ++i) {
          const auto iu = static_cast<std::size_t>(i);
          cx[iu] = std::cos(2.0 * kPi * out.frequency(i) * x.x());
          sx[iu] = std::sin(2.0 * kPi * out.frequency(i) * x.x());
          cy[iu] = std::cos(2.0 * kPi * out.frequency(i) * x.y());
          sy[iu] = std::sin(2.0 * kPi * out.frequency(i) * x.y());
        }
        // exp(-i (a + b)) = cos(a + b) - i sin(a + b).
        for (std::size_t j = 0; j < mu; ++j)
          for (std::size_t i = 0; i < mu; ++i) {
            acc.re[j * mu + i] += cx[i] * cy[j] - sx[i] * sy[j];
            acc.im[j * mu + i] -= sx[i] * cy[j] + cx[i] * sy[j];
          }
      }
    }
  });
  std::vector<double> re(mu * mu, 0.0), im(mu * mu, 0.0);
  for (const Sums& acc : partial)
    for (std::size_t k = 0; k < re.size(); ++k) {
      re[k] += acc.re[k];
      im[k] += acc.im[k];
    }
  const double inv_n = 1.0 / static_cast<double>(points.size());
  for (std::size_t k = 0; k < re.size(); ++k)
    out.power[k] = (re[k] * re[k] + im[k] * im[k]) * inv_n;
  return out;
}

RadialProfile radial_profile(const Spectrum2d& spectrum, double bin_width) {
  if (!(bin_width >= spectrum.step * (1.0 - 1e-9)))
    usage("bin_width must be at least the grid step");
  const int m = spectrum.size();
  const double f_max = spectrum.half * spectrum.step;
  // Only annuli that lie wholly inside the square grid.
  const auto bins = static_cast<std::size_t>(std::floor(f_max / bin_width + 1e-9));
  std::vector<double> sum(bins, 0.0), sum2(bins, 0.0);
  std::vector<std::size_t> count(bins, 0);
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      if (i == spectrum.half && j == spectrum.half) continue;
      const double f = std::hypot(spectrum.frequency(i), spectrum.frequency(j));
      const auto k = static_cast<std::size_t>(f / bin_width);
      if (k >= bins) continue;
      const double p = spectrum.at(i, j);
      sum[k] += p;
      sum2[k] += p * p;
      ++count[k];
    }
  RadialProfile out;
  for (std::size_t k = 0; k < bins; ++k) {
    if (count[k] < 2) continue;
    const double c = static_cast<double>(count[k]);
    const double mean = sum[k] / c;
    const double variance = std::max(0.0, sum2[k] / c - mean * mean);
    out.frequency.push_back((static_cast<double>(k) + 0.5) * bin_width);
    out.raps.push_back(mean);
    out.anisotropy_db.push_back(mean * mean > 1e-12 && variance > 0.0
                                    ? 10.0 * std::log10(variance / (mean * mean))
                                    : std::numeric_limits<double>::quiet_NaN());
    out.count.push_back(count[k]);
  }
  return out;
}

SpectrumSummary summarize_spectrum(const RadialProfile& p) {
  SpectrumSummary s;
  double low = 0.0, high = 0.0, aniso = 0.0;
  std::size_t nl = 0, nh = 0, na = 0;
  s.peak_value = -std::numeric_limits<double>::infinity();
  for (std::size_t k = 0; k < p.frequency.size(); ++k) {
    const double f = p.frequency[k];
    if (f < SpectrumSummary::kLowBand) {
      low += p.raps[k];
      ++nl;
    } else if (p.raps[k] > s.peak_value) {
      s.peak_value = p.raps[k];
      s.peak_frequency = f;
    }
    if (f >= 1.5 * SpectrumSummary::kCutoff) {
      high += p.raps[k];
      ++nh;
    }
    if (f >= SpectrumSummary::kCutoff && std::isfinite(p.anisotropy_db[k])) {
      aniso += p.anisotropy_db[k];
      ++na;
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (!std::isfinite(s.peak_value)) s.peak_value = nan;
  s.low_frequency_energy = nl > 0 ? low / static_cast<double>(nl) : nan;
  s.high_frequency_mean = nh > 0 ? high / static_cast<double>(nh) : nan;
  s.anisotropy_beyond_cutoff_db = na > 0 ? aniso / static_cast<double>(na) : nan;
  return s;
}

}  // namespace bluenoise
