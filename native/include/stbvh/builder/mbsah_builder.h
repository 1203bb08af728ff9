#pragma once
/// \file The STBVH builder (paper, algorithm 1) producing N-wide nodes directly: a node starts with one
/// child holding the whole set, and the child of largest area is split (object, temporal or, for static
/// triangles, spatial split, by the MBSAH) until N children exist. Children that used a temporal split, or
/// whose range shrank, make the node spatial-temporal. Subtrees are built in parallel with TBB, each written in the
/// tree's final depth-first order into its own buffer (tree_pieces.h), which the end of the build copies into the
/// tree's memory once. With BuildConfig::sequential_temporal (lazy intervals, whose leaf or node kind is known only
/// after their siblings are built) the tree is built into per-kind arrays and moved into that order afterwards
/// (depth_first_layout.h).

#include <tbb/concurrent_vector.h>
#include <tbb/task_group.h>

#include <algorithm>

#include "stbvh/builder/build_config.h"
#include "stbvh/builder/object_split.h"
#include "stbvh/builder/parallel_partition.h"
#include "stbvh/builder/root_refs.h"
#include "stbvh/builder/kway_temporal_split.h"
#include "stbvh/builder/spatial_split.h"
#include "stbvh/builder/temporal_split.h"
#include "stbvh/bvh/bvh.h"
#include "stbvh/builder/depth_first_layout.h"
#include "stbvh/builder/tree_pieces.h"

namespace stbvh {

/// Builds one Bvh<N> over all primitives of a scene for a time range.
template <int N>
class MbsahBuilder {
   public:
    MbsahBuilder(const Scene& scene, const BuildConfig& config, MemoryCounter& counter)
        : scene_(scene), config_(config), counter_(counter) {}

    /// Build over `range` (the whole shutter for the STBVH, one global segment for per_segment).
    Bvh<N> build(TimeRange range) {
        BuildSet root;
        root.range = range;
        root.refs = std::make_shared<PrimRefVector>(CountingAllocator<PrimRef>(&counter_));
        const TimeRange alive = make_root_refs(scene_, range, config_.count_linear_motion_once, *root.refs);
        root.end = root.refs->size();
        root.info = compute_set_info(scene_, root.data(), root.size());
        if (config_.spatial_splits) root.spare = size_t(double(std::max(config_.spatial_budget - 1.0f, 0.0f)) * double(root.size()));
        min_overlap_ = config_.spatial_alpha * root.info.lbounds.center_box().half_area();

        Bvh<N> bvh;
        bvh.root_range = alive;
        if (root.size() == 0) return bvh;
        bvh.root_bounds = root.info.lbounds.global(range);
        const Split split = find_split(root, 0);
        if (!arrays_then_layout()) {
            std::unique_ptr<Piece> piece = split.kind == Split::Leaf ? leaf_piece(root) : node_piece(std::move(root), split, 0);
            root.refs.reset();
            bvh.root = assemble_pieces(std::move(piece), bvh, assembly_peak_);
            return bvh;
        }
        bvh.root = split.kind == Split::Leaf ? make_large_leaf(root) : build_node(std::move(root), split, 0);
        tree_bytes_ = arrays_.bytes();
        bvh.root = depth_first_layout(arrays_, bvh.root, bvh, layout_extra_bytes_);
        return bvh;
    }

    /// Most bytes the build held at once: references, the tree as written so far (its buffers), and, while the
    /// tree is copied into its memory, the copied part and the buffers not yet copied. (With sequential_temporal:
    /// the references' peak plus the whole tree, or two copies of the tree while it moves to depth-first order.)
    size_t peak_bytes() const {
        if (!arrays_then_layout()) return std::max(tree_counter().peak(), assembly_peak_);
        return std::max(counter_.peak() + tree_bytes_, tree_bytes_ + layout_extra_bytes_);
    }

   private:
    /// True if the tree is built into per-kind arrays and moved into depth-first order afterwards (lazy intervals,
    /// or BuildConfig::write_in_final_order off), not written in final order.
    bool arrays_then_layout() const { return config_.sequential_temporal || !config_.write_in_final_order; }

    /// How a set is to be handled.
    struct Split {
        enum Kind { Leaf, Object, Temporal, KWay, Spatial, Median } kind = Leaf;
        ObjectSplit object;
        SpatialSplit spatial;
        float time = 0.0f;
        KWaySplit kway;
        /// For a Leaf: the kind the cheapest split has (its object, time or kway fields are set), used when
        /// the node splits this child anyway to fill a slot; the same split a search without the leaf
        /// option finds, kept so the search does not run twice.
        Kind fill = Median;
    };
    struct Child {
        BuildSet set;
        Split split;
        /// An interval of a sequential temporal split (BuildConfig::sequential_temporal): `set` is its parent's slice
        /// with the interval's range; the slice is re-bounded in place (rebound_in_place) and the child's split found
        /// only when the child is built, after the earlier intervals' subtrees, which only permute and re-bound
        /// references inside the slice, so it still holds every primitive.
        bool lazy = false;
    };

