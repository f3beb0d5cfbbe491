// SPDX-License-Identifier: MIT
// SymmetricTensor and the TensorField that carries the vote mesh's tensors to M_sub's vertices.
#include <oneapi/tbb/blocked_range.h>
#include <oneapi/tbb/parallel_for.h>

#include <algorithm>

#include "bluenoise/classification.h"
#include "classification_internal.h"

namespace bluenoise {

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
    for (const auto& [a, b] : parents) values.push_back(detail::mean(values[a], values[b]));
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

}  // namespace bluenoise
