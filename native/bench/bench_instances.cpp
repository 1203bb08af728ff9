// Instancing versus baking every copy: bytes, build time and closest-hit throughput of the two-level STBVH
// against one flat STBVH over world-space copies of the same motion.
//
// Usage: bench_instances [--copies N] [--scatter N] [--rays N] [--repeat K] [--glb PATH]
//
// - crowd: N copies (default 1,000) of one deforming prototype, a real morph-animated model (Horse.glb: 984
//   triangles, 15 morph targets, galloping) with 5 vertex steps, each copy walking along its own arc with 5
//   transform samples (instanced) or baked into world space at the same 5 steps (flat).
// - scatter: N static copies (default 10,000) of a bumpy blob (480 triangles), a forest-like scatter with
//   random rotation and scale: M = 1 instances versus 10,000 static meshes.
// Both sides are built with the same builder and settings; the same rays (from points of the baked copies)
// are traced through both, interleaved in slices. Figures are printed, never asserted.

#include <tbb/task_arena.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <string>

#include "bench_scenes.h"
#include "stbvh/builder/add_instance.h"
#include "stbvh/builder/build_accel.h"

using namespace stbvh;

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Rotation by `angle` about y, uniform `scale`, then translation.
AffineTransform place(float angle, float scale, Vec3f t) {
    AffineTransform a;
    const float c = std::cos(angle) * scale, s = std::sin(angle) * scale;
    a.m[0][0] = c, a.m[0][2] = s, a.m[2][0] = -s, a.m[2][2] = c, a.m[1][1] = scale;
    a.m[0][3] = t.x, a.m[1][3] = t.y, a.m[2][3] = t.z;
    return a;
}

/// One copy's world-space positions at every step of `proto` moved by its transform samples (one per step).
MotionGeometry bake(const MotionGeometry& proto, const std::vector<AffineTransform>& xs) {
    MotionGeometry g;
    g.type = GeometryType::Triangles;
    g.steps = proto.steps;
    g.num_vertices = proto.num_vertices;
    g.num_prims = proto.num_prims;
    g.indices = proto.indices;
    g.positions.resize(proto.positions.size());
    for (uint32_t k = 0; k < proto.steps; ++k) {
        const AffineTransform& x = xs[xs.size() == 1 ? 0 : k];
        for (uint32_t v = 0; v < proto.num_vertices; ++v) g.positions[size_t(k) * g.num_vertices + v] = x.point(proto.position(k, v));
    }
    g.finalize();
    return g;
}

struct Pair {
    std::string name;
    std::shared_ptr<const Scene> instanced, baked;
};

/// `copies` galloping horses, each on an arc with `steps` transform samples (instanced) / baked vertex steps.
Pair crowd(const std::string& glb, int copies, uint32_t steps) {
    const bench::gltf::MorphMesh horse = bench::gltf::load_glb_morph_mesh(glb);
    BBox3f rest;
    for (const Vec3f& p : horse.base) rest.extend(p);
    const float scale = 2.0f / std::max(1e-6f, reduce_max(rest.size()));
    const Vec3f offset(-rest.center().x, -rest.lower.y, -rest.center().z);
    auto proto_scene = std::make_shared<Scene>();
    MotionGeometry g;
    g.steps = steps;
    g.num_vertices = uint32_t(horse.base.size());
    g.num_prims = uint32_t(horse.indices.size() / 3);
    g.indices = horse.indices;
    g.positions.resize(size_t(steps) * g.num_vertices);
    for (uint32_t k = 0; k < steps; ++k) {
        const std::vector<Vec3f> p = horse.positions_at(horse.duration() * 0.25f * float(k) / float(steps - 1));
        for (uint32_t v = 0; v < g.num_vertices; ++v) g.positions[size_t(k) * g.num_vertices + v] = (p[v] + offset) * scale;
    }
    g.finalize();
    proto_scene->geometries.push_back(g);
    BuildConfig cfg;
    auto proto = std::shared_ptr<const Accel>(build_accel(proto_scene, cfg));
    auto inst = std::make_shared<Scene>(), flat = std::make_shared<Scene>();
    std::mt19937 rng(7);
    const int side = int(std::ceil(std::sqrt(float(copies))));
    for (int c = 0; c < copies; ++c) {
        const Vec3f pivot(float(c % side) * 3.0f + test::uniform(rng, -0.5f, 0.5f), 0.0f,
                          float(c / side) * 3.0f + test::uniform(rng, -0.5f, 0.5f));
        const float radius = test::uniform(rng, 3.0f, 10.0f), a0 = test::uniform(rng, 0.0f, 6.28f), da = test::uniform(rng, 0.1f, 0.3f);
        std::vector<AffineTransform> xs;
        for (uint32_t k = 0; k < steps; ++k) {
            const float a = a0 + da * float(k) / float(steps - 1);
            xs.push_back(place(-a, 1.0f, pivot + Vec3f(std::cos(a) * radius, 0.0f, std::sin(a) * radius)));
        }
        add_instance(*inst, proto, xs, {0.0f, 1.0f});
        flat->geometries.push_back(bake(g, xs));
    }
    return {"crowd " + std::to_string(copies) + " x Horse.glb (" + std::to_string(g.num_prims) + " tris, " +
                std::to_string(steps) + " steps)",
            inst, flat};
}

