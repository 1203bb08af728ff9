/// \file A/B of two traversal versions on the same trees, in one process (not part of the CMake build; run.sh
/// builds it): "old" is the traversal, node, leaf and triangle tests of a git revision's headers (side_trace.cpp,
/// compiled into namespace stbvh_old); "new" is the worktree's (side_trace.cpp again);
/// Embree 3 (one thread) is the reference. Per scene and ray kind (surface, camera, outside aimed in, interior):
/// throughput ratios old / Embree, new / Embree and new / old, each the median of `--runs` passes that trace the
/// rays in 2,000-ray slices, the three methods taking turns, timed in thread CPU time; and how many rays' hits
/// differ between old and new (byte for byte; must be 0).
/// Usage: traverse_ab [--rays N] [--runs R] SCENE... (static_tori static_soup static_slivers crowd mixed230k
/// sphere3turn_outside); KIND=camera (etc.) limits it to one ray kind.
#include <time.h>
#include <cstdio>
#include <cstring>
#include <functional>
#include "bench_scenes.h"
#include "embree_peer.h"
#include "stbvh/builder/mbsah_builder.h"
#include "stbvh/geometry/leaf_intersector.h"
#include "stbvh/traverse/traverse.h"
extern "C" bool traverse_ab_old_intersect(const void* scene, const void* bvh, const void* ray, void* hit);
extern "C" bool traverse_ab_new_intersect(const void* scene, const void* bvh, const void* ray, void* hit);
using namespace stbvh;
static double ts() { timespec t; clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t); return t.tv_sec + 1e-9 * t.tv_nsec; }
static double med(std::vector<double> v) { std::sort(v.begin(), v.end()); return v[v.size() / 2]; }
int main(int argc, char** argv) {
    size_t n = 100000; int runs = 5;
    std::vector<std::string> scenes;
    for (int i = 1; i < argc; ++i) {
        if (!strcmp(argv[i], "--rays")) n = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--runs")) runs = atoi(argv[++i]);
        else scenes.push_back(argv[i]);
    }
    for (const std::string& name : scenes) {
        bench::BenchScene bs = name == "static_tori" ? bench::static_tori_scene() : name == "static_soup" ? bench::static_soup_scene()
                               : name == "static_slivers" ? bench::static_slivers_scene() : name == "crowd" ? bench::crowd_scene()
                               : name == "mixed230k" ? bench::mixed230k_scene() : name == "sphere3turn_outside" ? bench::spinning_sphere_scene(3.0f, bench::RayOrigin::Outside)
                               : throw std::invalid_argument("unknown scene " + name);
        const Scene& scene = *bs.scene;
        BuildConfig cfg;
        MemoryCounter counter;
        MbsahBuilder<8> builder(scene, cfg, counter);
        const Bvh<8> bvh = builder.build(TimeRange(0, 1));
        // The old version traces its own copy of the tree: sharing one would let whichever traces second find the
        // slice's nodes in cache (identical code measured 1.02-1.15x "faster" that way on incoherent rays).
        Bvh<8> bvh_old;
        bvh_old.memory.assign(bvh.memory.begin(), bvh.memory.end());
        bvh_old.counts = bvh.counts, bvh_old.root = bvh.root, bvh_old.root_bounds = bvh.root_bounds, bvh_old.root_range = bvh.root_range;
        bench::EmbreePeerOptions eo; eo.device_config = "threads=1";
        const bench::EmbreePeer embree(bs.scene, eo);
        auto f_new = [&](const Ray& ray, Hit& hit) { return traverse_ab_new_intersect(&scene, &bvh, &ray, &hit); };
        auto f_old = [&](const Ray& ray, Hit& hit) { return traverse_ab_old_intersect(&scene, &bvh_old, &ray, &hit); };
        std::vector<std::function<bool(const Ray&, Hit&)>> fns = {[&](const Ray& r, Hit& h) { return embree.intersect(r, h); }, f_old, f_new};
        // "away" (only with KIND=away): the camera rays reversed, so each tests the root and misses all of it: the
        // per-ray fixed cost (setup, one node, the call).
        const char* kinds[] = {"surface", "camera", "outside", "interior", "away"};
        const char* only = getenv("KIND");
        for (int k = 0; k < 5; ++k) {
            if (only ? strcmp(only, kinds[k]) != 0 : k == 4) continue;
            std::vector<Ray> rays = k == 0 ? bench::make_surface_rays(scene, 12345, n) : k == 1 || k == 4 ? bench::make_camera_rays(scene, 777, n)
                                    : bench::make_volume_rays(scene, k == 2 ? bench::RayOrigin::Outside : bench::RayOrigin::Interior, 4242, n);
            if (k == 4)
                for (Ray& r : rays) r.dir = -r.dir;
            size_t diff = 0;
            for (const Ray& r : rays) { Hit a, b; f_old(r, a); f_new(r, b); diff += memcmp(&a, &b, sizeof a) != 0; }
            std::vector<double> ro, rn, rno, ns_e, ns_n;
            for (int run = 0; run < runs; ++run) {
                double sec[3] = {0, 0, 0};
                for (size_t b = 0; b < rays.size(); b += 2000)
                    for (int f = 0; f < 3; ++f) { const double t0 = ts(); for (size_t i = b; i < std::min(rays.size(), b + 2000); ++i) { Hit h; fns[f](rays[i], h); } sec[f] += ts() - t0; }
                ns_e.push_back(1e9 * sec[0] / double(rays.size())), ns_n.push_back(1e9 * sec[2] / double(rays.size()));
                ro.push_back(sec[0] / sec[1]); rn.push_back(sec[0] / sec[2]); rno.push_back(sec[1] / sec[2]);
            }
            std::printf("%-14s %-9s old/E %.3f  new/E %.3f  new/old %.3f (%.3f..%.3f)  hits differ %zu  ns/ray E %.0f new %.0f\n", name.c_str(), kinds[k], med(ro), med(rn), med(rno),
                        *std::min_element(rno.begin(), rno.end()), *std::max_element(rno.begin(), rno.end()), diff, med(ns_e), med(ns_n));
            std::fflush(stdout);
        }
    }
}
