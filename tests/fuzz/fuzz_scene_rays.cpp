// libFuzzer target: a scene and rays decoded from the fuzzer's bytes; checks invariants, not just "no crash".
//
// Scene: 1..6 geometries (triangles, some curves) with step counts 1, 2, 3, ..., 129, 130 and up to 300; full or
// partial lifetimes; vertex coordinates from a per-geometry scale mode (unit, tiny 1e-20, huge 1e15, far from
// the origin at 1e6, raw fuzzer floats) with forced degenerate primitives; sometimes a NaN or infinity.
// Checks:
//   - a scene with a non-finite position or radius is rejected by build_accel (std::invalid_argument), a finite
//     one never is;
//   - for every ray, the STBVH (width 8 and 4) and the per-segment BVHs give the brute-force closest hit bit for
//     bit (geometry, primitive, t, u, v), and their any-hit answer equals brute force's (which equals "the
//     closest hit exists").
// Rays: times 0, 1, geometry step times (the only temporal-split times) and their float neighbours, random times;
// tnear == tfar, finite and infinite tfar; origins near the geometry or raw.

#include <fuzzer/FuzzedDataProvider.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <stdexcept>
#include <vector>

#include "stbvh/builder/build_accel.h"

namespace {

using namespace stbvh;

const Scene* g_scene = nullptr;  // the scene being checked, for the report

/// Print primitive `prim` of geometry `geom` at every step (the report of a finding).
void print_prim(uint32_t geom, uint32_t prim) {
    if (!g_scene || geom >= g_scene->geometries.size()) return;
    const MotionGeometry& g = g_scene->geometries[geom];
    std::fprintf(stderr, "  geometry %u: %s, %u steps, time range [%.9g, %.9g], prim %u:\n", geom,
                 g.type == GeometryType::Triangles ? "triangles" : "curves", g.steps, g.time_range.lower,
                 g.time_range.upper, prim);
    for (uint32_t k = 0; k < std::min(g.steps, 4u); ++k)
        for (uint32_t c = 0; c < g.verts_per_prim(); ++c) {
            const Vec3f p = g.position(k, g.vertex(prim, c));
            std::fprintf(stderr, "    step %u corner %u: (%.9g, %.9g, %.9g) = (%a, %a, %a)\n", k, c, p.x, p.y, p.z, p.x,
                         p.y, p.z);
        }
}

[[noreturn]] void finding(const char* what, size_t ray, const Ray& r, const Hit& a, const Hit& b) {
    std::fprintf(stderr,
                 "FINDING: %s on ray %zu org (%a %a %a) dir (%a %a %a) time %a tnear %a tfar %a\n"
                 "  bvh:   geom %u prim %u t %.9g u %.9g v %.9g\n  brute: geom %u prim %u t %.9g u %.9g v %.9g\n",
                 what, ray, r.org.x, r.org.y, r.org.z, r.dir.x, r.dir.y, r.dir.z, r.time, r.tnear, r.tfar, a.geom_id,
                 a.prim_id, a.t, a.u, a.v, b.geom_id, b.prim_id, b.t, b.u, b.v);
    print_prim(a.geom_id, a.prim_id);
    print_prim(b.geom_id, b.prim_id);
    std::abort();
}

uint32_t pick_steps(FuzzedDataProvider& in) {
    static const uint32_t kSteps[] = {1, 1, 2, 3, 4, 5, 9, 17, 33, 128, 129, 130, 200, 257};
    if (in.ConsumeBool()) return in.PickValueInArray(kSteps);
    return in.ConsumeIntegralInRange<uint32_t>(1, 300);
}

TimeRange pick_lifetime(FuzzedDataProvider& in) {
    if (in.ConsumeIntegralInRange<int>(0, 2) != 0) return {0.0f, 1.0f};
    float a = float(in.ConsumeIntegralInRange<int>(0, 63)) / 64.0f, b = float(in.ConsumeIntegralInRange<int>(1, 64)) / 64.0f;
    if (in.ConsumeBool()) a = in.ConsumeFloatingPointInRange<float>(0.0f, 1.0f);
    if (a > b) std::swap(a, b);
    if (!(a < b)) return {0.0f, 1.0f};
    return {a, b};
}

/// A coordinate in the geometry's scale mode.
float coordinate(FuzzedDataProvider& in, int mode) {
    const float unit = in.ConsumeFloatingPointInRange<float>(-1.0f, 1.0f);
    switch (mode) {
        case 0: return unit * 10.0f;
        case 1: return unit * 1e-20f;                  // tiny
        case 2: return unit * 1e15f;                   // huge
        case 3: return 1e6f + unit;                    // far from the origin
        default: return unit * std::ldexp(1.0f, in.ConsumeIntegralInRange<int>(-60, 60));
    }
}

struct Decoded {
    Scene scene;
    bool non_finite = false;
};

Decoded decode_scene(FuzzedDataProvider& in) {
    Decoded d;
    const int geoms = in.ConsumeIntegralInRange<int>(1, 6);
    for (int gi = 0; gi < geoms; ++gi) {
        MotionGeometry g;
        g.type = in.ConsumeIntegralInRange<int>(0, 4) == 0 ? GeometryType::Curves : GeometryType::Triangles;
        g.steps = pick_steps(in);
        g.time_range = pick_lifetime(in);
        g.num_vertices = in.ConsumeIntegralInRange<uint32_t>(1, 12);
        g.num_prims = in.ConsumeIntegralInRange<uint32_t>(1, 10);
        const int mode = in.ConsumeIntegralInRange<int>(0, 4);
        // Base shape plus a per-step offset, so motion stays coherent yet fuzzer-controlled.
        std::vector<Vec3f> base(g.num_vertices);
        for (auto& p : base) p = Vec3f(coordinate(in, mode), coordinate(in, mode), coordinate(in, mode));
        const Vec3f velocity(coordinate(in, mode), coordinate(in, mode), coordinate(in, mode));
        g.positions.resize(size_t(g.steps) * g.num_vertices);
        for (uint32_t k = 0; k < g.steps; ++k) {
            const float u = g.steps > 1 ? float(k) / float(g.steps - 1) : 0.0f;
            const bool jitter = in.ConsumeIntegralInRange<int>(0, 7) == 0;  // an occasional jump at one step
            for (uint32_t v = 0; v < g.num_vertices; ++v) {
                Vec3f p = base[v] + velocity * u;
                if (jitter) p += Vec3f(coordinate(in, mode), coordinate(in, mode), coordinate(in, mode));
                g.positions[size_t(k) * g.num_vertices + v] = p;
            }
        }
        const uint32_t corners = g.verts_per_prim();
        for (uint32_t p = 0; p < g.num_prims; ++p) {
            const bool degenerate = in.ConsumeIntegralInRange<int>(0, 5) == 0;  // repeated vertex
            const uint32_t first = in.ConsumeIntegralInRange<uint32_t>(0, g.num_vertices - 1);
            for (uint32_t c = 0; c < corners; ++c)
                g.indices.push_back(degenerate ? first : in.ConsumeIntegralInRange<uint32_t>(0, g.num_vertices - 1));
        }
        if (g.type == GeometryType::Curves) {
            g.radii.resize(g.positions.size());
            const float scale = mode == 1 ? 1e-20f : (mode == 2 ? 1e14f : 0.3f);
            for (auto& r : g.radii) r = in.ConsumeFloatingPointInRange<float>(0.0f, 1.0f) * scale;
        }
        if (in.ConsumeIntegralInRange<int>(0, 15) == 0) {  // a NaN or infinity somewhere: must be rejected
            const float bad = in.ConsumeBool() ? NAN : (in.ConsumeBool() ? INFINITY : -INFINITY);
            const size_t at = in.ConsumeIntegralInRange<size_t>(0, g.positions.size() - 1);
            if (g.type == GeometryType::Curves && in.ConsumeBool()) g.radii[at] = bad;
            else g.positions[at].y = bad;
            d.non_finite = true;
        }
        g.finalize();
        d.scene.geometries.push_back(std::move(g));
    }
    return d;
}

/// A time worth testing: 0, 1, a geometry's step time, a float neighbour of one of these, or random.
float pick_time(FuzzedDataProvider& in, const Scene& s) {
    float t;
    switch (in.ConsumeIntegralInRange<int>(0, 4)) {
        case 0: t = 0.0f; break;
        case 1: t = 1.0f; break;
        case 2: case 3: {
            const MotionGeometry& g = s.geometries[in.ConsumeIntegralInRange<size_t>(0, s.geometries.size() - 1)];
            const uint32_t segs = std::max(1u, g.segments());
            const uint32_t k = in.ConsumeIntegralInRange<uint32_t>(0, segs);
            t = k == 0 ? g.time_range.lower
                       : (k == segs ? g.time_range.upper : g.time_range.lower + float(k) * g.time_range.size() / float(segs));
            break;
        }
        default: t = in.ConsumeFloatingPointInRange<float>(0.0f, 1.0f);
    }
    const int nudge = in.ConsumeIntegralInRange<int>(-1, 1);
    if (nudge != 0) t = std::nextafter(t, nudge < 0 ? 0.0f : 1.0f);
    return std::min(std::max(t, 0.0f), 1.0f);
}

Ray decode_ray(FuzzedDataProvider& in, const Scene& s) {
    Ray r;
    r.time = pick_time(in, s);
    const MotionGeometry& g = s.geometries[in.ConsumeIntegralInRange<size_t>(0, s.geometries.size() - 1)];
    const Vec3f target = g.positions[in.ConsumeIntegralInRange<size_t>(0, g.positions.size() - 1)];
    Vec3f dir(in.ConsumeFloatingPointInRange<float>(-1, 1), in.ConsumeFloatingPointInRange<float>(-1, 1),
              in.ConsumeFloatingPointInRange<float>(-1, 1));
    if (in.ConsumeIntegralInRange<int>(0, 3) == 0) dir = Vec3f(0.0f);  // axis-parallel: one axis only
    const int axis = in.ConsumeIntegralInRange<int>(0, 2);
    if (dir.x == 0.0f && dir.y == 0.0f && dir.z == 0.0f) (axis == 0 ? dir.x : axis == 1 ? dir.y : dir.z) = in.ConsumeBool() ? 1.0f : -1.0f;
    const float back = std::ldexp(1.0f, in.ConsumeIntegralInRange<int>(-20, 20));
    r.org = in.ConsumeBool() ? target - dir * back
                             : Vec3f(in.ConsumeFloatingPoint<float>(), in.ConsumeFloatingPoint<float>(), in.ConsumeFloatingPoint<float>());
    if (!is_finite(r.org)) r.org = target;
    r.dir = dir;
    switch (in.ConsumeIntegralInRange<int>(0, 3)) {
        case 0: break;  // [0, inf)
        case 1: r.tnear = r.tfar = back; break;  // tnear == tfar at the aimed point's distance
        case 2: r.tnear = back * in.ConsumeFloatingPointInRange<float>(0.0f, 1.0f); r.tfar = back * 2.0f; break;
        default: r.tfar = back * in.ConsumeFloatingPointInRange<float>(0.0f, 2.0f); break;
    }
    return r;
}

bool same_hit(const Hit& a, const Hit& b) {
    if (a.geom_id != b.geom_id || a.prim_id != b.prim_id) return false;
    if (!a.valid()) return true;
    return a.t == b.t && a.u == b.u && a.v == b.v;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
    FuzzedDataProvider in(data, size);
    Decoded d = decode_scene(in);
    auto scene = std::make_shared<const Scene>(std::move(d.scene));
    g_scene = scene.get();

    BuildConfig brute_cfg;
    brute_cfg.method = BuildMethod::Brute;
    std::unique_ptr<Accel> brute;
    try {
        brute = build_accel(scene, brute_cfg);
    } catch (const std::invalid_argument&) {
        if (!d.non_finite) std::abort();  // a finite scene must be accepted
        return 0;
    }
    if (d.non_finite) {
        std::fprintf(stderr, "FINDING: a scene with a non-finite position or radius was accepted\n");
        std::abort();
    }
    std::vector<std::unique_ptr<Accel>> accels;
    for (int variant = 0; variant < 3; ++variant) {
        BuildConfig c;
        c.method = variant == 2 ? BuildMethod::PerSegment : BuildMethod::Stbvh;
        c.width = variant == 1 ? 4 : 8;
        c.threads = 1;
        c.max_leaf_size = in.ConsumeIntegralInRange<int>(1, 16);
        // The w8 tree keeps the old min_leaf_size of 1 (a leaf per primitive: the most box tests, where pruning
        // against a closest hit shows; regressions/scene_rays/tiny_triangles_tie), the others the default.
        c.min_leaf_size = std::min(variant == 0 ? 1 : c.min_leaf_size, c.max_leaf_size);
        accels.push_back(build_accel(scene, c));
    }
    const int rays = in.ConsumeIntegralInRange<int>(1, 64);
    for (int i = 0; i < rays && in.remaining_bytes() > 0; ++i) {
        const Ray r = decode_ray(in, *scene);
        Hit expect;
        const bool hit = brute->intersect(r, expect);
        if (brute->occluded(r) != hit) finding("brute any-hit disagrees with brute closest hit", size_t(i), r, expect, expect);
        for (size_t a = 0; a < accels.size(); ++a) {
            Hit got;
            accels[a]->intersect(r, got);
            if (!same_hit(got, expect)) finding(a == 0 ? "stbvh w8 closest != brute" : a == 1 ? "stbvh w4 closest != brute" : "per_segment closest != brute", size_t(i), r, got, expect);
            if (accels[a]->occluded(r) != hit) finding("bvh any-hit != brute", size_t(i), r, got, expect);
        }
    }
    return 0;
}