    /// Fewest and most primitives of a leaf of `set`: the config's, or 1 and 1 where the set holds an instance
    /// (a leaf's instances are each entered, transformed and box-tested by every ray that reaches the leaf; Embree's
    /// instance builders use leaves of one instance too).
    size_t min_leaf(const BuildSet& set) const { return set.info.instances ? 1 : size_t(config_.min_leaf_size); }
    size_t max_leaf(const BuildSet& set) const { return set.info.instances ? 1 : size_t(config_.max_leaf_size); }

    /// True if a set may be split at all (more than min_leaf primitives, above the depth limit).
    bool splittable(const BuildSet& set, int depth) const {
        return set.size() > min_leaf(set) && depth < config_.max_depth;
    }

    /// True if a temporal split of `set` makes lazy intervals (BuildConfig::sequential_temporal), not arrays.
    bool sequential(const BuildSet& set) const {
        return config_.sequential_temporal && set.size() >= size_t(config_.sequential_min_refs);
    }

    /// The MBSAH decision of algorithm 1 (lines 2-10), with forced splits for oversized leaves. When a leaf
    /// wins, Split::fill names the cheapest split (what a search without the leaf option returns).
    Split find_split(const BuildSet& set, int depth) const {
        Split s;
        const size_t n = set.size();
        if (!splittable(set, depth)) return s;
        const float wa = set.weighted_area();
        const float leaf_cost = config_.intersection_cost * sah_blocks(set.info.segments, config_.sah_block_size) * wa;
        const float base = config_.traversal_cost * wa;
        constexpr float kInf = std::numeric_limits<float>::infinity();

        // `best` includes the leaf (when allowed), `fill_best` does not; split data is shared (the leaf has none).
        const float leaf = n <= max_leaf(set) ? leaf_cost : kInf;
        float best = leaf, fill_best = kInf;
        typename Split::Kind fill = Split::Median;
        auto offer = [&](typename Split::Kind kind, float cost) {
            if (!(cost < fill_best)) return false;
            fill_best = cost, fill = kind;
            if (cost < best) best = cost;
            return true;
        };
        const ObjectSplit os = find_object_split(set, config_.max_bins, config_.sah_block_size);
        const float object_cost = os.valid() ? base + config_.intersection_cost * os.cost * set.range.size() : kInf;
        if (offer(Split::Object, object_cost)) s.object = os;
        // SBVH: cut space where the object split's halves overlap (static triangles, within the duplication budget).
        if (set.spare > 0 && set.info.static_triangles && n >= size_t(config_.spatial_min_refs)) {
            const SpatialSplit ss = find_spatial_split(scene_, set, os, min_overlap_, config_.spatial_node_overlap, config_.sah_block_size);
            if (ss.valid() && offer(Split::Spatial, base + config_.intersection_cost * ss.cost * set.range.size())) s.spatial = ss;
        }

        if (config_.temporal_splits && !(object_cost < config_.theta * leaf_cost) &&
            set.range.size() > 1.01f * set.info.min_segment_size) {
            const TemporalSplit ts = find_temporal_split(scene_, set, config_.sah_block_size, config_.count_linear_motion_once);
            if (ts.valid() && offer(Split::Temporal, config_.lambda * (base + config_.intersection_cost * ts.cost)))
                s.time = ts.time;
            // Neither pays: look one level further, at k intervals (fast multi-turn motion).
            if (fill != Split::Temporal && config_.kway_temporal >= 2 && n > size_t(config_.max_leaf_size) &&
                !(object_cost < config_.kway_theta * leaf_cost)) {
                const KWayCosts costs{config_.traversal_cost, config_.intersection_cost, config_.sah_block_size, config_.max_bins,
                                      config_.count_linear_motion_once};
                PrimRefVector scratch{CountingAllocator<PrimRef>(&counter_)};
                scratch.reserve(n);
                const KWaySplit ks = find_kway_temporal_split(scene_, set, std::min(config_.kway_temporal, N), costs, scratch);
                // Against the object split seen just as far ahead (both sides' next level), not its one-level cost.
                const float ahead = os.valid() ? base + object_lookahead_cost(scene_, set, os, costs, scratch) : fill_best;
                const float kway_cost = config_.lambda * (base + ks.cost);
                if (ks.valid() && kway_cost < ahead && offer(Split::KWay, kway_cost)) s.kway = ks;
            }
        }
        s.fill = fill;
        s.kind = best < leaf ? fill : Split::Leaf;
        if (s.kind == Split::Leaf && n > max_leaf(set)) s.kind = Split::Median;
        return s;
    }

    /// Sets smaller than this partition and take their sides' figures in one serial pass; larger ones in one
    /// parallel in-place pass (parallel_partition.h).
    static constexpr size_t kSerialPartition = 8192;

