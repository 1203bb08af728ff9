#pragma once
/// \file The one check of a scene before it is built: every builder and query assumes what this proves.

#include "stbvh/motion/scene.h"

namespace stbvh {

/// Throws std::invalid_argument naming the geometry and first bad element if the scene breaks an
/// invariant: steps >= 1; arrays sized steps * vertices and prims * corners; indices in range; finite
/// positions (and radii >= 0 for curves); 0 <= t_begin < t_end <= 1. Linear in the scene size.
void check_scene(const Scene& scene);

}  // namespace stbvh
