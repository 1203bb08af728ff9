#pragma once
/// \file Transform motion the way Cycles does it (util/transform.h, transform.cpp): every 4x4 sample is
/// decomposed into translation, rotation quaternion and a 3x3 scale/shear (polar decomposition by the
/// iteration R <- (R + R^-T) / 2), consecutive quaternions are flipped onto the shorter arc, and a time
/// between samples lerps translation and scale/shear and slerps rotation (transform_motion_array_interpolate,
/// quat_interpolate). Rigid parts follow exact arcs, not chords.

#include <cmath>
#include <vector>

#include "stbvh/math/vec.h"

namespace stbvh {

/// A 3x4 affine transform, row-major: p' = m * (p, 1).
struct AffineTransform {
    float m[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};

    /// Transform a point.
    Vec3f point(Vec3f p) const {
        return {m[0][0] * p.x + m[0][1] * p.y + m[0][2] * p.z + m[0][3],
                m[1][0] * p.x + m[1][1] * p.y + m[1][2] * p.z + m[1][3],
                m[2][0] * p.x + m[2][1] * p.y + m[2][2] * p.z + m[2][3]};
    }
    /// Transform a direction (linear part only).
    Vec3f vector(Vec3f v) const {
        return {m[0][0] * v.x + m[0][1] * v.y + m[0][2] * v.z, m[1][0] * v.x + m[1][1] * v.y + m[1][2] * v.z,
                m[2][0] * v.x + m[2][1] * v.y + m[2][2] * v.z};
    }
    /// Multiply by the transposed linear part: the inverse-transpose rule for normals when called on the inverse.
    Vec3f transposed_vector(Vec3f v) const {
        return {m[0][0] * v.x + m[1][0] * v.y + m[2][0] * v.z, m[0][1] * v.x + m[1][1] * v.y + m[2][1] * v.z,
                m[0][2] * v.x + m[1][2] * v.y + m[2][2] * v.z};
    }
    /// Determinant of the linear part.
    float determinant() const {
        return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
               m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    }
    /// Inverse (the caller makes sure the determinant is not zero).
    AffineTransform inverse() const {
        const float id = 1.0f / determinant();
        AffineTransform r;
        r.m[0][0] = (m[1][1] * m[2][2] - m[1][2] * m[2][1]) * id;
        r.m[0][1] = (m[0][2] * m[2][1] - m[0][1] * m[2][2]) * id;
        r.m[0][2] = (m[0][1] * m[1][2] - m[0][2] * m[1][1]) * id;
        r.m[1][0] = (m[1][2] * m[2][0] - m[1][0] * m[2][2]) * id;
        r.m[1][1] = (m[0][0] * m[2][2] - m[0][2] * m[2][0]) * id;
        r.m[1][2] = (m[0][2] * m[1][0] - m[0][0] * m[1][2]) * id;
        r.m[2][0] = (m[1][0] * m[2][1] - m[1][1] * m[2][0]) * id;
        r.m[2][1] = (m[0][1] * m[2][0] - m[0][0] * m[2][1]) * id;
        r.m[2][2] = (m[0][0] * m[1][1] - m[0][1] * m[1][0]) * id;
        for (int i = 0; i < 3; ++i) r.m[i][3] = -(r.m[i][0] * m[0][3] + r.m[i][1] * m[1][3] + r.m[i][2] * m[2][3]);
        return r;
    }
};

/// A unit quaternion (w + x i + y j + z k).
struct Quaternion {
    float w = 1, x = 0, y = 0, z = 0;
};

inline float dot(const Quaternion& a, const Quaternion& b) { return a.w * b.w + a.x * b.x + a.y * b.y + a.z * b.z; }

inline Quaternion normalized(const Quaternion& q) {
    const float n = std::sqrt(dot(q, q));
    return {q.w / n, q.x / n, q.y / n, q.z / n};
}

/// The parts of Cycles' quat_interpolate(a, b, t) that do not depend on t (what a moving instance keeps per
/// segment, so that a ray pays no acos and no normalisation).
struct QuatArc {
    float c = 1.0f;       ///< dot(a, b)
    bool nlerp = true;    ///< nearly equal: normalised lerp instead of the arc
    float theta = 0.0f;   ///< the arc's angle
    Quaternion perp;      ///< the unit quaternion perpendicular to a towards b
};

/// quat_interpolate's t-independent part for a -> b.
inline QuatArc quat_arc(const Quaternion& a, const Quaternion& b) {
    QuatArc arc;
    arc.c = dot(a, b);
    arc.nlerp = arc.c > 0.9995f;
    if (arc.nlerp) return arc;
    arc.theta = std::acos(std::fmax(-1.0f, std::fmin(1.0f, arc.c)));
    arc.perp = normalized({b.w - a.w * arc.c, b.x - a.x * arc.c, b.y - a.y * arc.c, b.z - a.z * arc.c});
    return arc;
}

/// quat_interpolate(a, b, t) from its arc (the same bits).
inline Quaternion quat_at(const QuatArc& arc, const Quaternion& a, const Quaternion& b, float t) {
    if (arc.nlerp)
        return normalized({(1 - t) * a.w + t * b.w, (1 - t) * a.x + t * b.x, (1 - t) * a.y + t * b.y, (1 - t) * a.z + t * b.z});
    const Quaternion& perp = arc.perp;
    const float ct = std::cos(arc.theta * t), st = std::sin(arc.theta * t);
    return {a.w * ct + perp.w * st, a.x * ct + perp.x * st, a.y * ct + perp.y * st, a.z * ct + perp.z * st};
}

/// Cycles' quat_interpolate: nlerp when nearly equal, else the great arc (no flip here: transform_motion_decompose
/// already put consecutive samples on the same hemisphere).
inline Quaternion quat_interpolate(const Quaternion& a, const Quaternion& b, float t) {
    return quat_at(quat_arc(a, b), a, b, t);
}

/// Rotation angle (radians, in [0, pi]) of the relative rotation between two unit quaternions as interpolated
/// (the arc quat_interpolate sweeps is twice the angle between the quaternions).
inline float rotation_angle_between(const Quaternion& a, const Quaternion& b) {
    return 2.0f * std::acos(std::fmax(-1.0f, std::fmin(1.0f, dot(a, b))));
}

/// A transform split as Cycles' DecomposedTransform: world = T * R * S with S a 3x3 scale/shear.
struct DecomposedTransform {
    Quaternion rotation;
    Vec3f translation;
    float scale[3][3] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}};  ///< row-major 3x3, shear included

    /// Frobenius norm of the scale/shear matrix (a bound on how far it stretches a vector).
    float scale_norm() const {
        float s = 0;
        for (auto& r : scale) for (float v : r) s += v * v;
        return std::sqrt(s);
    }
};

