#pragma once
/// \file Analytic lights in Blender's units, in the conventions of Cycles 3.4 (`kernel/light/light.h`,
/// `scene/light.cpp`) or, with `cycles4`, of Cycles 4.x (Blender 4.0+; `kernel/light/point.h`, `spot.h`,
/// `area.h`, `distant.h`; `scene/light.cpp` at 4.5):
/// - point and spot: power P in W, a disk of `radius` that faces the shading point, radiance
///   P / (4π·πr²); in 4.x also a sphere of that radius (`sphere`, Blender's Soft Falloff off) of the
///   same radiance. The spot factor is cos α × smoothstep in 3.4, smoothstep alone in 4.x.
/// - sun: irradiance S in W/m². 3.4: directions through a disk of tan(angle/2) at unit distance
///   (normal irradiance S·(2/R²)(√(1+R²)−1)); 4.x: a uniform cone of half angle angle/2 and radiance
///   S / (π sin²(angle/2)), so the normal irradiance is exactly S.
/// - area: power P, square/rectangle/disk/ellipse, one-sided along the light's -Z; radiance P / (4A)
///   in 3.4, P / (πA) in 4.x (the emitted power is then P); the spread factor is the same.
/// - 4.x `normalize` off (Blender 4.2+): the power is not divided by the light's area (point/spot 4πr²,
///   area A, sun π sin²(angle/2)).
/// - the uniform world background (radiance colour × strength).

#include "stbvh/render/environment.h"
#include <algorithm>
#include <cmath>

#include "stbvh/math/ray.h"
#include "stbvh/render/sampler.h"

