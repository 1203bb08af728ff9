/// \file One side of traverse_ab (run.sh compiles it twice): the old side against the native/include of another
/// git revision with -Dstbvh=stbvh_old, so every inline function of that revision (traversal, node test, leaf and
/// triangle tests) lives in its own namespace beside the worktree's; the new side against the worktree's headers.
/// Both sides are the same code in their own translation unit, so the compiler inlines and places them alike (with
/// the new side compiled inside traverse_ab.cpp, identical code measured 0.97-1.02x). The scene and tree come
/// through void pointers: the two revisions must agree on the layout of Scene, Bvh<8>, Ray and Hit (traverse_ab
/// checks that the hits agree byte for byte, which a layout mismatch breaks). TRAVERSE_AB_FN names the function.
#include "stbvh/geometry/leaf_intersector.h"
#include "stbvh/traverse/traverse.h"

extern "C" bool TRAVERSE_AB_FN(const void* scene, const void* bvh, const void* ray, void* hit) {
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
