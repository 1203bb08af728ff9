#pragma once
/// \file The interface every acceleration structure (STBVH, per-segment baseline, brute force) offers.

#include <cstdint>
#include <memory>
#include <string>

#include "stbvh/math/ray.h"
#include "stbvh/motion/scene.h"
#include "stbvh/motion/scene_bounds.h"

namespace stbvh {

/// Figures of a built acceleration structure. Byte counts exclude the shared vertex data
/// (`geometry_bytes` reports that apart).
struct AccelStats {
    size_t bytes = 0;             ///< nodes + leaf primitive lists + index arrays
    size_t geometry_bytes = 0;    ///< shared vertex and index data of the scene
    size_t nodes = 0;             ///< inner nodes of all kinds
    size_t static_nodes = 0;      ///< inner nodes whose children do not move (boxes only)
    size_t spatial_nodes = 0;     ///< inner nodes with linear bounds, without time intervals
    size_t temporal_nodes = 0;    ///< spatial-temporal inner nodes
    size_t leaves = 0;            ///< leaf nodes
    size_t leaf_refs = 0;         ///< primitive references in leaves (duplicates across time included)
    size_t trees = 0;             ///< number of trees (per_segment builds one per global segment)
    double sah_cost = 0.0;        ///< MBSAH cost of the final tree(s), C_T = C_I = 1, relative to the half area
                                  ///< of the scene's box over the whole time range (one scale for every method)
    double build_seconds = 0.0;   ///< wall time of the build
    size_t peak_build_bytes = 0;  ///< most memory held at once during the build: references + tree, or the tree
                                  ///< twice while it is copied into its final layout (bvh.h)
    size_t peak_reference_bytes = 0;  ///< most build references (PrimRef arrays) held at once while building one tree
    size_t primitives = 0;        ///< primitives in the scene
    size_t segments = 0;          ///< motion segments in the scene (a static primitive counts one)
    size_t prototypes = 0;        ///< distinct prototypes the scene's instances use
    size_t instances = 0;         ///< instance geometries
    size_t transform_samples = 0; ///< transform samples over all instances
    size_t instance_bytes = 0;    ///< instance data (transform samples, cached transforms), part of geometry_bytes
    size_t prototype_bytes = 0;   ///< each distinct prototype once: its acceleration structure and geometry
};

/// An acceleration structure over a shared, immutable scene.
class Accel {
   public:
    virtual ~Accel() = default;
    /// Closest hit along the ray in [ray.tnear, ray.tfar] at ray.time; returns true and fills `hit` if any.
    virtual bool intersect(const Ray& ray, Hit& hit) const = 0;
    /// True if anything is hit in [ray.tnear, ray.tfar] at ray.time.
    virtual bool occluded(const Ray& ray) const = 0;
    /// The scene it was built over.
    const Scene& scene() const { return *scene_; }
    /// Shared ownership of the scene (for keeping it alive from Python).
    const std::shared_ptr<const Scene>& scene_ptr() const { return scene_; }
    /// Figures from the build.
    const AccelStats& stats() const { return stats_; }
    /// Box of the whole scene at every time (bounds an instance of this structure in its own space).
    const BBox3f& bounds() const { return bounds_; }

   protected:
    explicit Accel(std::shared_ptr<const Scene> scene) : scene_(std::move(scene)), bounds_(scene_bounds(*scene_)) {}
    std::shared_ptr<const Scene> scene_;
    BBox3f bounds_;
    AccelStats stats_;
};

}  // namespace stbvh
