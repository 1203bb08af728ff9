/// \file Acceleration-structure benchmark (a program that prints figures, not a timed test).
///
/// For each scene of bench_scenes.h, side by side in one run: build time, bytes, MBSAH cost, node counts, peak
/// build bytes, and single-thread / all-thread closest-hit throughput on the same incoherent rays, for
/// stbvh (width 4 and 8), per_segment (width 8) and Embree 3 (rtcSetGeometryTimeStepCount, RTC_SCENE_FLAG_NONE,
/// default build quality). Then the ratios issue 2 asks for: stbvh single-thread throughput / Embree's (target
/// >= 0.7, mixed scene) and crowd bytes stbvh / per_segment (target <= 0.3).
///
/// Usage: bench_accel [--rays N (default 500000)] [--scene mixed300k|crowd|herd] [--all] [--repeat K] [--markdown]
///                    [--gltf PATH (herd model; default ../shared/scenes/Horse.glb)]
///                    [--traversal-cost C_T (stbvh and per_segment builds; default BuildConfig's)]
/// By default the two scenes of issue 2 run (mixed300k, crowd); `--all` adds the herd of a real glTF model.
/// Threads: stbvh and Embree trace through the same TBB parallel loop inside a tbb::task_arena of 1 thread
/// (single) or of all hardware threads; builds use all threads.

#include <embree3/rtcore.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "bench_scenes.h"
#include "embree_peer.h"
#include "stbvh/build/build_accel.h"

using namespace stbvh;

namespace {

/// One row of the table.
struct Row {
    std::string method;
    double build_s = 0;
    size_t bytes = 0, peak = 0;
    double sah = -1;
    size_t nodes = 0, spatial = 0, temporal = 0, leaves = 0, trees = 0;
    double st_mrays = 0, mt_mrays = 0;
    size_t hits = 0;
    double same_as_embree = -1;  ///< fraction of rays with the same (geom, prim) answer as Embree
};

using IntersectFn = std::function<bool(const Ray&, Hit&)>;

/// Trace all rays through `fn` in an arena of `threads`; returns seconds (best of `repeat`) and fills `out`.
template <class F>
double trace(const F& fn, const std::vector<Ray>& rays, int threads, int repeat, std::vector<Hit>& out) {
    out.assign(rays.size(), Hit{});
    tbb::task_arena arena(threads);
    double best = 1e30;
    for (int r = 0; r < repeat; ++r) {
        const auto t0 = std::chrono::steady_clock::now();
        arena.execute([&] {
            tbb::parallel_for(tbb::blocked_range<size_t>(0, rays.size(), 256), [&](const tbb::blocked_range<size_t>& br) {
                for (size_t i = br.begin(); i != br.end(); ++i) {
                    Hit h;
                    if (!fn(rays[i], h)) h = Hit{};
                    out[i] = h;
                }
            });
        });
        best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    }
    return best;
}

std::string cpu_model() {
    std::ifstream f("/proc/cpuinfo");
    std::string line;
    while (std::getline(f, line))
        if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
    return "unknown";
}

std::string load_average() {
    std::ifstream f("/proc/loadavg");
    std::string line;
    std::getline(f, line);
    return line + "\n";
}

std::string mb(size_t bytes) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.2f", double(bytes) / (1024.0 * 1024.0));
    return buf;
}

void print_rows(const std::vector<Row>& rows, double num_rays, bool markdown) {
    if (markdown) {
        std::printf("| method | build s | bytes MB | peak build MB | MBSAH | nodes (spatial/temporal) | leaves | trees | "
                    "1-thread Mrays/s | all-thread Mrays/s | hit %% | same hit as Embree %% |\n");
        std::printf("|---|---:|---:|---:|---:|---|---:|---:|---:|---:|---:|---:|\n");
    } else {
        std::printf("%-16s %8s %10s %10s %9s %22s %9s %5s %9s %9s %6s %7s\n", "method", "build s", "bytes MB", "peak MB",
                    "MBSAH", "nodes (spat/temp)", "leaves", "trees", "1T Mr/s", "allT Mr/s", "hit%", "=embree%");
    }
    for (const Row& r : rows) {
        char sah[32], nodes[64], same[32], leaves[32], trees[32];
        if (r.sah >= 0) std::snprintf(sah, sizeof sah, "%.2f", r.sah); else std::snprintf(sah, sizeof sah, "n/a");
        if (r.nodes) std::snprintf(nodes, sizeof nodes, "%zu (%zu/%zu)", r.nodes, r.spatial, r.temporal);
        else std::snprintf(nodes, sizeof nodes, "n/a");
        if (r.leaves) std::snprintf(leaves, sizeof leaves, "%zu", r.leaves); else std::snprintf(leaves, sizeof leaves, "n/a");
        if (r.trees) std::snprintf(trees, sizeof trees, "%zu", r.trees); else std::snprintf(trees, sizeof trees, "n/a");
        if (r.same_as_embree >= 0) std::snprintf(same, sizeof same, "%.3f", 100.0 * r.same_as_embree);
        else std::snprintf(same, sizeof same, "-");
        if (markdown)
            std::printf("| %s | %.3f | %s | %s | %s | %s | %s | %s | %.3f | %.3f | %.1f | %s |\n", r.method.c_str(), r.build_s,
                        mb(r.bytes).c_str(), mb(r.peak).c_str(), sah, nodes, leaves, trees, r.st_mrays, r.mt_mrays,
                        100.0 * double(r.hits) / num_rays, same);
        else
            std::printf("%-16s %8.3f %10s %10s %9s %22s %9s %5s %9.3f %9.3f %6.1f %7s\n", r.method.c_str(), r.build_s,
                        mb(r.bytes).c_str(), mb(r.peak).c_str(), sah, nodes, leaves, trees, r.st_mrays, r.mt_mrays,
                        100.0 * double(r.hits) / num_rays, same);
    }
}

}  // namespace

