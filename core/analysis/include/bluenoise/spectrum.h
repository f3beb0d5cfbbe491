// SPDX-License-Identifier: MIT
// Spectral analysis of a point set on a surface: Wei & Wang's differential domain analysis (DDA)
// in the tangent frames of the samples, the radially averaged power spectrum (RAPS), the
// anisotropy in dB and the pair correlation function (PCF); plus the classical periodogram of
// planar points, against which the surface estimator is validated.
//
// Units. Lengths are divided by the hexagonal-packing spacing a = 2 sqrt(|M| / (2 sqrt(3) n))
// (QualityReport::spacing) and frequencies multiplied by it, so sets of any size on meshes of
// any size compare. In these units the density is rho = n a^2 / |M| = 2 / sqrt(3).
//
// Surface DDA (\cite Wei & Wang 2011, "Differential domain analysis for non-uniform
// sampling", SIGGRAPH, sections 4-5). For each source sample s whose geodesic neighbourhood of
// radius R_w does not reach a mesh boundary, and each other sample t within R_w of s:
//   d_st = g(s, t) * u_st,   u_st = unit projection of (x_t - x_s) onto s's tangent plane,
// written in s's tangent frame (e1 = the global x axis projected onto the plane, or the y axis
// where the normal is within 25 degrees of x; e2 = n x e1). g is the geodesic distance: the
// chord |x_t - x_s| unless the distance on M_ref between the snapped vertices exceeds it by more
// than the snapping distances of s and t plus 3 % (then the M_ref distance). A geodesic is never
// shorter than its chord and, between close points on a smooth patch, longer only by
// O(|d|^3 kappa^2); the rule keeps M_ref's snapping error out of the phases of smooth-patch
// pairs and still measures pairs across creases and thin walls along the surface.
// With a window w(d) = exp(-|d|^2 / (2 sigma^2)) for |d| < R_w (0 beyond), the spectrum is
//   P(f) = 1 + (1 / n_s) sum_s sum_t w(d_st) cos(2 pi f . d_st) - rho W(|f|),
// W the 2D Fourier transform of the truncated window (Hankel transform, by quadrature). The
// last term is what a uniform (Poisson) process of density rho contributes: it removes the DC
// peak, so white noise gives P = 1 and blue noise P ~ 0 at low frequency, a peak near the
// principal frequency and P -> 1 beyond. The window smooths the true spectrum by a Gaussian of
// standard deviation 1 / (2 pi sigma) in frequency (the "kernel smoothing" of DDA). On a plane
// the estimator is the windowed periodogram of the same points.
//
// RAPS and anisotropy (\cite Ulichney 1987; Lagae & Dutre 2008, "A comparison of methods for
// generating Poisson disk distributions"): over the annulus of grid frequencies with
// |f| in [k w, (k + 1) w),  RAPS = mean P,  anisotropy = 10 log10(variance P / RAPS^2) dB.
// An isotropic periodogram averaged over K independent sets has anisotropy ~ -10 log10 K dB;
// the window's smoothing lowers it further, so compare against the same estimator's value on a
// known isotropic set (a planar Poisson-disk set), not against an absolute number.
//
// PCF: g(r) = (1 / (n_s rho)) sum_s sum_t k_h(r - |d_st|) / (2 pi r), k_h a Gaussian of
// standard deviation h: 1 for uncorrelated points, 0 inside the Poisson-disk radius.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <vector>

#include "bluenoise/geodesic.h"
#include "bluenoise/mesh.h"