    /// Split a child into two (either side may be empty after a temporal split).
    void perform(Child& c, BuildSet& a, BuildSet& b) {
        BuildSet& set = c.set;
        if (c.split.kind == Split::Spatial) return perform_spatial_split(scene_, set, c.split.spatial, &counter_, a, b);
        if (c.split.kind == Split::Temporal) {
            perform_temporal_split(scene_, set, c.split.time, &counter_, config_.count_linear_motion_once, a, b);
            share_spare(set.spare, a, b);
            return;
        }
        PrimRef* begin = set.data();
        PrimRef* end = begin + set.size();
        PrimRef* mid;
        const bool object = c.split.kind == Split::Object;
        const ObjectSplit& os = c.split.object;
        auto left = [&](const PrimRef& p) { return os.bin_of(p) < os.pos; };
        // One pass: sides and figures; large sets in parallel and in place.
        auto partition = [&](auto static_bounds) {
            constexpr bool kStatic = decltype(static_bounds)::value;
            if (set.size() < kSerialPartition) return partition_with_info<kStatic>(scene_, begin, end, left, a.info, b.info);
            return begin + parallel_partition_with_info<kStatic>(scene_, begin, set.size(), left, a.info, b.info);
        };
        if (object) {
            mid = set.info.static_bounds ? partition(std::true_type{}) : partition(std::false_type{});
        } else {
            mid = begin + set.size() / 2;  // median split of the list (all centres coincide, or too many for a leaf)
        }
        const size_t nl = size_t(mid - begin);
        a.refs = b.refs = set.refs;
        a.range = b.range = set.range;
        a.begin = set.begin, a.end = set.begin + nl;
        b.begin = set.begin + nl, b.end = set.end;
        share_spare(set.spare, a, b);
        if (object) return;  // the partition took the figures
        a.info = compute_set_info(scene_, a.data(), a.size());
        b.info = compute_set_info(scene_, b.data(), b.size());
    }

    /// Share a set's duplication budget between its two halves in proportion to their sizes.
    static void share_spare(size_t spare, BuildSet& a, BuildSet& b) {
        const size_t n = a.size() + b.size();
        a.spare = n ? size_t(double(spare) * double(a.size()) / double(n)) : 0;
        b.spare = spare - a.spare;
    }

    /// Replace child `pick` by the intervals of its k-way split (as many as the node has room for: every
    /// stride-th cut when there are more); empty intervals are dropped. Returns the new child count.
    int perform_kway(Child* children, int pick, int count, int depth) {
        const KWaySplit& ks = children[pick].split.kway;
        const int room = N - count + 1, stride = (ks.count + room - 1) / room;
        float times[kMaxKWay + 1];
        int parts = 0;
        times[0] = ks.times[0];
        for (int i = stride; i < ks.count; i += stride) times[++parts] = ks.times[i];
        times[++parts] = ks.times[ks.count];
        if (sequential(children[pick].set)) return split_lazily(children, pick, count, times, parts, depth);
        BuildSet sets[kMaxKWay];
        const size_t spare = children[pick].set.spare;
        perform_kway_temporal_split(scene_, children[pick].set, times, parts, &counter_, config_.count_linear_motion_once, sets);
        bool placed = false;
        for (int i = 0; i < parts; ++i) {
            if (sets[i].size() == 0) continue;
            Child& c = placed ? children[count++] : children[pick];
            placed = true;
            c.set = std::move(sets[i]);
            c.set.spare = spare / size_t(parts);
            c.split = find_split(c.set, depth + 1);
        }
        return count;
    }

    /// Sequential temporal split of child `pick` into `parts` intervals (times[i], times[i + 1]): the intervals after
    /// the first become lazy children over the child's slice, appended in order (build_node builds lazy children
    /// in reverse: a slice nested in another's first interval is done before the outer slice is re-bounded). The
    /// first interval is re-bounded in place at once, so the node can split it further. Returns the new count.
    int split_lazily(Child* children, int pick, int count, const float* times, int parts, int depth) {
        Child& first = children[pick];
        for (int i = 1; i < parts; ++i) {
            Child& c = children[count++];
            c.set = first.set;
            c.set.range = TimeRange(times[i], times[i + 1]);
            c.lazy = true;
        }
        first.set.range = TimeRange(times[0], times[1]);
        rebound_in_place(scene_, first.set, config_.count_linear_motion_once);
        first.split = find_split(first.set, depth + 1);  // an empty first interval (dead time) becomes an empty leaf
        return count;
    }

    /// True if a leaf of these primitives can store them inline as static triangles: every one a triangle of a
    /// one-step geometry that lives over the whole shutter and is visible to every ray kind (no lifetime or
    /// visibility test, no segment lookup needed).
    bool inline_static_triangles(const PrimRef* refs, size_t n) const { return all_triangles_with_steps(refs, n, 1); }

    /// True if every primitive is a triangle of a geometry with `steps` time steps over the whole shutter, visible
    /// to every ray kind (for two steps the segment fraction is then the ray time: segment_rule(t, 0, 1, 1)).
    bool all_triangles_with_steps(const PrimRef* refs, size_t n, uint32_t steps) const {
        for (size_t i = 0; i < n; ++i) {
            const MotionGeometry& g = scene_.geometries[refs[i].geom_id];
            if (g.type != GeometryType::Triangles || g.steps != steps || g.time_range.lower != 0.0f || g.time_range.upper != 1.0f ||
                g.visibility != 0xFFFFFFFFu || (steps == 2 && g.time_scale != 1.0f))
                return false;
        }
        return true;
    }