/// Rotation matrix rows of a unit quaternion (Cycles' transform_rotate convention).
inline void quat_to_matrix(const Quaternion& q, float r[3][3]) {
    const float w = q.w, x = q.x, y = q.y, z = q.z;
    r[0][0] = 1 - 2 * (y * y + z * z); r[0][1] = 2 * (x * y - w * z);     r[0][2] = 2 * (x * z + w * y);
    r[1][0] = 2 * (x * y + w * z);     r[1][1] = 1 - 2 * (x * x + z * z); r[1][2] = 2 * (y * z - w * x);
    r[2][0] = 2 * (x * z - w * y);     r[2][1] = 2 * (y * z + w * x);     r[2][2] = 1 - 2 * (x * x + y * y);
}

/// Unit quaternion of a rotation matrix (Shepperd's method).
inline Quaternion matrix_to_quat(const float r[3][3]) {
    const float tr = r[0][0] + r[1][1] + r[2][2];
    Quaternion q;
    if (tr > 0.0f) {
        const float s = std::sqrt(tr + 1.0f) * 2.0f;
        q = {0.25f * s, (r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s};
    } else if (r[0][0] > r[1][1] && r[0][0] > r[2][2]) {
        const float s = std::sqrt(1.0f + r[0][0] - r[1][1] - r[2][2]) * 2.0f;
        q = {(r[2][1] - r[1][2]) / s, 0.25f * s, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s};
    } else if (r[1][1] > r[2][2]) {
        const float s = std::sqrt(1.0f + r[1][1] - r[0][0] - r[2][2]) * 2.0f;
        q = {(r[0][2] - r[2][0]) / s, (r[0][1] + r[1][0]) / s, 0.25f * s, (r[1][2] + r[2][1]) / s};
    } else {
        const float s = std::sqrt(1.0f + r[2][2] - r[0][0] - r[1][1]) * 2.0f;
        q = {(r[1][0] - r[0][1]) / s, (r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, 0.25f * s};
    }
    return normalized(q);
}

/// Cycles' transform_decompose: polar decomposition M = R * S in double (the iteration converges
/// quadratically; 100 iterations at most), a negative determinant moved into S, S = R^-1 * M.
/// Returns false if the linear part is singular (no rotation can be found).
inline bool decompose(const AffineTransform& a, DecomposedTransform& out) {
    double M[3][3], R[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) M[i][j] = R[i][j] = a.m[i][j];
    auto det3 = [](const double X[3][3]) {
        return X[0][0] * (X[1][1] * X[2][2] - X[1][2] * X[2][1]) - X[0][1] * (X[1][0] * X[2][2] - X[1][2] * X[2][0]) +
               X[0][2] * (X[1][0] * X[2][1] - X[1][1] * X[2][0]);
    };
    const double d = det3(M);
    if (!(std::fabs(d) > 0.0) || !std::isfinite(d)) return false;
    for (int it = 0; it < 100; ++it) {
        const double dr = det3(R);
        double Rit[3][3];  // inverse transpose = cofactor matrix / det
        Rit[0][0] = (R[1][1] * R[2][2] - R[1][2] * R[2][1]) / dr;
        Rit[0][1] = (R[1][2] * R[2][0] - R[1][0] * R[2][2]) / dr;
        Rit[0][2] = (R[1][0] * R[2][1] - R[1][1] * R[2][0]) / dr;
        Rit[1][0] = (R[0][2] * R[2][1] - R[0][1] * R[2][2]) / dr;
        Rit[1][1] = (R[0][0] * R[2][2] - R[0][2] * R[2][0]) / dr;
        Rit[1][2] = (R[0][1] * R[2][0] - R[0][0] * R[2][1]) / dr;
        Rit[2][0] = (R[0][1] * R[1][2] - R[0][2] * R[1][1]) / dr;
        Rit[2][1] = (R[0][2] * R[1][0] - R[0][0] * R[1][2]) / dr;
        Rit[2][2] = (R[0][0] * R[1][1] - R[0][1] * R[1][0]) / dr;
        double norm = 0.0;
        for (int i = 0; i < 3; ++i) {
            double row = 0.0;
            for (int j = 0; j < 3; ++j) {
                const double n = 0.5 * (R[i][j] + Rit[i][j]);
                row += std::fabs(R[i][j] - n);
                R[i][j] = n;
            }
            norm = std::max(norm, row);
        }
        if (norm <= 1e-12) break;
    }
    if (det3(R) < 0.0)
        for (auto& r : R) for (double& v : r) v = -v;
    float Rf[3][3];
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) Rf[i][j] = float(R[i][j]);
    out.rotation = matrix_to_quat(Rf);
    out.translation = {a.m[0][3], a.m[1][3], a.m[2][3]};
    for (int i = 0; i < 3; ++i)  // S = R^T * M (R orthonormal)
        for (int j = 0; j < 3; ++j) out.scale[i][j] = float(R[0][i] * M[0][j] + R[1][i] * M[1][j] + R[2][i] * M[2][j]);
    return true;
}

/// Cycles' transform_compose: T * R * S.
inline AffineTransform compose(const DecomposedTransform& d) {
    float r[3][3];
    quat_to_matrix(d.rotation, r);
    AffineTransform a;
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) a.m[i][j] = r[i][0] * d.scale[0][j] + r[i][1] * d.scale[1][j] + r[i][2] * d.scale[2][j];
        a.m[i][3] = d.translation[i];
    }
    return a;
}

