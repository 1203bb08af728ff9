/// \file One side of build_ab: builds bench scenes' w8 trees with the builder headers it was compiled against
/// (test::build_tree, one process, no Embree), and prints per scene and thread count the best build time of R
/// builds and an FNV-1a hash of the tree's memory and root, so two builders can be compared for time and for
/// building the same tree byte for byte.
///
///     tree_hash REPS [SCENE,SCENE,...]    (THREADS=1 or 2 to run one thread count only)

#include <tbb/task_arena.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench_scenes.h"
#include "tree_walk.h"

using namespace stbvh;

/// Whether `name` is one of the comma-separated names of `list` (an empty list names every scene).
static bool listed(const std::string& list, const std::string& name) {
    if (list.empty()) return true;
    for (size_t begin = 0; begin <= list.size();) {
        size_t end = list.find(',', begin);
        if (end == std::string::npos) end = list.size();
        if (list.compare(begin, end - begin, name) == 0) return true;
        begin = end + 1;
    }
    return false;
}

int main(int argc, char** argv) {
    const int reps = argc > 1 ? std::atoi(argv[1]) : 1;
    const std::string only = argc > 2 ? argv[2] : "";
    const char* threads_env = std::getenv("THREADS");
    const std::pair<const char*, bench::BenchScene (*)()> scenes[] = {
        {"static_tori", [] { return bench::static_tori_scene(); }},
        {"static_soup", [] { return bench::static_soup_scene(); }},
        {"static_slivers", [] { return bench::static_slivers_scene(); }},
        {"mixed230k", [] { return bench::mixed230k_scene(); }},
        {"crowd", [] { return bench::crowd_scene(); }},
        {"sphere3turn", [] { return bench::spinning_sphere_scene(3.0f, bench::RayOrigin::Outside); }},
    };
    for (const auto& [name, make] : scenes) {
        if (!listed(only, name)) continue;
        const bench::BenchScene bs = make();
        BuildConfig cfg;
        cfg.width = 8;
        for (int threads : {1, 2}) {
            if (threads_env && std::atoi(threads_env) != threads) continue;
            tbb::task_arena arena(threads);
            double best = 1e30;
            uint64_t hash = 0;
            for (int r = 0; r < reps; ++r) {
                const auto t0 = std::chrono::steady_clock::now();
                const Bvh<8> tree = arena.execute([&] { return test::build_tree<8>(*bs.scene, cfg); });
                best = std::min(best, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
                hash = 1469598103934665603ull;
                const unsigned char* p = tree.memory.empty() ? nullptr : tree.memory.data()->bytes;
                for (size_t i = 0, n = tree.memory.size() * sizeof(TreeLine); i < n; ++i) hash = (hash ^ p[i]) * 1099511628211ull;
                hash ^= tree.root.bits;
            }
            std::printf("%s threads=%d hash=%016llx best_s=%.4f\n", name, threads, (unsigned long long)hash, best);
            std::fflush(stdout);
        }
    }
}