    NodeRef make_leaf(const BuildSet& set) {
        const size_t n = set.size();
        if (n == 0) return NodeRef::empty();
        if (config_.progress) config_.progress->prims_done.fetch_add(n, std::memory_order_relaxed);
        if (config_.inline_static_triangles && inline_static_triangles(set.data(), n)) return make_triangle_leaf(set.data(), n);
        if (config_.inline_two_step_triangles && all_triangles_with_steps(set.data(), n, 2))
            return make_two_step_triangle_leaf(set.data(), n);
        auto it = arrays_.prims.grow_by(n);
        const size_t first = size_t(it - arrays_.prims.begin());
        const PrimRef* refs = set.data();
        for (size_t i = 0; i < n; ++i, ++it) {
            const MotionGeometry& g = scene_.geometries[refs[i].geom_id];
            PrimEntry e{refs[i].geom_id, refs[i].prim_id};
            for (uint32_t c = 0; c < g.verts_per_prim(); ++c) e.v[c] = g.vertex(refs[i].prim_id, c);
            *it = e;
        }
        return NodeRef::leaf(first, n);
    }

    /// A leaf, or, if the set has more primitives than one leaf reference can count (a set forced into a leaf at
    /// the depth limit), a node over N slices of it, each again a (large) leaf, as Embree's createLargeLeaf.
    /// Every slice keeps the whole set's bounds (conservative; such sets are rare).
    NodeRef make_large_leaf(const BuildSet& set) {
        const size_t n = set.size(), limit = std::min<size_t>(config_.leaf_count_limit, NodeRef::kMaxLeafCount);
        if (n <= limit) return make_leaf(set);
        const LBBox3f global = set.info.lbounds.global(set.range);
        bool moving = false;
        for (int a = 0; a < 3; ++a)
            moving |= global.bounds0.lower[a] != global.bounds1.lower[a] || global.bounds0.upper[a] != global.bounds1.upper[a];
        NodeRef refs[N];
        const size_t slice = (n + N - 1) / N;
        for (int i = 0; i < N; ++i) {
            BuildSet sub = set;
            sub.begin = std::min(set.end, set.begin + size_t(i) * slice);
            sub.end = std::min(set.end, sub.begin + slice);
            refs[i] = make_large_leaf(sub);
        }
        if (moving) {
            auto it = arrays_.spatial_nodes.grow_by(1);
            it->clear();
            for (int i = 0; i < N; ++i) if (!refs[i].is_empty()) it->set(i, refs[i], global);
            return NodeRef::spatial(size_t(it - arrays_.spatial_nodes.begin()));
        }
        auto it = arrays_.static_nodes.grow_by(1);
        it->clear();
        for (int i = 0; i < N; ++i) if (!refs[i].is_empty()) it->set(i, refs[i], global.bounds0);
        return NodeRef::static_node(size_t(it - arrays_.static_nodes.begin()));
    }

    /// A leaf of static triangles copied inline into blocks of four.
    NodeRef make_triangle_leaf(const PrimRef* refs, size_t n) {
        const size_t first = copy_into_blocks(arrays_.triangle_blocks, refs, n,
                                              [](Triangle4Block& block, int lane, const MotionGeometry& g, uint32_t p) {
                                                  block.tri.set(lane, g.position(0, g.vertex(p, 0)), g.position(0, g.vertex(p, 1)),
                                                                g.position(0, g.vertex(p, 2)));
                                              });
        return NodeRef::leaf_triangles(first, n);
    }

    /// A leaf of two-step triangles copied inline (both steps) into blocks of four.
    NodeRef make_two_step_triangle_leaf(const PrimRef* refs, size_t n) {
        const size_t first = copy_into_blocks(arrays_.two_step_blocks, refs, n,
                                              [](Triangle4TwoStepBlock& block, int lane, const MotionGeometry& g, uint32_t p) {
                                                  for (uint32_t k = 0; k < 2; ++k)
                                                      block.step[k].set(lane, g.position(k, g.vertex(p, 0)), g.position(k, g.vertex(p, 1)),
                                                                        g.position(k, g.vertex(p, 2)));
                                              });
        return NodeRef::leaf_two_step_triangles(first, n);
    }

    /// Append blocks of four lanes for `n` triangle references to `blocks` and return the first block's index;
    /// `set_lane(block, lane, geometry, prim)` copies one triangle's vertices, unused lanes get invalid ids.
    template <class Blocks, class SetLane>
    size_t copy_into_blocks(Blocks& blocks, const PrimRef* refs, size_t n, SetLane set_lane) {
        auto it = blocks.grow_by((n + 3) / 4);
        const size_t first = size_t(it - blocks.begin());
        fill_blocks(it, refs, n, set_lane);
        return first;
    }

