#pragma once
/// @file sampling.hpp
/// Surface samples with inward unit normals (docs/conventions.md: the set S of candidate
/// contacts). Deterministic for a seed: sample k depends only on (seed, k), never on the
/// number of threads.

#include "grasp_tool/mesh.hpp"

#include <cstdint>

namespace grasp_tool {

/// How points are spread over the surface.
enum class SampleMethod {
  /// Independent points, density proportional to area: face by area (binary search in the
  /// cumulative areas), then a uniform point in the triangle.
  random,
  /// Blue noise: `oversampling * count` random candidates, reduced to `count` by weighted
  /// sample elimination (Yuksel, "Sample Elimination for Generating Poisson Disk Sample
  /// Sets", Eurographics 2015) with Euclidean distances; even spacing, no clumps.
  even,
};

/// Options of sample_surface().
struct SampleOptions {
  int count = 2000;                  ///< K >= 0 points
  std::uint64_t seed = 0;
  SampleMethod method = SampleMethod::random;
  int oversampling = 5;              ///< even only: candidates per output point, >= 2
  /// OpenMP threads for large samples (>= 50000 points); <= 0: omp_get_max_threads().
  /// The samples do not depend on it.
  int threads = 0;
};

/// K points on the surface of `mesh` (validated, outward winding), in the mesh's frame, with
/// the inward unit normal of the face each lies on. Throws std::invalid_argument for
/// count < 0, oversampling < 2, or a mesh with no area.
SurfaceSample sample_surface(const Mesh& mesh, const SampleOptions& options = {});

}  // namespace grasp_tool
