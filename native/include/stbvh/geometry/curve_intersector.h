#pragma once
/// \file Ray / round-cone intersection for round linear hair segments.
///
/// A round cone is the convex hull of two spheres (pa, ra) and (pb, rb): equivalently the union of
/// the spheres with centre lerp(pa, pb, s) and radius lerp(ra, rb, s), s in [0, 1]. Its surface is
/// the exposed part of the two end spheres plus the cone that touches both tangentially. The cone
/// equation and its clipping follow Embree's round linear curves (roundline_intersector.h) and
/// Inigo Quilez's round-cone intersector; here both end spheres are part of the shape.
///
/// Closed form: because the shape is convex, a ray enters it at most once and leaves it at most
/// once, so the entry is the smallest and the exit the largest of these candidate distances:
///   - both roots of both end spheres (a sphere is inside the hull, so its roots never lie outside
///     [entry, exit], and an exposed part holds the true entry or exit),
///   - the roots of the cone quadric that lie between the two tangency planes (there the quadric
///     is the hull's boundary; outside them it is not, and the apex never lies between them).
/// No candidate needs a CSG "is this inside the other part" test.

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <limits>

#include "stbvh/math/vec.h"

namespace stbvh {

/// Result of a ray / round-cone test.
struct CurveHit {
    float t;   ///< distance along the caller's (unnormalized) direction
    float u;   ///< segment parameter in [0,1] along pa->pb (see intersect_round_cone)
    Vec3f Ng;  ///< outward geometric normal, unnormalized (length ~ the local radius)
};

namespace detail {

/// Running entry/exit of the ray through the convex shape, in the internal (unit-direction,
/// shifted-origin) parametrisation.
struct RoundConeSpan {
    float t_in = std::numeric_limits<float>::infinity();
    float t_out = -std::numeric_limits<float>::infinity();