    /// The children of the node for a set that is to be split (algorithm 1, lines 14-25, N-wide): fills `children`
    /// and returns their count; `temporal` is set if the node is spatial-temporal. Free slots are filled as Embree
    /// does: the child of largest area is split even if it would be a cheap leaf, since a slot of an existing node
    /// costs nothing; each child then decides leaf or node for itself.
    int make_children(BuildSet&& set, const Split& split, int depth, Child* children, bool& temporal) {
        if (config_.progress && config_.progress->cancel.load(std::memory_order_relaxed)) throw BuildCancelled();
        const TimeRange range = set.range;
        int count = 1;
        children[0] = {std::move(set), split};
        temporal = false;
        while (count < N) {
            int pick = -1;
            float best_area = -1.0f;
            for (int i = 0; i < count; ++i) {
                if (children[i].lazy || !splittable(children[i].set, depth + 1)) continue;
                const float area = children[i].set.info.lbounds.expected_half_area();
                if (area > best_area) best_area = area, pick = i;
            }
            if (pick < 0) break;
            Child& c = children[pick];
            if (c.split.kind == Split::Leaf) c.split.kind = c.split.fill;
            if (c.split.kind == Split::KWay) {
                count = perform_kway(children, pick, count, depth);
                temporal = true;
                continue;
            }
            if (c.split.kind == Split::Temporal && sequential(c.set)) {
                const float times[3] = {c.set.range.lower, c.split.time, c.set.range.upper};
                count = split_lazily(children, pick, count, times, 2, depth);
                temporal = true;
                continue;
            }
            BuildSet a, b;
            perform(c, a, b);
            temporal |= c.split.kind == Split::Temporal;
            // Empty halves (dead time) are dropped; the other half takes the slot.
            if (a.size() == 0) std::swap(a, b);
            c.set = std::move(a);
            c.split = find_split(c.set, depth + 1);
            if (b.size() != 0) {
                children[count].set = std::move(b);
                children[count].split = find_split(children[count].set, depth + 1);
                ++count;
            }
        }
        for (int i = 0; i < count; ++i) temporal |= !(children[i].set.range == range);
        // A child the depth limit keeps from splitting is a leaf (else the node's own unsplit set would recurse).
        for (int i = 0; i < count; ++i)
            if (!children[i].lazy && !splittable(children[i].set, depth + 1)) children[i].split.kind = Split::Leaf;
        return count;
    }

    /// Build the node for a set that is to be split into the per-kind arrays (sequential_temporal builds: the
    /// intervals of a large set's temporal split after the first are lazy children, not split again in this node).
    NodeRef build_node(BuildSet&& set, const Split& split, int depth) {
        Child children[N];
        bool temporal = false;
        const int count = make_children(std::move(set), split, depth, children, temporal);
        // Child bounds come from the sets (tight: re-bounded after temporal splits, paper line 25), taken as each
        // child is built (a lazy child's set exists only then).
        LBBox3f globals[N];
        TimeRange ranges[N];
        NodeRef refs[N];
        size_t total = 0;
        for (int i = 0; i < count; ++i) total += children[i].set.size();
        auto build_child = [&](int i) {
            Child& c = children[i];
            if (c.lazy) {
                rebound_in_place(scene_, c.set, config_.count_linear_motion_once);
                c.split = splittable(c.set, depth + 1) ? find_split(c.set, depth + 1) : Split{};
            }
            ranges[i] = c.set.range;
            globals[i] = c.set.info.lbounds.global(ranges[i]);
            refs[i] = c.split.kind == Split::Leaf ? make_large_leaf(c.set) : build_node(std::move(c.set), c.split, depth + 1);
            c.set.refs.reset();  // release temporal-split arrays as soon as the subtree is done
        };
        // Lazy children re-bound slices the other children live in: they come after all others, one after the
        // other, the last made first (split_lazily).
        if (total >= size_t(config_.parallel_threshold)) {
            tbb::task_group tg;
            for (int i = 0; i < count; ++i)
                if (!children[i].lazy) tg.run([&, i] { build_child(i); });
            tg.wait();
        } else {
            for (int i = 0; i < count; ++i)
                if (!children[i].lazy) build_child(i);
        }
        for (int i = count - 1; i >= 0; --i)
            if (children[i].lazy) build_child(i);
        // Interval children alive in no part of their range are empty: the others close up.
        int used = 0;
        for (int i = 0; i < count; ++i)
            if (!refs[i].is_empty()) refs[used] = refs[i], globals[used] = globals[i], ranges[used++] = ranges[i];
        if (used == 0) return NodeRef::empty();
        return make_node(refs, globals, ranges, used, temporal);
    }

    /// Allocate and fill an inner node: spatial-temporal if `temporal` (a child covers less time), else spatial if
    /// a child moves, else static.
    NodeRef make_node(const NodeRef* refs, const LBBox3f* globals, const TimeRange* ranges, int count, bool temporal) {
        const bool moving = any_moving(globals, count);
        if (temporal) {
            auto it = arrays_.temporal_nodes.grow_by(1);
            it->clear();
            for (int i = 0; i < count; ++i) it->set(i, refs[i], globals[i], ranges[i]);
            return NodeRef::temporal(size_t(it - arrays_.temporal_nodes.begin()));
        }
        if (moving) {
            auto it = arrays_.spatial_nodes.grow_by(1);
            it->clear();
            for (int i = 0; i < count; ++i) it->set(i, refs[i], globals[i]);
            return NodeRef::spatial(size_t(it - arrays_.spatial_nodes.begin()));
        }
        auto it = arrays_.static_nodes.grow_by(1);
        it->clear();
        for (int i = 0; i < count; ++i) it->set(i, refs[i], globals[i].bounds0);
        return NodeRef::static_node(size_t(it - arrays_.static_nodes.begin()));
    }

