// The path tracer: NEE + MIS over lights, emissive triangles and the world; Cycles bounce counting.
#include "stbvh/render/integrator.h"

#include "stbvh/geometry/prim_intersector.h"

#include <algorithm>
#include <cmath>

#include "stbvh/render/denoising_features.h"
#include "stbvh/render/light.h"
#include "stbvh/render/light_paths.h"
#include "stbvh/render/shader.h"
#include "stbvh/render/valid_reflection.h"

namespace stbvh::render {

namespace {

/// Power heuristic weight of strategy a against b (pdfs in the same measure).
inline float mis_power(float a, float b) {
    const float a2 = a * a, b2 = b * b;
    return a2 + b2 > 0.0f ? a2 / (a2 + b2) : 0.0f;
}

/// Offset for spawning rays off a surface: intersection distances carry errors of a few ulps of the
/// primitive's vertex coordinates (a 1000 m ground plane: ~1e-4), so scale with those and with |P|.
inline float ray_epsilon(float magnitude) { return 1e-5f + 4e-6f * magnitude; }

/// Unit vector of the inverse-transpose image of a unit normal (or `fallback` if it degenerates).
Vec3f transform_normal(const AffineTransform& world_to_instance, Vec3f n, Vec3f fallback) {
    const Vec3f w = world_to_instance.transposed_vector(n);
    const float l = length(w);
    return l > 0.0f && std::isfinite(l) ? w / l : fallback;
}

}  // namespace

Vec3f Integrator::terminator_lift(const SurfaceHit& sh, Vec3f L, bool below) const {
    const float cutoff = settings_.terminator_offset;
    if (!(cutoff > 0.0f) || !sh.smooth) return Vec3f(0.0f);
    const Vec3f Ng = below ? -sh.N : sh.N;  // the geometric normal of the light's side, as the shading normal says
    const float NL = std::fabs(dot(sh.Ns, L)), NgL = dot(Ng, L);
    const float amount = terminator_amount(NL, NgL, cutoff);
    if (!(amount > 0.0f)) return Vec3f(0.0f);
    const SmoothTriangle& t = sh.corners;
    const float w[3] = {1.0f - sh.b1 - sh.b2, sh.b1, sh.b2};
    Vec3f n = t.n[0] * w[0] + t.n[1] * w[1] + t.n[2] * w[2];     // not normalized, as Cycles
    if (sh.instanced) n = sh.to_world.vector(n);  // to world as a direction (scale kept), as Cycles
    const float h = terminator_height(t, w, dot(n, Ng) > 0.0f);
    const Vec3f lift = n * (h * amount);
    return is_finite(lift) ? lift : Vec3f(0.0f);
}

/// A hit on an instance: the surface of the prototype in instance space (its materials and corner normals),
/// moved to world space with the instance's transform at the ray time (normals by the inverse transpose).
SurfaceHit instance_surface_at(const Scene& scene, const Ray& ray, const Hit& hit) {
    const MotionGeometry& ig = scene.geometries[hit.inst_id];
    const Instance& inst = scene.instances[ig.instance_id];
    const InstanceTransforms tr = instance_transforms_at(inst, ig, ray.time);  // once for the ray and the surface
    const InstanceRay ir = instance_ray(tr.to_instance, ray);
    Hit local = hit;
    local.inst_id = kInvalidId;
    SurfaceHit s = surface_at(inst.prototype->scene(), ir.ray, local, nullptr);
    const AffineTransform& to_world = tr.to_world;
    // World area: cross(M u, M v) = det(M) M^-T cross(u, v), and M^-T = world_to_instance^T.
    const float area = s.area * std::fabs(to_world.determinant()) * length(ir.world_to_instance.transposed_vector(s.Ng));
    s.P = to_world.point(s.P);
    const float mirror = to_world.determinant() < 0.0f && s.triangle ? -1.0f : 1.0f;  // winding flips in a mirror
    s.Ng = transform_normal(ir.world_to_instance, s.Ng, -ray.dir) * mirror;
    s.N = dot(s.Ng, ray.dir) < 0.0f ? s.Ng : -s.Ng;
    s.Ns = transform_normal(ir.world_to_instance, s.Ns, s.N);
    if (dot(s.Ns, s.N) < 0.0f) s.Ns = -s.Ns;
    // b(x_world) = b_local(W x_world): gradients go by W^T (exact for offsets within the triangle's plane).
    s.grad_b1 = ir.world_to_instance.transposed_vector(s.grad_b1);
    s.grad_b2 = ir.world_to_instance.transposed_vector(s.grad_b2);
    s.to_world = to_world;
    s.instanced = true;
    s.area = s.triangle && std::isfinite(area) ? area : 0.0f;  // emissive ones are lights, as top-level ones
    s.offset = std::max(s.offset * std::max(1.0f, inst.samples[0].scale_norm()), ray_epsilon(reduce_max(abs(s.P))));
    return s;
}

SurfaceHit surface_at(const Scene& scene, const Ray& ray, const Hit& hit, const CornerNormals* normals) {
    if (hit.inst_id != kInvalidId) return instance_surface_at(scene, ray, hit);
    SurfaceHit s;
    const MotionGeometry& g = scene.geometries[hit.geom_id];
    s.material = g.material_ids.empty() ? 0u : g.material_ids[hit.prim_id];
    const SegmentLookup seg = g.segment_at(ray.time);
    const Vec3f P0 = ray.org + ray.dir * hit.t;
    if (g.type == GeometryType::Triangles) {
        s.triangle = true;
        const Vec3f p0 = g.position_at(seg, g.vertex(hit.prim_id, 0));
        const Vec3f p1 = g.position_at(seg, g.vertex(hit.prim_id, 1));
        const Vec3f p2 = g.position_at(seg, g.vertex(hit.prim_id, 2));
        const Vec3f n = cross(p1 - p0, p2 - p0);
        const float len = length(n);
        s.area = 0.5f * len;
        s.offset = ray_epsilon(std::max({reduce_max(abs(p0)), reduce_max(abs(p1)), reduce_max(abs(p2)),
                                         reduce_max(abs(P0))}));
        if (len > 0.0f && std::isfinite(len)) {
            s.grad_b1 = cross(p2 - p0, n) / (len * len);
            s.grad_b2 = cross(n, p1 - p0) / (len * len);
            s.Ng = n / len;
            s.P = P0 - s.Ng * dot(P0 - p0, s.Ng);  // back onto the plane: error ~ ulps of the vertices
        } else {
            s.Ng = -ray.dir;
            s.P = P0;
        }
        s.N = dot(s.Ng, ray.dir) < 0.0f ? s.Ng : -s.Ng;
        s.Ns = s.N;
        if (len > 0.0f) {
            // Barycentrics of P (for UVs and corner normals).
            const Vec3f v0 = p1 - p0, v1 = p2 - p0, v2 = s.P - p0;
            const float d00 = dot(v0, v0), d01 = dot(v0, v1), d11 = dot(v1, v1);
            const float d20 = dot(v2, v0), d21 = dot(v2, v1);
            const float den = d00 * d11 - d01 * d01;
            if (den > 0.0f) {
                s.b1 = std::clamp((d11 * d20 - d01 * d21) / den, 0.0f, 1.0f);
                s.b2 = std::clamp((d00 * d21 - d01 * d20) / den, 0.0f, 1.0f - s.b1);
            }
        }
        // Corner normals: given with the render, else stored with the geometry (prototypes carry their own).
        const uint32_t nsteps = normals && normals->steps > 0 ? normals->steps : g.normal_steps;
        const Vec3f* ndata = normals && normals->steps > 0 ? normals->normals.data() : g.corner_normals.data();
        if (nsteps > 0 && len > 0.0f) {
            const float b1 = s.b1, b2 = s.b2;
            const size_t P = g.num_prims, base = size_t(hit.prim_id) * 3;
            auto corner = [&](int c) {
                if (nsteps == 1) return ndata[base + c];
                return lerp(ndata[size_t(seg.index) * P * 3 + base + c], ndata[size_t(seg.index + 1) * P * 3 + base + c],
                            seg.fraction);
            };
            const Vec3f n0 = corner(0), n1 = corner(1), n2 = corner(2);
            const Vec3f ns = n0 * (1.0f - b1 - b2) + n1 * b1 + n2 * b2;
            const float nl = length(ns);
            if (nl > 0.0f && std::isfinite(nl)) {
                s.Ns = dot(s.Ng, ray.dir) < 0.0f ? ns / nl : -ns / nl;
                s.smooth = true;
                s.corners = SmoothTriangle{{p0, p1, p2}, {n0, n1, n2}};
            }
        }
        return s;
    } else {
        s.triangle = false;
        const Vec3f p0 = g.position_at(seg, g.vertex(hit.prim_id, 0));
        const Vec3f p1 = g.position_at(seg, g.vertex(hit.prim_id, 1));
        const Vec3f d = p1 - p0;
        const float dd = dot(d, d);
        const float f = dd > 0.0f ? std::clamp(dot(P0 - p0, d) / dd, 0.0f, 1.0f) : 0.0f;
        const Vec3f r = P0 - (p0 + d * f);
        const float rl = length(r);
        s.Ng = rl > 0.0f ? r / rl : -ray.dir;
        s.P = P0;
        s.N = dot(s.Ng, ray.dir) < 0.0f ? s.Ng : -s.Ng;
        s.Ns = s.N;
        s.offset = ray_epsilon(std::max({reduce_max(abs(p0)), reduce_max(abs(p1)), reduce_max(abs(P0))}));
    }
    return s;
}

ShadingContext Integrator::context_at(const Hit& hit, const SurfaceHit& sh, Vec3f dPdx, Vec3f dPdy) const {
    ShadingContext ctx;
    ctx.P = sh.P;
    ctx.N = sh.Ns;
    ctx.Ng = sh.N;
    ctx.backfacing = dot(sh.Ng, sh.N) < 0.0f;
    ctx.b1 = sh.b1;
    ctx.b2 = sh.b2;
    ctx.grad_b1 = sh.grad_b1;
    ctx.grad_b2 = sh.grad_b2;
    ctx.dPdx = dPdx;
    ctx.dPdy = dPdy;
    const size_t prim = hit.prim_id;
    if (uvs_ && hit.inst_id == kInvalidId && hit.geom_id < uvs_->size() && sh.triangle) {
        const CornerAttributes& ca = (*uvs_)[hit.geom_id];
        if ((prim + 1) * 6 <= ca.uv.size()) ctx.uv = ca.uv.data() + prim * 6;
        if (ca.channels > 0 && (prim + 1) * 3 * size_t(ca.channels) <= ca.attributes.size()) {
            ctx.attributes = ca.attributes.data() + prim * 3 * size_t(ca.channels);
            ctx.channels = ca.channels;
        }
    }
    // Nothing from the render: the geometry's own (`add_triangles(uvs=, attributes=)`), an instance hit's
    // from its prototype's geometry (tangents there in object space: turned with the instance's transform).
    if ((!ctx.uv || !ctx.attributes) && sh.triangle) {
        const Scene& scene = accel_.scene();
        const Scene* owner = &scene;
        if (hit.inst_id != kInvalidId) owner = &scene.instances[scene.geometries[hit.inst_id].instance_id].prototype->scene();
        if (hit.geom_id < owner->geometries.size()) {
            const MotionGeometry& g = owner->geometries[hit.geom_id];
            if (!ctx.uv && (prim + 1) * 6 <= g.corner_uvs.size()) ctx.uv = g.corner_uvs.data() + prim * 6;
            const size_t C = g.attribute_channels;
            if (!ctx.attributes && C > 0 && (prim + 1) * 3 * C <= g.corner_attributes.size()) {
                ctx.attributes = g.corner_attributes.data() + prim * 3 * C;
                ctx.channels = int(C);
                ctx.object_tangents = hit.inst_id != kInvalidId;
                ctx.object_to_world = sh.to_world;
            }
        }
    }
    return ctx;
}

ShadedPoint Integrator::shade_hit(const SurfaceHit& sh, const ShadingContext* ctx, float cos_no, bool backfacing,
                                  bool drop_reflection, bool drop_refraction) const {
    const Material& m = materials_.get(sh.material);
    if (!textures_ || !ctx || !m.textured()) return shade(m, cos_no, backfacing, drop_reflection, drop_refraction);
    return shade_textured(m, *textures_, *ctx, cos_no, backfacing, drop_reflection, drop_refraction);
}

Vec3f Integrator::shadow_transmittance(Ray shadow, float offset) const {
    if (!any_transparent_) return accel_.occluded(shadow) ? Vec3f(0.0f) : Vec3f(1.0f);
    // Cycles' transparent shadows: every surface on the segment multiplies by its transparency.
    const Scene& scene = accel_.scene();
    Vec3f T(1.0f);
    for (int crossed = 0; crossed <= settings_.transparent_bounces; ++crossed) {
        Hit hit;
        if (!accel_.intersect(shadow, hit)) return T;
        const CornerNormals* cn =
            normals_ && hit.inst_id == kInvalidId && hit.geom_id < normals_->size() ? &(*normals_)[hit.geom_id] : nullptr;
        const SurfaceHit sh = surface_at(scene, shadow, hit, cn);
        const ShadingContext ctx = context_at(hit, sh, Vec3f(0.0f), Vec3f(0.0f));
        const ShadedPoint sp = shade_hit(sh, &ctx, std::fabs(dot(sh.Ns, shadow.dir)), dot(sh.Ng, shadow.dir) > 0.0f);
        Vec3f tr(0.0f);
        for (int i = 0; i < sp.count; ++i)
            if (sp.lobes[size_t(i)].type == LobeType::Transparent) tr += sp.lobes[size_t(i)].weight;
        T *= tr;
        if (!(reduce_max(T) > 0.0f)) return Vec3f(0.0f);
        const float step = hit.t + std::max(sh.offset, offset);
        shadow.org = shadow.org + shadow.dir * step;
        shadow.tfar -= step;
        if (!(shadow.tfar > 0.0f)) return T;
    }
    return Vec3f(0.0f);  // more surfaces than transparent bounces allowed: opaque, as Cycles
}

PathSample Integrator::trace(const Ray& camera_ray, const PixelSampler& sampler, uint32_t si,
                             const RayDifferential* diff) const {
    PathSample out;
    const Scene& scene = accel_.scene();
    const std::vector<Light>& lights = lights_.lights();
    const IntegratorSettings& st = settings_;

    // Cycles' film_clamp_light: the RGB sum of a contribution is limited to 3 × the clamp value;
    // `bounce` 0 = direct light of the first surface (or seen by the camera).
    auto add = [&](Vec3f c, int bounce) {
        const float limit = bounce > 0 ? st.clamp_indirect : st.clamp_direct;
        if (limit > 0.0f) {
            const float sum = std::fabs(c.x) + std::fabs(c.y) + std::fabs(c.z);
            if (sum > 3.0f * limit) c *= 3.0f * limit / sum;
        }
        if (!(std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z))) return Vec3f(0.0f);
        // A bound far above any real radiance, so that the film's sums (and adaptive sampling's doubled
        // half sums) of any sample count stay finite when an input is absurd (a world strength of 1e38).
        constexpr float kMaxContribution = 1e30f;
        for (int k = 0; k < 3; ++k) c[k] = std::clamp(c[k], -kMaxContribution, kMaxContribution);
        out.L += c;
        return c;
    };
    // Denoising Data: looking for the first surface that is not mostly specular (Cycles'
    // PATH_RAY_DENOISING_FEATURES) with the product of the specular albedos on the way.
    bool features_pending = st.denoising_features;
    Vec3f feature_throughput(1.0f);
    // Emission and world reached while looking also go into the albedo feature, as Cycles does.
    auto add_emitted = [&](Vec3f c, int bounce) {
        const Vec3f added = add(c, bounce);
        if (features_pending) out.feature_albedo += feature_throughput * added;
    };

