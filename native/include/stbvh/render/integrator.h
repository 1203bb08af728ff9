#pragma once
/// \file The path tracer: materials as lobe mixtures (shader.h), next-event estimation with
/// multiple importance sampling (power heuristic) for every light with an area (and the world, and
/// emissive triangles) against the non-delta lobes, Russian roulette, and Cycles' bounce counting
/// (`max_bounces` N = N indirect bounces, i.e. at most N + 1 interactions per path; the same per
/// class: diffuse, glossy, transmission, and transparent pass-throughs, which do not count as
/// bounces). Secondary rays keep their path's time.

#include <cstdint>
#include <vector>

#include "stbvh/bvh/accel.h"
#include "stbvh/motion/transform_motion.h"
#include "stbvh/render/camera.h"
#include "stbvh/render/light_set.h"
#include "stbvh/render/material.h"
#include "stbvh/render/shadow_terminator.h"
#include "stbvh/render/sampler.h"
#include "stbvh/render/shader.h"

namespace stbvh::render {

/// Settings of the integrator.
struct IntegratorSettings {
    int max_bounces = 4;          ///< indirect bounces of any class (Cycles' max_bounces)
    int diffuse_bounces = 1 << 20;      ///< Cycles' diffuse_bounces (default: only max_bounces limits)
    int glossy_bounces = 1 << 20;       ///< Cycles' glossy_bounces
    int transmission_bounces = 1 << 20; ///< Cycles' transmission_bounces
    int transparent_bounces = 8;        ///< Cycles' transparent_max_bounces (pass-throughs, counted apart)
    float clamp_direct = 0.0f;    ///< Cycles `sample_clamp_direct` (0 = off)
    float clamp_indirect = 0.0f;  ///< Cycles `sample_clamp_indirect` (0 = off; Cycles' own default is 10)
    /// Cycles' Light Paths regularisation (light_paths.h). Filter Glossy (`blur_glossy`; 0 = off, Cycles'
    /// default is 1): microfacet lobes after low-pdf bounces are blurred.
    float filter_glossy = 0.0f;
    bool caustics_reflective = true;  ///< Cycles' `caustics_reflective`: false drops glossy reflection after a diffuse bounce
    bool caustics_refractive = true;  ///< Cycles' `caustics_refractive`: false drops refraction after a diffuse bounce
    /// Cycles' `light_sampling_threshold` (0 = off; Cycles' default 0.01, which 4.x ignores with its light tree):
    /// light samples weaker than it are terminated by roulette.
    float light_threshold = 0.0f;
    bool film_transparent = false;///< camera rays that miss give RGBA 0 instead of the world
    /// Cycles' shadow terminator geometry offset (shadow_terminator.h; 0 = off, Cycles' object default is 0.1):
    /// shadow rays of triangles with corner normals start from the smooth surface near the terminator.
    float terminator_offset = 0.0f;
    /// Russian roulette at surfaces reached after this many bounces (after a transparent pass-through: this many
    /// transparent ones), survival sqrt(max throughput): Cycles' path_state_continuation_probability with its
    /// defaults, Min Light Bounces 0 and Min Transparent Bounces 0, which its kernel stores plus one (`bounce <=
    /// min_bounce` keeps the path), so its roulette starts at the third surface.
    int rr_min_bounce = 2;
    bool denoising_features = false;  ///< fill PathSample's Cycles Denoising Data (feature_albedo, feature_normal)
    /// Cycles 3.x tilts the shading normal of every closure where the view's mirror direction would go
    /// below the surface (`ensure_valid_reflection`); Cycles 4.x only the specular ones
    /// (`maybe_ensure_valid_specular_reflection`): false shades a point whose lobes are all diffuse
    /// with the untilted (bumped / smooth) normal.
    bool tilt_diffuse_normals = true;
    /// Diffuse lobes under a Normal Map / Bump take Cycles 4.5's microfacet-based bump shadowing term
    /// (Conty Estevez et al. 2019) instead of 3.x's (Chiang et al. 2019).
    bool microfacet_bump_shadowing = false;
};

/// What one camera sample returns.
struct PathSample {
    Vec3f L;                 ///< radiance
    float alpha = 0.0f;      ///< 1 if the camera ray hit geometry (or film is not transparent)
    bool hit = false;        ///< the camera ray hit geometry
    Vec3f first_position;    ///< first hit position (when hit)
    Vec3f first_normal;      ///< first hit shading normal, facing the camera ray (when hit)
    Vec3f first_albedo;      ///< first hit diffuse albedo (when hit)
    /// Cycles' Denoising Albedo (with IntegratorSettings::denoising_features): the diffuse-like albedo of
    /// the first surface that is not mostly specular, times the specular albedos on the way to it,
    /// plus the emission and world seen on that way (Cycles' film_write_emission_or_background_pass).
    Vec3f feature_albedo;
    /// Cycles' Denoising Normal before the camera transform: the world-space shading normal of that
    /// surface (facing the ray); 0 when the path escaped or ended first, or the surface has no BSDF.
    Vec3f feature_normal;
    uint32_t rays = 0;       ///< rays traced (closest hit + shadow)
};

/// Per-corner shading normals of a triangle geometry (Blender's split normals: smooth and flat
/// faces alike), static or one set per time step of the geometry, interpolated like the positions.
struct CornerNormals {
    uint32_t steps = 0;          ///< 0 = none (flat shading), 1 = static, else the geometry's steps
    std::vector<Vec3f> normals;  ///< [steps][prims][3]
};

/// Per-corner data of a triangle geometry that texture programs read (static): the default UV map
/// and any number of float channels (named UV maps, colour attributes, tangents, generated and
/// object coordinates), interpolated over the triangle.
struct CornerAttributes {
    std::vector<float> uv;          ///< [prims][3] (u, v); empty = no UVs (textures read at (0, 0))
    int channels = 0;               ///< floats per corner in `attributes`
    std::vector<float> attributes;  ///< [prims][3][channels]
};

/// A camera ray's differentials: the rays through the neighbouring pixel in x and in y minus it
/// (pbrt's RayDifferential), for texture footprints.
struct RayDifferential {
    Vec3f dOdx, dOdy, dDdx, dDdy;
};

/// Surface data at a hit, with the geometry interpolated to the ray time.
struct SurfaceHit {
    Vec3f P;          ///< position (on the primitive's plane for triangles)
    Vec3f Ng;         ///< unit geometric normal (as the primitive is oriented)
    Vec3f N;          ///< unit geometric normal facing the incoming ray
    Vec3f Ns;         ///< unit shading normal on the side of N (= N without corner normals)
    float area = 0;   ///< triangle area at the ray time (triangles)
    float offset = 0; ///< distance to move spawned rays off the surface (grows with the primitive's coordinates)
    bool triangle = true;
    uint32_t material = 0;
    float b1 = 0, b2 = 0;  ///< barycentrics of P (triangles): P = (1 - b1 - b2)·p0 + b1·p1 + b2·p2
    Vec3f grad_b1, grad_b2;  ///< world-space gradients of b1 and b2 in the triangle's plane
    AffineTransform to_world;  ///< instance hits: the instance's transform at the ray time (else identity)
    bool smooth = false;       ///< a triangle with corner normals: `corners` holds it (the shadow terminator offset)
    SmoothTriangle corners;    ///< its corners and corner normals at the ray time, in its own (prototype's) space
    bool instanced = false;    ///< an instance hit: `to_world` maps the corners' space to world
};

/// Compute position and normals of a hit, interpolating the hit primitive's vertices (and corner
/// normals, if given for its geometry) to the ray time.
SurfaceHit surface_at(const Scene& scene, const Ray& ray, const Hit& hit, const CornerNormals* normals = nullptr);

/// The path tracer over an acceleration structure.
class Integrator {
   public:
    /// The references must outlive the integrator.
    /// `normals` (optional, per geometry id; may be shorter than the geometry list) give shading normals.
    /// `textures` and `uvs` (corner attributes per geometry id) feed the materials' texture programs.
    Integrator(const Accel& accel, const MaterialTable& materials, const LightSet& lights,
               const IntegratorSettings& settings, const std::vector<CornerNormals>* normals = nullptr,
               const TextureSet* textures = nullptr, const std::vector<CornerAttributes>* uvs = nullptr)
        : accel_(accel), materials_(materials), lights_(lights), settings_(settings), normals_(normals),
          textures_(textures), uvs_(uvs) {
        for (const Material& m : materials.materials)
            for (const ClosureDesc& c : m.closures) {
                bool alpha_tex = false;
                for (const TextureInput& in : c.inputs) alpha_tex |= in.param == ClosureParam::Alpha;
                any_transparent_ |= c.kind == ClosureKind::Transparent ||
                                    ((c.kind == ClosureKind::Principled || c.kind == ClosureKind::PrincipledV2) &&
                                     (c.alpha < 1.0f || alpha_tex));
            }
    }

