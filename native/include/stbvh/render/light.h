#pragma once
/// \file Analytic lights in Blender's units (Cycles 3.4 `kernel/light/light.h`, `scene/light.cpp`):
/// point and spot (power P in W, a disk of `radius` that faces the shading point, radiance
/// P / (4π·πr²)), sun (irradiance S in W/m², a disk of tan(angle/2) at unit distance), area
/// (power P, square/rectangle/disk/ellipse, one-sided along the light's -Z, radiance P / (4A)),
/// and the uniform world background (radiance colour × strength).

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

    // Derived by finalize().
    Vec3f radiance;           ///< emitted radiance of the surface (before spot/spread factors)
    float area = 0.0f;        ///< area of the emitting disk/rectangle/ellipse
    float spot_cos = -1.0f;   ///< cos(spot_size / 2)
    float spot_smooth = 0.0f; ///< (1 - spot_cos) * spot_blend
    float sun_tan = 0.0f;     ///< tan(angle / 2)
    float spread_tan_a = 0.0f, spread_norm = 1.0f;

    /// Compute the derived fields.
    void finalize() {
        constexpr float pi = float(M_PI);
        switch (type) {
            case LightType::Point:
            case LightType::Spot:
                area = pi * radius * radius;
                radiance = radius > 0.0f ? strength * (1.0f / (4.0f * pi * area)) : strength * (1.0f / (4.0f * pi));
                spot_cos = type == LightType::Spot ? std::cos(0.5f * spot_size) : -1.0f;
                spot_smooth = (1.0f - spot_cos) * spot_blend;
                break;
            case LightType::Sun:
                sun_tan = std::tan(0.5f * angle);
                radiance = sun_tan > 0.0f ? strength * (1.0f / (pi * sun_tan * sun_tan)) : strength;
                break;
            case LightType::AreaRect:
            case LightType::AreaEllipse: {
                area = length(axis_u) * length(axis_v) * (type == LightType::AreaEllipse ? pi * 0.25f : 1.0f);
                radiance = area > 0.0f ? strength * (1.0f / (4.0f * area)) : Vec3f(0.0f);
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
    /// True for lights sampled as a delta (point/spot of radius 0, sun of angle 0).
    bool is_delta() const {
        return ((type == LightType::Point || type == LightType::Spot) && !(radius > 0.0f)) ||
               (type == LightType::Sun && !(sun_tan > 0.0f));
    }
    /// Spot attenuation for the direction from the light to the shading point (3.4 keeps the cosine).
    float spot_factor(Vec3f light_to_point) const {
        if (type != LightType::Spot) return 1.0f;
        const float c = dot(direction, light_to_point);
        if (c <= spot_cos) return 0.0f;
        const float t = c - spot_cos;
        if (spot_smooth > 0.0f && t < spot_smooth) {
            const float x = t / spot_smooth;
            return c * x * x * (3.0f - 2.0f * x);
        }
        return c;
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

/// Sample an analytic light from shading point p. Returns false when it gives nothing.
inline bool sample_light(const Light& l, Vec3f p, Sample2 u, LightSample& s) {
    constexpr float pi = float(M_PI);
    switch (l.type) {
        case LightType::Point:
        case LightType::Spot: {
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
            if (l.sun_tan > 0.0f) {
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
            float a, b;
            if (l.type == LightType::AreaRect) { a = u.x - 0.5f; b = u.y - 0.5f; }
            else { concentric_disk(u, a, b); a *= 0.5f; b *= 0.5f; }
            const Vec3f q = l.position + l.axis_u * a + l.axis_v * b;
            const Vec3f d = q - p;
            const float dist = length(d);
            if (!(dist > 0.0f) || !(l.area > 0.0f)) return false;
            s.wi = d / dist;
            s.dist = dist;
            const float cos_l = dot(l.direction, -s.wi);
            if (!(cos_l > 0.0f)) return false;
            s.Li = l.radiance * l.spread_factor(cos_l);
            s.pdf = dist * dist / (l.area * cos_l);
            s.delta = false;
            return true;
        }
        case LightType::World: {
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
    float t = 0.0f;
    Vec3f Le;
    float pdf = 0.0f;
};

/// Intersect a ray (unit direction) with a finite light (point/spot disk facing the origin, area
/// front side) within (tmin, tmax). Distant lights and delta lights are never hit.
inline bool intersect_light(const Light& l, const Ray& ray, float tmin, float tmax, LightHit& h) {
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
        if (l.type == LightType::AreaRect) {
            if (std::fabs(a) > 0.5f || std::fabs(b) > 0.5f) return false;
        } else if (a * a + b * b > 0.25f) {
            return false;
        }
        h.t = t;
        h.Le = l.radiance * l.spread_factor(-denom);
        h.pdf = t * t / (l.area * -denom);
        return true;
    }
    return false;
}

/// Radiance a ray escaping along unit `dir` receives from a distant light (world or sun with an
/// angle), with the pdf `sample_light` would give. False if it sees nothing of it.
inline bool eval_distant_light(const Light& l, Vec3f dir, LightHit& h) {
    if (l.type == LightType::World) {
        h.t = std::numeric_limits<float>::infinity();
        h.Le = l.radiance;
        h.pdf = float(1.0 / (4.0 * M_PI));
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