    Ray ray = camera_ray;
    Vec3f beta(1.0f);
    float prev_pdf = 0.0f;    // solid-angle mixture pdf of the BSDF sample that produced `ray`
    bool prev_delta = false;  // `ray` came from a delta lobe: lights it reaches get MIS weight 1
    bool camera = true;       // camera ray, or seen through transparent surfaces only
    int bounce = 0;           // scattering events so far (transparent pass-throughs excluded)
    int diffuse = 0, glossy = 0, transmission = 0, transparent = 0;
    bool through_transparent = false;  // `ray` continues a transparent pass-through (Cycles' PATH_RAY_TRANSPARENT)
    float camera_transparency = 0.0f;  // throughput of a camera path that escaped through transparent surfaces
    // Light Paths regularisation (light_paths.h): the smallest BSDF pdf of the path (Filter Glossy) and
    // whether the last non-transparent bounce was diffuse (the caustics switches).
    float min_ray_pdf = std::numeric_limits<float>::max();
    bool after_diffuse = false;
    // A light NEE never samples (light_pdf 0) is found by BSDF sampling alone: weight 1.
    auto mis_bsdf = [&](float light_pdf) {
        return camera || prev_delta || !(light_pdf > 0.0f) ? 1.0f : mis_power(prev_pdf, light_pdf);
    };
    // Texture footprints: at the first hit the camera ray's differentials met with the tangent plane
    // (pbrt); further on none: point lookups, as Cycles' image textures always are (a filtered lookup
    // costs 2-4x more, and the random paths average the texture as well). Bump keeps Cycles' compact
    // ray width: the pixel's spread angle times the path length.
    const float spread = diff ? 0.5f * (length(diff->dDdx) + length(diff->dDdy)) : 0.0f;
    float path_length = 0.0f;

