/// \file Tests of intersect_round_cone against a brute-force double-precision oracle and analytic cases.
///
/// The oracle knows nothing of cones or quadrics. The round cone is the union of the spheres
/// (lerp(pa,pb,s), lerp(ra,rb,s)), so f(p) = min_s |p - c(s)| - r(s) is its signed distance (exact
/// outside, negative inside). f is jointly convex in (p, s), hence convex in s and, after minimising
/// over s, convex along any ray. The oracle minimises f over s and then along the ray by golden-section
/// search, and finds the entry (or, from inside, the exit) by bisection.
///
/// Tolerances. `band` is a few times what float rounding of the inputs can move the surface (about
/// 1e-6 of the radius plus 3e-7 of the shape-and-origin scale). Rays whose hit/miss status lies within
/// the band (silhouettes, surface points at tnear / tfar) are not compared for hit/miss. For hits, t
/// must lie within 1e-4 relative (of t, or of the shape size for small t) of the stretch of ray that
/// is within the band of the surface; that stretch is shorter than the 1e-4 bound on ~98% of the hits
/// and longer only at grazing incidence. u (within 1e-3) and the normal direction (within 0.045 rad,
/// i.e. cos 0.999, plus band / radius) are compared with the oracle's at the returned point.
/// Build with -DCURVE_TEST_SCALE=N for N times more random rays.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>

#include "stbvh/geometry/curve_intersector.h"

