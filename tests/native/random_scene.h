#pragma once
/// \file Deterministic random motion-blur scenes and rays for tests (BVH == brute force, Embree agreement)
/// and for benchmarks.
///
/// A scene is a set of triangle soups, triangle grids and (optionally) hair-like curve strands. Every
/// geometry gets a step count from `RandomSceneOptions::step_counts` (cycled, so each count appears), and
/// moves along a *curved* path sampled at its steps: a rotation about a random axis (some geometries turn
/// several times over the shutter), an orbit of its centre, and a travelling deformation wave. Some
/// geometries live only part of the shutter (`time_range` a sub-interval of [0, 1]); step count 1 gives
/// static geometry. Rays aim at random points of primitives (interpolated to the ray time) or go in
/// random directions, at times that include exactly 0, exactly 1, the geometries' time steps
/// (`t_begin + k * (t_end - t_begin) / segs`, so segment and lifetime boundaries) and uniform times.
///
/// Everything is driven by one std::mt19937 seeded with the caller's seed, so a seed names a scene (for a given
/// standard library: the std distributions are implementation-defined; here libstdc++).

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "stbvh/math/bbox.h"
#include "stbvh/math/ray.h"
#include "stbvh/math/vec.h"
#include "stbvh/motion/motion_geometry.h"
#include "stbvh/motion/scene.h"

namespace stbvh::test {

/// What `make_random_scene` generates.
struct RandomSceneOptions {
    /// Step counts, assigned to geometries in turn (geometry g gets step_counts[g % size]).
    std::vector<uint32_t> step_counts = {1, 2, 3, 9, 17, 33, 200};
    int geometries = 14;           ///< number of geometries
    int prims_per_geometry = 48;   ///< primitives per geometry (grids round to 2*m*m, strands to whole strands)
    bool curves = false;           ///< if true, every third geometry is a set of curve strands
    bool partial_lifetimes = true; ///< if true, about a third of the geometries live in a sub-interval of [0, 1]
    float motion_scale = 1.0f;     ///< scales rotation angles, orbit radii and wave amplitudes (0 = all static)
    float extent = 10.0f;          ///< geometry centres lie in [-extent, extent]^3
    float object_size = 2.0f;      ///< radius of one geometry around its centre
    bool wild_spins = true;        ///< if true, some geometries turn 1 to 4 full turns over their lifetime
};

/// How `make_random_rays` aims and clips rays.
struct RandomRayOptions {
    float aimed_fraction = 0.75f;     ///< rays aimed at a random point of a random primitive
    float dead_aim_fraction = 0.1f;   ///< of the aimed rays: aim at a geometry regardless of whether it is alive
    float time_zero_fraction = 0.1f;  ///< rays with time exactly 0
    float time_one_fraction = 0.1f;   ///< rays with time exactly 1
    float time_step_fraction = 0.3f;  ///< rays at a time step (segment/lifetime boundary) of a random geometry
    float clipped_fraction = 0.1f;    ///< rays with a finite tfar around the aimed distance (and some tnear > 0)
    float nonunit_fraction = 0.25f;   ///< rays whose direction is scaled by a factor in [0.25, 4]
};

/// Rotate p about unit axis `a` by `angle` (Rodrigues).
inline Vec3f rotate(Vec3f p, Vec3f a, float angle) {
    const float c = std::cos(angle), s = std::sin(angle);
    return p * c + cross(a, p) * s + a * (dot(a, p) * (1.0f - c));
}

/// Uniform float in [lo, hi).
inline float uniform(std::mt19937& rng, float lo, float hi) {
    return std::uniform_real_distribution<float>(lo, hi)(rng);
}

/// Uniform integer in [lo, hi].
inline uint32_t uniform_int(std::mt19937& rng, uint32_t lo, uint32_t hi) {
    return std::uniform_int_distribution<uint32_t>(lo, hi)(rng);
}

/// Uniform random unit vector.
inline Vec3f random_unit(std::mt19937& rng) {
    const float z = uniform(rng, -1.0f, 1.0f), phi = uniform(rng, 0.0f, 6.2831853f);
    const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    return {r * std::cos(phi), r * std::sin(phi), z};
}

/// `n` static triangles with separate corners, `corners(rng, i)` giving triangle i's three: the body of the soups.
template <class Corners>
inline MotionGeometry separate_triangles(uint32_t n, std::mt19937& rng, Corners corners) {
    MotionGeometry g;
    g.type = GeometryType::Triangles;
    g.steps = 1;
    g.num_vertices = 3 * n;
    g.num_prims = n;
    g.positions.resize(g.num_vertices);
    g.indices.resize(g.num_vertices);
    for (uint32_t i = 0; i < n; ++i) {
        corners(rng, &g.positions[3 * i]);
        for (uint32_t k = 0; k < 3; ++k) g.indices[3 * i + k] = 3 * i + k;
    }
    g.finalize();
    return g;
}

/// `n` small overlapping triangles with random corners within `size` of random centres in a cube of half size
/// `half`: the "soup" where every box overlaps many others.
inline MotionGeometry triangle_soup(uint32_t n, float half, float size, uint32_t seed) {
    std::mt19937 rng(seed);
    return separate_triangles(n, rng, [&](std::mt19937& r, Vec3f* p) {
        const Vec3f c(uniform(r, -half, half), uniform(r, -half, half), uniform(r, -half, half));
        for (int k = 0; k < 3; ++k) p[k] = c + random_unit(r) * (size * uniform(r, 0.3f, 1.0f));
    });
}

/// `n` long thin triangles (length in [min_length, max_length], width in [min_width, max_width]) in random
/// directions around random centres in a cube of half size `half`: where spatial splits pay.
inline MotionGeometry triangle_slivers(uint32_t n, float half, float min_length, float max_length, float min_width,
                                       float max_width, uint32_t seed) {
    std::mt19937 rng(seed);
    return separate_triangles(n, rng, [&](std::mt19937& r, Vec3f* p) {
        const Vec3f c(uniform(r, -half, half), uniform(r, -half, half), uniform(r, -half, half));
        const Vec3f along = random_unit(r) * (0.5f * uniform(r, min_length, max_length));
        const Vec3f side = normalize(cross(along, random_unit(r))) * uniform(r, min_width, max_width);
        p[0] = c - along, p[1] = c + along, p[2] = c + side;
    });
}

namespace detail {

using test::uniform;
using test::uniform_int;
using test::random_unit;
using test::rotate;

/// Two unit vectors orthogonal to n and to each other.
inline void basis(Vec3f n, Vec3f& e1, Vec3f& e2) {
    const Vec3f h = std::fabs(n.x) < 0.9f ? Vec3f(1, 0, 0) : Vec3f(0, 1, 0);
    e1 = normalize(cross(n, h));
    e2 = cross(n, e1);
}

/// The curved path of one geometry: object-space point p at normalized lifetime u in [0, 1] to world space.
struct MotionPath {
    Vec3f center, spin_axis, orbit_e1, orbit_e2, wave_dir, wave_normal, drift;
    float spin = 0, orbit_radius = 0, orbit_turns = 0, wave_amp = 0, wave_freq = 0, wave_turns = 0;

