#pragma once
/// \file Watertight ray/triangle intersection (Woop, Benthin, Wald: "Watertight Ray/Triangle
/// Intersection", JCGT 2(1), 2013). Two-sided; edges are shared exactly between neighbours.

#include <cfloat>
#include <cmath>

#include "stbvh/math/ray.h"

namespace stbvh {

/// Per-ray constants of the watertight test: the axis permutation and the shear.
struct WatertightRay {
    int kx, ky, kz;
    float Sx, Sy, Sz;
    Vec3f org, dir;

    explicit WatertightRay(const Ray& ray) : org(ray.org), dir(ray.dir) {
        kz = max_axis(abs(ray.dir));
        kx = kz == 2 ? 0 : kz + 1;
        ky = kx == 2 ? 0 : kx + 1;
        if (ray.dir[kz] < 0.0f) std::swap(kx, ky);  // keep the winding
        Sz = 1.0f / ray.dir[kz];
        Sx = ray.dir[kx] * Sz;
        Sy = ray.dir[ky] * Sz;
    }
};

/// Result of the triangle test: distance and barycentrics of v1 and v2.
struct TriangleHit {
    float t, u, v;
};

/// Relative slack of the division-free tfar pre-test (a few float roundings of T / det).
inline constexpr float kTriangleFarSlack = 1.0f + 8.0f * FLT_EPSILON;
/// The same on the tnear side, so a hit at exactly t = tnear (e.g. tnear == tfar) reaches the exact test.
inline constexpr float kTriangleNearSlack = 1.0f - 8.0f * FLT_EPSILON;

/// The float distance T / det interpolates the corners' depths (Az, Bz, Cz) with the weights U, V, W. When the
/// origin lies between the corners in depth and the hit is near compared to their spread, the sum cancels:
/// |U Az| + |V Bz| + |W Cz| > kTriangleCancellation * |T|. Its rounding (a few ulps of the larger sum, plus the
/// rounding of the corners relative to the origin) can then exceed the distance itself: a triangle 1e10 across
/// gave t = -0 for a plane 16 units away (tests/fuzz/regressions/scene_rays/triangle_1e10_cancelling_depths).
/// Such hits take their distance from plane_distance instead. Hits with all corners in front of the origin
/// (the sum of magnitudes equals |T|) never do.
inline constexpr float kTriangleCancellation = 16.0f;

/// True when the distance T of weights (U, V, W) and depths (Az, Bz, Cz) cancels (kTriangleCancellation); NaN
/// gives false. triangle4 evaluates the same operations in the same order.
inline bool depths_cancel(float U, float V, float W, float Az, float Bz, float Cz, float T) {
    return std::fabs(U * Az) + std::fabs(V * Bz) + std::fabs(W * Cz) > kTriangleCancellation * std::fabs(T);
}

/// Relative tolerance of plane_distance's box check: far above the double rounding of the plane point, far below the
/// float ulp by which the node test widens every box, so a point it keeps lies in every node box that holds the
/// triangle.
inline constexpr double kPlanePointTolerance = 0x1p-32;

/// Distance along the ray (in units of its direction) to the plane of (a, b, c), in double from the float corners,
/// rounded to float once: the corners relative to the origin, the normal and both dot products lose only double
/// roundings. NaN or inf for a ray parallel to the plane (no hit).
///
/// NaN too when the plane point lies outside the triangle's box (widened by kPlanePointTolerance of the coordinates'
/// scale): the float inside test (U, V, W) that let such a hit through is wrong. Its sheared corners round by ulps
/// of the depths, which for a sliver 5e11 long were 1e3, so it accepted a ray passing 14 units beside the triangle
/// (tests/fuzz/regressions/scene_rays/huge_sliver_1e11_beside_it): brute force "hit" it, while the STBVH's boxes
/// (correctly) culled it.
inline float plane_distance(const WatertightRay& r, Vec3f a, Vec3f b, Vec3f c) {
    double e1[3], e2[3], ao[3];
    for (int k = 0; k < 3; ++k)
        e1[k] = double(b[k]) - a[k], e2[k] = double(c[k]) - a[k], ao[k] = double(a[k]) - r.org[k];
    const double n[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const double num = n[0] * ao[0] + n[1] * ao[1] + n[2] * ao[2];
    const double den = n[0] * double(r.dir[0]) + n[1] * double(r.dir[1]) + n[2] * double(r.dir[2]);
    const double t = num / den;
    for (int k = 0; k < 3; ++k) {
        const double p = double(r.org[k]) + t * double(r.dir[k]);
        const double lo = std::fmin(std::fmin(a[k], b[k]), c[k]), hi = std::fmax(std::fmax(a[k], b[k]), c[k]);
        const double slack = kPlanePointTolerance * (std::fabs(r.org[k]) + std::fabs(t * r.dir[k]) + (hi - lo));
        if (p < lo - slack || p > hi + slack) return NAN;
    }
    return float(t);
}

/// Intersect triangle (a, b, c) with a ray whose distance must lie in [tnear, tfar].
inline bool intersect_triangle(const WatertightRay& r, float tnear, float tfar, Vec3f a, Vec3f b, Vec3f c,
                               TriangleHit& out) {
    const Vec3f A = a - r.org, B = b - r.org, C = c - r.org;
    const float Ax = A[r.kx] - r.Sx * A[r.kz], Ay = A[r.ky] - r.Sy * A[r.kz];
    const float Bx = B[r.kx] - r.Sx * B[r.kz], By = B[r.ky] - r.Sy * B[r.kz];
    const float Cx = C[r.kx] - r.Sx * C[r.kz], Cy = C[r.ky] - r.Sy * C[r.kz];
    float U = Cx * By - Cy * Bx;
    float V = Ax * Cy - Ay * Cx;
    float W = Bx * Ay - By * Ax;
    if (U == 0.0f || V == 0.0f || W == 0.0f) {  // on an edge: recompute in double to stay watertight
        U = float(double(Cx) * double(By) - double(Cy) * double(Bx));
        V = float(double(Ax) * double(Cy) - double(Ay) * double(Cx));
        W = float(double(Bx) * double(Ay) - double(By) * double(Ax));
    }
    if ((U < 0.0f || V < 0.0f || W < 0.0f) && (U > 0.0f || V > 0.0f || W > 0.0f)) return false;
    const float det = U + V + W;
    if (det == 0.0f) return false;
    const float Az = r.Sz * A[r.kz], Bz = r.Sz * B[r.kz], Cz = r.Sz * C[r.kz];
    const float T = U * Az + V * Bz + W * Cz;
    const bool cancel = depths_cancel(U, V, W, Az, Bz, Cz, T);
    // t = T / det must lie in [tnear, tfar]; compare without dividing, sign-aware, with slack: tfar is often the
    // closest hit so far, and a tie (same rounded t) must reach the exact test below and the id tie-break,
    // whichever primitive came first; a hit at exactly tnear must too.
    const float near_det = tnear * det * kTriangleNearSlack, far_det = tfar * det * kTriangleFarSlack;
    if (!cancel && (det > 0.0f ? (T < near_det || T > far_det) : (T > near_det || T < far_det))) return false;
    const float inv = 1.0f / det;
    out.t = cancel ? plane_distance(r, a, b, c) : T * inv;
    if (!(out.t >= tnear && out.t <= tfar)) return false;
    out.u = V * inv;
    out.v = W * inv;
    // A determinant so small that 1 / det overflows (tiny triangles, ~1e-20), or products that overflow (huge
    // coordinates), give t = inf or u, v = inf / NaN: no hit (triangle4 applies the same rule).
    return out.t <= FLT_MAX && std::fabs(out.u) <= FLT_MAX && std::fabs(out.v) <= FLT_MAX;
}

}  // namespace stbvh