namespace {

using stbvh::CurveHit;
using stbvh::intersect_round_cone;
using stbvh::Vec3f;

constexpr float kInf = std::numeric_limits<float>::infinity();

// ---------------------------------------------------------------------------------------------
// Double-precision brute-force oracle
// ---------------------------------------------------------------------------------------------

struct V3d {
    double x = 0, y = 0, z = 0;
};
V3d operator+(V3d a, V3d b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
V3d operator-(V3d a, V3d b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3d operator*(V3d a, double s) { return {a.x * s, a.y * s, a.z * s}; }
double dot(V3d a, V3d b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
double len(V3d a) { return std::sqrt(dot(a, a)); }
V3d to_d(Vec3f v) { return {v.x, v.y, v.z}; }


/// A round cone as the oracle and the float intersector both see it (float inputs, exact in double).
struct Shape {
    Vec3f pa, pb;
    float ra, rb;
    std::string str() const {
        char buf[256];
        std::snprintf(buf, sizeof buf, "pa=(%.9g,%.9g,%.9g) ra=%.9g pb=(%.9g,%.9g,%.9g) rb=%.9g", pa.x, pa.y, pa.z,
                      double(ra), pb.x, pb.y, pb.z, double(rb));
        return buf;
    }
    double length() const { return len(to_d(pb) - to_d(pa)); }
    double rmax() const { return std::max(ra, rb); }
    /// cos^2 of the cone half-angle; <= 0 when one end sphere encloses the other.
    double g_n() const {
        const double L = length(), dr = double(rb) - double(ra);
        return L > 0 ? 1.0 - dr * dr / (L * L) : -1.0;
    }
};

constexpr double kPhi = 0.6180339887498949;

/// Signed distance min_s |p - c(s)| - r(s); the minimising s goes to *s_out.
double ref_sdf(const Shape& sh, V3d p, double* s_out = nullptr) {
    const V3d a = to_d(sh.pa), ab = to_d(sh.pb) - a;
    const double ra = sh.ra, dr = double(sh.rb) - double(sh.ra);
    auto f = [&](double s) { return len(p - (a + ab * s)) - (ra + dr * s); };
    double lo = 0, hi = 1;
    double x1 = hi - kPhi * (hi - lo), x2 = lo + kPhi * (hi - lo);
    double f1 = f(x1), f2 = f(x2);
    for (int i = 0; i < 90; ++i) {
        if (f1 <= f2) { hi = x2; x2 = x1; f2 = f1; x1 = hi - kPhi * (hi - lo); f1 = f(x1); }
        else { lo = x1; x1 = x2; f1 = f2; x2 = lo + kPhi * (hi - lo); f2 = f(x2); }
    }
    double s = 0.5 * (lo + hi), best = f(s);
    if (const double f0 = f(0.0); f0 < best) { best = f0; s = 0.0; }
    if (const double f1e = f(1.0); f1e < best) { best = f1e; s = 1.0; }
    if (s_out) *s_out = s;
    return best;
}

struct RefHit {
    bool hit = false;
    bool ambiguous = false;  // hit/miss depends on rounding: do not compare hit/miss
    double t = 0, u = 0;
    V3d n;
    /// Where along the ray the point is within `band` of the surface, around t: the distances a
    /// float intersector may return for inputs known only to about `band`.
    double t_band_lo = 0, t_band_hi = 0;
};

/// Brute-force closest hit in [tnear, tfar] with the same inside-start rule as the intersector.
RefHit ref_intersect(const Shape& sh, Vec3f org_f, Vec3f dir_f, float tnear, float tfar, double band) {
    RefHit r;
    const V3d o = to_d(org_f), d = to_d(dir_f);
    const double dd = dot(d, d);
    auto f_at = [&](double t) { return ref_sdf(sh, o + d * t); };
    // Range: bounding sphere of the shape, a little enlarged, clipped by [tnear, tfar].
    const V3d m = (to_d(sh.pa) + to_d(sh.pb)) * 0.5;
    const double R = (0.5 * sh.length() + sh.rmax()) * 1.01 + 1e-30;
    const V3d om = o - m;
    const double b = dot(om, d) / dd;
    const V3d perp = om - d * b;
    const double h = (R * R - dot(perp, perp)) / dd;
    if (h < 0) return r;
    const double lo = std::max<double>(tnear, -b - std::sqrt(h));
    const double hi = std::min<double>(tfar, -b + std::sqrt(h));
    if (!(lo <= hi)) return r;
    const double flo = f_at(lo), fhi = f_at(hi);
    auto bisect = [&](double a, double c, double level) {  // f - level changes sign on [a, c]
        const bool a_below = f_at(a) <= level;
        for (int i = 0; i < 200; ++i) {
            const double mid = 0.5 * (a + c);
            if (mid <= a || mid >= c) break;
            ((f_at(mid) <= level) == a_below ? a : c) = mid;
        }
        return 0.5 * (a + c);
    };
    if (flo <= 0) {
        // Inside at tnear: the exit, if it comes before tfar.
        r.ambiguous = flo > -band || std::fabs(fhi) < band;
        if (fhi <= 0) return r;
        r.hit = true;
        r.t = bisect(lo, hi, 0.0);
        r.t_band_lo = flo < -band ? bisect(lo, r.t, -band) : lo;
        r.t_band_hi = fhi > band ? bisect(r.t, hi, band) : hi;
    } else {
        // Outside at tnear: minimise the convex f along the ray.
        double a = lo, c = hi;
        double x1 = c - kPhi * (c - a), x2 = a + kPhi * (c - a);
        double f1 = f_at(x1), f2 = f_at(x2);
        for (int i = 0; i < 120; ++i) {
            if (f1 <= f2) { c = x2; x2 = x1; f2 = f1; x1 = c - kPhi * (c - a); f1 = f_at(x1); }
            else { a = x1; x1 = x2; f1 = f2; x2 = a + kPhi * (c - a); f2 = f_at(x2); }
        }
        double tm = 0.5 * (a + c), fm = f_at(tm);
        if (fhi < fm) { tm = hi; fm = fhi; }
        r.ambiguous = std::fabs(fm) < band || flo < band;
        if (fm > 0) return r;
        r.hit = true;
        r.t = bisect(lo, tm, 0.0);
        r.t_band_lo = flo > band ? bisect(lo, r.t, band) : lo;
        r.t_band_hi = fm < -band ? bisect(r.t, tm, -band) : tm;
    }
    double s = 0;
    const V3d p = o + d * r.t;
    ref_sdf(sh, p, &s);
    r.u = s;
    r.n = p - (to_d(sh.pa) + (to_d(sh.pb) - to_d(sh.pa)) * s);
    return r;
}

// ---------------------------------------------------------------------------------------------
// Random shapes and rays
// ---------------------------------------------------------------------------------------------

struct Rng {
    std::mt19937 gen;
    explicit Rng(uint32_t seed) : gen(seed) {}
    float uni(float a = 0, float b = 1) { return std::uniform_real_distribution<float>(a, b)(gen); }
    float log_uni(float lo_exp, float hi_exp) { return std::pow(10.0f, uni(lo_exp, hi_exp)); }
    Vec3f unit() {
        for (;;) {
            const Vec3f v(uni(-1, 1), uni(-1, 1), uni(-1, 1));
            const float l2 = stbvh::dot(v, v);
            if (l2 > 1e-4f && l2 <= 1.0f) return v / std::sqrt(l2);
        }
    }
    Vec3f in_ball() {
        for (;;) {
            const Vec3f v(uni(-1, 1), uni(-1, 1), uni(-1, 1));
            if (stbvh::dot(v, v) <= 1.0f) return v;
        }
    }
};

enum class ShapeKind { General, Hair, Translated };

/// Random round cone; about half are special cases (capsule, apex, zero length, enclosed end).
Shape random_shape(Rng& rng, ShapeKind kind) {
    Shape s;
    float L = rng.log_uni(-2.0f, 0.5f);
    float ra = rng.log_uni(-2.5f, 0.0f), rb = rng.log_uni(-2.5f, 0.0f);
    if (kind == ShapeKind::Hair) {
        L = rng.log_uni(-1.0f, 0.3f);
        ra = L * rng.log_uni(-3.0f, -1.5f);
        rb = ra * rng.uni(0.3f, 1.2f);
    }
    const float c = rng.uni();
    if (c < 0.12f) rb = ra;                       // capsule
    else if (c < 0.20f) ra = 0.0f;                // apex at pa
    else if (c < 0.28f) rb = 0.0f;                // apex at pb
    else if (c < 0.33f) L = 0.0f;                 // zero length: a sphere
    else if (c < 0.41f) rb = ra + L * rng.uni(1.0f, 2.0f);   // sphere b encloses sphere a
    else if (c < 0.45f) ra = rb + L * rng.uni(1.0f, 1.5f);   // sphere a encloses sphere b
    else if (c < 0.50f) rb = ra + L * (1.0f - rng.log_uni(-7.0f, -1.0f));  // nearly enclosed (steep cone)
    s.pa = Vec3f(rng.uni(-1, 1), rng.uni(-1, 1), rng.uni(-1, 1));
    if (kind == ShapeKind::Translated) s.pa += Vec3f(100.0f, -60.0f, 30.0f);
    s.pb = s.pa + rng.unit() * L;
    s.ra = ra;
    s.rb = rb;
    return s;
}

/// A point near the surface of the shape (so that many rays hit, and many graze).
Vec3f near_surface_point(Rng& rng, const Shape& sh) {
    const float s = rng.uni();
    const Vec3f c = stbvh::lerp(sh.pa, sh.pb, s);
    const float r = stbvh::lerp(sh.ra, sh.rb, s);
    return c + rng.unit() * (r * rng.uni(0.0f, 1.3f));
}

/// A point on the surface and its outward unit normal: on the cone body, or on an exposed end cap.
void random_surface_point(Rng& rng, const Shape& sh, Vec3f& p, Vec3f& n) {
    const double gn = sh.g_n();
    const Vec3f rnd = rng.unit();
    if (gn <= 1e-6) {  // a single sphere
        const bool a_big = sh.ra >= sh.rb;
        n = rnd;
        p = (a_big ? sh.pa : sh.pb) + n * (a_big ? sh.ra : sh.rb);
        return;
    }
    const float L = float(sh.length());
    const Vec3f a = (sh.pb - sh.pa) / L;
    const float delta = (sh.rb - sh.ra) / L;
    const float pick = rng.uni();
    if (pick < 0.6f) {  // cone body: n = cos * radial - sin * axis, touching the sphere at s
        const Vec3f radial = stbvh::normalize(rnd - a * stbvh::dot(rnd, a));
        n = radial * float(std::sqrt(gn)) - a * delta;
        const float s = rng.uni();
        p = stbvh::lerp(sh.pa, sh.pb, s) + n * stbvh::lerp(sh.ra, sh.rb, s);
    } else {  // a cap: sphere a where n.a < -delta, sphere b where n.a > -delta
        n = rnd;
        const bool on_a = stbvh::dot(n, a) < -delta;
        p = on_a ? sh.pa + n * sh.ra : sh.pb + n * sh.rb;
    }
}

struct Stats {
    int rays = 0, compared = 0, hits = 0, ambiguous = 0, exits = 0, failures = 0;
    int well_conditioned = 0;  // hits whose rounding window is inside the plain 1e-4 bound
};

/// Float vs oracle on one ray; records a failure message for the first few mismatches.
void check_ray(const Shape& sh, Vec3f org, Vec3f dir, float tnear, float tfar, Stats& st) {
    ++st.rays;
    const double R = 0.5 * sh.length() + sh.rmax();
    const double dist = len(to_d(org) - (to_d(sh.pa) + to_d(sh.pb)) * 0.5);
    // Float rounding of the inputs and of the quadratic: about 1e-7 of the shape and origin scales.
#ifndef CURVE_BAND_R
#define CURVE_BAND_R 1e-6
#define CURVE_BAND_D 3e-7
#endif
    // Float rounding of the inputs (org - pa, the unit direction) and of the quadratic places the
    // surface to a few 1e-8 of the shape and origin scales; the band is several times that.
    const double band = CURVE_BAND_R * sh.rmax() + CURVE_BAND_D * (R + dist);
    const RefHit ref = ref_intersect(sh, org, dir, tnear, tfar, band);
    CurveHit h{};
    const bool hit = intersect_round_cone(org, dir, tnear, tfar, sh.pa, sh.ra, sh.pb, sh.rb, h);
    if (ref.ambiguous) { ++st.ambiguous; return; }
    ++st.compared;
    std::string why;
    char buf[256];
    if (hit != ref.hit) {
        std::snprintf(buf, sizeof buf, "hit=%d ref=%d (ref t=%.9g)", hit, ref.hit, ref.t);
        why = buf;
    } else if (hit) {
        ++st.hits;
        // t: within 1e-4 (relative to t, or to the shape's size in t units for small t) of where the
        // ray is within `band` of the surface. That window is narrower than 1e-4 except at grazing
        // incidence, where the rounding of the inputs alone moves the hit along the ray.
        const double dir_len = len(to_d(dir));
        const double t_tol = 1e-4 * std::max(std::fabs(ref.t), R / dir_len);
        if (ref.t_band_hi - ref.t_band_lo <= t_tol) ++st.well_conditioned;
        // u and Ng: those of the oracle at the point the intersector returned (so a grazing hit,
        // which may legitimately move along the ray, is still checked for consistency).
        double s_f = 0;
        const V3d p_f = to_d(org) + to_d(dir) * double(h.t);
        ref_sdf(sh, p_f, &s_f);
        const V3d n_ref = p_f - (to_d(sh.pa) + (to_d(sh.pb) - to_d(sh.pa)) * s_f);
        const V3d n = to_d(h.Ng);
        const double n_len = len(n), nr_len = len(n_ref);
        const double ncos = n_len > 0 && nr_len > 0 ? dot(n, n_ref) / (n_len * nr_len) : -2.0;
        const double r_at = sh.ra + (double(sh.rb) - sh.ra) * s_f;
        const double n_angle_tol = 0.045 + 4.0 * band / std::max(r_at, 1e-30);  // 0.045 rad: cos 0.999
        // u moves by 1 / (L cos^2(half angle)) per unit of axial position: ill-conditioned where the
        // cone is very steep (an end sphere nearly encloses the other). Not compared once the shape
        // is within the intersector's single-sphere margin.
        const bool u_checkable = sh.g_n() > 1e-6;
        const double u_tol = 1e-3 + (u_checkable ? band / (sh.length() * sh.g_n()) : 0.0);
        const bool is_exit = ref.t > tnear && ref_sdf(sh, to_d(org) + to_d(dir) * double(tnear)) < 0;
        if (is_exit) ++st.exits;
        if (!(h.t >= ref.t_band_lo - t_tol && h.t <= ref.t_band_hi + t_tol)) {
            std::snprintf(buf, sizeof buf, "t=%.9g ref=%.9g band [%.9g, %.9g] tol=%.3g", h.t, ref.t, ref.t_band_lo,
                          ref.t_band_hi, t_tol);
            why = buf;
        } else if (u_checkable && !(std::fabs(h.u - s_f) <= u_tol)) {
            std::snprintf(buf, sizeof buf, "u=%.9g ref=%.9g (t=%.9g, u at ref t %.9g)", h.u, s_f, h.t, ref.u);
            why = buf;
        } else if (!(h.u >= 0.0f && h.u <= 1.0f)) {
            std::snprintf(buf, sizeof buf, "u=%.9g outside [0,1]", h.u);
            why = buf;
        } else if (!(std::acos(std::min(ncos, 1.0)) <= n_angle_tol)) {
            std::snprintf(buf, sizeof buf, "normal cos=%.6f Ng=(%g,%g,%g) ref=(%g,%g,%g)", ncos, h.Ng.x, h.Ng.y,
                          h.Ng.z, n_ref.x, n_ref.y, n_ref.z);
            why = buf;
        }
    }
    if (!why.empty()) {
        if (++st.failures <= 10) {
            ADD_FAILURE() << why << "\n  " << sh.str() << "\n  org=(" << org.x << "," << org.y << "," << org.z
                          << ") dir=(" << dir.x << "," << dir.y << "," << dir.z << ") tnear=" << tnear
                          << " tfar=" << tfar;
        }
    }
}

/// Random rays of five families (aimed, from inside, windowed, grazing) against random shapes of one kind.
#ifndef CURVE_TEST_SCALE
#define CURVE_TEST_SCALE 1  // raise (e.g. -DCURVE_TEST_SCALE=50) for a long stress run
#endif
Stats run_random(uint32_t seed, ShapeKind kind, int shapes, int rays_per_shape) {
    Rng rng(seed);
    shapes *= CURVE_TEST_SCALE;
    Stats st;
    for (int i = 0; i < shapes; ++i) {
        const Shape sh = random_shape(rng, kind);
        const Vec3f m = (sh.pa + sh.pb) * 0.5f;
        const float R = 0.5f * float(sh.length()) + float(sh.rmax());
        for (int k = 0; k < rays_per_shape; ++k) {
            const int family = k % 5;
            if (family == 4) {
                // Grazing: tangent to the surface at a random point, offset by up to 1e-3 of the radius
                // inwards or outwards, so that the silhouette logic is exercised on both sides.
                Vec3f p, n;
                random_surface_point(rng, sh, p, n);
                Vec3f tan = rng.unit();
                tan = tan - n * stbvh::dot(tan, n);
                if (stbvh::dot(tan, tan) < 1e-6f) continue;
                tan = stbvh::normalize(tan);
                const Vec3f target = p + n * (float(sh.rmax()) * 1e-3f * rng.uni(-1.0f, 1.0f));
                const Vec3f org = target - tan * (R * rng.log_uni(0.0f, 1.0f));
                check_ray(sh, org, tan * rng.log_uni(-1.0f, 1.0f), 0.0f, kInf, st);
                continue;
            }
            if (family <= 1) {
                // From outside, aimed near the surface; unbounded.
                const Vec3f org = m + rng.unit() * (R * rng.log_uni(0.05f, 1.3f));
                const Vec3f dir = (near_surface_point(rng, sh) - org) * rng.log_uni(-1.0f, 1.0f);
                check_ray(sh, org, dir, 0.0f, kInf, st);
            } else if (family == 2) {
                // From inside a swept sphere (so inside the shape), random direction.
                const float s = rng.uni();
                const Vec3f org = stbvh::lerp(sh.pa, sh.pb, s) + rng.in_ball() * stbvh::lerp(sh.ra, sh.rb, s);
                check_ray(sh, org, rng.unit() * rng.log_uni(-1.0f, 1.0f), 0.0f, kInf, st);
            } else {
                // From outside with a random [tnear, tfar] window around the shape.
                const Vec3f org = m + rng.unit() * (R * rng.log_uni(0.05f, 1.3f));
                const Vec3f dir = (near_surface_point(rng, sh) - org) * rng.log_uni(-1.0f, 1.0f);
                const float t_mid = stbvh::length(m - org) / stbvh::length(dir);
                const float t_span = 1.5f * R / stbvh::length(dir);
                float t0 = t_mid + rng.uni(-1, 1) * t_span, t1 = t_mid + rng.uni(-1, 1) * t_span;
                if (t0 > t1) std::swap(t0, t1);
                check_ray(sh, org, dir, std::max(t0, 0.0f), t1, st);
            }
        }
    }
    return st;
}

void expect_meaningful(const Stats& st) {
    std::printf("    rays=%d compared=%d hits=%d (exits=%d, plain 1e-4 bound: %d) ambiguous=%d failures=%d\n",
                st.rays, st.compared, st.hits, st.exits, st.well_conditioned, st.ambiguous, st.failures);
    EXPECT_EQ(st.failures, 0);
    // Not vacuous: nearly every ray is compared and many of them hit, some from inside.
    EXPECT_GT(st.compared, st.rays * 90 / 100);
    EXPECT_GT(st.hits, st.rays / 4);
    EXPECT_GT(st.exits, st.rays / 20);
    EXPECT_GT(st.well_conditioned, st.hits * 9 / 10);
}

// Helpers for the analytic tests.
bool hit_of(Vec3f org, Vec3f dir, float tnear, float tfar, const Shape& s, CurveHit& h) {
    return intersect_round_cone(org, dir, tnear, tfar, s.pa, s.ra, s.pb, s.rb, h);
}
Vec3f unit_of(Vec3f v) { return stbvh::normalize(v); }

}  // namespace

// ---------------------------------------------------------------------------------------------
// The oracle itself, on shapes with textbook answers
// ---------------------------------------------------------------------------------------------

TEST(CurveIntersectorOracle, MatchesAnalyticSphereAndCapsule) {
    const Shape sphere{Vec3f(0, 0, 0), Vec3f(0, 0, 0), 1.0f, 1.0f};
    RefHit r = ref_intersect(sphere, Vec3f(0, 0, -5), Vec3f(0, 0, 2), 0, kInf, 1e-9);
    ASSERT_TRUE(r.hit);
    EXPECT_NEAR(r.t, 2.0, 1e-9);
    r = ref_intersect(sphere, Vec3f(0, 0.6f, -5), Vec3f(0, 0, 1), 0, kInf, 1e-9);
    ASSERT_TRUE(r.hit);
    EXPECT_NEAR(r.t, 5.0 - std::sqrt(1.0 - 0.6 * 0.6), 1e-6);
    r = ref_intersect(sphere, Vec3f(0, 0, 0), Vec3f(0, 0, 1), 0, kInf, 1e-9);  // from the centre: exit
    ASSERT_TRUE(r.hit);
    EXPECT_NEAR(r.t, 1.0, 1e-9);
    EXPECT_FALSE(ref_intersect(sphere, Vec3f(0, 1.01f, -5), Vec3f(0, 0, 1), 0, kInf, 1e-9).hit);
    const Shape capsule{Vec3f(0, 0, 0), Vec3f(4, 0, 0), 0.5f, 0.5f};
    r = ref_intersect(capsule, Vec3f(1, 0, -3), Vec3f(0, 0, 1), 0, kInf, 1e-9);
    ASSERT_TRUE(r.hit);
    EXPECT_NEAR(r.t, 2.5, 1e-9);
    EXPECT_NEAR(r.u, 0.25, 1e-6);
    // Tapered cone, ray parallel to the axis onto the body: sin(half angle) = 0.4 / 2 and the
    // surface's radius at axial z is (0.1 + 0.2 z) / cos(half angle).
    const Shape cone{Vec3f(0, 0, 0), Vec3f(0, 0, 2), 0.1f, 0.5f};
    const double x = double(0.3f), cos_h = std::sqrt(1.0 - 0.04);
    const double z_hit = (x * cos_h - 0.1f) / 0.2f;  // 0.1f: the shape's radius as stored
    r = ref_intersect(cone, Vec3f(0.3f, 0, -3), Vec3f(0, 0, 1), 0, kInf, 1e-9);
    ASSERT_TRUE(r.hit);
    EXPECT_NEAR(r.t, 3.0 + z_hit, 1e-6);
    EXPECT_NEAR(r.u, (z_hit + 0.1 * 0.2) / (2.0 * 0.96), 1e-5);  // s = (z + ra*delta) / (L cos^2)
}

// ---------------------------------------------------------------------------------------------
// Random comparisons against the oracle
// ---------------------------------------------------------------------------------------------

TEST(CurveIntersector, RandomGeneralShapesMatchOracle) { expect_meaningful(run_random(1234u, ShapeKind::General, 600, 12)); }

TEST(CurveIntersector, RandomHairShapesMatchOracle) { expect_meaningful(run_random(98765u, ShapeKind::Hair, 400, 12)); }

TEST(CurveIntersector, RandomTranslatedShapesMatchOracle) {
    expect_meaningful(run_random(4242u, ShapeKind::Translated, 300, 12));
}

// ---------------------------------------------------------------------------------------------
// Special cases with analytic answers
// ---------------------------------------------------------------------------------------------

TEST(CurveIntersector, CapsuleBodyHit) {
    const Shape s{Vec3f(0, 0, 0), Vec3f(4, 0, 0), 0.5f, 0.5f};
    CurveHit h;
    ASSERT_TRUE(hit_of(Vec3f(1, 0, -3), Vec3f(0, 0, 1), 0, kInf, s, h));
    EXPECT_NEAR(h.t, 2.5f, 1e-6f);
    EXPECT_NEAR(h.u, 0.25f, 1e-6f);
    const Vec3f n = unit_of(h.Ng);
    EXPECT_NEAR(n.z, -1.0f, 1e-6f);
}

TEST(CurveIntersector, RaysParallelToTheAxis) {
    // Capsule, ray along the axis: hits the cap of sphere a head-on.
    const Shape cap{Vec3f(0, 0, 0), Vec3f(0, 0, 2), 0.25f, 0.25f};
    CurveHit h;
    ASSERT_TRUE(hit_of(Vec3f(0, 0, -3), Vec3f(0, 0, 1), 0, kInf, cap, h));
    EXPECT_NEAR(h.t, 2.75f, 1e-6f);
    EXPECT_EQ(h.u, 0.0f);
    EXPECT_NEAR(unit_of(h.Ng).z, -1.0f, 1e-6f);
    // Off the axis but within the radius: still the cap, at the sphere's depth.
    ASSERT_TRUE(hit_of(Vec3f(0.2f, 0, -3), Vec3f(0, 0, 1), 0, kInf, cap, h));
    EXPECT_NEAR(h.t, 3.0f - std::sqrt(0.25f * 0.25f - 0.2f * 0.2f), 1e-6f);
    // Just outside the radius: miss (the cylinder quadric is degenerate here).
    EXPECT_FALSE(hit_of(Vec3f(0.26f, 0, -3), Vec3f(0, 0, 1), 0, kInf, cap, h));
    // From the other end, backwards along the axis: cap of sphere b.
    ASSERT_TRUE(hit_of(Vec3f(0, 0, 10), Vec3f(0, 0, -4), 0, kInf, cap, h));
    EXPECT_NEAR(h.t, (10.0f - 2.25f) / 4.0f, 1e-6f);
    EXPECT_EQ(h.u, 1.0f);
    // Tapered cone, ray along the axis from the thin end: hits the small cap.
    const Shape cone{Vec3f(0, 0, 0), Vec3f(0, 0, 2), 0.1f, 0.5f};
    ASSERT_TRUE(hit_of(Vec3f(0, 0, -3), Vec3f(0, 0, 1), 0, kInf, cone, h));
    EXPECT_NEAR(h.t, 2.9f, 1e-6f);
    ASSERT_TRUE(hit_of(Vec3f(0, 0, 5), Vec3f(0, 0, -1), 0, kInf, cone, h));
    EXPECT_NEAR(h.t, 2.5f, 1e-6f);
    // Tapered cone, ray parallel to the axis through the body: the cone surface at the right depth.
    // Cone: sin(half angle) = 0.4 / 2, tangent-line radius at axial z is (0.1 + 0.2 z) / cos.
    const float cos_h = std::sqrt(1.0f - 0.04f);
    const float x = 0.3f;  // radial offset of the ray
    const float z_hit = (x * cos_h - 0.1f) / 0.2f;
    ASSERT_TRUE(hit_of(Vec3f(x, 0, -3), Vec3f(0, 0, 1), 0, kInf, cone, h));
    EXPECT_NEAR(h.t, 3.0f + z_hit, 1e-5f);
    EXPECT_GT(h.u, 0.0f);
    EXPECT_LT(h.u, 1.0f);
}

TEST(CurveIntersector, ZeroRadiusEnds) {
    // Apex at pa: a ray across the axis near the apex sees a narrow cone, not a sphere.
    const Shape s{Vec3f(0, 0, 0), Vec3f(2, 0, 0), 0.0f, 0.5f};
    CurveHit h;
    ASSERT_TRUE(hit_of(Vec3f(1, 0, -5), Vec3f(0, 0, 1), 0, kInf, s, h));
    // Tangent cone from the apex: sin(half angle) = 0.5 / 2; at x = 1 its half-width is tan(half angle).
    EXPECT_NEAR(h.t, 5.0f - std::tan(std::asin(0.25f)), 1e-5f);
    EXPECT_FALSE(hit_of(Vec3f(-0.01f, 0, -5), Vec3f(0, 0, 1), 0, kInf, s, h));  // behind the apex
    // Apex at pb, mirrored.
    const Shape m{Vec3f(2, 0, 0), Vec3f(0, 0, 0), 0.5f, 0.0f};
    CurveHit hm;
    ASSERT_TRUE(hit_of(Vec3f(1, 0, -5), Vec3f(0, 0, 1), 0, kInf, m, hm));
    EXPECT_NEAR(hm.t, h.t, 1e-5f);
    EXPECT_NEAR(hm.u, 1.0f - h.u, 1e-5f);
    // Both radii zero: a line, nothing to hit from the side.
    const Shape line{Vec3f(0, 0, 0), Vec3f(2, 0, 0), 0.0f, 0.0f};
    EXPECT_FALSE(hit_of(Vec3f(1, 0.001f, -5), Vec3f(0, 0, 1), 0, kInf, line, h));
}

TEST(CurveIntersector, ZeroLengthIsTheLargerSphere) {
    const Shape s{Vec3f(1, 2, 3), Vec3f(1, 2, 3), 0.25f, 0.75f};
    CurveHit h;
    ASSERT_TRUE(hit_of(Vec3f(1, 2, -7), Vec3f(0, 0, 1), 0, kInf, s, h));
    EXPECT_NEAR(h.t, 10.0f - 0.75f, 1e-5f);
    EXPECT_EQ(h.u, 1.0f);
    ASSERT_TRUE(hit_of(Vec3f(1, 2.7f, -7), Vec3f(0, 0, 1), 0, kInf, s, h));  // outside the small one
    const Shape t{Vec3f(1, 2, 3), Vec3f(1, 2, 3), 0.75f, 0.25f};
    ASSERT_TRUE(hit_of(Vec3f(1, 2, -7), Vec3f(0, 0, 1), 0, kInf, t, h));
    EXPECT_NEAR(h.t, 10.0f - 0.75f, 1e-5f);
    EXPECT_EQ(h.u, 0.0f);
    const Shape e{Vec3f(1, 2, 3), Vec3f(1, 2, 3), 0.5f, 0.5f};
    ASSERT_TRUE(hit_of(Vec3f(1, 2, -7), Vec3f(0, 0, 1), 0, kInf, e, h));
    EXPECT_NEAR(h.t, 10.0f - 0.5f, 1e-5f);
}

TEST(CurveIntersector, EnclosedEndSphereIsJustTheBigSphere) {
    // Sphere b (radius 2 at x = 1) contains sphere a (radius 0.5 at 0): the shape is sphere b.
    const Shape s{Vec3f(0, 0, 0), Vec3f(1, 0, 0), 0.5f, 2.0f};
    CurveHit h;
    ASSERT_TRUE(hit_of(Vec3f(-10, 0, 0), Vec3f(1, 0, 0), 0, kInf, s, h));
    EXPECT_NEAR(h.t, 9.0f, 1e-5f);  // x = -1 on sphere b, not x = -0.5 on sphere a
    EXPECT_EQ(h.u, 1.0f);
    EXPECT_NEAR(unit_of(h.Ng).x, -1.0f, 1e-6f);
    // Exactly internally tangent (|dr| == L): still sphere b.
    const Shape tangent{Vec3f(0, 0, 0), Vec3f(1, 0, 0), 1.0f, 2.0f};
    ASSERT_TRUE(hit_of(Vec3f(-10, 0, 0), Vec3f(1, 0, 0), 0, kInf, tangent, h));
    EXPECT_NEAR(h.t, 9.0f, 1e-5f);
    ASSERT_TRUE(hit_of(Vec3f(1, 0, -10), Vec3f(0, 0, 1), 0, kInf, tangent, h));
    EXPECT_NEAR(h.t, 8.0f, 1e-5f);
}

TEST(CurveIntersector, TnearTfarClipping) {
    const Shape s{Vec3f(0, 0, 0), Vec3f(4, 0, 0), 0.5f, 0.5f};
    const Vec3f org(1, 0, -3), dir(0, 0, 1);  // entry t = 2.5, exit t = 3.5
    CurveHit h;
    EXPECT_FALSE(hit_of(org, dir, 0, 2.4f, s, h));     // ends before the entry
    EXPECT_FALSE(hit_of(org, dir, 3.6f, kInf, s, h));  // starts after the exit
    ASSERT_TRUE(hit_of(org, dir, 0, 2.5f, s, h));      // tfar exactly at the entry is inclusive
    EXPECT_NEAR(h.t, 2.5f, 1e-6f);
    ASSERT_TRUE(hit_of(org, dir, 3.0f, kInf, s, h));   // starts inside: the exit
    EXPECT_NEAR(h.t, 3.5f, 1e-6f);
    EXPECT_GT(unit_of(h.Ng).z, 0.999f);                // outward normal at the exit
    EXPECT_FALSE(hit_of(org, dir, 3.0f, 3.4f, s, h));  // inside, exit beyond tfar
    ASSERT_TRUE(hit_of(org, dir, 2.5f, 2.5f, s, h));   // degenerate window at the entry
    // A miss must leave the hit record alone.
    CurveHit keep{7.0f, 0.5f, Vec3f(1, 2, 3)};
    EXPECT_FALSE(hit_of(org, dir, 0, 1.0f, s, keep));
    EXPECT_EQ(keep.t, 7.0f);
    EXPECT_EQ(keep.u, 0.5f);
}

TEST(CurveIntersector, ShadowRaysFromTheSurface) {
    // Rays leaving a surface hit point with tnear = epsilon: outward ones miss (the shape is convex),
    // inward ones report the far side, as the oracle's inside-start rule says.
    Rng rng(77u);
    int outward = 0, inward = 0, inward_hits = 0;
    for (int i = 0; i < 3000; ++i) {
        const Shape s = random_shape(rng, ShapeKind::General);
        const Vec3f m = (s.pa + s.pb) * 0.5f;
        const float R = 0.5f * float(s.length()) + float(s.rmax());
        const Vec3f org = m + rng.unit() * (3.0f * R);
        const Vec3f dir0 = near_surface_point(rng, s) - org;
        CurveHit h;
        if (!hit_of(org, dir0, 0, kInf, s, h)) continue;
        const Vec3f hp = org + dir0 * h.t;
        const Vec3f n = unit_of(h.Ng);
        const float eps = 1e-3f * float(s.rmax());
        Vec3f out = rng.unit();
        if (stbvh::dot(out, n) < 0) out = -out;
        if (stbvh::dot(out, n) < 0.2f) continue;  // keep away from grazing directions
        ++outward;
        CurveHit ho;
        EXPECT_FALSE(hit_of(hp, out, eps, kInf, s, ho)) << s.str() << " t=" << ho.t;
        const Vec3f in = -out;
        const double band = 1e-5 * s.rmax() + 1e-6 * (R + 3.0 * R);
        const RefHit ref = ref_intersect(s, hp, in, eps, kInf, band);
        if (ref.ambiguous) continue;
        ++inward;
        CurveHit hi;
        const bool b = hit_of(hp, in, eps, kInf, s, hi);
        ASSERT_EQ(b, ref.hit) << s.str();
        if (!b) continue;
        ++inward_hits;
        EXPECT_GT(hi.t, eps);
        EXPECT_GT(stbvh::dot(hi.Ng, in), 0.0f) << "exit normal must point outward";
        EXPECT_NEAR(hi.t, ref.t, 1e-4 * std::max(ref.t, double(R))) << s.str();
    }
    EXPECT_GT(outward, 1000);
    EXPECT_GT(inward_hits, 800);
    EXPECT_GT(inward, inward_hits / 2);
}

TEST(CurveIntersector, DirectionScaleAndEndpointSwap) {
    Rng rng(5u);
    int checked = 0;
    for (int i = 0; i < 2000; ++i) {
        const Shape s = random_shape(rng, ShapeKind::General);
        const Shape sw{s.pb, s.pa, s.rb, s.ra};
        const Vec3f m = (s.pa + s.pb) * 0.5f;
        const float R = 0.5f * float(s.length()) + float(s.rmax());
        const Vec3f org = m + rng.unit() * (3.0f * R);
        const Vec3f dir = near_surface_point(rng, s) - org;
        CurveHit h1, h2, h3;
        const bool b1 = hit_of(org, dir, 0, kInf, s, h1);
        const bool b2 = hit_of(org, dir * 8.0f, 0, kInf, s, h2);  // power of two: exact scaling
        const bool b3 = hit_of(org, dir, 0, kInf, sw, h3);
        if (!b1) continue;
        const double ref_depth = -ref_sdf(s, to_d(org) + to_d(dir) * (double(h1.t) + 1e-3 * R / length(dir)));
        if (ref_depth < 1e-4 * R) continue;  // too close to a silhouette for an exact comparison
        ++checked;
        ASSERT_TRUE(b2 && b3) << s.str();
        EXPECT_NEAR(h2.t * 8.0f, h1.t, 1e-5f * h1.t);
        EXPECT_NEAR(h3.t, h1.t, 1e-4f * std::max(h1.t, R / length(dir)));
        if (s.g_n() > 1e-3) { EXPECT_NEAR(h3.u, 1.0f - h1.u, 1e-3f) << s.str(); }
        EXPECT_GT(stbvh::dot(unit_of(h1.Ng), unit_of(h3.Ng)), 0.999f);
    }
    EXPECT_GT(checked, 1000);
}

TEST(CurveIntersector, FarOriginAndDegenerateRays) {
    const Shape s{Vec3f(0, 0, 0), Vec3f(1, 0, 0), 0.01f, 0.02f};
    CurveHit h;
    // Origin 1000 units away: t keeps its relative precision.
    ASSERT_TRUE(hit_of(Vec3f(0.5f, 0, -1000), Vec3f(0, 0, 1), 0, kInf, s, h));
    const RefHit ref = ref_intersect(s, Vec3f(0.5f, 0, -1000), Vec3f(0, 0, 1), 0, kInf, 0.0);
    ASSERT_TRUE(ref.hit);
    EXPECT_NEAR(h.t, ref.t, 1e-6 * ref.t);
    // Pointing away: miss.
    EXPECT_FALSE(hit_of(Vec3f(0.5f, 0, -10), Vec3f(0, 0, -1), 0, kInf, s, h));
    // Zero and non-finite directions: miss, no NaN hits.
    EXPECT_FALSE(hit_of(Vec3f(0.5f, 0, -10), Vec3f(0, 0, 0), 0, kInf, s, h));
    EXPECT_FALSE(hit_of(Vec3f(0.5f, 0, -10), Vec3f(0, 0, kInf), 0, kInf, s, h));
    // Tiny direction: t scales up accordingly.
    ASSERT_TRUE(hit_of(Vec3f(0.5f, 0, -10), Vec3f(0, 0, 1e-3f), 0, kInf, s, h));
    EXPECT_NEAR(h.t, (10.0f - 0.015f) * 1e3f, 0.05f);
}
