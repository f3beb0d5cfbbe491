// SPDX-License-Identifier: MIT
// The OFF mesh writer.
#include <string>

#include "writers.h"

namespace bluenoise::detail {

std::string mesh_off_bytes(const TriangleMesh& mesh) {
  std::string out = "OFF\n" + std::to_string(mesh.positions.size()) + ' ' +
                    std::to_string(mesh.triangles.size()) + " 0\n";
  out.reserve(mesh.positions.size() * 64 + mesh.triangles.size() * 24);
  for (const Vec3& p : mesh.positions) {
    for (int k = 0; k < 3; ++k) {
      if (k > 0) out += ' ';
      append_double_text(out, p[k]);
    }
    out += '\n';
  }
  for (const Triangle& t : mesh.triangles)
    out += "3 " + std::to_string(t[0]) + ' ' + std::to_string(t[1]) + ' ' + std::to_string(t[2]) +
           '\n';
  return out;
}

}  // namespace bluenoise::detail
