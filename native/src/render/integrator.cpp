// The path tracer: NEE + MIS over lights, emissive triangles and the world; Cycles bounce counting.
#include "stbvh/render/integrator.h"

#include "stbvh/geometry/prim_intersector.h"

#include <algorithm>
#include <cmath>

namespace stbvh::render {

namespace {

constexpr float kInvPi = float(M_1_PI);

/// Power heuristic weight of strategy a against b (pdfs in the same measure).
inline float mis_power(float a, float b) {
    const float a2 = a * a, b2 = b * b;
    return a2 + b2 > 0.0f ? a2 / (a2 + b2) : 0.0f;
}

/// Offset for spawning rays off a surface: intersection distances carry errors of a few ulps of the
/// primitive's vertex coordinates (a 1000 m ground plane: ~1e-4), so scale with those and with |P|.
inline float ray_epsilon(float magnitude) { return 1e-5f + 4e-6f * magnitude; }

/// Cosine-weighted direction around unit n.
inline Vec3f sample_cosine(Vec3f n, Sample2 u) {
    float dx, dy;
    concentric_disk(u, dx, dy);
    const float dz = std::sqrt(std::max(0.0f, 1.0f - dx * dx - dy * dy));
    Vec3f t, b;
    make_basis(n, t, b);
    return normalize(t * dx + b * dy + n * dz);
}

/// Unit vector of the inverse-transpose image of a unit normal (or `fallback` if it degenerates).
Vec3f transform_normal(const AffineTransform& world_to_instance, Vec3f n, Vec3f fallback) {
    const Vec3f w = world_to_instance.transposed_vector(n);
    const float l = length(w);
    return l > 0.0f && std::isfinite(l) ? w / l : fallback;
}

}  // namespace

/// A hit on an instance: the surface of the prototype in instance space (its materials and corner normals),
/// moved to world space with the instance's transform at the ray time (normals by the inverse transpose).
SurfaceHit instance_surface_at(const Scene& scene, const Ray& ray, const Hit& hit) {
    const MotionGeometry& ig = scene.geometries[hit.inst_id];
    const Instance& inst = scene.instances[ig.instance_id];
    const InstanceRay ir = instance_ray(scene, ig, ray);
    Hit local = hit;
    local.inst_id = kInvalidId;
    SurfaceHit s = surface_at(inst.prototype->scene(), ir.ray, local, nullptr);
    const AffineTransform to_world = inst.transform_at(ig.segment_at(ray.time));
    s.P = to_world.point(s.P);
    const float mirror = to_world.determinant() < 0.0f && s.triangle ? -1.0f : 1.0f;  // winding flips in a mirror
    s.Ng = transform_normal(ir.world_to_instance, s.Ng, -ray.dir) * mirror;
    s.N = dot(s.Ng, ray.dir) < 0.0f ? s.Ng : -s.Ng;
    s.Ns = transform_normal(ir.world_to_instance, s.Ns, s.N);
    if (dot(s.Ns, s.N) < 0.0f) s.Ns = -s.Ns;
    s.area = 0.0f;  // instanced triangles are not in the light set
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
            s.Ng = n / len;
            s.P = P0 - s.Ng * dot(P0 - p0, s.Ng);  // back onto the plane: error ~ ulps of the vertices
        } else {
            s.Ng = -ray.dir;
            s.P = P0;
        }
        s.N = dot(s.Ng, ray.dir) < 0.0f ? s.Ng : -s.Ng;
        s.Ns = s.N;
        // Corner normals: given with the render, else stored with the geometry (prototypes carry their own).
        const uint32_t nsteps = normals && normals->steps > 0 ? normals->steps : g.normal_steps;
        const Vec3f* ndata = normals && normals->steps > 0 ? normals->normals.data() : g.corner_normals.data();
        if (nsteps > 0 && len > 0.0f) {
            // Barycentrics of P, then the corner normals at the ray time.
            const Vec3f v0 = p1 - p0, v1 = p2 - p0, v2 = s.P - p0;
            const float d00 = dot(v0, v0), d01 = dot(v0, v1), d11 = dot(v1, v1);
            const float d20 = dot(v2, v0), d21 = dot(v2, v1);
            const float den = d00 * d11 - d01 * d01;
            if (den > 0.0f) {
                float b1 = std::clamp((d11 * d20 - d01 * d21) / den, 0.0f, 1.0f);
                float b2 = std::clamp((d00 * d21 - d01 * d20) / den, 0.0f, 1.0f - b1);
                const size_t P = g.num_prims, base = size_t(hit.prim_id) * 3;
                auto corner = [&](int c) {
                    if (nsteps == 1) return ndata[base + c];
                    return lerp(ndata[size_t(seg.index) * P * 3 + base + c], ndata[size_t(seg.index + 1) * P * 3 + base + c],
                                seg.fraction);
                };
                const Vec3f ns = corner(0) * (1.0f - b1 - b2) + corner(1) * b1 + corner(2) * b2;
                const float nl = length(ns);
                if (nl > 0.0f && std::isfinite(nl)) s.Ns = dot(s.Ng, ray.dir) < 0.0f ? ns / nl : -ns / nl;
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

PathSample Integrator::trace(const Ray& camera_ray, const PixelSampler& sampler, uint32_t si) const {
    PathSample out;
    const Scene& scene = accel_.scene();
    const std::vector<Light>& lights = lights_.lights();
    const float p_light = lights_.light_pick_pdf();
    const int max_bounces = settings_.max_bounces;

    // Cycles' film_clamp_light: the RGB sum of a contribution is limited to 3 × the clamp value;
    // `bounce` 0 = direct light of the first surface (or seen by the camera).
    auto add = [&](Vec3f c, int bounce) {
        const float limit = bounce > 0 ? settings_.clamp_indirect : settings_.clamp_direct;
        if (limit > 0.0f) {
            const float sum = std::fabs(c.x) + std::fabs(c.y) + std::fabs(c.z);
            if (sum > 3.0f * limit) c *= 3.0f * limit / sum;
        }
        if (std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.z)) out.L += c;
    };

    Ray ray = camera_ray;
    Vec3f beta(1.0f);
    float prev_pdf = 0.0f;  // solid-angle pdf of the BSDF sample that produced `ray`
    out.alpha = settings_.film_transparent ? 0.0f : 1.0f;

    for (int bounce = 0;; ++bounce) {  // bounce = scattering events before this vertex
        const bool camera = bounce == 0;
        ray.mask = camera ? kCameraRay : kIndirectRay;
        Hit hit;
        const bool found = accel_.intersect(ray, hit);
        ++out.rays;
        const float tmax = found ? hit.t : ray.tfar;

        // ---- Finite lights crossed before the surface (lights do not block rays) ----
        for (const Light& l : lights) {
            if (camera && !l.visible_camera) continue;
            LightHit lh;
            if (!intersect_light(l, ray, ray.tnear, tmax, lh)) continue;
            const float w = camera ? 1.0f : mis_power(prev_pdf, p_light * lh.pdf);
            add(beta * lh.Le * w, bounce - 1);
        }

        // ---- Escaped: world and sun disks ----
        if (!found) {
            for (const Light& l : lights) {
                if (camera) {
                    if (l.type == LightType::World && settings_.film_transparent) continue;
                    if (l.type == LightType::Sun && !l.visible_camera) continue;
                }
                LightHit lh;
                if (!eval_distant_light(l, ray.dir, lh)) continue;
                const float w = camera ? 1.0f : mis_power(prev_pdf, p_light * lh.pdf);
                add(beta * lh.Le * w, bounce - 1);
            }
            break;
        }

        // ---- Surface ----
        const CornerNormals* cn = normals_ && hit.inst_id == kInvalidId && hit.geom_id < normals_->size()
                                      ? &(*normals_)[hit.geom_id] : nullptr;
        const SurfaceHit sh = surface_at(scene, ray, hit, cn);
        const Material& m = materials_.get(sh.material);
        if (camera) {
            out.hit = true;
            out.alpha = 1.0f;
            out.first_position = sh.P;
            out.first_normal = sh.Ns;
            out.first_albedo = m.base_color;
        }
        if (m.emissive()) {
            float w = 1.0f;
            if (!camera && sh.triangle && hit.inst_id == kInvalidId) {  // instanced emitters are not sampled as lights
                const float p_tri = lights_.triangle_pick_pdf(hit.geom_id, hit.prim_id);
                const float cos_l = std::fabs(dot(sh.Ng, ray.dir));
                if (p_tri > 0.0f && cos_l > 0.0f && sh.area > 0.0f)
                    w = mis_power(prev_pdf, p_tri * hit.t * hit.t / (sh.area * cos_l));
            }
            add(beta * m.emission * w, bounce - 1);
        }
        if (bounce > max_bounces) break;

        const uint32_t dim = dims::kBounceBase + dims::kPerBounce * uint32_t(bounce);
        const Sample2 u_pick = sampler.get2(si, dim);  // y: Russian roulette (x spare)
        if (bounce >= settings_.rr_min_bounce) {
            const float q = std::min(1.0f, reduce_max(beta));
            if (!(u_pick.y < q)) break;
            beta = beta / q;
        }
        const Vec3f albedo = m.base_color;
        if (!(reduce_max(albedo) > 0.0f)) break;
        const Vec3f P = sh.P + sh.N * sh.offset;

        // ---- Next-event estimation ----
        if (!lights_.empty()) {
            // As Cycles: one 2-D point picks the light with its first coordinate, which is then
            // rescaled within the chosen light and reused for the point on it, so the points of each
            // light stay stratified.
            const Sample2 u_2 = sampler.get2(si, dim + 1);
            const LightSet::Pick pk = lights_.pick(u_2.x);
            const Sample2 u_l{pk.remapped_u, u_2.y};
            LightSample ls;
            bool ok = false;
            if (!pk.is_triangle) {
                ok = sample_light(lights[pk.index], P, u_l, ls);
            } else {
                const EmissiveTriangle& et = lights_.emissive()[pk.index];
                const MotionGeometry& g = scene.geometries[et.geom_id];
                if (g.alive(ray.time)) {
                    const SegmentLookup seg = g.segment_at(ray.time);
                    const Vec3f a = g.position_at(seg, g.vertex(et.prim_id, 0));
                    const Vec3f b = g.position_at(seg, g.vertex(et.prim_id, 1));
                    const Vec3f c = g.position_at(seg, g.vertex(et.prim_id, 2));
                    const Vec3f n = cross(b - a, c - a);
                    const float len = length(n);
                    const float su = std::sqrt(u_l.x);
                    const float b0 = 1.0f - su, b1 = u_l.y * su;
                    const Vec3f q = a * b0 + b * b1 + c * (1.0f - b0 - b1);
                    const Vec3f d = q - P;
                    const float dist = length(d);
                    if (len > 0.0f && dist > 0.0f) {
                        ls.wi = d / dist;
                        ls.dist = dist;
                        const float cos_l = std::fabs(dot(n, ls.wi)) / len;
                        const uint32_t mid = g.material_ids.empty() ? 0u : g.material_ids[et.prim_id];
                        ls.Li = materials_.get(mid).emission;
                        ls.pdf = dist * dist / (0.5f * len * cos_l);
                        ls.delta = false;
                        ok = cos_l > 0.0f && std::isfinite(ls.pdf);
                    }
                }
            }
            if (ok && pk.pmf > 0.0f && ls.pdf > 0.0f) {
                // Shading normal for the cosine; light from behind the geometric surface is blocked.
                const float cos_r = dot(sh.Ns, ls.wi);
                if (cos_r > 0.0f && dot(sh.N, ls.wi) > 0.0f && reduce_max(ls.Li) > 0.0f) {
                    Ray shadow;
                    shadow.org = P;
                    shadow.dir = ls.wi;
                    shadow.tnear = 0.0f;
                    shadow.tfar = std::isfinite(ls.dist) ? ls.dist * (1.0f - 1e-4f) - sh.offset
                                                         : std::numeric_limits<float>::infinity();
                    shadow.time = ray.time;
                    shadow.mask = kShadowRay;
                    ++out.rays;
                    if (shadow.tfar > 0.0f && !accel_.occluded(shadow)) {
                        const float pdf_l = pk.pmf * ls.pdf;
                        const float w = ls.delta ? 1.0f : mis_power(pdf_l, cos_r * kInvPi);
                        add(beta * albedo * ls.Li * (kInvPi * cos_r * w / pdf_l), bounce);
                    }
                }
            }
        }

        // ---- Scatter (Lambert, cosine-weighted: throughput × albedo) ----
        const Vec3f wi = sample_cosine(sh.Ns, sampler.get2(si, dim + 2));
        const float cos_o = dot(wi, sh.Ns);
        if (!(cos_o > 0.0f) || !(dot(wi, sh.N) > 0.0f)) break;  // below the geometric surface: absorbed
        prev_pdf = cos_o * kInvPi;
        beta *= albedo;
        ray = Ray{};
        ray.org = P;
        ray.dir = wi;
        ray.tnear = 0.0f;
        ray.tfar = std::numeric_limits<float>::infinity();
        ray.time = camera_ray.time;
    }
    return out;
}

}  // namespace stbvh::render
