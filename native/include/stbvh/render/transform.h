#pragma once
/// \file Affine transforms and their decomposition into translation, rotation (quaternion) and
/// scale, so that motion between steps is interpolated the way Cycles does (util/transform.h):
/// linear translation and scale, slerp for rotation, which keeps rotating objects from shrinking.

#include <cmath>

#include "stbvh/math/vec.h"

namespace stbvh::render {

/// A 3x4 affine transform, row-major: p' = M * (p, 1).
struct Affine {
    float m[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};  ///< rows of [R | t]

    /// Transform a point.
    Vec3f point(Vec3f p) const {
        return {m[0][0] * p.x + m[0][1] * p.y + m[0][2] * p.z + m[0][3],
                m[1][0] * p.x + m[1][1] * p.y + m[1][2] * p.z + m[1][3],
                m[2][0] * p.x + m[2][1] * p.y + m[2][2] * p.z + m[2][3]};
    }
    /// Transform a direction (no translation).
    Vec3f vector(Vec3f v) const {
        return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z, m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
                m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
    }
    /// Column c of the linear part (c < 3) or the translation (c == 3).
    Vec3f column(int c) const { return {m[0][c], m[1][c], m[2][c]}; }
};

/// A unit quaternion (w + xi + yj + zk).
struct Quat {
    float w = 1, x = 0, y = 0, z = 0;  ///< scalar part, vector part
};

/// Quaternion of an orthonormal, right-handed rotation matrix given by its columns.
inline Quat quat_from_columns(Vec3f c0, Vec3f c1, Vec3f c2) {
    // Shepperd's method on the matrix R with R[i][j] = column j, row i.
    const float r00 = c0.x, r11 = c1.y, r22 = c2.z;
    const float tr = r00 + r11 + r22;
    Quat q;
    if (tr > 0.0f) {
        const float s = std::sqrt(tr + 1.0f) * 2.0f;
        q = {0.25f * s, (c1.z - c2.y) / s, (c2.x - c0.z) / s, (c0.y - c1.x) / s};
    } else if (r00 > r11 && r00 > r22) {
        const float s = std::sqrt(1.0f + r00 - r11 - r22) * 2.0f;
        q = {(c1.z - c2.y) / s, 0.25f * s, (c1.x + c0.y) / s, (c2.x + c0.z) / s};
    } else if (r11 > r22) {
        const float s = std::sqrt(1.0f + r11 - r00 - r22) * 2.0f;
        q = {(c2.x - c0.z) / s, (c1.x + c0.y) / s, 0.25f * s, (c2.y + c1.z) / s};
    } else {
        const float s = std::sqrt(1.0f + r22 - r00 - r11) * 2.0f;
        q = {(c0.y - c1.x) / s, (c2.x + c0.z) / s, (c2.y + c1.z) / s, 0.25f * s};
    }
    const float n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    return {q.w / n, q.x / n, q.y / n, q.z / n};
}

/// Rotation matrix columns of a unit quaternion.
inline void quat_to_columns(const Quat& q, Vec3f& c0, Vec3f& c1, Vec3f& c2) {
    const float w = q.w, x = q.x, y = q.y, z = q.z;
    c0 = {1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)};
    c1 = {2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)};
    c2 = {2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)};
}

/// Spherical linear interpolation along the shorter arc.
inline Quat slerp(Quat a, Quat b, float t) {
    float d = a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z;
    if (d < 0.0f) { b = {-b.w, -b.x, -b.y, -b.z}; d = -d; }
    float wa, wb;
    if (d > 0.9995f) {
        wa = 1.0f - t; wb = t;
    } else {
        const float th = std::acos(d), s = std::sin(th);
        wa = std::sin((1.0f - t) * th) / s;
        wb = std::sin(t * th) / s;
    }
    Quat q{wa * a.w + wb * b.w, wa * a.x + wb * b.x, wa * a.y + wb * b.y, wa * a.z + wb * b.z};
    const float n = std::sqrt(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
    return {q.w / n, q.x / n, q.y / n, q.z / n};
}

/// An affine transform split into translation, rotation and per-axis scale (no shear).
struct DecomposedTransform {
    Vec3f translation;  ///< column 3
    Quat rotation;      ///< unit quaternion
    Vec3f scale{1.0f};  ///< per-axis scale (x negative for mirrored matrices)

    /// Decompose (Gram–Schmidt on the columns; a mirrored matrix gets a negative x scale).
    static DecomposedTransform from(const Affine& a) {
        DecomposedTransform d;
        d.translation = a.column(3);
        Vec3f c0 = a.column(0), c1 = a.column(1), c2 = a.column(2);
        float sx = length(c0);
        if (!(sx > 0.0f)) { c0 = {1, 0, 0}; sx = 0.0f; } else c0 = c0 / sx;
        c1 = c1 - c0 * dot(c0, c1);
        float sy = length(c1);
        if (!(sy > 0.0f)) { c1 = normalize(cross(c2, c0)); sy = 0.0f; } else c1 = c1 / sy;
        Vec3f c2o = c2 - c0 * dot(c0, c2) - c1 * dot(c1, c2);
        float sz = length(c2o);
        Vec3f c2n = cross(c0, c1);
        if (sz > 0.0f && dot(c2o, c2n) < 0.0f) { sx = -sx; c0 = -c0; c2n = cross(c0, c1); }
        d.rotation = quat_from_columns(c0, c1, c2n);
        d.scale = {sx, sy, sz};
        return d;
    }
    /// Recompose the affine transform.
    Affine compose() const {
        Vec3f c0, c1, c2;
        quat_to_columns(rotation, c0, c1, c2);
        c0 *= scale.x; c1 *= scale.y; c2 *= scale.z;
        Affine a;
        for (int r = 0; r < 3; ++r) {
            a.m[r][0] = c0[r]; a.m[r][1] = c1[r]; a.m[r][2] = c2[r]; a.m[r][3] = translation[r];
        }
        return a;
    }
};

/// Interpolate decomposed transforms: linear translation and scale, slerp rotation.
inline DecomposedTransform interpolate(const DecomposedTransform& a, const DecomposedTransform& b, float f) {
    DecomposedTransform d;
    d.translation = lerp(a.translation, b.translation, f);
    d.rotation = slerp(a.rotation, b.rotation, f);
    d.scale = lerp(a.scale, b.scale, f);
    return d;
}

}  // namespace stbvh::render