namespace bluenoise {

/// A 2D power spectrum on the square grid f = (i - half, j - half) * step, i, j in [0, 2 half].
struct Spectrum2d {
  double step = 0.05;         ///< grid step, in 1 / spacing
  int half = 0;               ///< the grid has 2 half + 1 frequencies per axis
  std::vector<double> power;  ///< row-major: power[j * (2 half + 1) + i] is P(fx_i, fy_j)
  [[nodiscard]] int size() const { return 2 * half + 1; }
  [[nodiscard]] double frequency(int i) const { return (i - half) * step; }
  [[nodiscard]] double at(int i, int j) const {
    return power[static_cast<std::size_t>(j) * static_cast<std::size_t>(size()) +
                 static_cast<std::size_t>(i)];
  }
};

/// RAPS and anisotropy per radial bin (bin k covers |f| in [k w, (k + 1) w); `frequency` is its
/// centre). Bins with fewer than two grid frequencies are left out.
struct RadialProfile {
  std::vector<double> frequency;      ///< 1 / spacing
  std::vector<double> raps;           ///< mean power in the annulus
  std::vector<double> anisotropy_db;  ///< 10 log10(variance / mean^2) in the annulus
  std::vector<std::size_t> count;     ///< grid frequencies in the annulus
};

/// Scalars for tables. Bands (in 1 / spacing): low f < kLowBand; beyond the cut-off
/// f >= kCutoff (a maximal Poisson-disk set peaks near 1.0-1.1 in these units).
struct SpectrumSummary {
  static constexpr double kLowBand = 0.5;
  static constexpr double kCutoff = 1.0;
  double peak_frequency = 0.0;               ///< argmax of the RAPS over f >= kLowBand
  double peak_value = 0.0;                   ///< the RAPS there
  double low_frequency_energy = 0.0;         ///< mean RAPS over 0 < f < kLowBand (white noise: 1)
  double high_frequency_mean = 0.0;          ///< mean RAPS over f >= 1.5 kCutoff (ideal: 1)
  double anisotropy_beyond_cutoff_db = 0.0;  ///< mean anisotropy (dB) over f >= kCutoff
};

/// Pair correlation function g(r), r in units of the spacing.
struct PairCorrelation {
  std::vector<double> r;
  std::vector<double> g;
};

struct SpectrumOptions {
  double window_sigma = 1.5;    ///< sigma of the Gaussian window, in spacings (> 0)
  double window_extent = 3.0;   ///< R_w = window_extent * window_sigma (in [1, 6])
  double f_max = 3.0;           ///< highest frequency of the grid, 1 / spacing (> 0)
  double f_step = 0.05;         ///< grid step, 1 / spacing (> 0, at most f_max / 4)
  double bin_width = 0.05;      ///< radial bin width, 1 / spacing (>= f_step)
  double pcf_step = 0.02;       ///< PCF abscissa step, spacings
  double pcf_bandwidth = 0.04;  ///< PCF Gaussian kernel standard deviation h, spacings
  /// M_ref (as in QualityOptions): the input split until every edge is at most this fraction of
  /// the spacing; geodesics are measured there, samples snapped to its nearest vertex.
  double geodesic_edge_fraction = 0.25;
  Geodesic geodesic = Geodesic::Fmm;
  std::size_t max_reference_vertices = 40'000'000;
};

/// What surface_spectrum() measures.
struct SurfaceSpectrum {
  Spectrum2d spectrum;
  RadialProfile radial;
  PairCorrelation pcf;
  SpectrumSummary summary;
  std::size_t points = 0;              ///< n
  std::size_t sources = 0;             ///< n_s: samples whose neighbourhood is complete
  std::size_t boundary_sources = 0;    ///< samples left out as sources (window reaches a boundary)
  double mean_neighbours = 0.0;        ///< mean samples within R_w of a source
  double spacing = 0.0;                ///< mesh units
  double bin_width = 0.05;             ///< of `radial`, 1 / spacing
  std::size_t reference_vertices = 0;  ///< M_ref
  std::size_t runs = 1;                ///< sets averaged (average_spectra)
};

/// Surface DDA of `points` (on `mesh`, a repaired edge-manifold mesh) per the header comment.
/// Throws Error(Usage) for fewer than two points, options out of range, an empty mesh or an
/// M_ref over max_reference_vertices, and Error(InvalidInput) when every sample's window
/// reaches a boundary (the mesh is too small for the window). Pure; thread-safe (oneTBB).
[[nodiscard]] SurfaceSpectrum surface_spectrum(const TriangleMesh& mesh,
                                               const std::vector<Vec3>& points,
                                               const SpectrumOptions& options = {});

/// Mean of several sets' spectra and PCFs (same options), with the radial profile and the
/// summary recomputed from the mean spectrum. Throws Error(Usage) for an empty list or grids
/// that differ.
[[nodiscard]] SurfaceSpectrum average_spectra(const std::vector<SurfaceSpectrum>& spectra);

/// The periodogram P(f) = (1 / n) |sum_k exp(-2 pi i f . x_k / spacing)|^2 of planar points on
/// the grid of step `f_step` up to `f_max` (both in 1 / spacing). For points in a square of side
/// L, a step of spacing / L puts the grid on the zeros of the square window's transform, so the
/// DC peak does not leak (the centre, f = 0, is n). Throws Error(Usage) for an empty set or a
/// bad grid. Thread-safe.
[[nodiscard]] Spectrum2d periodogram_2d(const std::vector<Eigen::Vector2d>& points, double spacing,
                                        double f_max, double f_step);

/// RAPS and anisotropy of a spectrum in bins of `bin_width` (1 / spacing, >= the grid step).
/// The centre frequency is left out.
[[nodiscard]] RadialProfile radial_profile(const Spectrum2d& spectrum, double bin_width);

/// The summary scalars of a radial profile (SpectrumSummary).
[[nodiscard]] SpectrumSummary summarize_spectrum(const RadialProfile& profile);

}  // namespace bluenoise