namespace stbvh::render {

/// Kind of light.
enum class LightType : int { Point = 0, Spot = 1, Sun = 2, AreaRect = 3, AreaEllipse = 4, World = 5 };

/// One light. Fill the inputs, then call `finalize()`.
struct Light {
    LightType type = LightType::Point;
    Vec3f strength{1.0f};       ///< colour × energy (W; W/m² for the sun; colour × strength for the world)
    Vec3f position;             ///< centre (point, spot, area)
    Vec3f direction{0, 0, -1};  ///< unit direction the light shines along (the light's local -Z)
    Vec3f axis_u{1, 0, 0};      ///< area: full edge vector along local X (matrix column 0 × size)
    Vec3f axis_v{0, 1, 0};      ///< area: full edge vector along local Y (matrix column 1 × size_y)
    float radius = 0.0f;        ///< point/spot: `shadow_soft_size`
    float spot_size = float(M_PI);  ///< spot: full cone angle in radians
    float spot_blend = 0.0f;        ///< spot: blend in [0, 1]
    float angle = 0.0f;             ///< sun: angular diameter in radians
    float spread = float(M_PI);     ///< area: spread in radians
    bool visible_camera = false;    ///< seen directly by camera rays (Blender's default for new lights is off)
    bool cycles4 = false;           ///< Cycles 4.x conventions (Blender 4.0+) rather than Cycles 3.4's (file doc)
    bool sphere = false;            ///< point/spot, 4.x only: a sphere of `radius` (Soft Falloff off), not a disk
    bool normalize = true;          ///< 4.x only: power divided by the light's area (Blender 4.2+ `normalize`)
    /// 4.x spot: the inverse of the light object's 3x3 matrix (row-major), through which Cycles 4.x measures
    /// the cone (`spot_light_to_local`), so a non-uniform scale makes it elliptical; all zero: not given
    /// (the cone is round about `direction`, as in 3.4, which ignores the scale).
    float spot_inverse[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
    const EnvironmentMap* env = nullptr;  ///< world: an environment map (radiance = env × strength), owned by the renderer

    // Derived by finalize().
    Vec3f radiance;           ///< emitted radiance of the surface (before spot/spread factors)
    float area = 0.0f;        ///< area of the emitting disk/rectangle/ellipse
    float spot_cos = -1.0f;   ///< cos(spot_size / 2)
    float spot_smooth = 0.0f; ///< (1 - spot_cos) * spot_blend
    float sun_tan = 0.0f;     ///< tan(angle / 2)
    float sun_half = 0.0f;    ///< 4.x sun: half angle, angle / 2
    float sun_omc = 0.0f;     ///< 4.x sun: 1 - cos(angle / 2) of its cone
    float spread_tan_a = 0.0f, spread_norm = 1.0f;  ///< spread: tan(a) and the normalization of the falloff
    bool spot_scaled = false;  ///< 4.x spot: `spot_inverse` is given

    /// Compute the derived fields.
    void finalize() {
        constexpr float pi = float(M_PI);
        if (!cycles4) sphere = false, normalize = true;  // 3.4 has neither
        if (!(radius > 0.0f)) sphere = false;
        switch (type) {
            case LightType::Point:
            case LightType::Spot: {
                area = pi * radius * radius;
                // 3.4: 1 / (4π·πr²); 4.x: 1 / (π · sphere area 4πr²), the same (4 for radius 0: 1 / (4π)).
                const float norm = !normalize ? 1.0f : radius > 0.0f ? 4.0f * area : 4.0f;
                radiance = strength * (1.0f / (pi * norm));
                spot_cos = type == LightType::Spot ? std::cos(0.5f * spot_size) : -1.0f;
                spot_scaled = false;
                for (float x : spot_inverse) spot_scaled = spot_scaled || x != 0.0f;
                spot_smooth = (1.0f - spot_cos) * spot_blend;
                break;
            }
            case LightType::Sun:
                sun_tan = std::tan(0.5f * angle);
                if (cycles4) {
                    sun_half = 0.5f * angle;
                    const float s = std::sin(0.5f * sun_half);
                    sun_omc = 2.0f * s * s;
                    const float sin_half = std::sin(sun_half);
                    radiance = sun_half > 0.0f && normalize ? strength * (1.0f / (pi * sin_half * sin_half)) : strength;
                } else {
                    radiance = sun_tan > 0.0f ? strength * (1.0f / (pi * sun_tan * sun_tan)) : strength;
                }
                break;
            case LightType::AreaRect:
            case LightType::AreaEllipse: {
                area = length(axis_u) * length(axis_v) * (type == LightType::AreaEllipse ? pi * 0.25f : 1.0f);
                if (cycles4) radiance = area > 0.0f ? strength * (1.0f / (pi * (normalize ? area : 1.0f))) : Vec3f(0.0f);
                else radiance = area > 0.0f ? strength * (1.0f / (4.0f * area)) : Vec3f(0.0f);
                const float a = 0.5f * (pi - std::max(spread, pi / 180.0f));
                spread_tan_a = std::tan(a);
                spread_norm = 2.0f / (2.0f + (2.0f * a - pi) * spread_tan_a);
                break;
            }
            case LightType::World:
                radiance = strength;
                break;
        }
    }
    /// True if next-event estimation samples this light. A constant world is not sampled, as Cycles 3.4
    /// disables background MIS when the world does not vary over directions: BSDF-sampled rays alone
    /// find it, and the light samples go to the lights that need them.
    bool sampled_by_nee() const { return type != LightType::World || env != nullptr; }
    /// True for lights sampled as a delta (point/spot of radius 0, sun of angle 0).
    bool is_delta() const {
        return ((type == LightType::Point || type == LightType::Spot) && !(radius > 0.0f)) ||
               (type == LightType::Sun && !(sun_tan > 0.0f));
    }
    /// True for a 4.x sphere point/spot light.
    bool is_sphere() const { return sphere && (type == LightType::Point || type == LightType::Spot); }
    /// Spot attenuation for the direction from the light to the shading point (3.4 keeps the cosine,
    /// 4.x has the smoothstep alone).
    float spot_factor(Vec3f light_to_point) const {
        if (type != LightType::Spot) return 1.0f;
        float c = dot(direction, light_to_point);
        if (cycles4 && spot_scaled) {  // the cosine in the light's local frame, its -Z the axis
            const float* m = spot_inverse;
            const Vec3f v = light_to_point;
            const Vec3f lv{m[0] * v.x + m[1] * v.y + m[2] * v.z, m[3] * v.x + m[4] * v.y + m[5] * v.z,
                           m[6] * v.x + m[7] * v.y + m[8] * v.z};
            const float len = length(lv);
            c = len > 0.0f ? -lv.z / len : -1.0f;
        }
        if (c <= spot_cos) return 0.0f;
        const float t = c - spot_cos;
        const float scale = cycles4 ? 1.0f : c;
        if (spot_smooth > 0.0f && t < spot_smooth) {
            const float x = t / spot_smooth;
            return scale * x * x * (3.0f - 2.0f * x);
        }
        return scale;
    }
    /// Area-light spread factor for the cosine between the light normal and the emitted direction.
    float spread_factor(float cos_psi) const {
        if (spread_tan_a == 0.0f) return 1.0f;
        const float s = std::sqrt(std::max(0.0f, 1.0f - cos_psi * cos_psi));
        const float tan_psi = s / std::max(cos_psi, 1e-8f);
        return std::max(0.0f, (1.0f - spread_tan_a * tan_psi) * spread_norm);
    }
};

/// A light sample seen from a shading point.
struct LightSample {
    Vec3f wi;                 ///< unit direction towards the light
    float dist = 0.0f;        ///< distance to the sampled point (infinity for distant lights)
    Vec3f Li;                 ///< incident radiance (delta lights: irradiance at normal incidence)
    float pdf = 0.0f;         ///< solid-angle pdf (1 for delta lights)
    bool delta = false;
};

/// Orthonormal basis (t, b) around a unit vector n (Duff et al. 2017).
inline void make_basis(Vec3f n, Vec3f& t, Vec3f& b) {
    const float sign = std::copysign(1.0f, n.z);
    const float a = -1.0f / (sign + n.z);
    const float bb = n.x * n.y * a;
    t = {1.0f + sign * n.x * n.x * a, sign * bb, -sign * n.x};
    b = {bb, sign + n.y * n.y * a, -n.y};
}

/// Concentric map of the unit square onto the unit disk (Shirley–Chiu).
inline void concentric_disk(Sample2 u, float& dx, float& dy) {
    const float ox = 2.0f * u.x - 1.0f, oy = 2.0f * u.y - 1.0f;
    if (ox == 0.0f && oy == 0.0f) { dx = dy = 0.0f; return; }
    float r, th;
    if (std::fabs(ox) > std::fabs(oy)) { r = ox; th = float(M_PI / 4) * (oy / ox); }
    else { r = oy; th = float(M_PI / 2) - float(M_PI / 4) * (ox / oy); }
    dx = r * std::cos(th);
    dy = r * std::sin(th);
}

/// 1 - cos θ for sin²θ = s2 (θ < π/2), without the cancellation of 1 - √(1 - s2).
inline float sin_sqr_to_one_minus_cos(float s2) { return s2 / (1.0f + std::sqrt(std::max(0.0f, 1.0f - s2))); }

/// Uniform direction in the cone around unit `w` whose half angle θ has 1 - cos θ = `omc`
/// (solid-angle pdf 1 / (2π·omc)).
inline Vec3f sample_cone(Vec3f w, float omc, Sample2 u) {
    Vec3f t, b;
    make_basis(w, t, b);
    const float x = u.x * omc;  // 1 - cos of the sampled angle
    const float sin_t = std::sqrt(std::max(0.0f, x * (2.0f - x)));
    const float phi = 2.0f * float(M_PI) * u.y;
    return normalize(w * (1.0f - x) + (t * std::cos(phi) + b * std::sin(phi)) * sin_t);
}

/// Solid-angle pdf with which `sample_light` picks a direction towards a 4.x sphere light seen from
/// a point at squared distance d2 from its centre: uniform over the visible cone outside, uniform over
/// all directions inside (Cycles samples the cosine hemisphere there; both are unbiased).
inline float sphere_light_pdf(float d2, float r2) {
    return d2 > r2 ? float(0.5 / M_PI) / sin_sqr_to_one_minus_cos(r2 / d2) : float(0.25 / M_PI);
}

/// Sample a 4.x sphere point/spot light (Cycles 4.x `point_light_sample`, `spot_light_sample`): the
/// spot factor applies from outside the sphere only.
inline bool sample_sphere_light(const Light& l, Vec3f p, Sample2 u, LightSample& s) {
    const Vec3f to_c = l.position - p;
    const float d2 = dot(to_c, to_c), r2 = l.radius * l.radius;
    const float d = std::sqrt(d2);
    if (!(d > 0.0f)) return false;
    const Vec3f w = to_c / d;
    float f = 1.0f;
    if (d2 > r2) {
        s.wi = sample_cone(w, sin_sqr_to_one_minus_cos(r2 / d2), u);
        f = l.spot_factor(-s.wi);
    } else {
        const float z = 1.0f - 2.0f * u.x;
        const float rr = std::sqrt(std::max(0.0f, 1.0f - z * z));
        const float phi = 2.0f * float(M_PI) * u.y;
        s.wi = {rr * std::cos(phi), rr * std::sin(phi), z};
    }
    if (!(f > 0.0f)) return false;
    const float cos_t = dot(s.wi, w);
    const Vec3f c = cross(s.wi, w);
    const float h = std::sqrt(std::max(0.0f, r2 - d2 * dot(c, c)));  // law of cosines
    s.dist = d2 > r2 ? d * cos_t - h : d * cos_t + h;
    if (!(s.dist > 0.0f)) return false;
    s.Li = l.radiance * f;
    s.pdf = sphere_light_pdf(d2, r2);
    s.delta = false;
    return true;
}

/// Part of a rectangle light that can reach p through its spread (Cycles 3.4
/// `area_light_spread_clamp_area_light`): the light's rectangle intersected with the square of half
/// size h·tan(spread/2) around p's projection (h = p's height over the light plane). Bounds are in
/// fractions of axis_u / axis_v, within [-0.5, 0.5]. False if p is behind the light or the part is empty.
inline bool spread_clamp_rect(const Light& l, Vec3f p, float& a0, float& a1, float& b0, float& b1) {
    a0 = b0 = -0.5f;
    a1 = b1 = 0.5f;
    if (l.spread_tan_a == 0.0f) return true;
    const Vec3f d = p - l.position;
    const float h = dot(d, l.direction);
    if (!(h > 0.0f)) return false;
    const float lu = length(l.axis_u), lv = length(l.axis_v);
    const float r = h / l.spread_tan_a;  // h·tan(spread/2): tan(a) = cot(spread/2)
    const float pu = dot(d, l.axis_u) / (lu * lu), pv = dot(d, l.axis_v) / (lv * lv);
    a0 = std::max(a0, pu - r / lu); a1 = std::min(a1, pu + r / lu);
    b0 = std::max(b0, pv - r / lv); b1 = std::min(b1, pv + r / lv);
    return a1 > a0 && b1 > b0;
}

/// A rectangle as seen from a point, for solid-angle sampling (Ureña, Fajardo, King, "An
/// Area-Preserving Parametrization for Spherical Rectangles", EGSR 2013), in single precision as Cycles'
/// rect_light_sample computes it.
struct SphericalRect {
    Vec3f o, x, y, z;               ///< the point and the local frame (z points away from the rectangle)
    float x0, x1, y0, y1, z0;       ///< rectangle bounds in that frame (z0 < 0)
    float b0, b1, k, solid_angle;   ///< constants of the parametrization

