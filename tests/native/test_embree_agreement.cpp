/// \file Embree 3 as an outside oracle: STBVH (widths 4 and 8) and Embree must find the same hits on the same
/// random motion-blur scenes and rays (times 0, 1, segment/lifetime boundaries and random).
///
/// Triangles are checked tightly. Where STBVH and Embree disagree, a double-precision reference (the triangle
/// interpolated to the ray time with the segment rule, then intersected in double) decides who is right:
/// - STBVH right, Embree wrong: reported, not a failure. Embree 3.13.5 under-bounds some geometries whose
///   time range ends before 1 (a ray whose tfar stops just behind the hit then misses), so these do occur;
/// - either answer within an edge/grazing/tfar tolerance of the reference: "near edge", allowed if rare;
/// - the same primitive with only t off by more than 1e-5 relative: counted per side (single-precision t of a tiny
///   triangle seen from afar); allowed for stbvh only if rare (0.05% of rays);
/// - otherwise STBVH is wrong: the test fails and prints seed, ray (hex floats), expected and got.
/// Curves are compared loosely (Embree's round linear curve differs from a round cone at joints and caps).

#include <gtest/gtest.h>

#include <cfloat>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "../../native/bench/embree_peer.h"
#include "random_scene.h"
#include "stbvh/builder/build_accel.h"

