// The three acceleration structures behind one interface: STBVH, per-segment linear BVHs, brute force.

#include "stbvh/builder/build_accel.h"

#include <tbb/task_arena.h>

#include <chrono>
#include <stdexcept>
#include <unordered_set>

#include "stbvh/builder/mbsah_builder.h"
#include "stbvh/bvh/bvh_stats.h"
#include "stbvh/geometry/leaf_intersector.h"
#include "stbvh/motion/scene_check.h"
#include "stbvh/traverse/traverse.h"

namespace stbvh {

BuildMethod parse_build_method(const std::string& name) {
    if (name == "stbvh") return BuildMethod::Stbvh;
    if (name == "per_segment") return BuildMethod::PerSegment;
    if (name == "brute") return BuildMethod::Brute;
    throw std::invalid_argument("method must be 'stbvh', 'per_segment' or 'brute', got '" + name + "'");
}

const char* build_method_name(BuildMethod m) {
    switch (m) {
        case BuildMethod::Stbvh: return "stbvh";
        case BuildMethod::PerSegment: return "per_segment";
        case BuildMethod::Brute: return "brute";
    }
    return "?";
}

namespace {

size_t scene_segments(const Scene& scene) {
    size_t s = 0;
    for (const auto& g : scene.geometries) s += size_t(g.num_prims) * std::max(g.segments(), 1u);
    return s;
}

/// Instance figures of a scene: every distinct prototype counted once.
void add_instance_stats(const Scene& scene, AccelStats& st) {
    std::unordered_set<const Accel*> seen;
    for (const Instance& inst : scene.instances) {
        st.transform_samples += inst.samples.size();
        const Accel* p = inst.prototype.get();
        if (!seen.insert(p).second) continue;
        st.prototype_bytes += p->stats().bytes + p->stats().geometry_bytes + p->stats().prototype_bytes;
    }
    st.instances = scene.instances.size();
    st.prototypes = seen.size();
    st.instance_bytes = scene.instance_bytes();
}

/// One or more N-wide trees; a ray uses tree floor(time * trees) (one tree for the STBVH).
template <int N>
class TreeAccel final : public Accel {
   public:
    TreeAccel(std::shared_ptr<const Scene> scene, const BuildConfig& config) : Accel(std::move(scene)) {
        const auto start = std::chrono::steady_clock::now();
        BuildConfig cfg = config;
        const Scene& s = *scene_;
        const uint32_t trees = config.method == BuildMethod::PerSegment ? s.max_segments() : 1;
        if (config.method == BuildMethod::PerSegment) cfg.temporal_splits = false;
        auto tree_range = [trees](uint32_t k) {
            return trees == 1 ? TimeRange(0.0f, 1.0f) : TimeRange(float(k) / float(trees), float(k + 1) / float(trees));
        };
        for (uint32_t k = 0; k < trees; ++k) {
            const TimeRange range = tree_range(k);
            MemoryCounter total;             // this tree's references and the tree as it is written
            MemoryCounter counter(&total);   // this tree's temporary references
            MbsahBuilder<N> builder(s, cfg, counter);
            trees_.push_back(builder.build(range));
            // Peak while building tree k: the trees before it, plus the most this build held at once.
            stats_.peak_build_bytes = std::max(stats_.peak_build_bytes, stats_.bytes + builder.peak_bytes());
            stats_.peak_reference_bytes = std::max(stats_.peak_reference_bytes, counter.peak());
            stats_.bytes += trees_.back().bytes();
        }
        stats_.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        // Statistics walk every tree: outside the timed build.
        double cost = 0.0;
        for (uint32_t k = 0; k < trees; ++k) {
            const TreeFigures f = tree_figures(s, trees_[k], tree_range(k));
            stats_.spatial_nodes += f.spatial;
            stats_.static_nodes += f.static_nodes;
            stats_.temporal_nodes += f.temporal;
            stats_.leaves += f.leaves;
            stats_.leaf_refs += f.leaf_refs;
            cost += f.cost;
        }
        stats_.trees = trees;
        stats_.nodes = stats_.static_nodes + stats_.spatial_nodes + stats_.temporal_nodes;
        // One normalization for every structure of a scene (the scene's box over the whole time range), so that
        // per_segment's trees and one STBVH compare: normalizing each tree by its own root would credit a tree
        // whose root is large (an STBVH root over a whole arc of motion) with a small cost.
        const double scene_area = double(bounds_.half_area());
        stats_.sah_cost = scene_area > 0.0 ? cost / scene_area : 0.0;
        stats_.geometry_bytes = s.geometry_bytes();
        stats_.primitives = s.num_prims();
        stats_.segments = scene_segments(s);
        add_instance_stats(s, stats_);
    }