    /// Set up for point o and the rectangle corner + [0, lu]·ex + [0, lv]·ey (ex, ey unit, orthogonal).
    bool init(Vec3f p, Vec3f corner, Vec3f ex, float lu, Vec3f ey, float lv) {
        o = p; x = ex; y = ey; z = cross(ex, ey);
        const Vec3f d = corner - p;
        z0 = dot(d, z);
        if (z0 > 0.0f) { z = -z; z0 = -z0; }
        x0 = dot(d, x); y0 = dot(d, y);
        x1 = x0 + lu; y1 = y0 + lv;
        if (!(z0 < 0.0f)) return false;
        const float diff[4] = {x0 - x1, y1 - y0, x1 - x0, y0 - y1};
        const float base[4] = {y0, x1, y1, x0};
        float nz[4];
        for (int i = 0; i < 4; ++i) {
            nz[i] = base[i] * diff[i];
            nz[i] /= std::sqrt(z0 * z0 * diff[i] * diff[i] + nz[i] * nz[i]);
        }
        auto sacos = [](float v) { return std::acos(std::clamp(v, -1.0f, 1.0f)); };
        const float g0 = sacos(-nz[0] * nz[1]), g1 = sacos(-nz[1] * nz[2]);
        const float g2 = sacos(-nz[2] * nz[3]), g3 = sacos(-nz[3] * nz[0]);
        b0 = nz[0]; b1 = nz[2];
        k = 2.0f * float(M_PI) - g2 - g3;
        solid_angle = g0 + g1 - k;
        return solid_angle > 0.0f && std::isfinite(solid_angle);
    }
    /// Point on the rectangle for uniform (u, v): uniformly distributed in solid angle.
    Vec3f sample(Sample2 u) const {
        const float au = u.x * solid_angle + k;
        const float fu = (std::cos(au) * b0 - b1) / std::sin(au);
        float cu = std::copysign(1.0f / std::sqrt(fu * fu + b0 * b0), fu);
        cu = std::clamp(cu, -1.0f, 1.0f);
        float xu = -(cu * z0) / std::max(std::sqrt(1.0f - cu * cu), 1e-7f);
        xu = std::clamp(xu, x0, x1);
        const float dd = std::sqrt(xu * xu + z0 * z0);
        const float h0 = y0 / std::sqrt(dd * dd + y0 * y0), h1 = y1 / std::sqrt(dd * dd + y1 * y1);
        const float hv = h0 + u.y * (h1 - h0), hv2 = hv * hv;
        const float yv = hv2 < 1.0f - 1e-6f ? std::clamp(hv * dd / std::sqrt(1.0f - hv2), y0, y1) : y1;
        return o + x * xu + y * yv + z * z0;
    }
};

/// Below this solid angle (sr) rectangles are sampled by area: the solid angle is a difference of angles near
/// pi, which single precision resolves to about 1e-6 sr (0.1% here), and for a light this small the area
/// sampling's pdf varies little over it.
inline constexpr float kMinSphericalRect = 1e-3f;

/// Set up sampling of a rectangle light (after the spread clamp) from p: fills the clamp bounds,
/// and `sr` when solid-angle sampling applies (returns 1), or 0 for area sampling, -1 for nothing.
inline int rect_light_setup(const Light& l, Vec3f p, float& a0, float& a1, float& b0, float& b1, SphericalRect& sr) {
    if (!spread_clamp_rect(l, p, a0, a1, b0, b1)) return -1;
    const float lu = length(l.axis_u), lv = length(l.axis_v);
    const Vec3f ex = l.axis_u / lu, ey = l.axis_v / lv;
    const Vec3f corner = l.position + l.axis_u * a0 + l.axis_v * b0;
    if (sr.init(p, corner, ex, lu * (a1 - a0), ey, lv * (b1 - b0)) && sr.solid_angle > kMinSphericalRect) return 1;
    return 0;
}

/// Sample an analytic light from shading point p. Returns false when it gives nothing.
inline bool sample_light(const Light& l, Vec3f p, Sample2 u, LightSample& s) {
    constexpr float pi = float(M_PI);
    switch (l.type) {
        case LightType::Point:
        case LightType::Spot: {
            if (l.is_sphere()) return sample_sphere_light(l, p, u, s);
            Vec3f q = l.position;
            Vec3f to_p = p - l.position;
            const float d0 = length(to_p);
            if (!(d0 > 0.0f)) return false;
            const Vec3f n = to_p / d0;
            if (l.radius > 0.0f) {
                Vec3f t, b;
                make_basis(n, t, b);
                float dx, dy;
                concentric_disk(u, dx, dy);
                q = q + (t * dx + b * dy) * l.radius;
            }
            Vec3f d = q - p;
            const float dist = length(d);
            if (!(dist > 0.0f)) return false;
            s.wi = d / dist;
            s.dist = dist;
            const float f = l.spot_factor(-s.wi);
            if (!(f > 0.0f)) return false;
            if (l.radius > 0.0f) {
                const float cos_l = dot(n, -s.wi);
                if (!(cos_l > 0.0f)) return false;
                s.Li = l.radiance * f;
                s.pdf = dist * dist / (l.area * cos_l);
                s.delta = false;
            } else {
                s.Li = l.radiance * (f / (dist * dist));
                s.pdf = 1.0f;
                s.delta = true;
            }
            return true;
        }
        case LightType::Sun: {
            const Vec3f towards = -l.direction;
            s.dist = std::numeric_limits<float>::infinity();
            if (l.cycles4 && l.sun_half > 0.0f) {  // 4.x: a uniform cone of constant radiance
                s.wi = sample_cone(towards, l.sun_omc, u);
                s.Li = l.radiance;
                s.pdf = float(0.5 / M_PI) / l.sun_omc;
                s.delta = false;
            } else if (l.sun_tan > 0.0f) {
                Vec3f t, b;
                make_basis(towards, t, b);
                float dx, dy;
                concentric_disk(u, dx, dy);
                s.wi = normalize(towards + (t * dx + b * dy) * l.sun_tan);
                const float c = dot(s.wi, towards);
                const float inv = 1.0f / (pi * l.sun_tan * l.sun_tan * c * c * c);
                s.Li = l.strength * inv;
                s.pdf = inv;
                s.delta = false;
            } else {
                s.wi = towards;
                s.Li = l.strength;
                s.pdf = 1.0f;
                s.delta = true;
            }
            return true;
        }
        case LightType::AreaRect:
        case LightType::AreaEllipse: {
            float a, b, area = l.area;
            Vec3f q;
            float solid_angle = 0.0f;
            if (l.type == LightType::AreaRect) {
                float a0, a1, b0, b1;
                SphericalRect sr;
                const int mode = rect_light_setup(l, p, a0, a1, b0, b1, sr);
                if (mode < 0) return false;
                if (mode == 1) {
                    q = sr.sample(u);
                    solid_angle = sr.solid_angle;
                } else {
                    a = a0 + u.x * (a1 - a0);
                    b = b0 + u.y * (b1 - b0);
                    area = l.area * (a1 - a0) * (b1 - b0);
                    q = l.position + l.axis_u * a + l.axis_v * b;
                }
            } else {
                concentric_disk(u, a, b); a *= 0.5f; b *= 0.5f;
                q = l.position + l.axis_u * a + l.axis_v * b;
            }
            const Vec3f d = q - p;
            const float dist = length(d);
            if (!(dist > 0.0f) || !(area > 0.0f)) return false;
            s.wi = d / dist;
            s.dist = dist;
            const float cos_l = dot(l.direction, -s.wi);
            if (!(cos_l > 0.0f)) return false;
            s.Li = l.radiance * l.spread_factor(cos_l);
            s.pdf = solid_angle > 0.0f ? 1.0f / solid_angle : dist * dist / (area * cos_l);
            s.delta = false;
            return true;
        }
        case LightType::World: {
            if (l.env) {
                s.wi = l.env->sample(u, s.pdf);
                s.dist = std::numeric_limits<float>::infinity();
                s.Li = l.env->radiance(s.wi) * l.radiance;
                s.delta = false;
                return s.pdf > 0.0f;
            }
            const float z = 1.0f - 2.0f * u.x;
            const float r = std::sqrt(std::max(0.0f, 1.0f - z * z));
            const float phi = 2.0f * pi * u.y;
            s.wi = {r * std::cos(phi), r * std::sin(phi), z};
            s.dist = std::numeric_limits<float>::infinity();
            s.Li = l.radiance;
            s.pdf = 1.0f / (4.0f * pi);
            s.delta = false;
            return true;
        }
    }
    return false;
}

/// What a ray sees of a light it hits: emitted radiance, distance, and the solid-angle pdf with
/// which `sample_light` would have produced that direction from the ray origin.
struct LightHit {
    float t = 0.0f;    ///< ray distance (infinity for distant lights)
    Vec3f Le;          ///< emitted radiance towards the ray origin
    float pdf = 0.0f;  ///< solid-angle pdf of sample_light for this direction
};

/// Intersect a ray (unit direction) with a finite light (point/spot disk facing the origin, area
/// front side) within (tmin, tmax). Distant lights and delta lights are never hit.
inline bool intersect_light(const Light& l, const Ray& ray, float tmin, float tmax, LightHit& h) {
    if (l.is_sphere()) {
        const Vec3f oc = ray.org - l.position;
        const float b = dot(oc, ray.dir), r2 = l.radius * l.radius, d2 = dot(oc, oc);
        const Vec3f perp = oc - ray.dir * b;
        const float disc = r2 - dot(perp, perp);
        if (!(disc >= 0.0f)) return false;
        const float sq = std::sqrt(disc);
        float t = -b - sq;
        if (!(t > tmin)) t = -b + sq;
        if (!(t > tmin && t < tmax)) return false;
        const float f = d2 > r2 ? l.spot_factor(-ray.dir) : 1.0f;
        if (!(f > 0.0f)) return false;
        h.t = t;
        h.Le = l.radiance * f;
        h.pdf = sphere_light_pdf(d2, r2);
        return true;
    }
    if (l.type == LightType::Point || l.type == LightType::Spot) {
        if (!(l.radius > 0.0f)) return false;
        const Vec3f to_o = ray.org - l.position;
        const float d0 = length(to_o);
        if (!(d0 > 0.0f)) return false;
        const Vec3f n = to_o / d0;
        const float denom = dot(ray.dir, n);
        if (!(denom < 0.0f)) return false;
        const float t = dot(l.position - ray.org, n) / denom;
        if (!(t > tmin && t < tmax)) return false;
        const Vec3f q = ray.org + ray.dir * t;
        const Vec3f r = q - l.position;
        if (dot(r, r) > l.radius * l.radius) return false;
        const float f = l.spot_factor(-ray.dir);
        if (!(f > 0.0f)) return false;
        h.t = t;
        h.Le = l.radiance * f;
        h.pdf = t * t / (l.area * -denom);
        return true;
    }
    if (l.type == LightType::AreaRect || l.type == LightType::AreaEllipse) {
        if (!(l.area > 0.0f)) return false;
        const float denom = dot(ray.dir, l.direction);
        if (!(denom < 0.0f)) return false;  // back side: invisible
        const float t = dot(l.position - ray.org, l.direction) / denom;
        if (!(t > tmin && t < tmax)) return false;
        const Vec3f r = ray.org + ray.dir * t - l.position;
        const float a = dot(r, l.axis_u) / dot(l.axis_u, l.axis_u);
        const float b = dot(r, l.axis_v) / dot(l.axis_v, l.axis_v);
        float area = l.area;
        float solid_angle = 0.0f;
        if (l.type == LightType::AreaRect) {
            float a0, a1, b0, b1;
            SphericalRect sr;
            const int mode = rect_light_setup(l, ray.org, a0, a1, b0, b1, sr);
            if (mode < 0) return false;
            if (a < a0 || a > a1 || b < b0 || b > b1) return false;  // outside the spread: no light
            if (mode == 1) solid_angle = sr.solid_angle;
            area = l.area * (a1 - a0) * (b1 - b0);
        } else if (a * a + b * b > 0.25f) {
            return false;
        }
        h.t = t;
        h.Le = l.radiance * l.spread_factor(-denom);
        h.pdf = solid_angle > 0.0f ? 1.0f / solid_angle : t * t / (area * -denom);
        return true;
    }
    return false;
}

/// Radiance a ray escaping along unit `dir` receives from a distant light (world or sun with an
/// angle), with the pdf `sample_light` would give. False if it sees nothing of it.
inline bool eval_distant_light(const Light& l, Vec3f dir, LightHit& h) {
    if (l.type == LightType::World) {
        h.t = std::numeric_limits<float>::infinity();
        h.Le = l.env ? l.env->radiance(dir) * l.radiance : l.radiance;
        h.pdf = l.env ? l.env->pdf(dir) : float(1.0 / (4.0 * M_PI));
        return true;
    }
    if (l.type == LightType::Sun && l.cycles4 && l.sun_half > 0.0f) {
        const float c = dot(dir, -l.direction);
        if (!(std::atan2(length(cross(dir, -l.direction)), c) <= l.sun_half)) return false;
        h.t = std::numeric_limits<float>::infinity();
        h.Le = l.radiance;
        h.pdf = float(0.5 / M_PI) / l.sun_omc;
        return true;
    }
    if (l.type == LightType::Sun && l.sun_tan > 0.0f) {
        const float c = dot(dir, -l.direction);
        if (!(c > 0.0f)) return false;
        const float s2 = std::max(0.0f, 1.0f - c * c);
        if (s2 > l.sun_tan * l.sun_tan * c * c) return false;
        const float inv = 1.0f / (float(M_PI) * l.sun_tan * l.sun_tan * c * c * c);
        h.t = std::numeric_limits<float>::infinity();
        h.Le = l.strength * inv;
        h.pdf = inv;
        return true;
    }
    return false;
}

}  // namespace stbvh::render