    /// True if any of the global bounds differs between t = 0 and t = 1.
    static bool any_moving(const LBBox3f* globals, int count) {
        bool moving = false;
        for (int i = 0; i < count; ++i) {
            const LBBox3f& g = globals[i];
            moving |= !(g.bounds0.lower.x == g.bounds1.lower.x && g.bounds0.lower.y == g.bounds1.lower.y &&
                        g.bounds0.lower.z == g.bounds1.lower.z && g.bounds0.upper.x == g.bounds1.upper.x &&
                        g.bounds0.upper.y == g.bounds1.upper.y && g.bounds0.upper.z == g.bounds1.upper.z);
        }
        return moving;
    }

    // ---- Writing in final order (every build without sequential_temporal; tree_pieces.h) ----
    // Without lazy children no child is empty (empty halves and intervals are dropped when the children are made),
    // and whether a child is a leaf list or a subtree, and its bounds, are known before any child is built: the
    // node's kind and size are known first, so it is reserved first, its leaf children's lists follow it, then its
    // inner children's subtrees, which is the order depth_first_layout.h gives.

    /// Most primitives one leaf reference counts.
    size_t leaf_limit() const { return std::min<size_t>(config_.leaf_count_limit, NodeRef::kMaxLeafCount); }
    /// True if child `c` is a leaf whose list follows its parent node (not a large leaf, which is a node).
    bool is_list(const Child& c) const { return c.split.kind == Split::Leaf && c.set.size() <= leaf_limit(); }
    /// First buffer size for a subtree over `n` references (grown as needed, trimmed when done).
    static size_t expected_bytes(size_t n) { return n * 16 + 1024; }
    /// Where the Pieces' buffers are counted: the joint counter of references and tree (the references' counter's
    /// parent) if there is one.
    MemoryCounter& tree_counter() const { return counter_.parent() ? *counter_.parent() : counter_; }

    /// Node kind for children with these bounds: spatial-temporal if `temporal`, else spatial if a child moves.
    static NodeRef::Kind node_kind(const LBBox3f* globals, int count, bool temporal) {
        if (temporal) return NodeRef::Temporal;
        return any_moving(globals, count) ? NodeRef::Spatial : NodeRef::Static;
    }
    static size_t kind_bytes(NodeRef::Kind kind) {
        return kind == NodeRef::Temporal ? sizeof(TemporalNode<N>) : kind == NodeRef::Spatial ? sizeof(SpatialNode<N>) : sizeof(StaticNode<N>);
    }

    /// Fill the node reserved at `unit` of `out` (as make_node fills one: cleared, then each child set).
    NodeRef write_node(TreeBuffer& out, uint64_t unit, NodeRef::Kind kind, const NodeRef* refs, const LBBox3f* globals,
                       const TimeRange* ranges, int count) {
        if (kind == NodeRef::Temporal) {
            TemporalNode<N>* node = out.at<TemporalNode<N>>(unit);
            node->clear();
            for (int i = 0; i < count; ++i) node->set(i, refs[i], globals[i], ranges[i]);
            ++out.counts.temporal_nodes;
            return NodeRef::temporal(unit);
        }
        if (kind == NodeRef::Spatial) {
            SpatialNode<N>* node = out.at<SpatialNode<N>>(unit);
            node->clear();
            for (int i = 0; i < count; ++i) node->set(i, refs[i], globals[i]);
            ++out.counts.spatial_nodes;
            return NodeRef::spatial(unit);
        }
        StaticNode<N>* node = out.at<StaticNode<N>>(unit);
        node->clear();
        for (int i = 0; i < count; ++i) node->set(i, refs[i], globals[i].bounds0);
        ++out.counts.static_nodes;
        return NodeRef::static_node(unit);
    }

