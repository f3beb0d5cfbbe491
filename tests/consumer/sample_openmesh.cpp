// SPDX-License-Identifier: MIT
// sample_openmesh INPUT N: reads INPUT with OpenMesh, samples and remeshes it through the
// installed bluenoise::openmesh, and prints the remesh's V, E, F and V - E + F.
#include <bluenoise/openmesh.h>

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  OpenMesh::TriMesh mesh;
  if (argc != 3 || !OpenMesh::IO::read_mesh(mesh, argv[1])) {
    std::fprintf(stderr, "usage: sample_openmesh INPUT N (INPUT readable by OpenMesh)\n");
    return 64;
  }
  bluenoise::PipelineOptions options;
  options.sampling.target_samples = std::stoul(argv[2]);
  options.triangulate = true;
  const bluenoise::OpenMeshSampling s = bluenoise::sample_openmesh(mesh, options);
  const OpenMesh::TriMesh& r = *s.remesh;
  std::printf("samples %zu remesh V %zu E %zu F %zu chi %ld\n", s.samples.n_vertices(),
              r.n_vertices(), r.n_edges(), r.n_faces(),
              static_cast<long>(r.n_vertices()) - static_cast<long>(r.n_edges()) +
                  static_cast<long>(r.n_faces()));
  return 0;
}
