#pragma once
/// @file sampling.hpp
/// Surface samples with inward unit normals (docs/conventions.md: the set S of candidate
/// contacts). Deterministic for a seed: sample k depends only on (seed, k), never on the
/// number of threads.

#include "grasp_tool/export.hpp"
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

/// Most points sample_surface() draws: 10^7 (0.5 GB of samples, and the search's tables on
/// top); more is a typo or a hostile option, refused before any allocation.
inline constexpr int kMaxSamples = 10'000'000;

/// Options of sample_surface().
struct SampleOptions {
  int count = 2000;                  ///< K points, 0 <= K <= kMaxSamples
  std::uint64_t seed = 0;
  SampleMethod method = SampleMethod::random;
  int oversampling = 5;              ///< even only: candidates per output point, >= 2
  /// OpenMP threads for large samples (>= 50000 points); <= 0: omp_get_max_threads().
  /// The samples do not depend on it.
  int threads = 0;
};

/// K points on the surface of `mesh` (validated, outward winding), in the mesh's frame, with
/// the inward unit normal of the face each lies on. Throws std::invalid_argument for
/// count < 0 or > kMaxSamples, oversampling < 2, threads > 1024, or a mesh with no area.
GRASP_TOOL_API SurfaceSample sample_surface(const Mesh& mesh, const SampleOptions& options = {});

}  // namespace grasp_tool
