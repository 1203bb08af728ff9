/// \file Build-only benchmark (prints figures; not a timed test): Embree 3 and STBVH w8 builds of the same scene,
/// alternated run by run so background load hits both alike, at one thread and at all threads. Prints the median
/// build seconds, the median of the per-run ratios to Embree, bytes, peak build bytes, nodes and MBSAH of each
/// build variant (`--variant`, A/B in one binary). With `--rays N`, the variants' trees (of the last run) also trace
/// N incoherent rays one thread, interleaved in slices, R times: the median throughput relative to the first variant.
///
/// Usage: bench_build [--scene NAME]... [--runs R (default 5)] [--threads T (0 = all; repeatable; default 1 and 0)]
///                    [--variant NAME]... [--gltf PATH] [--rays N]
/// Variants: default, min_leaf_N (N = 1..4), sequential, sequential_all (every temporal split lazy), eager (sequential_temporal off), kway0, per_segment.

#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "bench_scenes.h"
#include "embree_peer.h"
#include "paper_scenes.h"
#include "stbvh/builder/build_accel.h"

using namespace stbvh;

namespace {

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string load_average() {
    std::ifstream f("/proc/loadavg");
    std::string line;
    std::getline(f, line);
    return line;
}

/// A named change of the default BuildConfig; false if the name is unknown.
bool apply_variant(const std::string& name, BuildConfig& c) {
    if (name == "default") return true;
    if (name == "sequential") return c.sequential_temporal = true;
    if (name == "sequential_all") return (c.sequential_min_refs = 1), c.sequential_temporal = true;
    if (name == "eager") return !(c.sequential_temporal = false);
    if (name == "kway0") return (c.kway_temporal = 0), true;
    if (name == "per_segment") return (c.method = BuildMethod::PerSegment), true;
    if (name.rfind("min_leaf_", 0) == 0) {
        c.min_leaf_size = std::atoi(name.c_str() + 9);
        return c.min_leaf_size >= 1 && c.min_leaf_size <= 16;
    }
    return false;
}

double mb(size_t b) { return double(b) / 1048576.0; }

/// Seconds per accel to trace `rays` one thread, the accels taking turns slice by slice (load hits all alike).
std::vector<double> trace_interleaved(const std::vector<std::unique_ptr<Accel>>& accels, const std::vector<Ray>& rays) {
    std::vector<double> seconds(accels.size(), 0.0);
    const size_t slices = 10;
    size_t hits = 0;
    for (size_t k = 0; k < slices; ++k)
        for (size_t m = 0; m < accels.size(); ++m) {
            const auto t0 = std::chrono::steady_clock::now();
            for (size_t i = rays.size() * k / slices; i < rays.size() * (k + 1) / slices; ++i) {
                Hit h;
                hits += accels[m]->intersect(rays[i], h);
            }
            seconds[m] += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        }
    if (hits == 0) std::printf("(no ray hit anything)\n");
    return seconds;
}

}  // namespace

