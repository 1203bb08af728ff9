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
#include "stbvh/build/build_accel.h"

using namespace stbvh;

namespace {

double trace_seconds(const std::function<bool(const Ray&, Hit&)>& fn, const std::vector<Ray>& rays) {
    tbb::task_arena arena(1);
    double best = 1e30;
    for (int rep = 0; rep < 2; ++rep) {
        const auto t0 = std::chrono::steady_clock::now();
        size_t hits = 0;
        arena.execute([&] {
            for (const Ray& r : rays) {
                Hit h;
                hits += fn(r, h);
            }
        });
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
        if (hits == size_t(-1)) std::printf("unreachable\n");
    }
    return best;
}

struct Variant {
    const char* name;
    std::function<void(BuildConfig&)> set;
};

}  // namespace

int main(int argc, char** argv) {
    size_t num_rays = 200000;
    std::string which = "mixed300k";
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--rays") && i + 1 < argc) num_rays = std::strtoull(argv[++i], nullptr, 10);
        else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) which = argv[++i];
    }
    const bench::BenchScene bs = which == "crowd" ? bench::crowd_scene() : bench::mixed_scene();
    const std::vector<Ray> rays = bench::make_surface_rays(*bs.scene, 7, num_rays);
    std::printf("scene %s: %zu triangles, %zu rays, single-thread tracing, best of 2\n", which.c_str(),
                bs.scene->num_prims(), rays.size());

    bench::EmbreePeer embree(bs.scene);
    const double te = trace_seconds([&](const Ray& r, Hit& h) { return embree.intersect(r, h); }, rays);
    std::printf("%-34s %9s %9s %8s %9s %9s %8s\n", "config", "build s", "MB", "MBSAH", "nodes", "leafrefs", "vs embree");
    std::printf("%-34s %9s %9.1f %8s %9s %9s %8.3f   (%.3f Mrays/s)\n", "embree3", "-",
                double(embree.stats().bytes) / 1e6, "-", "-", "-", 1.0, double(rays.size()) / te / 1e6);

    const std::vector<Variant> variants = {
        {"default (w8)", [](BuildConfig&) {}},
        {"w4", [](BuildConfig& c) { c.width = 4; }},
        {"sah_block_size 2", [](BuildConfig& c) { c.sah_block_size = 2; }},
        {"sah_block_size 4", [](BuildConfig& c) { c.sah_block_size = 4; }},
        {"lambda 1.5", [](BuildConfig& c) { c.lambda = 1.5f; }},
        {"lambda 1.0", [](BuildConfig& c) { c.lambda = 1.0f; }},
        {"theta 0.3", [](BuildConfig& c) { c.theta = 0.3f; }},
        {"max_leaf_size 4", [](BuildConfig& c) { c.max_leaf_size = 4; }},
        {"no temporal splits", [](BuildConfig& c) { c.temporal_splits = false; }},
    };
    for (const Variant& v : variants) {
        BuildConfig cfg;
        v.set(cfg);
        auto accel = build_accel(bs.scene, cfg);
        const AccelStats& s = accel->stats();
        const double t = trace_seconds([&](const Ray& r, Hit& h) { return accel->intersect(r, h); }, rays);
        std::printf("%-34s %9.2f %9.1f %8.2f %9zu %9zu %8.3f   (%.3f Mrays/s)\n", v.name, s.build_seconds,
                    double(s.bytes) / 1e6, s.sah_cost, s.nodes, s.leaf_refs, te / t, double(rays.size()) / t / 1e6);
    }
    return 0;
}
