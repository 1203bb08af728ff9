/// \file Acceleration-structure benchmark (a program that prints figures, not a timed test).
///
/// For each scene of bench_scenes.h, side by side in one run: build time, bytes, MBSAH cost, node counts, peak
/// build bytes, and single-thread / all-thread closest-hit throughput on the same incoherent rays, plus camera
/// rays, for stbvh (width 4 and 8), per_segment (width 8) and Embree 3 (rtcSetGeometryTimeStepCount,
/// RTC_SCENE_FLAG_NONE, default build quality); then the ratios of issue 12 (against Embree and against
/// per_segment) as medians over `--runs` repetitions of the interleaved tracing, and a summary table.
///
/// Usage: bench_accel [--rays N (default 500000)] [--scene NAME]... [--all] [--paper] [--repeat K] [--runs R] [--markdown]
///                    [--st-build (also one-thread builds of Embree and stbvh w8)] [--no-all-threads]
///                    [--gltf PATH (herd model; default ../shared/scenes/Horse.glb)]
///                    [--traversal-cost C_T (stbvh and per_segment builds; default BuildConfig's)]
///                    [--kway K (most intervals of the look-ahead k-way temporal split; 0 = off)]
///                    [--no-inline (static triangles in primitive-entry leaves, not inline blocks)]
///                    [--no-inline-two-step (two-step triangles in primitive-entry leaves, not inline blocks)]
///                    [--paper-segments (the MBSAH counts every active segment, also of linear motion, as the paper)]
///                    [--sequential (BuildConfig::sequential_temporal)] [--min-leaf-size M (BuildConfig::min_leaf_size)]
///                    [--no-spatial (no SBVH spatial splits)] [--spatial-budget B (most references per primitive)]
///                    [--spatial-node-overlap F] [--spatial-min-refs M] (BuildConfig::spatial_node_overlap, spatial_min_refs)
///                    [--spatial-ab (also stbvh w8 without spatial splits, traced in the same interleaved runs)]
///                    [--embree-high (also Embree at RTC_BUILD_QUALITY_HIGH, its spatial split BVH, traced alike)]
///                    [--no-ray-kinds (skip the static scenes' ray-kind table)]
/// Static scenes (every geometry one step) also get a ray-kind table: Embree and stbvh w8 (and w4) trace, one thread,
/// interleaved in one run (thread CPU time, 2,000-ray slices), four kinds of rays: from surfaces, camera rays, from outside aimed in, and from random
/// points of the bounds (interior, empty space), so no ray kind is measured alone.
/// Scenes: static_tori, static_soup, static_slivers, mixed230k, sphere{1,3}turn_{outside,centre}, circle, mixed300k, crowd (by
/// default) and herd (a real glTF model; with --all or --scene herd); the paper-like scenes of paper_scenes.h
/// (paper_character, paper_translate, paper_rotate05, paper_rotate2, paper_crowd, paper_train; with --all, --scene
/// or --paper). --paper runs those and circle and ends with the paper's Tables 2 and 3 on them (paper_table.h).
/// Threads: stbvh and Embree trace through the same TBB parallel loop inside a tbb::task_arena of 1 thread
/// (single) or of all hardware threads; builds use all threads.

#include <embree3/rtcore.h>
#include <time.h>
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
#include "paper_table.h"
#include "stbvh/builder/build_accel.h"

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

/// Median of a list (the list is copied).
double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

/// Seconds per method for tracing `rays` with `threads`, interleaved by slices so background load falls on all
/// methods alike; hits of each method go to `hits[m]` if not null.
std::vector<double> trace_interleaved(const std::vector<IntersectFn>& fns, const std::vector<Ray>& rays, int threads, int repeat,
                                      std::vector<std::vector<Hit>>* hits) {
    const size_t M = fns.size();
    std::vector<double> seconds(M, 0.0);
    std::vector<Hit> scratch;
    const std::vector<Ray> warm(rays.begin(), rays.begin() + std::min<size_t>(rays.size(), 10000));
    for (size_t m = 0; m < M; ++m) trace(fns[m], warm, threads, 1, scratch);
    const size_t slices = std::max<size_t>(1, std::min<size_t>(10, rays.size() / 1000));
    for (size_t k = 0; k < slices; ++k) {
        const size_t b = rays.size() * k / slices, e = rays.size() * (k + 1) / slices;
        const std::vector<Ray> slice(rays.begin() + b, rays.begin() + e);
        for (size_t m = 0; m < M; ++m) {
            seconds[m] += trace(fns[m], slice, threads, repeat, scratch);
            if (hits) std::copy(scratch.begin(), scratch.end(), (*hits)[m].begin() + b);
        }
    }
    return seconds;
}