int main(int argc, char** argv) {
    size_t num_rays = 500000;
    float traversal_cost = -1.0f;  // < 0: BuildConfig's default
    int repeat = 1;
    bool markdown = false;
    std::string only;
    std::string gltf_path = "../shared/scenes/Horse.glb";
    bool all = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--rays") && i + 1 < argc) num_rays = std::strtoull(argv[++i], nullptr, 10);
        else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) only = argv[++i];
        else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--markdown")) markdown = true;
        else if (!std::strcmp(argv[i], "--all")) all = true;
        else if (!std::strcmp(argv[i], "--gltf") && i + 1 < argc) gltf_path = argv[++i];
        else if (!std::strcmp(argv[i], "--traversal-cost") && i + 1 < argc) traversal_cost = float(std::atof(argv[++i]));
        else {
            std::fprintf(stderr, "usage: %s [--rays N] [--scene mixed300k|crowd|herd] [--all] [--gltf PATH] [--repeat K] [--markdown] "
                         "[--traversal-cost C_T]\n", argv[0]);
            return 2;
        }
    }
    const int all_threads = tbb::this_task_arena::max_concurrency();
    std::printf("bench_accel: %s, %u hardware threads (TBB max concurrency %d), Embree %s, %zu rays per scene, best of %d\n",
                cpu_model().c_str(), std::thread::hardware_concurrency(), all_threads, RTC_VERSION_STRING, num_rays, repeat);
    std::printf("stbvh/per_segment BuildConfig: defaults%s\n",
                traversal_cost >= 0.0f ? (" except traversal_cost = " + std::to_string(traversal_cost)).c_str() : "");
    std::printf("load average at start: %s", load_average().c_str());
    std::printf("rays: incoherent (origin at a random point of a random primitive, uniform direction, uniform time), "
                "closest hit\n\n");

    double mixed_ratio4 = -1, mixed_ratio8 = -1, crowd_bytes_ratio = -1, crowd_bytes_ratio4 = -1;
    struct Maker { std::string name; std::function<bench::BenchScene()> make; bool by_default; };
    const std::vector<Maker> makers = {{"mixed300k", [] { return bench::mixed_scene(); }, true},
                                       {"crowd", [] { return bench::crowd_scene(); }, true},
                                       {"herd", [&] { return bench::herd_scene(gltf_path); }, false}};
    for (const Maker& maker : makers) {
        if (only.empty() ? !(maker.by_default || all) : maker.name != only) continue;
        bench::BenchScene bs;
        try {
            bs = maker.make();
        } catch (const std::exception& e) {
            std::printf("== %s: skipped (%s)\n\n", maker.name.c_str(), e.what());
            continue;
        }
        const Scene& scene = *bs.scene;
        size_t segs = 0;
        for (const auto& g : scene.geometries) segs += size_t(g.num_prims) * std::max(1u, g.segments());
        std::printf("== %s: %s\n   %zu geometries, %zu triangles, %zu triangle segments, max segments %u, vertex data %s MB\n",
                    bs.name.c_str(), bs.description.c_str(), scene.geometries.size(), scene.num_prims(), segs,
                    scene.max_segments(), mb(scene.geometry_bytes()).c_str());
        std::fflush(stdout);
        const std::vector<Ray> rays = bench::make_surface_rays(scene, 12345, num_rays);
        const double n = double(rays.size());

        // Build everything first (all threads), then trace interleaved: the rays are cut into slices and every
        // method traces slice k before any traces slice k + 1, so background load on a shared machine hits all
        // methods alike and the ratios stay meaningful.
        std::vector<Row> rows;
        std::vector<IntersectFn> fns;
        bench::EmbreePeer embree(bs.scene);
        {
            Row r;
            r.method = "embree3";
            r.build_s = embree.stats().build_seconds;
            r.bytes = embree.stats().bytes;
            r.peak = embree.stats().peak_bytes;
            rows.push_back(r);
            fns.push_back([&embree](const Ray& ray, Hit& h) { return embree.intersect(ray, h); });
            std::printf("   built embree3 in %.2f s\n", r.build_s);
        }
        struct Config { const char* name; BuildMethod method; int width; };
        const Config configs[] = {{"stbvh w4", BuildMethod::Stbvh, 4},
                                  {"stbvh w8", BuildMethod::Stbvh, 8},
                                  {"per_segment w8", BuildMethod::PerSegment, 8}};
        std::vector<std::unique_ptr<Accel>> accels;
        for (const Config& c : configs) {
            BuildConfig cfg;
            cfg.method = c.method;
            cfg.width = c.width;
            if (traversal_cost >= 0.0f) cfg.traversal_cost = traversal_cost;
            accels.push_back(build_accel(bs.scene, cfg));
            const Accel* accel = accels.back().get();
            const AccelStats& s = accel->stats();
            Row r;
            r.method = c.name;
            r.build_s = s.build_seconds;
            r.bytes = s.bytes;
            r.peak = s.peak_build_bytes;
            r.sah = s.sah_cost;
            r.nodes = s.nodes;
            r.spatial = s.spatial_nodes;
            r.temporal = s.temporal_nodes;
            r.leaves = s.leaves;
            r.trees = s.trees;
            rows.push_back(r);
            fns.push_back([accel](const Ray& ray, Hit& h) { return accel->intersect(ray, h); });
            std::printf("   built %s in %.2f s\n", c.name, s.build_seconds);
            std::fflush(stdout);
        }
        const size_t M = rows.size();
        std::vector<std::vector<Hit>> all_hits(M, std::vector<Hit>(rays.size()));
        const size_t slices = std::max<size_t>(1, std::min<size_t>(10, rays.size() / 1000));
        std::vector<Hit> scratch;
        for (int threads : {1, all_threads}) {
            std::vector<double> seconds(M, 0.0);
            for (size_t m = 0; m < M; ++m)  // warm-up
                trace(fns[m], std::vector<Ray>(rays.begin(), rays.begin() + std::min<size_t>(rays.size(), 10000)), threads, 1,
                      scratch);
            for (size_t k = 0; k < slices; ++k) {
                const size_t b = rays.size() * k / slices, e = rays.size() * (k + 1) / slices;
                const std::vector<Ray> slice(rays.begin() + b, rays.begin() + e);
                for (size_t m = 0; m < M; ++m) {
                    seconds[m] += trace(fns[m], slice, threads, repeat, scratch);
                    if (threads == 1) std::copy(scratch.begin(), scratch.end(), all_hits[m].begin() + b);
                }
            }
            for (size_t m = 0; m < M; ++m) (threads == 1 ? rows[m].st_mrays : rows[m].mt_mrays) = n / seconds[m] / 1e6;
            if (all_threads == 1) { for (Row& r : rows) r.mt_mrays = r.st_mrays; break; }
        }
        for (size_t m = 0; m < M; ++m) {
            size_t same = 0;
            for (size_t i = 0; i < rays.size(); ++i) {
                rows[m].hits += all_hits[m][i].valid();
                same += all_hits[m][i].geom_id == all_hits[0][i].geom_id && all_hits[m][i].prim_id == all_hits[0][i].prim_id;
            }
            if (m > 0) rows[m].same_as_embree = double(same) / n;
        }
        std::printf("\n");
        print_rows(rows, n, markdown);
        const Row& e = rows[0];
        const Row& w4 = rows[1];
        const Row& w8 = rows[2];
        const Row& ps = rows[3];
        std::printf("\n   stbvh/embree single-thread throughput: w4 %.3f, w8 %.3f;  all threads: w4 %.3f, w8 %.3f\n",
                    w4.st_mrays / e.st_mrays, w8.st_mrays / e.st_mrays, w4.mt_mrays / e.mt_mrays, w8.mt_mrays / e.mt_mrays);
        std::printf("   bytes stbvh/per_segment: w4 %.3f, w8 %.3f;  stbvh w8/embree bytes %.3f\n\n",
                    double(w4.bytes) / double(ps.bytes), double(w8.bytes) / double(ps.bytes), double(w8.bytes) / double(e.bytes));
        if (bs.name == "mixed300k") { mixed_ratio4 = w4.st_mrays / e.st_mrays; mixed_ratio8 = w8.st_mrays / e.st_mrays; }
        if (bs.name == "crowd") {
            crowd_bytes_ratio = double(w8.bytes) / double(ps.bytes);
            crowd_bytes_ratio4 = double(w4.bytes) / double(ps.bytes);
        }
        std::fflush(stdout);
    }
    std::printf("load average at end: %s", load_average().c_str());
    std::printf("== issue 2 targets\n");
    if (mixed_ratio8 >= 0)
        std::printf("   mixed300k single-thread stbvh/embree: w8 %.3f, w4 %.3f (target >= 0.7): %s\n", mixed_ratio8, mixed_ratio4,
                    std::max(mixed_ratio8, mixed_ratio4) >= 0.7 ? "met" : "NOT met");
    if (crowd_bytes_ratio >= 0)
        std::printf("   crowd bytes stbvh/per_segment: w8 %.3f, w4 %.3f (target <= 0.3): %s\n", crowd_bytes_ratio,
                    crowd_bytes_ratio4, crowd_bytes_ratio <= 0.3 ? "met" : "NOT met");
    return 0;
}