    /// The leaf list of `set` written at the end of `out` (make_leaf's list, in place).
    NodeRef write_leaf(const BuildSet& set, TreeBuffer& out) {
        const size_t n = set.size();
        if (n == 0) return NodeRef::empty();
        if (config_.progress) config_.progress->prims_done.fetch_add(n, std::memory_order_relaxed);
        const PrimRef* refs = set.data();
        const size_t blocks = (n + 3) / 4;
        if (config_.inline_static_triangles && inline_static_triangles(refs, n)) {
            const uint64_t unit = out.reserve(blocks * sizeof(Triangle4Block), kTreeUnit);
            fill_blocks(out.at<Triangle4Block>(unit), refs, n, [](Triangle4Block& block, int lane, const MotionGeometry& g, uint32_t p) {
                block.tri.set(lane, g.position(0, g.vertex(p, 0)), g.position(0, g.vertex(p, 1)), g.position(0, g.vertex(p, 2)));
            });
            out.counts.triangle_blocks += blocks;
            return NodeRef::leaf_triangles(unit, n);
        }
        if (config_.inline_two_step_triangles && all_triangles_with_steps(refs, n, 2)) {
            const uint64_t unit = out.reserve(blocks * sizeof(Triangle4TwoStepBlock), kTreeUnit);
            fill_blocks(out.at<Triangle4TwoStepBlock>(unit), refs, n,
                        [](Triangle4TwoStepBlock& block, int lane, const MotionGeometry& g, uint32_t p) {
                            for (uint32_t k = 0; k < 2; ++k)
                                block.step[k].set(lane, g.position(k, g.vertex(p, 0)), g.position(k, g.vertex(p, 1)),
                                                  g.position(k, g.vertex(p, 2)));
                        });
            out.counts.two_step_blocks += blocks;
            return NodeRef::leaf_two_step_triangles(unit, n);
        }
        const uint64_t unit = out.reserve(n * sizeof(PrimEntry), kTreeUnit);
        PrimEntry* e = out.at<PrimEntry>(unit);
        for (size_t i = 0; i < n; ++i) {
            const MotionGeometry& g = scene_.geometries[refs[i].geom_id];
            PrimEntry entry{refs[i].geom_id, refs[i].prim_id};
            for (uint32_t c = 0; c < g.verts_per_prim(); ++c) entry.v[c] = g.vertex(refs[i].prim_id, c);
            e[i] = entry;
        }
        out.counts.prims += n;
        return NodeRef::leaf(unit, n);
    }

    /// make_large_leaf written at the end of `out`: a leaf list, or a node over N slices (its leaf slices' lists
    /// after it, then its larger slices).
    NodeRef write_large_leaf(const BuildSet& set, TreeBuffer& out) {
        const size_t n = set.size();
        if (n <= leaf_limit()) return write_leaf(set, out);
        const LBBox3f global = set.info.lbounds.global(set.range);
        const NodeRef::Kind kind = any_moving(&global, 1) ? NodeRef::Spatial : NodeRef::Static;
        const uint64_t unit = out.reserve(kind_bytes(kind), sizeof(TreeLine));
        NodeRef refs[N];
        BuildSet subs[N];
        const size_t slice = (n + N - 1) / N;
        for (int i = 0; i < N; ++i) {
            subs[i] = set;
            subs[i].begin = std::min(set.end, set.begin + size_t(i) * slice);
            subs[i].end = std::min(set.end, subs[i].begin + slice);
        }
        for (int i = 0; i < N; ++i)
            if (subs[i].size() <= leaf_limit()) refs[i] = write_leaf(subs[i], out);
        for (int i = 0; i < N; ++i)
            if (subs[i].size() > leaf_limit()) refs[i] = write_large_leaf(subs[i], out);
        // As make_large_leaf: the non-empty slices at their own slots, every one with the whole set's bounds.
        if (kind == NodeRef::Spatial) {
            SpatialNode<N>* node = out.at<SpatialNode<N>>(unit);
            node->clear();
            for (int i = 0; i < N; ++i) if (!refs[i].is_empty()) node->set(i, refs[i], global);
            ++out.counts.spatial_nodes;
            return NodeRef::spatial(unit);
        }
        StaticNode<N>* node = out.at<StaticNode<N>>(unit);
        node->clear();
        for (int i = 0; i < N; ++i) if (!refs[i].is_empty()) node->set(i, refs[i], global.bounds0);
        ++out.counts.static_nodes;
        return NodeRef::static_node(unit);
    }

    /// Bounds and ranges of the children (their sets') and the kind of their node.
    NodeRef::Kind child_bounds(const Child* children, int count, bool temporal, LBBox3f* globals, TimeRange* ranges) const {
        for (int i = 0; i < count; ++i) ranges[i] = children[i].set.range, globals[i] = children[i].set.info.lbounds.global(ranges[i]);
        return node_kind(globals, count, temporal);
    }

    /// Write the node over `children` and its whole subtree at the end of `out`, in final order (one task).
    NodeRef write_children(Child* children, int count, bool temporal, int depth, TreeBuffer& out) {
        LBBox3f globals[N];
        TimeRange ranges[N];
        NodeRef refs[N];
        const NodeRef::Kind kind = child_bounds(children, count, temporal, globals, ranges);
        const uint64_t unit = out.reserve(kind_bytes(kind), sizeof(TreeLine));
        for (int i = 0; i < count; ++i)
            if (is_list(children[i])) refs[i] = write_leaf(children[i].set, out), children[i].set.refs.reset();
        for (int i = 0; i < count; ++i) {
            Child& c = children[i];
            if (is_list(c)) continue;
            refs[i] = c.split.kind == Split::Leaf ? write_large_leaf(c.set, out) : write_subtree(std::move(c.set), c.split, depth + 1, out);
            c.set.refs.reset();  // release temporal-split arrays as soon as the subtree is done
        }
        const int used = compact(refs, globals, ranges, count);
        return write_node(out, unit, kind, refs, globals, ranges, used);
    }

