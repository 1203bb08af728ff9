#pragma once
/// \file Builder settings with the paper's defaults (Woop, Áfra, Benthin 2017, section 3).

#include <cstdint>
#include <string>

#include "stbvh/builder/build_progress.h"

namespace stbvh {

/// Which acceleration structure to build.
enum class BuildMethod { Stbvh, PerSegment, Brute };

/// All constants of the STBVH builder. Defaults follow the paper (theta, lambda) and Embree (C_I per block of
/// 4, leaf sizes, bins), except C_T, chosen by measurement (native/bench/RESULTS.md).
struct BuildConfig {
    BuildMethod method = BuildMethod::Stbvh;  ///< stbvh, per_segment or brute
    int width = 8;                 ///< branching factor N: 4 or 8
    float theta = 0.5f;            ///< try temporal splits only if the object split costs >= theta * leaf cost (its cost
                                   ///< with C_T; without C_T: the same trees, RESULTS.md issue 12 round 4)
    float lambda = 1.25f;          ///< penalty on the temporal split cost
    float traversal_cost = 1.5f;   ///< C_T of the build heuristic (1.5: same speed as 1, a quarter fewer bytes; see RESULTS.md)
    float intersection_cost = 1.0f;///< C_I (per primitive segment)
    int sah_block_size = 4;        ///< SAH counts segments in blocks of this many: leaves test 4 triangles at once (as Embree)
    int min_leaf_size = 4;         ///< never split a set of this many primitives or fewer (4, as Embree: one block;
                                   ///< 1-4 trace alike, 4 has up to 14% fewer bytes; RESULTS.md, issue 12)
    int max_leaf_size = 16;        ///< never make a leaf of more (unless the depth limit forces it); sets that hold
                                   ///< an instance ignore both sizes: their leaves hold one primitive (as Embree's)
    int max_bins = 32;             ///< object-split bins: min(max_bins, 4 + 0.05 * n)
    int max_depth = 64;            ///< below this depth a set becomes a leaf
    uint32_t leaf_count_limit = (1u << 22) - 1;  ///< most primitives one leaf reference counts (NodeRef's 22-bit
                                   ///< field); a larger forced leaf becomes a node over several leaves. Lower only in tests
    bool temporal_splits = true;   ///< allow temporal splits (off = linear-bounds BVH)
    int kway_temporal = 8;         ///< most intervals of the look-ahead k-way temporal split (kway_temporal_split.h;
                                   ///< < 2 = off: the paper's binary temporal split only)
    float kway_theta = 0.8f;       ///< ... tried only where the object split saves less than this share of the leaf cost
                                   ///< (its halves are nearly as large as the set: sweeps cover the node) and the
                                   ///< binary temporal split does not pay either
    bool count_linear_motion_once = true;  ///< a primitive moving linearly over a set's range (straight translation)
                                   ///< counts as one active segment in the MBSAH, not one per time step: a temporal
                                   ///< split cannot shrink its bounds (false: the paper's count; RESULTS.md, issue 12)
    bool inline_static_triangles = true;  ///< leaves of static triangles store their vertices inline (triangle4_block.h)
    bool inline_two_step_triangles = true;  ///< leaves of two-step triangles store both steps inline (triangle4_two_step_block.h)
    bool spatial_splits = true;    ///< SBVH spatial splits of static triangle sets (spatial_split.h; Stich et al. 2009)
    float spatial_budget = 2.0f;   ///< ... at most this many references per primitive in all (the duplication budget)
    float spatial_alpha = 1e-5f;   ///< ... tried only where the object split's halves overlap by more than this share
                                   ///< of the root's area (Stich et al.'s alpha)
    float spatial_node_overlap = 0.5f;  ///< ... and by at least this share of the set's own area (Embree: 0.2; 0.5
                                   ///< leaves soups and meshes as they were, where spatial splits did not pay: RESULTS.md)
    int spatial_min_refs = 1024;   ///< ... in sets of at least this many references (binning small sets costs build time)
    bool sequential_temporal = false;  ///< temporal splits of sets of sequential_min_refs or more make no arrays: the
                                   ///< intervals are built one after the other, each re-bounding its parent's slice in
                                   ///< place (peak build memory: one reference array; such intervals are not split again
                                   ///< to fill their parent node)
    int sequential_min_refs = 4096;///< ... smaller sets copy their halves (small arrays) and fill their node with them
    int parallel_threshold = 4096; ///< sets at least this large build their children as parallel tasks
    bool write_in_final_order = true;  ///< subtrees are written in the tree's final order into buffers, copied once
                                   ///< into its memory (tree_pieces.h); false: per-kind arrays moved into that order
                                   ///< afterwards (depth_first_layout.h: the same tree, twice the memory; for tests;
                                   ///< sequential_temporal builds always take that path)
    int threads = 0;               ///< 0 = all hardware threads
    BuildProgress* progress = nullptr; ///< if set: counts leaf references and lets a watcher cancel the build
};

/// Parse a method name ("stbvh", "per_segment", "brute"); throws std::invalid_argument otherwise.
BuildMethod parse_build_method(const std::string& name);
/// Name of a method.
const char* build_method_name(BuildMethod m);

}  // namespace stbvh
