/// \file The "old" side of traverse_ab when it compares whole header trees (run.sh): compiled against the
/// native/include of another git revision with -Dstbvh=stbvh_old, so every inline function of that revision
/// (traversal, node test, leaf and triangle tests) lives in its own namespace beside the worktree's. The scene
/// and tree come from the new side through void pointers: the two revisions must agree on the layout of Scene,
/// Bvh<8>, Ray and Hit (run.sh's callers check that the hits agree byte for byte, which a layout mismatch breaks).
#include "stbvh/geometry/leaf_intersector.h"
#include "stbvh/traverse/traverse.h"

extern "C" bool traverse_ab_old_intersect(const void* scene, const void* bvh, const void* ray, void* hit) {
    using namespace stbvh;
    const Scene& s = *static_cast<const Scene*>(scene);
    const Bvh<8>& b = *static_cast<const Bvh<8>*>(bvh);
    const Ray& r = *static_cast<const Ray*>(ray);
    Hit& h = *static_cast<Hit*>(hit);
    LeafIntersector leaf(s, b.base(), r);
    h = Hit{};
    traverse_closest(b, r, [&](NodeRef ref, float) { return leaf.closest(ref, h); });
    return h.valid();
}