namespace {

using namespace stbvh;

/// Relative tolerance on t for "same hit".
constexpr double kTRel = 1e-5;
/// A reference barycentric this close to 0 is "near an edge" (widened for far, thin or grazing triangles).
constexpr double kEdgeEps = 1e-4;
/// |cos| between ray and triangle normal below this is "grazing".
constexpr double kGrazing = 1e-3;

/// The double-precision reference test of one primitive (triangles only).
struct RefTri {
    bool hit = false;       ///< inside (all barycentrics >= 0) and t in [tnear, tfar]
    double t = INFINITY;    ///< plane distance (even if outside)
    double margin = -1.0;   ///< smallest normalized barycentric (negative = outside)
    double cosine = 0.0;    ///< |cos| of ray and normal
    double edge_band = kEdgeEps;  ///< |margin| below this is within single-precision reach of an edge
    bool near_edge(const Ray& r) const {
        const bool near_range = std::fabs(t - double(r.tfar)) <= 1e-4 * std::fabs(t) + 1e-6 ||
                                std::fabs(t - double(r.tnear)) <= 1e-4 * std::fabs(t) + 1e-6;
        return std::fabs(margin) < edge_band || cosine < kGrazing || near_range;
    }
};

RefTri reference_triangle(const MotionGeometry& g, uint32_t prim, const Ray& r) {
    RefTri out;
    const SegmentLookup s = g.segment_at(r.time);
    const Vec3f a = g.position_at(s, g.vertex(prim, 0)), b = g.position_at(s, g.vertex(prim, 1)),
                c = g.position_at(s, g.vertex(prim, 2));
    const double e1[3] = {double(b.x) - a.x, double(b.y) - a.y, double(b.z) - a.z};
    const double e2[3] = {double(c.x) - a.x, double(c.y) - a.y, double(c.z) - a.z};
    const double d[3] = {r.dir.x, r.dir.y, r.dir.z};
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    const double dl = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    const double pv[3] = {d[1] * e2[2] - d[2] * e2[1], d[2] * e2[0] - d[0] * e2[2], d[0] * e2[1] - d[1] * e2[0]};
    const double det = e1[0] * pv[0] + e1[1] * pv[1] + e1[2] * pv[2];
    if (nl == 0.0 || dl == 0.0 || det == 0.0) return out;
    out.cosine = std::fabs(det) / (nl * dl);
    // A float intersector sees the vertices relative to the ray origin with an absolute error ~ eps * distance;
    // relative to the smallest altitude of the triangle projected along the ray that is a barycentric error of
    // ~ eps * distance / (altitude * cos): small far-away slivers at grazing angles are ambiguous.
    const double l0 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    const double l1 = std::sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
    const double e3[3] = {e2[0] - e1[0], e2[1] - e1[1], e2[2] - e1[2]};
    const double l2 = std::sqrt(e3[0] * e3[0] + e3[1] * e3[1] + e3[2] * e3[2]);
    const double altitude = nl / std::max({l0, l1, l2});
    const double dist = std::sqrt(double(r.org.x - a.x) * (r.org.x - a.x) + double(r.org.y - a.y) * (r.org.y - a.y) +
                                  double(r.org.z - a.z) * (r.org.z - a.z)) + std::max({l0, l1, l2});
    out.edge_band = std::max(kEdgeEps, 8.0 * double(FLT_EPSILON) * dist / (altitude * out.cosine));
    const double tv[3] = {double(r.org.x) - a.x, double(r.org.y) - a.y, double(r.org.z) - a.z};
    const double u = (tv[0] * pv[0] + tv[1] * pv[1] + tv[2] * pv[2]) / det;
    const double q[3] = {tv[1] * e1[2] - tv[2] * e1[1], tv[2] * e1[0] - tv[0] * e1[2], tv[0] * e1[1] - tv[1] * e1[0]};
    const double v = (d[0] * q[0] + d[1] * q[1] + d[2] * q[2]) / det;
    out.t = (e2[0] * q[0] + e2[1] * q[1] + e2[2] * q[2]) / det;
    out.margin = std::min({u, v, 1.0 - u - v});
    out.hit = out.margin >= 0.0 && out.t >= r.tnear && out.t <= r.tfar;
    return out;
}

/// The reference closest hit over all alive triangles; `near` is set if any candidate that matters (the
/// closest hit, or any primitive whose plane distance is within tolerance of it or which is near an edge
/// in front of it) makes the answer ambiguous.
struct RefClosest {
    Hit hit;
    bool near = false;
};

RefClosest reference_closest(const Scene& scene, const Ray& r) {
    RefClosest out;
    double best = INFINITY;
    RefTri best_tri;
    for (uint32_t gid = 0; gid < scene.geometries.size(); ++gid) {
        const MotionGeometry& g = scene.geometries[gid];
        if (g.type != GeometryType::Triangles || !g.alive(r.time)) continue;
        for (uint32_t p = 0; p < g.num_prims; ++p) {
            const RefTri rt = reference_triangle(g, p, r);
            if (rt.hit && rt.t < best) {
                best = rt.t;
                best_tri = rt;
                out.hit.t = float(rt.t);
                out.hit.geom_id = gid;
                out.hit.prim_id = p;
            }
        }
    }
    if (out.hit.valid()) out.near = best_tri.near_edge(r);
    return out;
}

/// Same primitive and t within tolerance.
bool same_hit(const Hit& a, const Hit& b) {
    if (a.valid() != b.valid()) return false;
    if (!a.valid()) return true;
    return a.geom_id == b.geom_id && a.prim_id == b.prim_id &&
           std::fabs(double(a.t) - double(b.t)) <= kTRel * std::max(std::fabs(double(a.t)), 1e-3);
}

std::string describe(const Ray& r) {
    char buf[400];
    std::snprintf(buf, sizeof buf, "org (%a, %a, %a) dir (%a, %a, %a) tnear %a tfar %a time %a (%.9g)", r.org.x, r.org.y,
                  r.org.z, r.dir.x, r.dir.y, r.dir.z, r.tnear, r.tfar, r.time, r.time);
    return buf;
}
std::string describe(const Hit& h) {
    if (!h.valid()) return "miss";
    char buf[160];
    std::snprintf(buf, sizeof buf, "geom %u prim %u t %.9g", h.geom_id, h.prim_id, h.t);
    return buf;
}

/// Tallies of one comparison.
struct Tally {
    size_t rays = 0, hits = 0, agree = 0;
    size_t embree_t = 0;      ///< same primitive, stbvh's t matches the reference, Embree's does not
    size_t embree_wrong = 0;  ///< stbvh matches the reference, Embree hits another primitive or misses
    size_t near_edge = 0;     ///< ambiguous: near an edge, grazing, at tfar, or equal-distance primitives
    size_t stbvh_t = 0;       ///< same primitive, Embree's t matches the reference, stbvh's is off by > kTRel
    size_t stbvh_wrong = 0;   ///< stbvh hits another primitive or misses, unambiguously
    double stbvh_max_t_rel = 0.0;  ///< largest relative t error of stbvh against the reference (same primitive)
    size_t occluded_mismatch = 0, occluded_vs_intersect = 0;
    std::vector<std::string> failures;   ///< first wrong hits (seed, ray, expected, got)
    std::vector<std::string> t_examples; ///< first "stbvh t off" cases
    void print(const char* what) const {
        std::printf("[embree agreement] %s: %zu rays, %zu hits; agree %zu; embree t off %zu, embree wrong %zu "
                    "(stbvh confirmed by the double reference); near edge %zu (%.4f%%); stbvh t off %zu (max rel "
                    "error %.3g), stbvh wrong %zu; occluded: vs embree %zu, vs own intersect %zu\n",
                    what, rays, hits, agree, embree_t, embree_wrong, near_edge,
                    100.0 * double(near_edge) / double(std::max<size_t>(rays, 1)), stbvh_t, stbvh_max_t_rel, stbvh_wrong,
                    occluded_mismatch, occluded_vs_intersect);
    }
};

double t_rel(const Hit& a, const Hit& b) {
    return std::fabs(double(a.t) - double(b.t)) / std::max(std::fabs(double(b.t)), 1e-3);
}
bool same_prim(const Hit& a, const Hit& b) { return a.valid() && b.valid() && a.geom_id == b.geom_id && a.prim_id == b.prim_id; }

/// Decide who is right about one ray; `s` is stbvh's hit, `e` Embree's.
void judge(const Scene& scene, uint32_t seed, const char* what, const Ray& ray, const Hit& s, const Hit& e, Tally& tally) {
    if (same_hit(s, e)) {
        ++tally.agree;
        return;
    }
    const RefClosest ref = reference_closest(scene, ray);
    if (same_prim(s, ref.hit)) tally.stbvh_max_t_rel = std::max(tally.stbvh_max_t_rel, t_rel(s, ref.hit));
    auto fail = [&](const char* kind, std::vector<std::string>& list) {
        if (list.size() < 10)
            list.push_back(std::string(what) + " seed " + std::to_string(seed) + " (" + kind + "): ray " +
                                     describe(ray) + "\n    expected (double reference) " + describe(ref.hit) +
                                     ", embree " + describe(e) + ", got (stbvh) " + describe(s));
    };
    // How close to an edge (or grazing, or tfar) is each side's own answer, according to the reference?
    auto answer_near = [&](const Hit& h) {
        if (!h.valid()) return false;
        const MotionGeometry& g = scene.geometries[h.geom_id];
        if (g.type != GeometryType::Triangles) return false;
        return reference_triangle(g, h.prim_id, ray).near_edge(ray);
    };
    // Two different prims at the same distance (shared edges of grids): either is right.
    auto tie = [&](const Hit& a, const Hit& b) {
        return a.valid() && b.valid() && std::fabs(double(a.t) - double(b.t)) <= kTRel * std::fabs(double(b.t));
    };
    const bool s_ok = same_hit(s, ref.hit) || tie(s, ref.hit);
    const bool e_ok = same_hit(e, ref.hit) || tie(e, ref.hit);
    if (same_prim(s, e) && same_prim(s, ref.hit)) {  // the same primitive: only t differs
        if (s_ok && !e_ok) ++tally.embree_t;
        else if (e_ok && !s_ok && !ref.near) { ++tally.stbvh_t; fail("t off", tally.t_examples); }
        else ++tally.near_edge;
    } else if (s_ok && !e_ok) {
        ++tally.embree_wrong;
    } else if (ref.near || answer_near(s) || answer_near(e) || (s_ok && e_ok)) {
        ++tally.near_edge;
    } else {
        ++tally.stbvh_wrong;
        fail("wrong hit", tally.failures);
    }
}

std::unique_ptr<Accel> build(const std::shared_ptr<const Scene>& scene, int width) {
    BuildConfig config;
    config.method = BuildMethod::Stbvh;
    config.width = width;
    return build_accel(scene, config);
}

/// Triangle scenes: every seed, both widths, intersect and occluded.
void run_triangle_agreement(const test::RandomSceneOptions& options, const std::vector<uint32_t>& seeds, size_t rays_per_seed,
                            const char* label) {
    for (int width : {4, 8}) {
        Tally tally;
        for (uint32_t seed : seeds) {
            auto scene = std::make_shared<const Scene>(test::make_random_scene(seed, options));
            bench::EmbreePeer embree(scene);
            auto accel = build(scene, width);
            const std::vector<Ray> rays = test::make_random_rays(*scene, seed, rays_per_seed);
            for (const Ray& ray : rays) {
                ++tally.rays;
                Hit s, e;
                const bool hs = accel->intersect(ray, s);
                const bool he = embree.intersect(ray, e);
                if (!hs) s = Hit{};
                if (!he) e = Hit{};
                tally.hits += hs;
                judge(*scene, seed, label, ray, s, e, tally);
                const bool os = accel->occluded(ray), oe = embree.occluded(ray);
                tally.occluded_vs_intersect += os != hs;
                tally.occluded_mismatch += os != oe;
            }
        }
        const std::string what = std::string(label) + " width " + std::to_string(width);
        tally.print(what.c_str());
        for (const auto& f : tally.failures) ADD_FAILURE() << f;
        EXPECT_EQ(tally.stbvh_wrong, 0u) << what;
        // Both intersectors are single precision: a tiny triangle seen from afar can put either t off the double
        // reference by more than kTRel (Embree more often than stbvh on these scenes). Allowed only if rare.
        EXPECT_LE(double(tally.stbvh_t), 5e-4 * double(tally.rays))
            << what << ": t off the double reference by more than " << kTRel
            << " relative where Embree is within, too often (largest: " << tally.stbvh_max_t_rel << "); first:\n"
            << (tally.t_examples.empty() ? std::string() : tally.t_examples.front());
        EXPECT_LE(double(tally.near_edge), 1e-3 * double(tally.rays)) << what << ": too many near-edge disagreements";
        EXPECT_EQ(tally.occluded_vs_intersect, 0u) << what << ": occluded() disagrees with intersect()";
        // Occluded answers only differ from Embree's where the closest-hit answers do.
        EXPECT_LE(tally.occluded_mismatch, tally.near_edge + tally.embree_wrong + tally.stbvh_wrong) << what;
        EXPECT_GT(tally.hits, tally.rays / 4) << what << ": the rays should hit often";
    }
}

TEST(EmbreeAgreement, MixedStepsTriangles) {
    test::RandomSceneOptions o;  // steps 1, 2, 3, 9, 17, 33, 200; partial lifetimes; curved motion
    run_triangle_agreement(o, {1, 2, 3, 4}, 20000, "mixed steps");
}

TEST(EmbreeAgreement, FullLifetimesTriangles) {
    test::RandomSceneOptions o;
    o.partial_lifetimes = false;
    o.step_counts = {1, 2, 5, 17, 64, 129};
    run_triangle_agreement(o, {11, 12}, 20000, "full lifetimes");
}

TEST(EmbreeAgreement, StaticTriangles) {
    test::RandomSceneOptions o;
    o.step_counts = {1};
    o.partial_lifetimes = false;
    run_triangle_agreement(o, {21}, 20000, "static");
}

TEST(EmbreeAgreement, ThousandStepsTriangles) {
    // 1000 steps is past Embree's 129: the peer splits it into consecutive sub-ranges.
    test::RandomSceneOptions o;
    o.step_counts = {1000, 2, 1000, 3};
    o.geometries = 6;
    run_triangle_agreement(o, {31}, 10000, "1000 steps");
}

TEST(EmbreeAgreement, CurvesLoose) {
    test::RandomSceneOptions o;
    o.curves = true;
    for (int width : {4, 8}) {
        size_t rays_total = 0, hitmiss = 0, curve_both = 0, curve_t_close = 0, tri_both = 0, tri_same = 0;
        for (uint32_t seed : {41u, 42u}) {
            auto scene = std::make_shared<const Scene>(test::make_random_scene(seed, o));
            bench::EmbreePeer embree(scene);
            auto accel = build(scene, width);
            for (const Ray& ray : test::make_random_rays(*scene, seed, 20000)) {
                ++rays_total;
                Hit s, e;
                const bool hs = accel->intersect(ray, s), he = embree.intersect(ray, e);
                if (hs != he) { ++hitmiss; continue; }
                if (!hs) continue;
                const bool sc = scene->geometries[s.geom_id].type == GeometryType::Curves;
                const bool ec = scene->geometries[e.geom_id].type == GeometryType::Curves;
                if (sc && ec && s.geom_id == e.geom_id) {
                    ++curve_both;
                    curve_t_close += std::fabs(s.t - e.t) <= 1e-2f * std::max(1.0f, std::fabs(e.t));
                } else if (!sc && !ec) {
                    ++tri_both;
                    tri_same += same_hit(s, e);
                }
            }
        }
        std::printf("[embree agreement] curves width %d: %zu rays, hit/miss differ %zu (%.3f%%), both hit the same curve "
                    "geometry %zu (t within 1%%: %zu), both hit triangles %zu (same: %zu)\n",
                    width, rays_total, hitmiss, 100.0 * double(hitmiss) / double(rays_total), curve_both, curve_t_close,
                    tri_both, tri_same);
        EXPECT_LE(double(hitmiss), 0.01 * double(rays_total)) << "width " << width;
        EXPECT_GT(curve_both, 100u) << "width " << width << ": the rays should hit curves";
        EXPECT_GE(double(curve_t_close), 0.98 * double(curve_both)) << "width " << width;
        EXPECT_GE(double(tri_same), 0.995 * double(tri_both)) << "width " << width;
    }
}

}  // namespace
