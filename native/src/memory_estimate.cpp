// Memory estimates: the memory-limit checks of Scene.build (scene + build) and of render (scene + tree + film)
// compare these with the limit before allocating.

#include "stbvh/builder/memory_estimate.h"

#include <algorithm>

namespace stbvh {

size_t estimate_build_bytes(const Scene& scene, const BuildConfig& config) {
    if (config.method == BuildMethod::Brute) return 0;  // brute force keeps only the scene
    const size_t trees = config.method == BuildMethod::PerSegment ? scene.max_segments() : 1;
    size_t bytes = 0;
    for (const MotionGeometry& g : scene.geometries) {
        const size_t per_prim = trees > 1 ? trees : std::max<size_t>(g.segments(), 1);
        size_t refs = size_t(g.num_prims) * per_prim;
        // Spatial splits add at most (spatial_budget - 1) references per primitive to each tree.
        if (config.spatial_splits) refs += size_t(double(std::max(config.spatial_budget - 1.0f, 0.0f)) * double(g.num_prims)) * trees;
        bytes += refs * (g.type == GeometryType::Instance ? kEstimateBytesPerInstanceReference : kEstimateBytesPerReference);
    }
    return bytes + kEstimateFixedBytes;
}

size_t estimate_scene_bytes(const Scene& scene) {
    size_t bytes = scene.geometry_bytes() + scene.geometries.size() * sizeof(MotionGeometry);
    for (const MotionGeometry& g : scene.geometries)
        bytes += g.material_ids.size() * sizeof(uint32_t) + g.corner_normals.size() * sizeof(Vec3f) +
                 (g.corner_uvs.size() + g.corner_attributes.size()) * sizeof(float);
    return bytes;
}

size_t estimate_film_bytes(int width, int height, bool aovs, bool denoising_features) {
    return size_t(std::max(width, 0)) * size_t(std::max(height, 0)) * film_channels(aovs, denoising_features) *
           kFilmCopies * sizeof(float);
}

}  // namespace stbvh