    void add(float t) {
        t_in = std::min(t_in, t);
        t_out = std::max(t_out, t);
    }
};

/// Both roots of a sphere of radius r, with the ray origin `o` relative to its centre and unit
/// direction d. Uses the closest-approach form (h = r^2 - |perpendicular offset|^2), which keeps
/// its precision for small spheres seen from afar (Haines et al., "Precision Improvements for
/// Ray/Sphere Intersection", Ray Tracing Gems, 2019).
inline void add_sphere_roots(Vec3f o, Vec3f d, float r, RoundConeSpan& span) {
    const float b = -dot(o, d);
    const Vec3f perp = o + d * b;
    const float h = r * r - dot(perp, perp);
    if (!(h >= 0.0f)) return;
    const float s = std::sqrt(h);
    span.add(b - s);
    span.add(b + s);
}

/// True when the point org + t*dir lies in the box of the two end spheres, widened as round_outward
/// (motion/linear_bounds.h) widens primitive bounds (8 ulps of the box's magnitude) plus the rounding of
/// the point itself (8 ulps of |org| + |t*dir|). A solution outside it is a rounding artefact: the
/// quadric is solved in coordinates of the size of |pb - pa| and of the origin's distance to the
/// midpoint, so a segment of length 1e13 blurs a nearby ray origin by ~1e6. The BVH, whose boxes hold
/// these bounds, never reaches such a "hit", so brute force must not report it either.
inline bool within_segment_box(Vec3f org, Vec3f dir, float t, Vec3f pa, float ra, Vec3f pb, float rb) {
    for (int a = 0; a < 3; ++a) {
        const float lo = std::min(pa[a] - ra, pb[a] - rb), hi = std::max(pa[a] + ra, pb[a] + rb);
        const float step = dir[a] * t, p = org[a] + step;
        const float e = 8.0f * FLT_EPSILON * (std::max(std::fabs(lo), std::fabs(hi)) + std::fabs(org[a]) + std::fabs(step)) + FLT_MIN;
        if (!(p >= lo - e && p <= hi + e)) return false;
    }
    return true;
}

}  // namespace detail

/// Closest intersection of the ray org + t*dir (dir not necessarily unit length) with the round cone
/// (pa, ra) - (pb, rb), t in [tnear, tfar]; returns true and fills `hit` when found (`hit` is left
/// untouched on a miss).
///
/// - `u` is the parameter s of the swept sphere (lerp(pa,pb,s), lerp(ra,rb,s)) whose surface holds
///   the hit: 0 on the exposed cap of sphere a, 1 on the cap of sphere b, linear between the two
///   tangency circles on the cone (the same convention as Embree's round linear curves). It is
///   *not* the orthogonal projection onto the axis, which differs on a tapered cone.
/// - `Ng` = hit point - lerp(pa, pb, u): outward, length ~ lerp(ra, rb, u).
/// - Inside start: if the point at tnear is inside the shape (the entry lies before tnear), the
///   exit point is returned when it lies in [tnear, tfar]. Thus a shadow or continuation ray leaving
///   the surface outward with tnear = epsilon misses this segment, and one going inward (e.g.
///   transmission through a fibre) reports the far side. The normal is outward in both cases.
/// - Degenerate inputs: negative radii count as 0; a zero-length segment, or one sphere enclosing
///   the other (|rb - ra| >= |pb - pa|, up to a relative 1e-6 margin), is the larger sphere alone;
///   ra == rb is a capsule; a zero radius gives a cone apex; a zero or non-finite dir is a miss.
/// - A solution whose point lies outside the end spheres' box (beyond rounding) is a miss
///   (detail::within_segment_box): with huge segments the float solve can land far off the shape.
///
/// Precision: computed relative to the end nearer the origin, with the origin first moved along the
/// ray to its closest approach to that end, and with a unit direction (t is scaled back at the end),
/// so far-away origins only lose what the float inputs themselves lose (|org - pa| rounding), and a
/// segment much longer than the origin's distance to its near end stays exact there. Near
/// double roots of the cone (silhouettes, rays through a sharp tip) are re-solved about the
/// parabola's vertex. What remains is the input rounding, which at grazing incidence moves the
/// hit along the ray by (rounding / cos incidence), as for any float intersector.
inline bool intersect_round_cone(Vec3f org, Vec3f dir, float tnear, float tfar, Vec3f pa, float ra, Vec3f pb,
                                 float rb, CurveHit& hit) {
    // --- Unit direction, origin relative to pa and moved next to the segment ---
    const float dir_len2 = dot(dir, dir);
    if (!(dir_len2 > 0.0f) || !(dir_len2 < std::numeric_limits<float>::infinity())) return false;
    const float inv_dir_len = 1.0f / std::sqrt(dir_len2);
    const Vec3f d = dir * inv_dir_len;
    ra = std::max(ra, 0.0f);
    rb = std::max(rb, 0.0f);
    // Reference end: the one nearer the origin becomes pa (u is flipped back at the end), so the shape near
    // it keeps its precision even when the segment is far longer than the origin's distance to that end.
    const bool flip = dot(org - pb, org - pb) < dot(org - pa, org - pa);
    if (flip) {
        std::swap(pa, pb);
        std::swap(ra, rb);
    }
    const Vec3f dP = pb - pa;
    const float shift = -dot(org - pa, d);   // unit-t of closest approach to pa
    const Vec3f O = (org - pa) + d * shift;  // internal origin; world unit-t = shift + t

    // --- Early out: the ray line passes outside the bounding sphere of the segment ---
    // (L/2 + rmax)^2 <= 2 (L^2/4 + rmax^2), so no square root is needed; the slack covers rounding.
    const float L2 = dot(dP, dP);
    const float r_max = std::max(ra, rb);
    const Vec3f to_mid = O - dP * 0.5f;
    const Vec3f off_mid = to_mid - d * dot(to_mid, d);  // perpendicular offset of the ray line from the midpoint
    if (dot(off_mid, off_mid) > (0.5f * L2 + 2.0f * r_max * r_max) * 1.001f) return false;

    detail::RoundConeSpan span;
    const float dr = rb - ra;
    // g_n = 1 - (dr/L)^2 = cos^2 of the cone's half-angle; <= 0 when one sphere holds the other.
    const float g_n = L2 > 0.0f ? 1.0f - dr * dr / L2 : -1.0f;
    const bool single_sphere = !(g_n > 1e-6f);
    // Unit axis a, slope delta = dr/L, and the map from the axial coordinate z (from pa) of a cone
    // point to its sphere parameter: s = (z + ra*delta) * s_scale, 0 / 1 on the two tangency circles.
    Vec3f a;
    float delta = 0.0f, s_scale = 0.0f;

    if (single_sphere) {
        // --- One sphere contains the other (or zero length): the larger sphere alone ---
        if (ra >= rb) detail::add_sphere_roots(O, d, ra, span);
        else detail::add_sphere_roots(O - dP, d, rb, span);
    } else {
        // --- End spheres ---
        detail::add_sphere_roots(O, d, ra, span);
        detail::add_sphere_roots(O - dP, d, rb, span);

        // --- Cone body ---
        // A point at radial distance rho and axial coordinate z is on the cone when
        // g_n * rho^2 = (ra + delta*z)^2. Along the ray rho^2(t) = |cO + t*cd|^2 and
        // z(t) = z0 + t*dz, which gives A t^2 + 2B t + C = 0. Cross products (rather than
        // rho^2 = |O|^2 - z^2) keep rays nearly parallel to the axis accurate.
        const float L = std::sqrt(L2);
        a = dP * (1.0f / L);
        delta = dr / L;
        s_scale = 1.0f / (L * g_n);
        const Vec3f cd = cross(d, a);
        const float dz = dot(d, a);
        const float A = g_n * dot(cd, cd) - delta * delta * dz * dz;
        float t_base = 0.0f;  // the quadratic's origin along the ray
        float B, C, D, s_org;
        auto coefficients = [&](Vec3f Ob) {
            const Vec3f cO = cross(Ob, a);
            const float z0 = dot(Ob, a);
            const float w0 = ra + delta * z0;  // (scaled) cone radius at the origin's axial coordinate
            B = g_n * dot(cd, cO) - delta * dz * w0;
            C = g_n * dot(cO, cO) - w0 * w0;
            D = B * B - A * C;
            s_org = (z0 + ra * delta) * s_scale;
        };
        coefficients(O);
        // Nearly a double root (a silhouette, or a ray passing close to the apex of a sharp tip):
        // the roots are then set by the small difference B^2 - AC of large numbers. Recompute the
        // coefficients from the geometry about the parabola's vertex, where they are small.
        if (D < 1e-2f * B * B && A != 0.0f) {
            t_base = -B / A;
            coefficients(O + d * t_base);
        }
        if (D >= 0.0f) {
            const float s_dt = dz * s_scale;
            const float q = -(B + std::copysign(std::sqrt(D), B));  // stable root pair q/A, C/q
            // A == 0 (ray parallel to a generator line) leaves the single root C/q; q == 0 only
            // with B == D == 0, a double root at t_base that q/A gives.
            if (q != 0.0f) {
                const float t = C / q, s = s_org + t * s_dt;
                if (s >= 0.0f && s <= 1.0f) span.add(t_base + t);
            }
            if (A != 0.0f) {
                const float t = q / A, s = s_org + t * s_dt;
                if (s >= 0.0f && s <= 1.0f) span.add(t_base + t);
            }
        }
    }

    // --- Closest of entry / exit in [tnear, tfar] ---
    if (!(span.t_in <= span.t_out)) return false;
    float t_int = span.t_in;
    float t_w = (shift + span.t_in) * inv_dir_len;
    if (!(t_w >= tnear)) {  // tnear lies inside the shape (or past it): the exit
        t_int = span.t_out;
        t_w = (shift + span.t_out) * inv_dir_len;
        if (!(t_w >= tnear)) return false;
    }
    if (!(t_w <= tfar)) return false;
    if (!detail::within_segment_box(org, dir, t_w, pa, ra, pb, rb)) return false;

    // --- u and normal from the hit point ---
    // u comes from the point rather than from the part that was hit: on the caps it clamps to 0 / 1
    // and across the cap/cone seams (where the parts are tangent and either may win by a rounding
    // error) it stays continuous.
    const Vec3f p = O + d * t_int;  // relative to pa
    float u;
    if (single_sphere) u = ra >= rb ? 0.0f : 1.0f;
    else u = std::min(std::max((dot(p, a) + ra * delta) * s_scale, 0.0f), 1.0f);
    hit.t = t_w;
    hit.u = flip ? 1.0f - u : u;
    hit.Ng = p - dP * u;
    return true;
}

}  // namespace stbvh