/// `copies` static blobs scattered with random rotation and scale.
Pair scatter(int copies) {
    const bench::MeshData blob = bench::make_blob(1.0f, 20, 13, Vec3f(1.0f, 1.6f, 1.0f), 0.15f, 5);
    auto proto_scene = std::make_shared<Scene>();
    const MotionGeometry g = bench::moving_mesh(blob, bench::CurvedMotion{}, 1);
    proto_scene->geometries.push_back(g);
    BuildConfig cfg;
    auto proto = std::shared_ptr<const Accel>(build_accel(proto_scene, cfg));
    auto inst = std::make_shared<Scene>(), flat = std::make_shared<Scene>();
    std::mt19937 rng(9);
    const float extent = 2.5f * std::sqrt(float(copies));
    for (int c = 0; c < copies; ++c) {
        const std::vector<AffineTransform> xs{place(test::uniform(rng, 0.0f, 6.28f), test::uniform(rng, 0.6f, 1.4f),
                                                    {test::uniform(rng, -extent, extent), 0.0f, test::uniform(rng, -extent, extent)})};
        add_instance(*inst, proto, xs, {0.0f, 1.0f});
        flat->geometries.push_back(bake(g, xs));
    }
    return {"scatter " + std::to_string(copies) + " static blobs (" + std::to_string(g.num_prims) + " tris)", inst, flat};
}

double trace(const Accel& a, const std::vector<Ray>& rays, size_t begin, size_t end, size_t& hits) {
    const auto t0 = std::chrono::steady_clock::now();
    for (size_t i = begin; i < end; ++i) {
        Hit h;
        hits += a.intersect(rays[i], h);
    }
    return seconds_since(t0);
}

void run(const Pair& p, size_t num_rays, int repeat) {
    std::printf("\n### %s\n\n", p.name.c_str());
    BuildConfig cfg;
    std::vector<double> bi, bb;
    std::shared_ptr<const Accel> ai, ab;
    for (int r = 0; r < repeat; ++r) {  // builds alternate, so load falls on both alike
        ai = build_accel(p.instanced, cfg);
        bi.push_back(ai->stats().build_seconds);
        ab.reset();
        ab = build_accel(p.baked, cfg);
        bb.push_back(ab->stats().build_seconds);
    }
    std::sort(bi.begin(), bi.end());
    std::sort(bb.begin(), bb.end());
    const AccelStats &si = ai->stats(), &sb = ab->stats();
    const std::vector<Ray> rays = bench::make_surface_rays(*p.baked, 11, num_rays);
    double ti = 0, tb = 0;
    size_t hi = 0, hb = 0;
    tbb::task_arena one(1);
    one.execute([&] {
        const size_t slices = 10;
        for (size_t s = 0; s < slices; ++s) {
            const size_t b = rays.size() * s / slices, e = rays.size() * (s + 1) / slices;
            ti += trace(*ai, rays, b, e, hi);
            tb += trace(*ab, rays, b, e, hb);
        }
    });
    const size_t total_i = si.bytes + si.geometry_bytes + si.prototype_bytes, total_b = sb.bytes + sb.geometry_bytes;
    std::printf("| figure | instanced | baked | instanced / baked |\n|---|---:|---:|---:|\n");
    std::printf("| top-level tree bytes | %zu | %zu | %.4f |\n", si.bytes, sb.bytes, double(si.bytes) / double(sb.bytes));
    std::printf("| geometry bytes (top level; instances' own data) | %zu | %zu | %.4f |\n", si.geometry_bytes, sb.geometry_bytes,
                double(si.geometry_bytes) / double(sb.geometry_bytes));
    std::printf("| prototype bytes (tree + geometry, once) | %zu | - | |\n", si.prototype_bytes);
    std::printf("| **total bytes** | %zu | %zu | **%.4f** |\n", total_i, total_b, double(total_i) / double(total_b));
    std::printf("| build seconds, median of %d (all threads) | %.4f | %.4f | **%.4f** |\n", repeat, bi[bi.size() / 2],
                bb[bb.size() / 2], bi[bi.size() / 2] / bb[bb.size() / 2]);
    std::printf("| closest-hit Mrays/s, 1 thread | %.3f | %.3f | %.3f |\n", rays.size() / ti * 1e-6, rays.size() / tb * 1e-6, tb / ti);
    std::printf("| rays hit | %zu | %zu | |\n", hi, hb);
    std::printf("| prototypes / instances / transform samples | %zu / %zu / %zu | - | |\n", si.prototypes, si.instances,
                si.transform_samples);
    std::printf("| temporal nodes / spatial nodes / static nodes (top) | %zu / %zu / %zu | %zu / %zu / %zu | |\n",
                si.temporal_nodes, si.spatial_nodes, si.static_nodes, sb.temporal_nodes, sb.spatial_nodes, sb.static_nodes);
}

}  // namespace

int main(int argc, char** argv) {
    int copies = 1000, scatter_copies = 10000, repeat = 5;
    size_t rays = 200000;
    std::string glb = "../shared/scenes/Horse.glb";
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--copies") && i + 1 < argc) copies = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--scatter") && i + 1 < argc) scatter_copies = std::atoi(argv[++i]);
        else if (!std::strcmp(argv[i], "--rays") && i + 1 < argc) rays = std::strtoull(argv[++i], nullptr, 10);
        else if (!std::strcmp(argv[i], "--repeat") && i + 1 < argc) repeat = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--glb") && i + 1 < argc) glb = argv[++i];
        else { std::fprintf(stderr, "usage: bench_instances [--copies N] [--scatter N] [--rays N] [--repeat K] [--glb PATH]\n"); return 2; }
    }
    try {
        run(crowd(glb, copies, 5), rays, repeat);
        run(scatter(scatter_copies), rays, repeat);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bench_instances: %s\n", e.what());
        return 1;
    }
    return 0;
}