double thread_seconds() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
}

/// Thread CPU seconds per method for tracing `rays` on this thread, the methods taking turns slice by slice (2,000
/// rays); time the thread was descheduled on a loaded machine is not counted. Hits of method m go to (*hits)[m].
std::vector<double> trace_thread_interleaved(const std::vector<IntersectFn>& fns, const std::vector<Ray>& rays,
                                             std::vector<std::vector<Hit>>* hits) {
    std::vector<double> seconds(fns.size(), 0.0);
    for (size_t m = 0; m < fns.size(); ++m)  // warm-up
        for (size_t i = 0; i < std::min<size_t>(rays.size(), 2000); ++i) {
            Hit h;
            fns[m](rays[i], h);
        }
    for (size_t b = 0; b < rays.size(); b += 2000) {
        const size_t e = std::min(rays.size(), b + 2000);
        for (size_t m = 0; m < fns.size(); ++m) {
            const double t0 = thread_seconds();
            for (size_t i = b; i < e; ++i) {
                Hit h;
                if (!fns[m](rays[i], h)) h = Hit{};
                if (hits) (*hits)[m][i] = h;
            }
            seconds[m] += thread_seconds() - t0;
        }
    }
    return seconds;
}

/// One row of the ray-kind table: one scene, one kind of rays, Embree against stbvh w8 and w4.
struct KindRow {
    std::string scene, kind;
    size_t rays = 0;
    double embree = 0, w8 = 0, w4 = 0;        ///< one-thread Mrays/s, medians over runs
    double w8_e = 0, w8_lo = 0, w8_hi = 0;    ///< w8 / Embree throughput: median, min, max over runs
    double w4_e = 0;                          ///< w4 / Embree, median
    double hit = 0;                           ///< fraction of rays Embree hits
};

/// The four ray kinds of a static scene (`n` rays each): surface starts, camera rays, from outside aimed in, and
/// from random points of the bounds; `fns` = {Embree, stbvh w8, stbvh w4} trace them on this thread, interleaved
/// by slices, timed in thread CPU time, every kind in every run, `runs` times.
std::vector<KindRow> trace_ray_kinds(const std::string& scene_name, const Scene& scene, const std::vector<IntersectFn>& fns, size_t n,
                                     int runs) {
    struct Kind { const char* name; std::vector<Ray> rays; };
    std::vector<Kind> kinds;
    kinds.push_back({"surface", bench::make_surface_rays(scene, 12345, n)});
    kinds.push_back({"camera", bench::make_camera_rays(scene, 777, n)});
    kinds.push_back({"outside", bench::make_volume_rays(scene, bench::RayOrigin::Outside, 4242, n)});
    kinds.push_back({"interior", bench::make_volume_rays(scene, bench::RayOrigin::Interior, 2424, n)});
    std::vector<KindRow> rows(kinds.size());
    std::vector<std::vector<double>> e(kinds.size()), w8(kinds.size()), w4(kinds.size()), r8(kinds.size()), r4(kinds.size());
    for (int run = 0; run < runs; ++run)
        for (size_t k = 0; k < kinds.size(); ++k) {
            std::vector<std::vector<Hit>> hits(fns.size(), std::vector<Hit>(kinds[k].rays.size()));
            const std::vector<double> s = trace_thread_interleaved(fns, kinds[k].rays, run == 0 ? &hits : nullptr);
            const double m = double(kinds[k].rays.size()) / 1e6;
            e[k].push_back(m / s[0]), w8[k].push_back(m / s[1]), w4[k].push_back(m / s[2]);
            r8[k].push_back(s[0] / s[1]), r4[k].push_back(s[0] / s[2]);
            if (run == 0) {
                size_t h = 0;
                for (const Hit& x : hits[0]) h += x.valid();
                rows[k].hit = double(h) / double(std::max<size_t>(1, kinds[k].rays.size()));
            }
        }
    for (size_t k = 0; k < kinds.size(); ++k) {
        KindRow& r = rows[k];
        r.scene = scene_name, r.kind = kinds[k].name, r.rays = kinds[k].rays.size();
        r.embree = median(e[k]), r.w8 = median(w8[k]), r.w4 = median(w4[k]);
        r.w8_e = median(r8[k]), r.w4_e = median(r4[k]);
        r.w8_lo = *std::min_element(r8[k].begin(), r8[k].end()), r.w8_hi = *std::max_element(r8[k].begin(), r8[k].end());
    }
    return rows;
}