    /// Drop empty children (none are expected without lazy children; kept for safety), returning the count.
    static int compact(NodeRef* refs, LBBox3f* globals, TimeRange* ranges, int count) {
        int used = 0;
        for (int i = 0; i < count; ++i)
            if (!refs[i].is_empty()) refs[used] = refs[i], globals[used] = globals[i], ranges[used++] = ranges[i];
        return used;
    }

    /// The subtree of a set that is to be split, written at the end of `out` (one task).
    NodeRef write_subtree(BuildSet&& set, const Split& split, int depth, TreeBuffer& out) {
        Child children[N];
        bool temporal = false;
        const int count = make_children(std::move(set), split, depth, children, temporal);
        return write_children(children, count, temporal, depth, out);
    }

    /// A Piece holding the leaf (or large leaf) of `set`.
    std::unique_ptr<Piece> leaf_piece(const BuildSet& set) {
        auto piece = std::make_unique<Piece>(&tree_counter(), expected_bytes(set.size()));
        piece->root = write_large_leaf(set, piece->buffer);
        piece->buffer.shrink_to_fit();
        return piece;
    }

    /// The subtree of a set that is to be split, as Pieces: one Piece written by this task if the children hold
    /// fewer than parallel_threshold references, else a split Piece (this node and its leaf children's lists)
    /// whose inner children are built as parallel tasks, each its own Piece.
    std::unique_ptr<Piece> node_piece(BuildSet&& set, const Split& split, int depth) {
        Child children[N];
        bool temporal = false;
        const int count = make_children(std::move(set), split, depth, children, temporal);
        size_t total = 0;
        for (int i = 0; i < count; ++i) total += children[i].set.size();
        if (total < size_t(config_.parallel_threshold)) {
            auto piece = std::make_unique<Piece>(&tree_counter(), expected_bytes(total));
            piece->root = write_children(children, count, temporal, depth, piece->buffer);
            piece->buffer.shrink_to_fit();
            return piece;
        }
        LBBox3f globals[N];
        TimeRange ranges[N];
        NodeRef refs[N];
        const NodeRef::Kind kind = child_bounds(children, count, temporal, globals, ranges);
        size_t list_refs = 0;
        for (int i = 0; i < count; ++i) list_refs += is_list(children[i]) ? children[i].set.size() : 0;
        auto piece = std::make_unique<Piece>(&tree_counter(), expected_bytes(list_refs));
        piece->split = true;
        const uint64_t unit = piece->buffer.reserve(kind_bytes(kind), sizeof(TreeLine));
        for (int i = 0; i < count; ++i)
            if (is_list(children[i])) refs[i] = write_leaf(children[i].set, piece->buffer), children[i].set.refs.reset();
        std::unique_ptr<Piece> sub[N];
        tbb::task_group tg;
        for (int i = 0; i < count; ++i) {
            if (is_list(children[i])) continue;
            tg.run([&, i] {
                Child& c = children[i];
                sub[i] = c.split.kind == Split::Leaf ? leaf_piece(c.set) : node_piece(std::move(c.set), c.split, depth + 1);
                refs[i] = sub[i]->root;  // an inner node of the child's Piece (assemble_pieces links it)
                c.set.refs.reset();
            });
        }
        tg.wait();
        for (int i = 0; i < count; ++i)
            if (sub[i] && sub[i]->root.is_inner()) piece->children.push_back(std::move(sub[i]));
        const int used = compact(refs, globals, ranges, count);
        piece->root = write_node(piece->buffer, unit, kind, refs, globals, ranges, used);
        piece->buffer.shrink_to_fit();
        return piece;
    }

    /// Fill `count` consecutive blocks of four lanes from `it` for `n` triangle references; `set_lane(block, lane,
    /// geometry, prim)` copies one triangle's vertices, unused lanes get invalid ids.
    template <class It, class SetLane>
    void fill_blocks(It it, const PrimRef* refs, size_t n, SetLane set_lane) {
        using Block = std::remove_reference_t<decltype(*it)>;
        const size_t count = (n + 3) / 4;
        for (size_t b = 0; b < count; ++b, ++it) {
            Block& block = *it;
            block = Block{};
            for (int lane = 0; lane < 4; ++lane) {
                const size_t i = 4 * b + size_t(lane);
                if (i >= n) {
                    block.geom_id[lane] = block.prim_id[lane] = kInvalidId;
                    continue;
                }
                set_lane(block, lane, scene_.geometries[refs[i].geom_id], refs[i].prim_id);
                block.geom_id[lane] = refs[i].geom_id;
                block.prim_id[lane] = refs[i].prim_id;
            }
        }
    }

    const Scene& scene_;
    const BuildConfig& config_;
    MemoryCounter& counter_;
    BuildArrays<N> arrays_;  ///< nodes and leaf lists in allocation order, until depth_first_layout
    size_t tree_bytes_ = 0, layout_extra_bytes_ = 0;  ///< sequential_temporal builds: arrays' bytes, copy's extra
    size_t assembly_peak_ = 0;  ///< other builds: most bytes held while the Pieces are copied (assemble_pieces)
    float min_overlap_ = 0.0f;  ///< half area the object split's halves must overlap by for a spatial split to be tried
};

}  // namespace stbvh
