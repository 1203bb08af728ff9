// estimate_build_bytes: the memory-limit check of Scene.build compares this with the limit before building.

#include "stbvh/builder/memory_estimate.h"

#include <algorithm>

namespace stbvh {

size_t estimate_build_bytes(const Scene& scene, const BuildConfig& config) {
    if (config.method == BuildMethod::Brute) return 0;  // brute force keeps only the scene
    const size_t trees = config.method == BuildMethod::PerSegment ? scene.max_segments() : 1;
    size_t refs = 0;
    for (const MotionGeometry& g : scene.geometries) {
        const size_t per_prim = trees > 1 ? trees : std::max<size_t>(g.segments(), 1);
        refs += size_t(g.num_prims) * per_prim;
    }
    return refs * kEstimateBytesPerReference + kEstimateFixedBytes;
}

}  // namespace stbvh
