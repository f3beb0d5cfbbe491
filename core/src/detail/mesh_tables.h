// SPDX-License-Identifier: MIT
// Internal: the union-find and the edge table that the topology statistics (mesh.cpp) and the
// repair (mesh_repair.cpp) share.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <numeric>
#include <vector>

#include "bluenoise/mesh.h"

namespace bluenoise::detail {

/// Disjoint sets over 0..n-1 with path halving; a set's root is its smallest element.
class UnionFind {
 public:
  explicit UnionFind(std::size_t n) : parent_(n, 0) {
    std::iota(parent_.begin(), parent_.end(), std::size_t{0});
  }
  std::size_t find(std::size_t x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void unite(std::size_t a, std::size_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent_[std::max(a, b)] = std::min(a, b);
  }

 private:
  std::vector<std::size_t> parent_;
};

/// Undirected edges of a triangle soup: corners (3 * face + local edge, the edge running from
/// corner `local` to corner `local + 1`) grouped by edge, groups ordered by (min, max) vertex;
/// within a group, in increasing corner (= face) order.
struct EdgeTable {
  std::vector<std::uint32_t> corners;    // grouped corners
  std::vector<std::size_t> group_begin;  // group g is corners[group_begin[g], group_begin[g+1])
  [[nodiscard]] std::size_t size() const { return group_begin.size() - 1; }
};

/// Linear in practice (a counting sort by the smaller vertex, then a small sort per bucket);
/// deterministic. Every index in `tris` is below `vertex_count`.
EdgeTable build_edge_table(const std::vector<Triangle>& tris, std::size_t vertex_count);

}  // namespace bluenoise::detail
