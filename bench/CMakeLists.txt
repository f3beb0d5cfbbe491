# SPDX-License-Identifier: MIT
# Benchmark programs (outside ctest). Peers (Open3D, MeshLab) are built by bench/peers scripts.