    Vec3f operator()(Vec3f p, float u) const {
        const float two_pi = 6.2831853f;
        const Vec3f wave = wave_normal * (wave_amp * std::sin(wave_freq * dot(p, wave_dir) + two_pi * wave_turns * u));
        const float oa = two_pi * orbit_turns * u;
        const Vec3f orbit = (orbit_e1 * (std::cos(oa) - 1.0f) + orbit_e2 * std::sin(oa)) * orbit_radius;
        return rotate(p + wave, spin_axis, spin * u) + center + orbit + drift * u;
    }
};

inline MotionPath random_path(std::mt19937& rng, const RandomSceneOptions& o) {
    MotionPath m;
    m.center = Vec3f(uniform(rng, -o.extent, o.extent), uniform(rng, -o.extent, o.extent),
                     uniform(rng, -o.extent, o.extent));
    m.spin_axis = random_unit(rng);
    basis(random_unit(rng), m.orbit_e1, m.orbit_e2);
    m.wave_dir = random_unit(rng);
    m.wave_normal = random_unit(rng);
    m.drift = random_unit(rng) * (uniform(rng, 0.0f, 0.3f) * o.extent * o.motion_scale);
    const bool wild = o.wild_spins && uniform(rng, 0.0f, 1.0f) < 0.25f;
    const float turns = wild ? uniform(rng, 1.0f, 4.0f) : uniform(rng, 0.0f, 0.5f);
    m.spin = 6.2831853f * turns * o.motion_scale;
    m.orbit_radius = uniform(rng, 0.0f, 0.4f) * o.extent * o.motion_scale;
    m.orbit_turns = uniform(rng, 0.1f, 1.5f);
    m.wave_amp = uniform(rng, 0.0f, 0.3f) * o.object_size * o.motion_scale;
    m.wave_freq = uniform(rng, 0.5f, 3.0f) / o.object_size;
    m.wave_turns = uniform(rng, 0.5f, 3.0f);
    return m;
}

/// A random lifetime: [0, 1] or, when partial lifetimes are on, sometimes [a, 1], [0, b] or [a, b].
inline TimeRange random_lifetime(std::mt19937& rng, const RandomSceneOptions& o) {
    if (!o.partial_lifetimes || uniform(rng, 0.0f, 1.0f) >= 0.35f) return {0.0f, 1.0f};
    const uint32_t form = uniform_int(rng, 0, 2);
    float a = uniform(rng, 0.05f, 0.6f), b = uniform(rng, a + 0.1f, 0.95f);
    if (form == 0) return {a, 1.0f};
    if (form == 1) return {0.0f, b};
    return {a, b};
}

}  // namespace detail

/// Fill `geom.positions` (and radii for curves) by moving object-space points along `path` over the steps.
inline void sample_motion(MotionGeometry& geom, const std::vector<Vec3f>& object_points,
                          const detail::MotionPath& path, const std::vector<float>& base_radii = {}) {
    geom.num_vertices = uint32_t(object_points.size());
    geom.positions.resize(size_t(geom.steps) * geom.num_vertices);
    if (!base_radii.empty()) geom.radii.resize(geom.positions.size());
    for (uint32_t k = 0; k < geom.steps; ++k) {
        const float u = geom.steps > 1 ? float(k) / float(geom.steps - 1) : 0.0f;
        for (uint32_t v = 0; v < geom.num_vertices; ++v) {
            geom.positions[size_t(k) * geom.num_vertices + v] = path(object_points[v], u);
            if (!base_radii.empty())  // radii breathe over time, never below half the base radius
                geom.radii[size_t(k) * geom.num_vertices + v] =
                    base_radii[v] * (1.0f + 0.4f * std::sin(6.2831853f * u + float(v)));
        }
    }
}

/// Object-space triangle soup: `n` independent triangles of size ~ object_size / 4 within object_size.
inline void make_soup(std::mt19937& rng, int n, float size, std::vector<Vec3f>& pts, std::vector<uint32_t>& idx) {
    for (int i = 0; i < n; ++i) {
        const Vec3f c = detail::random_unit(rng) * (size * std::cbrt(detail::uniform(rng, 0.0f, 1.0f)));
        for (int j = 0; j < 3; ++j) {
            idx.push_back(uint32_t(pts.size()));
            pts.push_back(c + detail::random_unit(rng) * (0.25f * size * detail::uniform(rng, 0.2f, 1.0f)));
        }
    }
}

/// Object-space grid of m x m quads (2*m*m triangles sharing vertices), wavy, in a random plane.
inline void make_grid(std::mt19937& rng, int m, float size, std::vector<Vec3f>& pts, std::vector<uint32_t>& idx) {
    Vec3f e1, e2;
    const Vec3f n = detail::random_unit(rng);
    detail::basis(n, e1, e2);
    const float bump = detail::uniform(rng, 0.0f, 0.3f) * size, freq = detail::uniform(rng, 1.0f, 4.0f) / size;
    for (int j = 0; j <= m; ++j)
        for (int i = 0; i <= m; ++i) {
            const float x = (float(i) / m * 2.0f - 1.0f) * size, y = (float(j) / m * 2.0f - 1.0f) * size;
            pts.push_back(e1 * x + e2 * y + n * (bump * std::sin(freq * x) * std::cos(freq * y)));
        }
    for (int j = 0; j < m; ++j)
        for (int i = 0; i < m; ++i) {
            const uint32_t a = uint32_t(j * (m + 1) + i), b = a + 1, c = a + uint32_t(m + 1), d = c + 1;
            idx.insert(idx.end(), {a, b, d, a, d, c});
        }
}

/// Object-space hair: strands of `segs_per_strand` segments each, vertices consecutive within a strand
/// (segment index = first vertex, as Embree's linear curves expect).
inline void make_strands(std::mt19937& rng, int strands, int segs_per_strand, float size, std::vector<Vec3f>& pts,
                         std::vector<float>& radii, std::vector<uint32_t>& idx) {
    for (int s = 0; s < strands; ++s) {
        Vec3f p = detail::random_unit(rng) * (0.6f * size * detail::uniform(rng, 0.0f, 1.0f));
        Vec3f d = detail::random_unit(rng);
        const float len = size * detail::uniform(rng, 0.1f, 0.3f);
        const float r = size * detail::uniform(rng, 0.01f, 0.04f);
        for (int k = 0; k <= segs_per_strand; ++k) {
            if (k < segs_per_strand) idx.insert(idx.end(), {uint32_t(pts.size()), uint32_t(pts.size() + 1)});
            pts.push_back(p);
            radii.push_back(r * (1.0f - 0.5f * float(k) / float(segs_per_strand)));
            d = normalize(d + detail::random_unit(rng) * 0.5f);
            p += d * len;
        }
    }
}

/// A deterministic random scene (see the file comment). Every geometry is finalized.
inline Scene make_random_scene(uint32_t seed, const RandomSceneOptions& o = {}) {
    std::mt19937 rng(seed);
    Scene scene;
    for (int g = 0; g < o.geometries; ++g) {
        MotionGeometry geom;
        geom.steps = o.step_counts.empty() ? 1u : std::max(1u, o.step_counts[size_t(g) % o.step_counts.size()]);
        geom.time_range = detail::random_lifetime(rng, o);
        const detail::MotionPath path = detail::random_path(rng, o);
        std::vector<Vec3f> pts;
        std::vector<float> radii;
        const bool curve = o.curves && g % 3 == 2;
        if (curve) {
            geom.type = GeometryType::Curves;
            const int per = 4;
            make_strands(rng, std::max(1, o.prims_per_geometry / per), per, o.object_size, pts, radii, geom.indices);
            geom.num_prims = uint32_t(geom.indices.size() / 2);
        } else {
            geom.type = GeometryType::Triangles;
            if (g % 2 == 0) {
                make_soup(rng, std::max(1, o.prims_per_geometry), o.object_size, pts, geom.indices);
            } else {
                const int m = std::max(1, int(std::lround(std::sqrt(o.prims_per_geometry / 2.0))));
                make_grid(rng, m, o.object_size, pts, geom.indices);
            }
            geom.num_prims = uint32_t(geom.indices.size() / 3);
        }
        sample_motion(geom, pts, path, radii);
        geom.finalize();
        scene.geometries.push_back(std::move(geom));
    }
    return scene;
}

/// Bounds of every vertex (and radius) of every step of the scene.
inline BBox3f scene_bounds(const Scene& scene) {
    BBox3f b;
    for (const auto& g : scene.geometries)
        for (size_t i = 0; i < g.positions.size(); ++i) {
            const float r = g.radii.empty() ? 0.0f : g.radii[i];
            b.extend(BBox3f(g.positions[i] - Vec3f(r), g.positions[i] + Vec3f(r)));
        }
    return b;
}

/// A random point on primitive `prim` of `geom` at global time `t` (vertices interpolated with the segment
/// rule; outside the lifetime the nearest step is used). For curves: a point on the segment's axis.
inline Vec3f random_point_on_prim(std::mt19937& rng, const MotionGeometry& geom, uint32_t prim, float t) {
    SegmentLookup s = geom.segment_at(t);
    s.fraction = std::min(std::max(s.fraction, 0.0f), 1.0f);
    if (geom.type == GeometryType::Curves) {
        const float f = detail::uniform(rng, 0.0f, 1.0f);
        return lerp(geom.position_at(s, geom.vertex(prim, 0)), geom.position_at(s, geom.vertex(prim, 1)), f);
    }
    float b1 = detail::uniform(rng, 0.0f, 1.0f), b2 = detail::uniform(rng, 0.0f, 1.0f);
    if (b1 + b2 > 1.0f) { b1 = 1.0f - b1; b2 = 1.0f - b2; }
    const Vec3f p0 = geom.position_at(s, geom.vertex(prim, 0)), p1 = geom.position_at(s, geom.vertex(prim, 1)),
                p2 = geom.position_at(s, geom.vertex(prim, 2));
    return p0 * (1.0f - b1 - b2) + p1 * b1 + p2 * b2;
}

/// The time steps of a geometry in global time: t_begin + k * (t_end - t_begin) / segs, k = 0..segs
/// (both lifetime ends included; a static geometry gives its two lifetime ends).
inline float geometry_step_time(const MotionGeometry& g, uint32_t k) {
    const uint32_t segs = std::max(1u, g.segments());
    if (k == 0) return g.time_range.lower;
    if (k >= segs) return g.time_range.upper;
    return g.time_range.lower + float(k) * (g.time_range.upper - g.time_range.lower) / float(segs);
}

/// `n` deterministic random rays over `scene` (see the file comment and RandomRayOptions).
inline std::vector<Ray> make_random_rays(const Scene& scene, uint32_t seed, size_t n, const RandomRayOptions& o = {}) {
    std::mt19937 rng(seed ^ 0x9E3779B9u);
    std::vector<Ray> rays;
    rays.reserve(n);
    const BBox3f bounds = scene_bounds(scene);
    const Vec3f lo = bounds.is_empty() ? Vec3f(-1.0f) : bounds.lower, hi = bounds.is_empty() ? Vec3f(1.0f) : bounds.upper;
    const float diag = std::max(1e-3f, length(hi - lo));
    const uint32_t num_geoms = uint32_t(scene.geometries.size());
    std::vector<uint32_t> alive;
    for (size_t i = 0; i < n; ++i) {
        Ray ray;
        // Time: exactly 0, exactly 1, a time step of some geometry, or uniform.
        const float tsel = detail::uniform(rng, 0.0f, 1.0f);
        if (tsel < o.time_zero_fraction) {
            ray.time = 0.0f;
        } else if (tsel < o.time_zero_fraction + o.time_one_fraction) {
            ray.time = 1.0f;
        } else if (tsel < o.time_zero_fraction + o.time_one_fraction + o.time_step_fraction && num_geoms > 0) {
            const MotionGeometry& g = scene.geometries[detail::uniform_int(rng, 0, num_geoms - 1)];
            ray.time = geometry_step_time(g, detail::uniform_int(rng, 0, std::max(1u, g.segments())));
        } else {
            ray.time = detail::uniform(rng, 0.0f, 1.0f);
        }
        // Direction and origin: aimed at a primitive (alive at the ray time, mostly) or random.
        Vec3f dir = detail::random_unit(rng);
        float aim_dist = -1.0f;
        if (num_geoms > 0 && detail::uniform(rng, 0.0f, 1.0f) < o.aimed_fraction) {
            alive.clear();
            for (uint32_t g = 0; g < num_geoms; ++g)
                if (scene.geometries[g].alive(ray.time) && scene.geometries[g].num_prims > 0) alive.push_back(g);
            uint32_t gid;
            if (alive.empty() || detail::uniform(rng, 0.0f, 1.0f) < o.dead_aim_fraction)
                gid = detail::uniform_int(rng, 0, num_geoms - 1);
            else
                gid = alive[detail::uniform_int(rng, 0, uint32_t(alive.size() - 1))];
            const MotionGeometry& g = scene.geometries[gid];
            if (g.num_prims > 0) {
                const Vec3f target = random_point_on_prim(rng, g, detail::uniform_int(rng, 0, g.num_prims - 1), ray.time);
                aim_dist = diag * detail::uniform(rng, 0.01f, 1.0f);
                ray.org = target - dir * aim_dist;
            }
        }
        if (aim_dist < 0.0f) {
            const Vec3f pad = (hi - lo) * 0.25f;
            ray.org = Vec3f(detail::uniform(rng, lo.x - pad.x, hi.x + pad.x), detail::uniform(rng, lo.y - pad.y, hi.y + pad.y),
                            detail::uniform(rng, lo.z - pad.z, hi.z + pad.z));
        }
        float scale = 1.0f;
        if (detail::uniform(rng, 0.0f, 1.0f) < o.nonunit_fraction) scale = std::exp2(detail::uniform(rng, -2.0f, 2.0f));
        ray.dir = dir * scale;
        if (detail::uniform(rng, 0.0f, 1.0f) < o.clipped_fraction) {
            const float d = aim_dist > 0.0f ? aim_dist : diag * 0.5f;
            ray.tfar = d * detail::uniform(rng, 0.5f, 1.5f) / scale;
            if (detail::uniform(rng, 0.0f, 1.0f) < 0.5f) ray.tnear = d * detail::uniform(rng, 0.0f, 0.5f) / scale;
        }
        rays.push_back(ray);
    }
    return rays;
}

}  // namespace stbvh::test
