#pragma once
/// \file Cycles' `ensure_valid_reflection` (kernel/closure/bsdf_util.h, applied to the shading normal
/// of every surface closure in 3.4): where the mirror direction of the view about the shading normal
/// would point below the geometric surface (smooth normals at silhouettes), the normal is tilted
/// towards the geometric one just enough to lift that reflection to a small threshold above it.

#include <cmath>

#include "stbvh/math/vec.h"

namespace stbvh::render {

/// The shading normal N adjusted so the reflection of I (unit, towards the viewer) lies above the
/// geometric normal Ng (unit, on I's side).
inline Vec3f ensure_valid_reflection(Vec3f Ng, Vec3f I, Vec3f N) {
    const Vec3f R = N * (2.0f * dot(N, I)) - I;
    const float threshold = std::min(0.9f * dot(Ng, I), 0.01f);
    if (dot(Ng, R) >= threshold) return N;
    const Vec3f Xr = N - Ng * dot(N, Ng);
    const float xl = length(Xr);
    if (!(xl > 0.0f)) return Ng;
    const Vec3f X = Xr / xl;
    const float Ix = dot(I, X), Iz = dot(I, Ng);
    const float Ix2 = Ix * Ix, Iz2 = Iz * Iz;
    const float a = Ix2 + Iz2;
    const float b = std::sqrt(std::max(0.0f, Ix2 * (a - threshold * threshold)));
    const float c = Iz * threshold + a;
    const float fac = 0.5f / a;
    const float N1_z2 = fac * (b + c), N2_z2 = fac * (-b + c);
    bool valid1 = N1_z2 > 1e-5f && N1_z2 <= 1.0f + 1e-5f;
    bool valid2 = N2_z2 > 1e-5f && N2_z2 <= 1.0f + 1e-5f;
    float nx, nz;
    if (valid1 && valid2) {
        const float N1x = std::sqrt(std::max(0.0f, 1.0f - N1_z2)), N1z = std::sqrt(std::max(0.0f, N1_z2));
        const float N2x = std::sqrt(std::max(0.0f, 1.0f - N2_z2)), N2z = std::sqrt(std::max(0.0f, N2_z2));
        const float R1 = 2.0f * (N1x * Ix + N1z * Iz) * N1z - Iz;
        const float R2 = 2.0f * (N2x * Ix + N2z * Iz) * N2z - Iz;
        valid1 = R1 >= 1e-5f;
        valid2 = R2 >= 1e-5f;
        const bool first = (valid1 && valid2) ? R1 < R2 : R1 > R2;
        nx = first ? N1x : N2x;
        nz = first ? N1z : N2z;
    } else if (valid1 || valid2) {
        const float z2 = valid1 ? N1_z2 : N2_z2;
        nx = std::sqrt(std::max(0.0f, 1.0f - z2));
        nz = std::sqrt(std::max(0.0f, z2));
    } else {
        return Ng;
    }
    return normalize(X * nx + Ng * nz);
}

}  // namespace stbvh::render