    bool intersect(const Ray& ray, Hit& hit) const override {
        const Bvh<N>& bvh = tree_for(ray.time);
        LeafIntersector leaf(*scene_, bvh.base(), ray);
        hit = Hit{};
        traverse_closest(bvh, ray, [&](NodeRef ref, float) { return leaf.closest(ref, hit); });
        return hit.valid();
    }

    bool occluded(const Ray& ray) const override {
        const Bvh<N>& bvh = tree_for(ray.time);
        LeafIntersector leaf(*scene_, bvh.base(), ray);
        return traverse_any(bvh, ray, [&](NodeRef ref) { return leaf.any(ref); });
    }

    /// The trees (one for the STBVH); for tests and statistics.
    const std::vector<Bvh<N>>& trees() const { return trees_; }

   private:
    /// Tree k covers [k/K, (k+1)/K]; compare against the same float boundaries the build used.
    const Bvh<N>& tree_for(float time) const {
        const size_t K = trees_.size();
        if (K == 1) return trees_[0];
        size_t k = std::min(size_t(std::max(0.0f, time) * float(K)), K - 1);
        if (k > 0 && time < float(k) / float(K)) --k;
        if (k + 1 < K && time >= float(k + 1) / float(K)) ++k;
        return trees_[k];
    }
    std::vector<Bvh<N>> trees_;
};

/// Every primitive tested: the reference in tests.
class BruteAccel final : public Accel {
   public:
    explicit BruteAccel(std::shared_ptr<const Scene> scene) : Accel(std::move(scene)) {
        stats_.geometry_bytes = scene_->geometry_bytes();
        stats_.primitives = scene_->num_prims();
        stats_.segments = scene_segments(*scene_);
        add_instance_stats(*scene_, stats_);
    }
    bool intersect(const Ray& ray, Hit& hit) const override {
        const LeafRay lr(ray);
        hit = Hit{};
        for (uint32_t g = 0; g < scene_->geometries.size(); ++g)
            for (uint32_t p = 0; p < scene_->geometries[g].num_prims; ++p) intersect_prim(*scene_, {g, p}, lr, hit);
        return hit.valid();
    }
    bool occluded(const Ray& ray) const override {
        const LeafRay lr(ray);
        for (uint32_t g = 0; g < scene_->geometries.size(); ++g)
            for (uint32_t p = 0; p < scene_->geometries[g].num_prims; ++p)
                if (occluded_prim(*scene_, {g, p}, lr)) return true;
        return false;
    }
};

}  // namespace

std::unique_ptr<Accel> build_accel(std::shared_ptr<const Scene> scene, const BuildConfig& config) {
    if (!scene) throw std::invalid_argument("scene is null");
    check_scene(*scene);
    if (config.width != 4 && config.width != 8)
        throw std::invalid_argument("width must be 4 or 8, got " + std::to_string(config.width));
    if (!(config.theta >= 0.0f) || !(config.lambda > 0.0f))
        throw std::invalid_argument("theta must be >= 0 and lambda > 0");
    if (config.min_leaf_size < 1 || config.max_leaf_size < config.min_leaf_size ||
        size_t(config.max_leaf_size) > NodeRef::kMaxLeafCount)
        throw std::invalid_argument("need 1 <= min_leaf_size <= max_leaf_size <= 4194303");
    if (config.sequential_min_refs < 1) throw std::invalid_argument("sequential_min_refs must be >= 1");
    if (config.leaf_count_limit < 1) throw std::invalid_argument("leaf_count_limit must be >= 1");
    if (config.sah_block_size < 1 || config.sah_block_size > 64) throw std::invalid_argument("sah_block_size must be in [1, 64]");
    if (config.max_bins < 2 || config.max_bins > kMaxBins) throw std::invalid_argument("max_bins must be in [2, 32]");
    if (config.max_depth < 1 || config.max_depth > 120) throw std::invalid_argument("max_depth must be in [1, 120]");
    if (!(config.spatial_budget >= 1.0f && config.spatial_budget <= 16.0f) || !(config.spatial_alpha >= 0.0f && config.spatial_alpha <= 1.0f) ||
        !(config.spatial_node_overlap >= 0.0f && config.spatial_node_overlap <= 1.0f))
        throw std::invalid_argument("need 1 <= spatial_budget <= 16, 0 <= spatial_alpha <= 1 and 0 <= spatial_node_overlap <= 1");
    if (config.spatial_min_refs < 2) throw std::invalid_argument("spatial_min_refs must be >= 2");
    if (config.method == BuildMethod::Brute) return std::make_unique<BruteAccel>(std::move(scene));

    auto build = [&]() -> std::unique_ptr<Accel> {
        if (config.width == 4) return std::make_unique<TreeAccel<4>>(scene, config);
        return std::make_unique<TreeAccel<8>>(scene, config);
    };
    if (config.threads > 0) {
        tbb::task_arena arena(config.threads);
        return arena.execute(build);
    }
    return build();
}

}  // namespace stbvh
