#pragma once
/// \file How many bytes a build will need, from the scene alone, before anything is allocated.

#include <cstddef>

#include "stbvh/builder/build_config.h"
#include "stbvh/motion/scene.h"

namespace stbvh {

/// Upper estimate of AccelStats::peak_build_bytes for `config` over `scene` (references and the tree; the scene's
/// own vertex data is not included). It was fitted when the tree was held twice while it moved to depth-first order
/// (depth_first_layout.h, now only sequential_temporal builds); builds that write the tree in final order
/// (tree_pieces.h) hold it once, so it is a looser bound for them:
///   references = sum over geometries of primitives * max(segments, 1) (every motion segment its own reference:
///                the worst temporal duplication), or primitives * global segments for per_segment (every tree
///                holds every primitive), plus (spatial_budget - 1) * primitives per tree with spatial splits on
///                (the most duplicates their budget allows);
///   bytes      = references * kEstimateBytesPerReference (kEstimateBytesPerInstanceReference for instances)
///                + kEstimateFixedBytes.
/// The per-reference figure is the largest measured peak per primitive segment (110 bytes, static to 65 steps,
/// widths 4 and 8) with a 45% margin. Instances take leaves of one primitive (mbsah_builder.h), each with its own
/// slot in a node: up to 425 bytes per instance segment were measured (300 to 10,000 instances, 1 to 33 steps, up
/// to two turns, widths 4 and 8; the most where few instances turn fast), and their figure has a 50% margin.
/// tests/python/test_memory_limit.py checks both stay above the measured peak.
size_t estimate_build_bytes(const Scene& scene, const BuildConfig& config);

/// Bytes of the scene's own arrays (positions, radii, indices, material ids, corner normals and UVs, instance data; a
/// prototype's own tree is not counted): allocated by add_triangles / add_curves / add_instance before any build,
/// and resident during every build and render over the scene.
size_t estimate_scene_bytes(const Scene& scene);

/// Floats per pixel of a render's film: the sums (RGBA; with AOVs also depth, depth count, normal, albedo;
/// with the denoising features their albedo and normal).
inline constexpr size_t film_channels(bool aovs, bool denoising_features = false) {
    return (aovs ? 12 : 4) + (denoising_features ? 6 : 0);
}
/// Copies of the film alive at once: the sums, the resolved image and the array handed to Python.
inline constexpr size_t kFilmCopies = 3;
/// Bytes of a render's film: width * height * film_channels * kFilmCopies floats.
size_t estimate_film_bytes(int width, int height, bool aovs, bool denoising_features = false);

/// Bytes per reference of estimate_build_bytes.
inline constexpr size_t kEstimateBytesPerReference = 160;
/// Bytes per instance reference of estimate_build_bytes.
inline constexpr size_t kEstimateBytesPerInstanceReference = 640;
/// Bytes of estimate_build_bytes independent of the scene (node pools, the root's arrays).
inline constexpr size_t kEstimateFixedBytes = 64 * 1024;

}  // namespace stbvh
