// SPDX-License-Identifier: MIT
#include "bluenoise/radius.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "bluenoise/errors.h"

namespace bluenoise {

double minimum_radius(double area, std::size_t n, double alpha) {
  return alpha * std::sqrt(area / (std::numbers::pi * static_cast<double>(n)));
}

std::vector<double> vertex_radii(const Classification& classification, double r_min,
                                 const std::array<double, 3>& c) {
  std::vector<double> radii(classification.classes.size());
  for (std::size_t v = 0; v < radii.size(); ++v) {
    const double cv = c[static_cast<std::size_t>(classification.classes[v])];
    const auto& ev = classification.eigenvalues[v];
    radii[v] = r_min * (std::exp(cv * ev[1]) + std::exp(cv * ev[2]));
  }
  return radii;
}

CountModel count_model(const TriangleMesh& mesh, const VertexAdjacency& adjacency,
                       const Classification& classification, const std::vector<double>& radii) {
  if (radii.size() != classification.classes.size())
    throw Error(ErrorCode::Internal, "count_model: one radius per vertex expected");
  const auto& classes = classification.classes;
  CountModel model;
  for (std::size_t v = 0; v < classes.size(); ++v) {
    const auto vi = static_cast<Index>(v);
    switch (classes[v]) {
      case VertexClass::Corner:
        model.corners += 1.0;
        break;
      case VertexClass::Sharp: {
        double length = 0.0;
        for (Index u : adjacency.neighbors(vi))
          if (classes[u] != VertexClass::Smooth)
            length += 0.5 * (mesh.positions[u] - mesh.positions[v]).norm();
        model.length_term += kLengthPacking * length / radii[v];
        break;
      }
      case VertexClass::Smooth: {
        double a = 0.0;
        for (Index f : adjacency.triangles(vi)) a += triangle_area(mesh, f) / 3.0;
        model.area_term += kAreaPacking * a / (radii[v] * radii[v]);
        break;
      }
    }
  }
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
