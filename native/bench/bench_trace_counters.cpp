/// \file Where a ray's time goes (a program that prints figures, not a timed test): per-ray counts of the
/// STBVH w8 traversal against per_segment's trees (inner nodes by kind, leaves, triangle blocks, triangles), and
/// one-thread throughput ratios against Embree and per_segment measured in thread CPU time
/// (CLOCK_THREAD_CPUTIME_ID: time the thread was descheduled on a loaded machine is not counted), with the rays
/// cut into slices of 2,000 that every method traces in turn, median of `--runs` passes.
///
/// Usage: bench_trace_counters [--rays N (default 100000)] [--runs R (default 5)] [--camera | --outside | --interior]
///                             [--scene NAME]...
/// Scenes: static_tori, static_soup, mixed230k, mixed300k, crowd, sphere{1,3}turn_{outside,centre} (default: all
/// of them but mixed230k and mixed300k). Rays as bench_accel's: incoherent from the scene's own origin (or camera rays
/// with --camera, rays from outside aimed in with --outside, from random points of the bounds with --interior).
#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "bench_scenes.h"
#include "embree_peer.h"
#include "stbvh/builder/build_accel.h"
#include "stbvh/builder/mbsah_builder.h"
#include "stbvh/geometry/leaf_intersector.h"
#include "stbvh/traverse/traverse.h"

using namespace stbvh;

