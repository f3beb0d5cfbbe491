// SPDX-License-Identifier: MIT
#include "triangle_tree.h"

#include <algorithm>
#include <numeric>

namespace bluenoise::detail {

Vec3 closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + (d1 / (d1 - d3)) * ab;
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + (d2 / (d2 - d6)) * ac;
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b);
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

TriangleTree::TriangleTree(const TriangleMesh& mesh) : mesh_(mesh) {
  order_.resize(mesh.triangles.size());
  std::iota(order_.begin(), order_.end(), 0u);
  centroids_.resize(order_.size());
  for (std::size_t f = 0; f < order_.size(); ++f) {
    const auto& t = mesh.triangles[f];
    centroids_[f] = (mesh.positions[t[0]] + mesh.positions[t[1]] + mesh.positions[t[2]]) / 3.0;
  }
  if (order_.empty()) return;
  nodes_.emplace_back();
  build_into(0, 0, static_cast<std::uint32_t>(order_.size()));
}

TriangleTree::Hit TriangleTree::nearest(const Vec3& p) const {
  Hit hit;
  if (nodes_.empty()) return hit;
  std::vector<std::uint32_t> stack{0};
  while (!stack.empty()) {
    const Node& node = nodes_[stack.back()];
    stack.pop_back();
    if (node.box.squaredExteriorDistance(p) >= hit.squared_distance) continue;
    if (node.count > 0) {
      for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
        const auto& t = mesh_.triangles[order_[i]];
        const Vec3 q = closest_on_triangle(p, mesh_.positions[t[0]], mesh_.positions[t[1]],
                                           mesh_.positions[t[2]]);
        const double d = (q - p).squaredNorm();
        if (d < hit.squared_distance) hit = {d, order_[i], q};
      }
      continue;
    }
    const double dl = nodes_[node.first].box.squaredExteriorDistance(p);
    const double dr = nodes_[node.first + 1].box.squaredExteriorDistance(p);
    if (dl < dr) {
      stack.push_back(node.first + 1);
      stack.push_back(node.first);
    } else {
      stack.push_back(node.first);
      stack.push_back(node.first + 1);
    }
  }
  return hit;
}

void TriangleTree::build_into(std::uint32_t slot, std::uint32_t begin, std::uint32_t end) {
  Eigen::AlignedBox3d box, centres;
  for (std::uint32_t i = begin; i < end; ++i) {
    for (Index v : mesh_.triangles[order_[i]]) box.extend(mesh_.positions[v]);
    centres.extend(centroids_[order_[i]]);
  }
  nodes_[slot].box = box;
  if (end - begin <= 4) {
    nodes_[slot].first = begin;
    nodes_[slot].count = end - begin;
    return;
  }
  Eigen::Index axis = 0;
  centres.sizes().maxCoeff(&axis);
  const std::uint32_t mid = begin + (end - begin) / 2;
  std::nth_element(
      order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
      [&](std::uint32_t x, std::uint32_t y) { return centroids_[x][axis] < centroids_[y][axis]; });
  const auto children = static_cast<std::uint32_t>(nodes_.size());
  nodes_.resize(nodes_.size() + 2);
  build_into(children, begin, mid);
  build_into(children + 1, mid, end);
  nodes_[slot].first = children;
  nodes_[slot].count = 0;
}

}  // namespace bluenoise::detail