int main(int argc, char** argv) {
    std::vector<std::string> scenes, variants;
    std::vector<int> threads;
    int runs = 5;
    size_t num_rays = 0;
    std::string gltf_path = "../shared/scenes/Horse.glb";
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) scenes.push_back(argv[++i]);
        else if (!std::strcmp(argv[i], "--variant") && i + 1 < argc) variants.push_back(argv[++i]);
        else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads.push_back(std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--runs") && i + 1 < argc) runs = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--gltf") && i + 1 < argc) gltf_path = argv[++i];
        else if (!std::strcmp(argv[i], "--rays") && i + 1 < argc) num_rays = std::strtoull(argv[++i], nullptr, 10);
        else {
            std::fprintf(stderr, "usage: %s [--scene NAME]... [--runs R] [--threads T]... [--variant NAME]... [--gltf PATH] [--rays N]\n",
                         argv[0]);
            return 2;
        }
    }
    if (scenes.empty()) scenes = {"static_tori", "static_soup", "mixed230k", "crowd", "sphere3turn_outside", "circle"};
    if (variants.empty()) variants = {"default"};
    if (threads.empty()) threads = {1, 0};
    for (const std::string& v : variants) {
        BuildConfig c;
        if (!apply_variant(v, c)) {
            std::fprintf(stderr, "unknown variant '%s'\n", v.c_str());
            return 2;
        }
    }
    const std::vector<std::pair<std::string, std::function<bench::BenchScene()>>> makers = {
        {"static_tori", [] { return bench::static_tori_scene(); }},
        {"static_soup", [] { return bench::static_soup_scene(); }},
        {"mixed230k", [] { return bench::mixed230k_scene(); }},
        {"mixed300k", [] { return bench::mixed_scene(); }},
        {"crowd", [] { return bench::crowd_scene(); }},
        {"herd", [&] { return bench::herd_scene(gltf_path); }},
        {"sphere1turn_outside", [] { return bench::spinning_sphere_scene(1.0f, bench::RayOrigin::Outside); }},
        {"sphere3turn_outside", [] { return bench::spinning_sphere_scene(3.0f, bench::RayOrigin::Outside); }},
        {"circle", [] { return bench::circle_scene(); }},
        {"paper_rotate2", [&] { return bench::paper::character_scene(gltf_path, "paper_rotate2", 2.0f, 33); }}};
    std::printf("bench_build: %d runs, load average at start %s\n", runs, load_average().c_str());
    std::printf("| scene | threads | variant | build s (median) | / Embree (median of runs) | runs | peak build MB | / Embree peak | peak refs MB | MB | nodes | temporal | MBSAH |\n");
    std::printf("|---|---:|---|---:|---:|---|---:|---:|---:|---:|---:|---:|---:|\n");
    for (const std::string& name : scenes) {
        auto it = std::find_if(makers.begin(), makers.end(), [&](const auto& m) { return m.first == name; });
        if (it == makers.end()) {
            std::fprintf(stderr, "unknown scene '%s'\n", name.c_str());
            return 2;
        }
        const bench::BenchScene bs = it->second();
        for (int t : threads) {
            std::vector<double> embree_s;
            size_t embree_peak = 0, embree_bytes = 0;
            std::vector<std::vector<double>> secs(variants.size()), ratios(variants.size());
            std::vector<AccelStats> stats(variants.size());
            std::vector<std::unique_ptr<Accel>> last(variants.size());
            for (int r = 0; r < runs; ++r) {
                bench::EmbreePeerOptions o;
                if (t > 0) o.device_config = "threads=" + std::to_string(t);
                double e;
                {
                    bench::EmbreePeer peer(bs.scene, o);
                    e = peer.stats().build_seconds;
                    embree_peak = peer.stats().peak_bytes, embree_bytes = peer.stats().bytes;
                }
                embree_s.push_back(e);
                for (size_t v = 0; v < variants.size(); ++v) {
                    BuildConfig c;
                    apply_variant(variants[v], c);
                    c.threads = t;
                    last[v] = build_accel(bs.scene, c);
                    stats[v] = last[v]->stats();
                    secs[v].push_back(stats[v].build_seconds);
                    ratios[v].push_back(stats[v].build_seconds / e);
                }
            }
            std::printf("| %s | %s | embree3 | %.3f | 1 | | %.2f | 1 | | %.2f | | | |\n", name.c_str(), t ? std::to_string(t).c_str() : "all",
                        median(embree_s), mb(embree_peak), mb(embree_bytes));
            for (size_t v = 0; v < variants.size(); ++v) {
                std::string per_run;
                for (double x : ratios[v]) {
                    char buf[16];
                    std::snprintf(buf, sizeof buf, per_run.empty() ? "%.3f" : " %.3f", x);
                    per_run += buf;
                }
                const AccelStats& s = stats[v];
                std::printf("| %s | %s | %s | %.3f | %.3f | %s | %.2f | %.3f | %.2f | %.2f | %zu | %zu | %.2f |\n", name.c_str(),
                            t ? std::to_string(t).c_str() : "all", variants[v].c_str(), median(secs[v]), median(ratios[v]),
                            per_run.c_str(), mb(s.peak_build_bytes), double(s.peak_build_bytes) / double(embree_peak),
                            mb(s.peak_reference_bytes), mb(s.bytes), s.nodes, s.temporal_nodes, s.sah_cost);
            }
            std::fflush(stdout);
            if (num_rays == 0 || variants.size() < 2 || t != threads.back()) continue;
            const std::vector<Ray> rays = bs.origin == bench::RayOrigin::Surface ? bench::make_surface_rays(*bs.scene, 12345, num_rays)
                                                                                  : bench::make_volume_rays(*bs.scene, bs.origin, 12345, num_rays);
            std::vector<std::vector<double>> rel(variants.size());
            for (int r = 0; r < runs; ++r) {
                const std::vector<double> sec = trace_interleaved(last, rays);
                for (size_t v = 0; v < variants.size(); ++v) rel[v].push_back(sec[0] / sec[v]);
            }
            std::printf("   %s, one-thread throughput / %s's (median of %d interleaved traces of %zu rays):", name.c_str(),
                        variants[0].c_str(), runs, rays.size());
            for (size_t v = 1; v < variants.size(); ++v) std::printf(" %s %.3f", variants[v].c_str(), median(rel[v]));
            std::printf("\n");
        }
    }
    std::printf("load average at end: %s\n", load_average().c_str());
    return 0;
}