    /// Trace one path from a camera ray (unit direction, clip range in tnear/tfar). With `diff`,
    /// texture lookups at the first hit filter over the pixel's footprint (pbrt's ray differentials),
    /// later hits over an isotropic footprint growing with the path length (see trace()).
    PathSample trace(const Ray& camera_ray, const PixelSampler& sampler, uint32_t sample_index,
                     const RayDifferential* diff = nullptr) const;

   private:
    /// Transmittance of a shadow segment: 0 or 1 with opaque materials only, else the product of
    /// the transparency of the surfaces it crosses (Cycles' transparent shadows).
    Vec3f shadow_transmittance(Ray shadow, float offset) const;
    /// The shadow terminator offset of a shadow ray toward L from `sh` (zero unless enabled and `sh.smooth`);
    /// `below`: the light is below the shading normal.
    Vec3f terminator_lift(const SurfaceHit& sh, Vec3f L, bool below) const;
    /// The texture-program context of a triangle hit with a pixel footprint (dPdx, dPdy).
    ShadingContext context_at(const Hit& hit, const SurfaceHit& sh, Vec3f dPdx, Vec3f dPdy) const;
    /// The lobes of the surface at a hit; `ctx` (may be null) feeds the material's texture programs.
    /// `drop_reflection` / `drop_refraction`: the caustics switches at this surface (shade()).
    ShadedPoint shade_hit(const SurfaceHit& sh, const ShadingContext* ctx, float cos_no, bool backfacing,
                          bool drop_reflection = false, bool drop_refraction = false) const;

    const Accel& accel_;
    const MaterialTable& materials_;
    const LightSet& lights_;
    IntegratorSettings settings_;
    const std::vector<CornerNormals>* normals_;
    const TextureSet* textures_;
    const std::vector<CornerAttributes>* uvs_;
    bool any_transparent_ = false;  ///< some material has a transparent closure (shadows must look at materials)
};

}  // namespace stbvh::render
