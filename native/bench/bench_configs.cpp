/// \file Builder-settings sweep (prints figures; not a timed test): the same scene and rays through STBVH
/// builds with different BuildConfig values, side by side with Embree 3, single-threaded tracing.
///
/// Usage: bench_configs [--rays N] [--scene mixed300k|crowd]

#include <tbb/task_arena.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <functional>
#include <string>

#include "bench_scenes.h"
#include "embree_peer.h"
#include "stbvh/builder/build_accel.h"

using namespace stbvh;

namespace {

/// Seconds to trace rays [begin, end) single-threaded through `fn`.
double trace_slice(const std::function<bool(const Ray&, Hit&)>& fn, const std::vector<Ray>& rays, size_t begin,
                   size_t end, size_t& hits) {
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = begin; i < end; ++i) {
        Hit h;
        hits += fn(rays[i], h);
    }
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct Variant {
    const char* name;
    std::function<void(BuildConfig&)> set;
};

}  // namespace

int main(int argc, char** argv) {
    size_t num_rays = 200000;
    std::string which = "mixed300k";
    bool freeze = false, only_default = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--rays") && i + 1 < argc) num_rays = std::strtoull(argv[++i], nullptr, 10);
        else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) which = argv[++i];
        else if (!std::strcmp(argv[i], "--static")) freeze = true;
        else if (!std::strcmp(argv[i], "--only-default")) only_default = true;
    }
    bench::BenchScene bs = which == "crowd" ? bench::crowd_scene() : bench::mixed_scene();
    if (freeze) {  // --static: every geometry keeps only its first step (isolates motion handling)
        auto frozen = std::make_shared<Scene>(*bs.scene);
        for (MotionGeometry& g : frozen->geometries) {
            g.positions.resize(g.num_vertices);
            if (!g.radii.empty()) g.radii.resize(g.num_vertices);
            g.steps = 1;
            g.finalize();
        }
        bs.scene = frozen;
    }
    const std::vector<Ray> rays = bench::make_surface_rays(*bs.scene, 7, num_rays);
    std::printf("scene %s: %zu triangles, %zu rays, single-thread tracing, 10 interleaved slices\n", which.c_str(),
                bs.scene->num_prims(), rays.size());

    // Build everything first, then trace the rays in slices, every method on the same slice before the next
    // slice: background load then falls on all methods alike and the ratios stay meaningful.
    bench::EmbreePeer embree(bs.scene);
    std::vector<Variant> variants = {
        {"default (w8)", [](BuildConfig&) {}},
        {"w4", [](BuildConfig& c) { c.width = 4; }},
        {"traversal_cost 2", [](BuildConfig& c) { c.traversal_cost = 2.0f; }},
        {"traversal_cost 1 (paper)", [](BuildConfig& c) { c.traversal_cost = 1.0f; }},
        {"sah_block_size 8", [](BuildConfig& c) { c.sah_block_size = 8; }},
        {"sah_block_size 2", [](BuildConfig& c) { c.sah_block_size = 2; }},
        {"sah_block_size 1", [](BuildConfig& c) { c.sah_block_size = 1; }},
        {"max_leaf_size 8", [](BuildConfig& c) { c.max_leaf_size = 8; }},
        {"lambda 1.5", [](BuildConfig& c) { c.lambda = 1.5f; }},
        {"lambda 1.0", [](BuildConfig& c) { c.lambda = 1.0f; }},
        {"max_leaf_size 32", [](BuildConfig& c) { c.max_leaf_size = 32; }},
    };
    std::vector<std::unique_ptr<Accel>> accels;
    if (only_default) variants.resize(1);
    for (const Variant& v : variants) {
        BuildConfig cfg;
        v.set(cfg);
        accels.push_back(build_accel(bs.scene, cfg));
    }
    std::vector<std::function<bool(const Ray&, Hit&)>> fns;
    fns.push_back([&](const Ray& r, Hit& h) { return embree.intersect(r, h); });
    for (auto& a : accels) fns.push_back([&a](const Ray& r, Hit& h) { return a->intersect(r, h); });
    std::vector<double> seconds(fns.size(), 0.0);
    std::vector<size_t> hits(fns.size(), 0);
    tbb::task_arena arena(1);
    arena.execute([&] {
        const size_t slices = 10;
        for (size_t s = 0; s < slices; ++s) {
            const size_t b = rays.size() * s / slices, e = rays.size() * (s + 1) / slices;
            for (size_t m = 0; m < fns.size(); ++m) seconds[m] += trace_slice(fns[m], rays, b, e, hits[m]);
        }
    });
    std::printf("%-24s %8s %8s %8s %9s %9s %9s %9s\n", "config", "build s", "MB", "MBSAH", "nodes", "leaves",
                "leafrefs", "vs embree");
    std::printf("%-24s %8.2f %8.1f %8s %9s %9s %9s %9.3f  (%.3f Mrays/s)\n", "embree3", embree.stats().build_seconds,
                double(embree.stats().bytes) / 1e6, "-", "-", "-", "-", 1.0, double(rays.size()) / seconds[0] / 1e6);
    for (size_t i = 0; i < variants.size(); ++i) {
        const AccelStats& s = accels[i]->stats();
        std::printf("%-24s %8.2f %8.1f %8.2f %9zu %9zu %9zu %9.3f  (%.3f Mrays/s)%s\n", variants[i].name,
                    s.build_seconds, double(s.bytes) / 1e6, s.sah_cost, s.nodes, s.leaves, s.leaf_refs,
                    seconds[0] / seconds[i + 1], double(rays.size()) / seconds[i + 1] / 1e6,
                    hits[i + 1] == hits[0] ? "" : "  (hit count differs from Embree)");
    }
    return 0;
}
