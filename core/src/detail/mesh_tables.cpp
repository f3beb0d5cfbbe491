// SPDX-License-Identifier: MIT
#include "mesh_tables.h"

namespace bluenoise::detail {

EdgeTable build_edge_table(const std::vector<Triangle>& tris, std::size_t vertex_count) {
  // Bucket the corners by the smaller vertex of their edge (counting sort), then sort each small
  // bucket by (larger vertex, corner) packed in one integer.
  std::vector<std::size_t> start(vertex_count + 1, 0);
  for (const auto& t : tris)
    for (int i = 0; i < 3; ++i) ++start[std::min(t[i], t[(i + 1) % 3]) + 1];
  std::partial_sum(start.begin(), start.end(), start.begin());
  std::vector<std::uint64_t> bucket(3 * tris.size());
  std::vector<std::size_t> fill(start.begin(), start.end() - 1);
  for (std::size_t f = 0; f < tris.size(); ++f)
    for (int i = 0; i < 3; ++i) {
      const Index a = tris[f][i];
      const Index b = tris[f][(i + 1) % 3];
      bucket[fill[std::min(a, b)]++] = (std::uint64_t{std::max(a, b)} << 32) | (3 * f + i);
    }
  EdgeTable table;
  table.corners.reserve(bucket.size());
  for (std::size_t v = 0; v < vertex_count; ++v) {
    const auto first = bucket.begin() + static_cast<std::ptrdiff_t>(start[v]);
    const auto last = bucket.begin() + static_cast<std::ptrdiff_t>(start[v + 1]);
    std::sort(first, last);
    for (auto it = first; it != last; ++it) {
      if (it == first || (*it >> 32) != (*(it - 1) >> 32))
        table.group_begin.push_back(table.corners.size());
      table.corners.push_back(static_cast<std::uint32_t>(*it & 0xffffffffu));
    }
  }
  table.group_begin.push_back(table.corners.size());
  return table;
}

}  // namespace bluenoise::detail