/// interpolate(a, b, t) with the rotation's arc computed beforehand (quat_arc(a.rotation, b.rotation)).
inline DecomposedTransform interpolate(const DecomposedTransform& a, const DecomposedTransform& b, const QuatArc& arc,
                                       float t) {
    DecomposedTransform d;
    d.rotation = quat_at(arc, a.rotation, b.rotation, t);
    d.translation = lerp(a.translation, b.translation, t);
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) d.scale[i][j] = (1 - t) * a.scale[i][j] + t * b.scale[i][j];
    return d;
}

/// Cycles' transform_interpolate between two decomposed samples at fraction t.
inline DecomposedTransform interpolate(const DecomposedTransform& a, const DecomposedTransform& b, float t) {
    return interpolate(a, b, quat_arc(a.rotation, b.rotation), t);
}

/// Cycles' transform_motion_decompose: decompose every sample and flip each quaternion onto the hemisphere of
/// the one before, so interpolation takes the shorter arc. Returns the index of the first singular sample, or -1.
inline long decompose_motion(const std::vector<AffineTransform>& samples, std::vector<DecomposedTransform>& out) {
    out.resize(samples.size());
    for (size_t i = 0; i < samples.size(); ++i) {
        if (!decompose(samples[i], out[i])) return long(i);
        if (i > 0 && dot(out[i - 1].rotation, out[i].rotation) < 0.0f) {
            Quaternion& q = out[i].rotation;
            q = {-q.w, -q.x, -q.y, -q.z};
        }
    }
    return -1;
}

}  // namespace stbvh
