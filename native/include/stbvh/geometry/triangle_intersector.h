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
    Vec3f org;

    explicit WatertightRay(const Ray& ray) : org(ray.org) {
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
    // t = T / det must lie in [tnear, tfar]; compare without dividing, sign-aware, with slack: tfar is often the
    // closest hit so far, and a tie (same rounded t) must reach the exact test below and the id tie-break,
    // whichever primitive came first; a hit at exactly tnear must too.
    const float near_det = tnear * det * kTriangleNearSlack, far_det = tfar * det * kTriangleFarSlack;
    if (det > 0.0f ? (T < near_det || T > far_det) : (T > near_det || T < far_det)) return false;
    const float inv = 1.0f / det;
    out.t = T * inv;
    if (!(out.t >= tnear && out.t <= tfar)) return false;
    out.u = V * inv;
    out.v = W * inv;
    // A determinant so small that 1 / det overflows (tiny triangles, ~1e-20), or products that overflow (huge
    // coordinates), give t = inf or u, v = inf / NaN: no hit (triangle4 applies the same rule).
    return out.t <= FLT_MAX && std::fabs(out.u) <= FLT_MAX && std::fabs(out.v) <= FLT_MAX;
}

}  // namespace stbvh