void print_kind_rows(const std::vector<KindRow>& rows) {
    std::printf("| scene | rays | count | Embree hits %% | embree3 Mrays/s | stbvh w8 Mrays/s | **w8 / Embree** (min-max) | w4 / Embree |\n");
    std::printf("|---|---|---:|---:|---:|---:|---:|---:|\n");
    for (const KindRow& r : rows)
        std::printf("| %s | %s | %zu | %.1f | %.3f | %.3f | **%.3f** (%.3f-%.3f) | %.3f |\n", r.scene.c_str(), r.kind.c_str(), r.rays,
                    100.0 * r.hit, r.embree, r.w8, r.w8_e, r.w8_lo, r.w8_hi, r.w4_e);
    std::printf("\n");
}

}  // namespace

int main(int argc, char** argv) {
    size_t num_rays = 500000;
    float traversal_cost = -1.0f;  // < 0: BuildConfig's default
    int repeat = 1, runs = 1, kway = -1, min_leaf_size = -1;  // < 0: BuildConfig's default
    bool markdown = false, st_build = false, all_threads_runs = true, inline_static = true,
         inline_two_step = true, paper_segments = false, spatial = true, spatial_ab = false, embree_high = false, sequential = false,
         ray_kinds = true;
    float spatial_budget = -1.0f, spatial_node_overlap = -1.0f;
    int spatial_min_refs = -1;
    std::vector<std::string> only;
    std::string gltf_path = "../shared/scenes/Horse.glb";
    bool all = false, paper = false;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--rays") && i + 1 < argc) num_rays = std::strtoull(argv[++i], nullptr, 10);
        else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) only.push_back(argv[++i]);
        else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--markdown")) markdown = true;
        else if (!std::strcmp(argv[i], "--all")) all = true;
        else if (!std::strcmp(argv[i], "--paper")) paper = true;
        else if (!std::strcmp(argv[i], "--st-build")) st_build = true;
        else if (!std::strcmp(argv[i], "--no-all-threads")) all_threads_runs = false;
        else if (!std::strcmp(argv[i], "--gltf") && i + 1 < argc) gltf_path = argv[++i];
        else if (!std::strcmp(argv[i], "--traversal-cost") && i + 1 < argc) traversal_cost = float(std::atof(argv[++i]));
        else if (!std::strcmp(argv[i], "--kway") && i + 1 < argc) kway = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--no-inline")) inline_static = false;
        else if (!std::strcmp(argv[i], "--no-inline-two-step")) inline_two_step = false;
        else if (!std::strcmp(argv[i], "--paper-segments")) paper_segments = true;
        else if (!std::strcmp(argv[i], "--sequential")) sequential = true;
        else if (!std::strcmp(argv[i], "--min-leaf-size") && i + 1 < argc) min_leaf_size = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--no-spatial")) spatial = false;
        else if (!std::strcmp(argv[i], "--spatial-ab")) spatial_ab = true;
        else if (!std::strcmp(argv[i], "--embree-high")) embree_high = true;
        else if (!std::strcmp(argv[i], "--no-ray-kinds")) ray_kinds = false;
        else if (!std::strcmp(argv[i], "--spatial-budget") && i + 1 < argc) spatial_budget = float(std::atof(argv[++i]));
        else if (!std::strcmp(argv[i], "--spatial-node-overlap") && i + 1 < argc) spatial_node_overlap = float(std::atof(argv[++i]));
        else if (!std::strcmp(argv[i], "--spatial-min-refs") && i + 1 < argc) spatial_min_refs = std::atoi(argv[++i]);
        else {
            std::fprintf(stderr, "usage: %s [--rays N] [--scene NAME]... [--all] [--paper] [--gltf PATH] [--repeat K] [--runs R] [--markdown] "
                         "[--st-build] [--no-all-threads] [--traversal-cost C_T] [--kway K] [--no-inline] [--no-inline-two-step] [--paper-segments] [--sequential] [--min-leaf-size M]\n"
                         "       [--no-spatial] [--spatial-budget B] [--spatial-node-overlap F] [--spatial-min-refs M] [--spatial-ab] [--embree-high] [--no-ray-kinds]\n", argv[0]);
            return 2;
        }
    }
    const int all_threads = tbb::this_task_arena::max_concurrency();
    std::printf("bench_accel: %s, %u hardware threads (TBB max concurrency %d), Embree %s, %zu rays per scene, best of %d, "
                "median of %d runs\n",
                cpu_model().c_str(), std::thread::hardware_concurrency(), all_threads, RTC_VERSION_STRING, num_rays, repeat, runs);
    std::printf("stbvh/per_segment BuildConfig: defaults%s\n",
                traversal_cost >= 0.0f ? (" except traversal_cost = " + std::to_string(traversal_cost)).c_str() : "");
    std::printf("load average at start: %s", load_average().c_str());
    std::printf("rays: incoherent (surface: origin at a random point of a random primitive; outside: from a sphere of 3 scene "
                "radii aimed into the bounds; centre: from the bounds centre), uniform direction and time, closest hit; "
                "camera: pinhole grid in scanline order from 2 scene radii\n\n");

    struct Maker { std::string name; std::function<bench::BenchScene()> make; bool by_default; };
    const std::vector<Maker> makers = {
        {"static_tori", [] { return bench::static_tori_scene(); }, true},
        {"static_soup", [] { return bench::static_soup_scene(); }, true},
        {"static_slivers", [] { return bench::static_slivers_scene(); }, true},
        {"mixed230k", [] { return bench::mixed230k_scene(); }, true},
        {"sphere1turn_outside", [] { return bench::spinning_sphere_scene(1.0f, bench::RayOrigin::Outside); }, true},
        {"sphere1turn_centre", [] { return bench::spinning_sphere_scene(1.0f, bench::RayOrigin::Centre); }, true},
        {"sphere3turn_outside", [] { return bench::spinning_sphere_scene(3.0f, bench::RayOrigin::Outside); }, true},
        {"sphere3turn_centre", [] { return bench::spinning_sphere_scene(3.0f, bench::RayOrigin::Centre); }, true},
        {"circle", [] { return bench::circle_scene(); }, true},
        {"mixed300k", [] { return bench::mixed_scene(); }, true},
        {"crowd", [] { return bench::crowd_scene(); }, true},
        {"herd", [&] { return bench::herd_scene(gltf_path); }, false},
        {"paper_character", [&] { return bench::paper::character_scene(gltf_path, "paper_character", 1.0f, 17); }, false},
        {"paper_translate", [&] { return bench::paper::translate_scene(gltf_path); }, false},
        {"paper_rotate05", [&] { return bench::paper::character_scene(gltf_path, "paper_rotate05", 0.5f, 9); }, false},
        {"paper_rotate2", [&] { return bench::paper::character_scene(gltf_path, "paper_rotate2", 2.0f, 33); }, false},
        {"paper_crowd", [&] { return bench::paper::crowd_scene(gltf_path); }, false},
        {"paper_train", [] { return bench::paper::train_scene(); }, false}};
    if (paper && only.empty())
        only = {"paper_character", "paper_translate", "paper_rotate05", "paper_rotate2", "paper_crowd", "paper_train", "circle"};
    std::vector<bench::paper::SceneFigures> paper_figures;
    struct Summary { std::string scene; double w8_e_st, w8_e_mt, w8_e_cam, w4_e_st, w8_ps_st, w8_ps_cam, bytes_e, bytes_ps, build_e, build1_e, sah; };
    std::vector<Summary> summary;
    struct AbSummary { std::string scene; double st, mt, cam, off_e, bytes, build, sah_on, sah_off; };
    std::vector<KindRow> kind_rows;
    std::vector<AbSummary> ab_summary;
    for (const Maker& maker : makers) {
        if (only.empty() ? !(maker.by_default || all) : std::find(only.begin(), only.end(), maker.name) == only.end()) continue;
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
        // Embree traces the circle 400-7000x slower than stbvh (see RESULTS.md), so it gets at most 20000 rays there
        // (1000 with --paper): 500000 rays would keep Embree busy for hours.
        const size_t circle_rays = paper ? 1000 : 20000;
        const size_t scene_rays = maker.name == "circle" ? std::min(num_rays, circle_rays) : num_rays;
        const std::vector<Ray> rays = bs.origin == bench::RayOrigin::Surface ? bench::make_surface_rays(scene, 12345, scene_rays)
                                                                              : bench::make_volume_rays(scene, bs.origin, 12345, scene_rays);
        const std::vector<Ray> camera_rays = bench::make_camera_rays(scene, 777, scene_rays / 2);
        const double n = double(rays.size());

        // Build everything first (all threads), then trace interleaved: the rays are cut into slices and every
        // method traces slice k before any traces slice k + 1, so background load on a shared machine hits all
        // methods alike and the ratios stay meaningful.
        std::vector<Row> rows;
        std::vector<IntersectFn> fns;
        bench::EmbreePeer embree(bs.scene);
        double embree_build1 = -1, stbvh_build1 = -1;
        if (st_build) {  // one-thread builds of Embree and stbvh w8, for the build-time ratio only
            bench::EmbreePeerOptions o;
            o.device_config = "threads=1";
            bench::EmbreePeer e1(bs.scene, o);
            embree_build1 = e1.stats().build_seconds;
            BuildConfig cfg;
            cfg.threads = 1;
            if (traversal_cost >= 0.0f) cfg.traversal_cost = traversal_cost;
            if (kway >= 0) cfg.kway_temporal = kway;
            cfg.inline_static_triangles = inline_static;
            cfg.inline_two_step_triangles = inline_two_step;
            cfg.count_linear_motion_once = !paper_segments;
            cfg.sequential_temporal = sequential;
            if (min_leaf_size > 0) cfg.min_leaf_size = min_leaf_size;
            cfg.spatial_splits = spatial;
            if (spatial_budget >= 1.0f) cfg.spatial_budget = spatial_budget;
            if (spatial_node_overlap >= 0.0f) cfg.spatial_node_overlap = spatial_node_overlap;
            if (spatial_min_refs >= 0) cfg.spatial_min_refs = spatial_min_refs;
            stbvh_build1 = build_accel(bs.scene, cfg)->stats().build_seconds;
            std::printf("   one-thread builds: embree3 %.3f s, stbvh w8 %.3f s (ratio %.3f)\n", embree_build1, stbvh_build1,
                        stbvh_build1 / embree_build1);
            if (spatial_ab) {
                cfg.spatial_splits = false;
                const double off = build_accel(bs.scene, cfg)->stats().build_seconds;
                std::printf("   one-thread build without spatial splits: stbvh w8 %.3f s (with / without %.3f)\n", off, stbvh_build1 / off);
            }
        }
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
        struct Config { const char* name; BuildMethod method; int width; bool no_spatial = false; };
        std::vector<Config> configs = {{"stbvh w4", BuildMethod::Stbvh, 4},
                                       {"stbvh w8", BuildMethod::Stbvh, 8},
                                       {"per_segment w8", BuildMethod::PerSegment, 8}};
        if (spatial_ab) configs.push_back({"w8 no-spatial", BuildMethod::Stbvh, 8, true});
        std::vector<std::unique_ptr<Accel>> accels;
        for (const Config& c : configs) {
            BuildConfig cfg;
            cfg.method = c.method;
            cfg.width = c.width;
            if (traversal_cost >= 0.0f) cfg.traversal_cost = traversal_cost;
            if (kway >= 0) cfg.kway_temporal = kway;
            cfg.inline_static_triangles = inline_static;
            cfg.inline_two_step_triangles = inline_two_step;
            cfg.count_linear_motion_once = !paper_segments;
            cfg.sequential_temporal = sequential;
            if (min_leaf_size > 0) cfg.min_leaf_size = min_leaf_size;
            cfg.spatial_splits = spatial;
            if (spatial_budget >= 1.0f) cfg.spatial_budget = spatial_budget;
            if (spatial_node_overlap >= 0.0f) cfg.spatial_node_overlap = spatial_node_overlap;
            if (spatial_min_refs >= 0) cfg.spatial_min_refs = spatial_min_refs;
            if (c.no_spatial) cfg.spatial_splits = false;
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
        std::unique_ptr<bench::EmbreePeer> high;
        size_t high_index = 0;
        if (embree_high) {
            bench::EmbreePeerOptions o;
            o.quality = RTC_BUILD_QUALITY_HIGH;
            high = std::make_unique<bench::EmbreePeer>(bs.scene, o);
            Row r;
            r.method = "embree3 high";
            r.build_s = high->stats().build_seconds;
            r.bytes = high->stats().bytes;
            r.peak = high->stats().peak_bytes;
            high_index = rows.size();
            rows.push_back(r);
            bench::EmbreePeer* peer = high.get();
            fns.push_back([peer](const Ray& ray, Hit& h) { return peer->intersect(ray, h); });
            std::printf("   built embree3 high in %.2f s\n", r.build_s);
        }
        const size_t M = rows.size();
        std::vector<std::vector<Hit>> all_hits(M, std::vector<Hit>(rays.size()));
        // Per run: Mrays/s of every method (one thread, all threads, camera rays one thread); the table shows medians.
        std::vector<std::vector<double>> st(M), mt(M), cam(M);
        std::vector<double> r_w8_e, r_w8_e_mt, r_w8_e_cam, r_w4_e, r_w8_ps, r_w8_ps_cam, r_w4_ps, r_ab, r_ab_mt, r_ab_cam, r_ab_e, r_hi,
            r_hi_cam, r_hi_e;
        for (int run = 0; run < runs; ++run) {
            const std::vector<double> s1 = trace_interleaved(fns, rays, 1, repeat, run == 0 ? &all_hits : nullptr);
            const std::vector<double> sc = trace_interleaved(fns, camera_rays, 1, repeat, nullptr);
            const std::vector<double> sm = all_threads > 1 && all_threads_runs ? trace_interleaved(fns, rays, all_threads, repeat, nullptr) : s1;
            for (size_t m = 0; m < M; ++m) {
                st[m].push_back(n / s1[m] / 1e6);
                mt[m].push_back(n / sm[m] / 1e6);
                cam[m].push_back(double(camera_rays.size()) / sc[m] / 1e6);
            }
            r_w8_e.push_back(s1[0] / s1[2]);
            r_w4_e.push_back(s1[0] / s1[1]);
            r_w8_e_mt.push_back(sm[0] / sm[2]);
            r_w8_e_cam.push_back(sc[0] / sc[2]);
            r_w8_ps.push_back(s1[3] / s1[2]);
            r_w4_ps.push_back(s1[3] / s1[1]);
            r_w8_ps_cam.push_back(sc[3] / sc[2]);
            if (spatial_ab) {
                r_ab.push_back(s1[4] / s1[2]), r_ab_mt.push_back(sm[4] / sm[2]), r_ab_cam.push_back(sc[4] / sc[2]);
                r_ab_e.push_back(s1[0] / s1[4]);
            }
            if (embree_high) {
                r_hi.push_back(s1[high_index] / s1[2]), r_hi_cam.push_back(sc[high_index] / sc[2]);
                r_hi_e.push_back(s1[0] / s1[high_index]);
            }
        }
        for (size_t m = 0; m < M; ++m) rows[m].st_mrays = median(st[m]), rows[m].mt_mrays = median(mt[m]);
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
        std::printf("\n   camera rays, one thread (Mrays/s, median): embree3 %.3f, stbvh w4 %.3f, stbvh w8 %.3f, per_segment %.3f\n",
                    median(cam[0]), median(cam[1]), median(cam[2]), median(cam[3]));
        std::printf("   stbvh/embree throughput (median of %d runs): one thread w4 %.3f, w8 %.3f (runs:", runs, median(r_w4_e), median(r_w8_e));
        for (double r : r_w8_e) std::printf(" %.3f", r);
        std::printf(");  all threads w8 %.3f;  camera w8 %.3f\n", median(r_w8_e_mt), median(r_w8_e_cam));
        std::printf("   stbvh w8/per_segment throughput: one thread %.3f, camera %.3f\n", median(r_w8_ps), median(r_w8_ps_cam));
        std::printf("   bytes stbvh/per_segment: w4 %.3f, w8 %.3f;  stbvh w8/embree bytes %.3f;  build stbvh w8/embree (all threads) %.3f\n\n",
                    double(w4.bytes) / double(ps.bytes), double(w8.bytes) / double(ps.bytes), double(w8.bytes) / double(e.bytes),
                    w8.build_s / e.build_s);
        if (spatial_ab) {
            const Row& ns = rows[4];
            std::printf("   spatial A/B: stbvh w8 / w8 no-spatial throughput one thread %.3f (runs:", median(r_ab));
            for (double r : r_ab) std::printf(" %.3f", r);
            std::printf("), all threads %.3f, camera %.3f; no-spatial / embree one thread %.3f; bytes %.3f, build %.3f, MBSAH %.2f / %.2f\n\n",
                        median(r_ab_mt), median(r_ab_cam), median(r_ab_e), double(w8.bytes) / double(ns.bytes), w8.build_s / ns.build_s,
                        w8.sah, ns.sah);
            ab_summary.push_back({bs.name, median(r_ab), median(r_ab_mt), median(r_ab_cam), median(r_ab_e), double(w8.bytes) / double(ns.bytes),
                                  w8.build_s / ns.build_s, w8.sah, ns.sah});
        }
        if (embree_high) {
            const Row& hr = rows[high_index];
            std::printf("   embree high (spatial splits): stbvh w8 / embree high one thread %.3f, camera %.3f; embree high / embree "
                        "one thread %.3f; bytes w8 / embree high %.3f; build embree high / embree %.3f\n\n",
                        median(r_hi), median(r_hi_cam), median(r_hi_e), double(w8.bytes) / double(hr.bytes), hr.build_s / e.build_s);
        }
        if (ray_kinds && scene.max_segments() == 1 && scene.instances.empty()) {
            bool all_static = true;
            for (const auto& g : scene.geometries) all_static &= g.steps == 1;
            if (all_static) {
                const std::vector<KindRow> k = trace_ray_kinds(bs.name, scene, {fns[0], fns[2], fns[1]}, scene_rays, runs);
                print_kind_rows(k);
                kind_rows.insert(kind_rows.end(), k.begin(), k.end());
            }
        }
        summary.push_back({bs.name, median(r_w8_e), median(r_w8_e_mt), median(r_w8_e_cam), median(r_w4_e), median(r_w8_ps),
                           median(r_w8_ps_cam), double(w8.bytes) / double(e.bytes), double(w8.bytes) / double(ps.bytes),
                           w8.build_s / e.build_s, st_build ? stbvh_build1 / embree_build1 : -1.0, w8.sah});
        bench::paper::SceneFigures pf{bs.name, bs.description, scene.num_prims(), rays.size(), {}, median(r_w4_e), median(r_w8_e),
                                      median(r_w4_ps), median(r_w8_ps)};
        for (const Row& r : rows)
            pf.methods.push_back({r.method, double(r.bytes) / 1048576.0, r.sah, double(scene.num_prims()) / r.build_s / 1e6, r.st_mrays,
                                  double(r.peak) / 1048576.0});
        paper_figures.push_back(pf);
        std::fflush(stdout);
    }
    std::printf("load average at end: %s", load_average().c_str());
    if (paper) bench::paper::print_tables(paper_figures, runs, repeat);
    std::printf("\n== summary: stbvh w8 ratios (medians of %d runs)\n\n", runs);
    std::printf("| scene | vs Embree 1 thread | all threads | camera | w4 vs Embree | vs per_segment 1 thread | camera | "
                "bytes / Embree | bytes / per_segment | build / Embree (all threads) | build / Embree (1 thread) | MBSAH w8 |\n");
    std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for (const Summary& s : summary) {
        char b1[32];
        if (s.build1_e >= 0) std::snprintf(b1, sizeof b1, "%.2f", s.build1_e); else std::snprintf(b1, sizeof b1, "-");
        std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f | %s | %.2f |\n", s.scene.c_str(), s.w8_e_st,
                    s.w8_e_mt, s.w8_e_cam, s.w4_e_st, s.w8_ps_st, s.w8_ps_cam, s.bytes_e, s.bytes_ps, s.build_e, b1, s.sah);
    }
    if (!kind_rows.empty()) {
        std::printf("\n== static scenes by ray kind: throughput / Embree's, one thread (thread CPU time), median of %d runs (min-max)\n\n", runs);
        print_kind_rows(kind_rows);
    }
    if (spatial_ab) {
        std::printf("\n== spatial splits A/B: stbvh w8 (default, spatial splits) against w8 without (medians of %d runs)\n\n", runs);
        std::printf("| scene | on / off 1 thread | all threads | camera | off vs Embree 1 thread | bytes on / off | build on / off | MBSAH on | MBSAH off |\n");
        std::printf("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        for (const AbSummary& s : ab_summary)
            std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.3f | %.2f | %.2f | %.2f |\n", s.scene.c_str(), s.st, s.mt, s.cam, s.off_e, s.bytes,
                        s.build, s.sah_on, s.sah_off);
    }
    return 0;
}