    for (uint32_t vertex = 0;; ++vertex) {  // vertex = surfaces reached so far (sampler dimensions)
        ray.mask = camera ? kCameraRay : kIndirectRay;
        Hit hit;
        const bool found = accel_.intersect(ray, hit);
        ++out.rays;
        const float tmax = found ? hit.t : ray.tfar;

        // ---- Finite lights crossed before the surface (lights do not block rays) ----
        for (size_t i = 0; i < lights.size(); ++i) {
            const Light& l = lights[i];
            if (camera && !l.visible_camera) continue;
            LightHit lh;
            if (!intersect_light(l, ray, ray.tnear, tmax, lh)) continue;
            add_emitted(beta * lh.Le * mis_bsdf(lights_.light_pick_pdf(i) * lh.pdf), bounce - 1);
        }

        // ---- Escaped: world and sun disks ----
        if (!found) {
            if (camera) camera_transparency = std::clamp(average(beta), 0.0f, 1.0f);
            for (size_t i = 0; i < lights.size(); ++i) {
                const Light& l = lights[i];
                if (camera) {
                    if (l.type == LightType::World && st.film_transparent) continue;
                    if (l.type == LightType::Sun && !l.visible_camera) continue;
                }
                LightHit lh;
                if (!eval_distant_light(l, ray.dir, lh)) continue;
                add_emitted(beta * lh.Le * mis_bsdf(lights_.light_pick_pdf(i) * lh.pdf), bounce - 1);
            }
            break;
        }

        // ---- Surface: shading point and its lobes ----
        const CornerNormals* cn =
            normals_ && hit.inst_id == kInvalidId && hit.geom_id < normals_->size() ? &(*normals_)[hit.geom_id] : nullptr;
        SurfaceHit sh = surface_at(scene, ray, hit, cn);
        const Vec3f wo_world = -ray.dir;
        path_length += hit.t;
        const Material& mat = materials_.get(sh.material);
        ShadingContext ctx;
        const Vec3f unmapped_normal = sh.Ns;
        bool mapped = false;
        const bool programs = textures_ && mat.textured() && sh.triangle;
        if (programs) {
            Vec3f dPdx(0.0f), dPdy(0.0f);
            float width = spread * path_length;  // Cycles' compact ray width at the hit (for Bump)
            if (vertex == 0 && diff)
                width = 0.5f * (length(diff->dOdx + diff->dDdx * hit.t) + length(diff->dOdy + diff->dDdy * hit.t));
            if (vertex == 0 && diff) {
                // pbrt: the neighbouring rays meet the tangent plane at P + dPdx, P + dPdy.
                const auto offset = [&](Vec3f dO, Vec3f dD) {
                    const Vec3f o = ray.org + dO, d = ray.dir + dD;
                    const float den = dot(sh.N, d);
                    if (!(std::fabs(den) > 1e-8f)) return Vec3f(0.0f);
                    const float t = dot(sh.N, sh.P - o) / den;
                    const Vec3f q = o + d * t - sh.P;
                    return is_finite(q) ? q : Vec3f(0.0f);
                };
                dPdx = offset(diff->dOdx, diff->dDdx);
                dPdy = offset(diff->dOdy, diff->dDdy);
            }
            ctx = context_at(hit, sh, dPdx, dPdy);
            // Cycles' make_orthonormals(Ng) (util/math_float3.h) scaled by the width: its Bump offsets.
            const Vec3f n = sh.N;
            const Vec3f a = (n.x != n.y || n.x != n.z) ? Vec3f(n.z - n.y, n.x - n.z, n.y - n.x)
                                                       : Vec3f(n.z - n.y, n.x + n.z, -n.y - n.x);
            const float al = length(a);
            if (al > 0.0f && width > 0.0f) {
                ctx.bump_dx = a * (width / al);
                ctx.bump_dy = cross(n, a / al) * width;
            }
            const Vec3f nm = material_normal(mat, *textures_, ctx);
            if (nm.x != ctx.N.x || nm.y != ctx.N.y || nm.z != ctx.N.z) {  // Normal Map / Bump
                sh.Ns = nm;  // ensure_valid_reflection below tilts it back where it faces away, as Cycles
                ctx.N = nm;
                mapped = true;
            }
        }
        const Vec3f valid_n = sh.triangle ? ensure_valid_reflection(sh.N, wo_world, sh.Ns) : sh.Ns;
        ShadingFrame frame(valid_n);
        Vec3f wo = frame.to_local(wo_world);
        const bool back = dot(sh.Ng, ray.dir) > 0.0f;
        const bool drop_refl = after_diffuse && !st.caustics_reflective;
        const bool drop_refr = after_diffuse && !st.caustics_refractive;
        ShadedPoint sp = shade_hit(sh, programs ? &ctx : nullptr, std::max(wo.z, 0.0f), back, drop_refl, drop_refr);
        if (!settings_.tilt_diffuse_normals && sp.all_diffuse() &&
            (valid_n.x != sh.Ns.x || valid_n.y != sh.Ns.y || valid_n.z != sh.Ns.z)) {
            // Cycles 4.x: diffuse closures keep the untilted normal (only specular ones are tilted).
            frame = ShadingFrame(sh.Ns);
            wo = frame.to_local(wo_world);
            sp = shade_hit(sh, programs ? &ctx : nullptr, std::max(wo.z, 0.0f), back, drop_refl, drop_refr);
        }
        blur_lobes(sp, filter_glossy_alpha(st.filter_glossy, min_ray_pdf));  // Cycles' Filter Glossy
        if (mapped) {
            sp.bumped = true;
            sp.unbumped = frame.to_local(unmapped_normal);
            sp.microfacet_bump_shadowing = settings_.microfacet_bump_shadowing;
        }
        if (vertex == 0) {
            out.hit = true;
            out.first_position = sh.P;
            out.first_normal = sh.Ns;
            out.first_albedo = sp.albedo;
        }
        if (reduce_max(sp.emission) > 0.0f) {
            float w = 1.0f;
            if (!camera && !prev_delta && sh.triangle) {
                const float p_tri = lights_.triangle_pick_pdf(hit.geom_id, hit.prim_id, hit.inst_id);
                const float cos_l = std::fabs(dot(sh.Ng, ray.dir));
                if (p_tri > 0.0f && cos_l > 0.0f && sh.area > 0.0f)
                    w = mis_power(prev_pdf, p_tri * hit.t * hit.t / (sh.area * cos_l));
            }
            add_emitted(beta * sp.emission * w, bounce - 1);
        }
        if (features_pending) {
            const DenoisingFeatureHit f = denoising_features_at(sp, std::max(wo.z, 0.0f));
            if (f.write) {
                if (f.has_closures) out.feature_normal = frame.n;
                out.feature_albedo += feature_throughput * f.diffuse_albedo;
                features_pending = false;
            } else {
                feature_throughput *= f.specular_albedo;
            }
        }
        if (bounce > st.max_bounces || diffuse > st.diffuse_bounces || glossy > st.glossy_bounces ||
            transmission > st.transmission_bounces || transparent > st.transparent_bounces) {
            break;
        }

        const uint32_t dim = dims::kBounceBase + dims::kPerBounce * vertex;
        const Sample2 u_pick = sampler.get2(si, dim);  // x: lobe pick, y: Russian roulette
        // Russian roulette as Cycles' path_state_continuation_probability (IntegratorSettings::rr_min_bounce).
        if ((through_transparent ? transparent : bounce) >= st.rr_min_bounce) {
            const float q = std::min(1.0f, std::sqrt(reduce_max(beta)));
            if (!(u_pick.y < q)) break;
            beta = beta / q;
        }
        if (sp.count == 0) {
            break;
        }
        const Vec3f P_above = sh.P + sh.N * sh.offset, P_below = sh.P - sh.N * sh.offset;

        // ---- Next-event estimation ----
        if (!lights_.empty()) {
            // As Cycles: one 2-D point picks the light with its first coordinate, which is then
            // rescaled within the chosen light and reused for the point on it, so the points of each
            // light stay stratified. Lights above the geometric surface are shaded through the
            // reflection lobes, lights below it through the transmission lobes.
            const Sample2 u_2 = sampler.get2(si, dim + 1);
            const LightSet::Pick pk = lights_.pick(u_2.x);
            const Sample2 u_l{pk.remapped_u, u_2.y};
            LightSample ls;
            bool ok = false;
            Vec3f P = P_above;
            if (!pk.is_triangle) {
                ok = sample_light(lights[pk.index], P, u_l, ls);
                if (ok && dot(sh.Ns, ls.wi) < 0.0f) ok = sample_light(lights[pk.index], P = P_below, u_l, ls);
            } else {
                Vec3f a, b, c;
                uint32_t mid = 0;
                if (emissive_triangle_at(scene, lights_.emissive()[pk.index], ray.time, a, b, c, mid)) {
                    const Vec3f n = cross(b - a, c - a);
                    const float len = length(n);
                    const float su = std::sqrt(u_l.x);
                    const float b0 = 1.0f - su, b1 = u_l.y * su;
                    const Vec3f q = a * b0 + b * b1 + c * (1.0f - b0 - b1);
                    if (dot(q - sh.P, sh.Ns) < 0.0f) P = P_below;
                    const Vec3f d = q - P;
                    const float dist = length(d);
                    if (len > 0.0f && dist > 0.0f) {
                        ls.wi = d / dist;
                        ls.dist = dist;
                        const float cos_l = std::fabs(dot(n, ls.wi)) / len;
                        ls.Li = materials_.get(mid).emission;
                        ls.pdf = dist * dist / (0.5f * len * cos_l);
                        ls.delta = false;
                        ok = cos_l > 0.0f && std::isfinite(ls.pdf);
                    }
                }
            }
            if (ok && pk.pmf > 0.0f && ls.pdf > 0.0f && reduce_max(ls.Li) > 0.0f) {
                // As Cycles, the shading normal tells reflection from transmission (a facet turned slightly away
                // from a light that its smooth or custom normals face is lit through its reflection lobes), and
                // only lobes of that side are evaluated.
                const bool below = dot(sh.Ns, ls.wi) < 0.0f;
                const Vec3f wi = frame.to_local(ls.wi);
                BsdfEval e = (below == (wi.z < 0.0f)) ? sp.eval(wo, wi) : BsdfEval{};
                const float pdf_l = pk.pmf * ls.pdf;
                const float w = ls.delta ? 1.0f : mis_power(pdf_l, e.pdf);
                // Cycles' light threshold: a weak sample (BSDF x light / pdf x MIS, before the throughput and
                // the shadow ray) survives by roulette.
                const float keep = reduce_max(e.value) > 0.0f
                                       ? light_keep_probability(e.value * ls.Li * (w / pdf_l), st.light_threshold)
                                       : 0.0f;
                if (keep < 1.0f && keep > 0.0f && !(sampler.get2(si, dims::kLightTerminate + vertex).x < keep))
                    e.value = Vec3f(0.0f);
                if (reduce_max(e.value) > 0.0f) {
                    Ray shadow;
                    shadow.org = P + terminator_lift(sh, ls.wi, below);
                    shadow.dir = ls.wi;
                    shadow.tnear = 0.0f;
                    shadow.tfar = std::isfinite(ls.dist) ? ls.dist * (1.0f - 1e-4f) - sh.offset
                                                         : std::numeric_limits<float>::infinity();
                    shadow.time = ray.time;
                    shadow.mask = kShadowRay;
                    ++out.rays;
                    if (shadow.tfar > 0.0f) {
                        const Vec3f T = shadow_transmittance(shadow, sh.offset);
                        if (reduce_max(T) > 0.0f) add(beta * T * e.value * ls.Li * (w / (pdf_l * keep)), bounce);
                    }
                }
            }
        }

        // ---- Scatter: pick a lobe, sample it ----
        BsdfSample bs;
        int picked = 0;
        if (!sp.sample(wo, u_pick.x, sampler.get2(si, dim + 2), bs, picked)) break;
        const Lobe& lobe = sp.lobes[size_t(picked)];
        const Vec3f wi = frame.to_world(bs.wi);
        const bool below = dot(wi, sh.N) < 0.0f;
        if (below != bs.transmission) break;  // the shading normal sent it to the wrong side: absorbed
        beta *= bs.weight;
        if (!(reduce_max(beta) > 0.0f)) break;
        const BounceClass cls = lobe.bounce_class();
        Ray next{};
        next.org = below ? P_below : P_above;
        next.dir = normalize(wi);
        next.tnear = 0.0f;
        next.tfar = std::numeric_limits<float>::infinity();
        next.time = camera_ray.time;
        ray = next;
        through_transparent = cls == BounceClass::Transparent;
        if (through_transparent) {  // straight on: not a bounce, MIS state kept
            ++transparent;
            continue;
        }
        camera = false;
        // Filter Glossy's min_ray_pdf: a singular sample has Cycles' pdf 1e6 x its pick probability.
        min_ray_pdf = std::min(min_ray_pdf, bs.delta ? kSingularPdf * lobe.sample_weight / sp.sample_weight_sum : bs.pdf);
        after_diffuse = cls == BounceClass::Diffuse;
        prev_pdf = bs.pdf;
        prev_delta = bs.delta;
        ++bounce;
        if (cls == BounceClass::Diffuse) ++diffuse;
        else if (cls == BounceClass::Glossy) ++glossy;
        else ++transmission;
    }
    // Alpha as Cycles: 1 - the throughput with which the camera path escaped through transparent surfaces.
    out.alpha = st.film_transparent ? 1.0f - camera_transparency : 1.0f;
    return out;
}

}  // namespace stbvh::render