namespace {

double thread_seconds() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

/// Sums over all rays of what a traversal touched.
struct Counts {
    double static_nodes = 0, spatial_nodes = 0, temporal_nodes = 0, leaves = 0, blocks = 0, triangles = 0;
};

/// The trees of a method over [0, 1]: one STBVH, or one per global segment (per_segment), and the one a time uses.
struct Trees {
    std::vector<Bvh<8>> trees;
    const Bvh<8>& at(float time) const {  // the choice of build_accel.cpp's TreeAccel::tree_for
        const size_t K = trees.size();
        if (K == 1) return trees[0];
        size_t k = std::min(size_t(std::max(0.0f, time) * float(K)), K - 1);
        if (k > 0 && time < float(k) / float(K)) --k;
        if (k + 1 < K && time >= float(k + 1) / float(K)) ++k;
        return trees[k];
    }
};

Trees build_trees(const Scene& scene, BuildMethod method) {
    BuildConfig cfg;
    cfg.method = method;
    if (method == BuildMethod::PerSegment) cfg.temporal_splits = false;
    const uint32_t K = method == BuildMethod::PerSegment ? scene.max_segments() : 1;
    Trees t;
    for (uint32_t k = 0; k < K; ++k) {
        MemoryCounter counter;
        MbsahBuilder<8> builder(scene, cfg, counter);
        t.trees.push_back(builder.build(K == 1 ? TimeRange(0, 1) : TimeRange(float(k) / float(K), float(k + 1) / float(K))));
    }
    return t;
}

Counts count(const Scene& scene, const Trees& t, const std::vector<Ray>& rays) {
    Counts c;
    for (const Ray& ray : rays) {
        const Bvh<8>& bvh = t.at(ray.time);
        LeafIntersector leaf(scene, bvh.base(), ray);
        Hit hit;
        auto on_leaf = [&](NodeRef ref, float) {
            c.leaves += 1, c.blocks += double((ref.leaf_count() + 3) / 4), c.triangles += double(ref.leaf_count());
            return leaf.closest(ref, hit);
        };
        auto on_node = [&](NodeRef ref) {
            (ref.kind() == NodeRef::Static ? c.static_nodes : ref.kind() == NodeRef::Spatial ? c.spatial_nodes : c.temporal_nodes) += 1;
        };
        traverse_closest(bvh, ray, on_leaf, on_node);
    }
    return c;
}

void print_counts(const char* name, const Counts& c, double n) {
    std::printf("   %-14s per ray: inner nodes %.2f (static %.2f, spatial %.2f, temporal %.2f), leaves %.2f, blocks %.2f, triangles %.2f\n",
                name, (c.static_nodes + c.spatial_nodes + c.temporal_nodes) / n, c.static_nodes / n, c.spatial_nodes / n,
                c.temporal_nodes / n, c.leaves / n, c.blocks / n, c.triangles / n);
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
    size_t num_rays = 100000;
    int runs = 5;
    bool camera = false;
    bool embree_stats = false;  // Embree's own tree statistics (device config verbose=2) after its build
    int volume = -1;  // >= 0: a bench::RayOrigin for every scene
    std::vector<std::string> only;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--rays") && i + 1 < argc) num_rays = std::strtoull(argv[++i], nullptr, 10);
        else if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--camera")) camera = true;
        else if (!std::strcmp(argv[i], "--embree-stats")) embree_stats = true;
        else if (!std::strcmp(argv[i], "--outside")) volume = int(bench::RayOrigin::Outside);
        else if (!std::strcmp(argv[i], "--interior")) volume = int(bench::RayOrigin::Interior);
        else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) only.push_back(argv[++i]);
        else {
            std::fprintf(stderr, "usage: %s [--rays N] [--runs R] [--camera | --outside | --interior] [--embree-stats] [--scene NAME]...\n", argv[0]);
            return 2;
        }
    }
    struct Maker { std::string name; std::function<bench::BenchScene()> make; bool by_default; };
    const std::vector<Maker> makers = {
        {"static_tori", [] { return bench::static_tori_scene(); }, true},
        {"static_soup", [] { return bench::static_soup_scene(); }, true},
        {"static_slivers", [] { return bench::static_slivers_scene(); }, false},
        {"mixed230k", [] { return bench::mixed230k_scene(); }, false},
        {"mixed300k", [] { return bench::mixed_scene(); }, false},
        {"crowd", [] { return bench::crowd_scene(); }, true},
        {"sphere1turn_outside", [] { return bench::spinning_sphere_scene(1.0f, bench::RayOrigin::Outside); }, true},
        {"sphere1turn_centre", [] { return bench::spinning_sphere_scene(1.0f, bench::RayOrigin::Centre); }, true},
        {"sphere3turn_outside", [] { return bench::spinning_sphere_scene(3.0f, bench::RayOrigin::Outside); }, true},
        {"sphere3turn_centre", [] { return bench::spinning_sphere_scene(3.0f, bench::RayOrigin::Centre); }, true}};
    std::printf("bench_trace_counters: %zu %s rays per scene, one thread, thread CPU time, median of %d passes\n", num_rays,
                camera ? "camera" : volume == int(bench::RayOrigin::Outside) ? "outside" : volume == int(bench::RayOrigin::Interior) ? "interior" : "incoherent", runs);
    for (const Maker& m : makers) {
        if (only.empty() ? !m.by_default : std::find(only.begin(), only.end(), m.name) == only.end()) continue;
        const bench::BenchScene bs = m.make();
        const Scene& scene = *bs.scene;
        const std::vector<Ray> rays = camera ? bench::make_camera_rays(scene, 777, num_rays)
                                      : volume >= 0 ? bench::make_volume_rays(scene, bench::RayOrigin(volume), 12345, num_rays)
                                      : bs.origin == bench::RayOrigin::Surface ? bench::make_surface_rays(scene, 12345, num_rays)
                                                                               : bench::make_volume_rays(scene, bs.origin, 12345, num_rays);
        const double n = double(rays.size());
        std::printf("== %s (%zu rays)\n", m.name.c_str(), rays.size());
        print_counts("stbvh w8", count(scene, build_trees(scene, BuildMethod::Stbvh), rays), n);
        print_counts("per_segment w8", count(scene, build_trees(scene, BuildMethod::PerSegment), rays), n);

        bench::EmbreePeerOptions eo;
        eo.device_config = embree_stats ? "threads=1,verbose=2" : "threads=1";
        const bench::EmbreePeer embree(bs.scene, eo);
        BuildConfig st, ps;
        ps.method = BuildMethod::PerSegment;
        const auto stbvh = build_accel(bs.scene, st), per_segment = build_accel(bs.scene, ps);
        const std::vector<std::function<bool(const Ray&, Hit&)>> fns = {
            [&](const Ray& r, Hit& h) { return embree.intersect(r, h); },
            [&](const Ray& r, Hit& h) { return stbvh->intersect(r, h); },
            [&](const Ray& r, Hit& h) { return per_segment->intersect(r, h); }};
        auto trace = [&](size_t f, size_t b, size_t e) {
            const double t0 = thread_seconds();
            for (size_t i = b; i < e; ++i) {
                Hit h;
                fns[f](rays[i], h);
            }
            return thread_seconds() - t0;
        };
        for (size_t f = 0; f < fns.size(); ++f) trace(f, 0, std::min<size_t>(rays.size(), 5000));  // warm up
        std::vector<double> vs_embree, vs_per_segment;
        for (int run = 0; run < runs; ++run) {
            double sec[3] = {0, 0, 0};
            for (size_t b = 0; b < rays.size(); b += 2000)
                for (size_t f = 0; f < fns.size(); ++f) sec[f] += trace(f, b, std::min(rays.size(), b + 2000));
            vs_embree.push_back(sec[0] / sec[1]);
            vs_per_segment.push_back(sec[2] / sec[1]);
        }
        std::printf("   stbvh w8 throughput / Embree %.3f (%.3f..%.3f), / per_segment %.3f (%.3f..%.3f)\n", median(vs_embree),
                    *std::min_element(vs_embree.begin(), vs_embree.end()), *std::max_element(vs_embree.begin(), vs_embree.end()),
                    median(vs_per_segment), *std::min_element(vs_per_segment.begin(), vs_per_segment.end()),
                    *std::max_element(vs_per_segment.begin(), vs_per_segment.end()));
        std::fflush(stdout);
    }
    return 0;
}
