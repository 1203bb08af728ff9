// Progressive tiled rendering with TBB; per-pixel sums in sample order (thread-count independent).
#include "stbvh/render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace stbvh::render {

struct Renderer::Impl {
    std::shared_ptr<const Accel> accel;
    Camera camera;
    MaterialTable materials;
    LightSet lights;
    std::vector<CornerNormals> normals;
    TextureSet textures;
    std::vector<CornerAttributes> uvs;
    Integrator integrator;
    PixelFilter filter;
    Shutter shutter;
    tbb::task_arena arena;
    int width, height;
    bool textured = false;         // some material has texture programs: camera rays carry differentials
    std::vector<float> rgba;       // sums
    std::vector<float> depth;      // sums of planar depth of hitting samples
    std::vector<uint32_t> depth_n; // hitting samples
    std::vector<float> normal, albedo;
    std::vector<float> feature_albedo, feature_normal;  // sums of Cycles' Denoising Data
    Vec3f camera_x, camera_y, camera_z;  // Cycles' camera space (x right, y up, z forward) in world space
    std::vector<int> tile_samples;  // samples per pixel done in each tile (the round count reached)
    int tiles_x = 1, tiles_y = 1;
    // Adaptive sampling (only allocated when on).
    AdaptiveSchedule adaptive;
    std::vector<float> half;            // [n][3] twice the sum of each pixel's half samples (Cycles' aux buffer)
    std::vector<int> pixel_samples;     // [n] samples each pixel got (Cycles' sample count pass)
    std::vector<uint8_t> converged;     // [n] 1 = the pixel stopped (Cycles' aux buffer w)
    std::vector<int> tile_active;       // unconverged pixels per tile, as of the last check
    int last_check = 0;                 // sample count of the last check
    bool all_converged = false;

    Impl(std::shared_ptr<const Accel> a, Camera cam, MaterialTable mats, std::vector<Light> ls,
         const RenderSettings& s, std::vector<CornerNormals> ns, TextureSet tex, std::vector<CornerAttributes> uv)
        : accel(std::move(a)),
          camera(std::move(cam)),
          materials(std::move(mats)),
          lights(std::move(ls), accel->scene(), materials),
          normals(std::move(ns)),
          textures(std::move(tex)),
          uvs(std::move(uv)),
          integrator(*accel, materials, lights, s.integrator, &normals, &textures, &uvs),
          filter(s.filter, s.filter_width),
          shutter(s.shutter_curve),
          arena(s.threads > 0 ? s.threads : tbb::task_arena::automatic),
          width(camera.params().width),
          height(camera.params().height) {
        for (const Material& m : materials.materials) textured |= m.textured();
        textured &= s.texture_differentials;
    }
};

Renderer::Renderer(std::shared_ptr<const Accel> accel, Camera camera, MaterialTable materials,
                   std::vector<Light> lights, RenderSettings settings, std::vector<CornerNormals> normals,
                   TextureSet textures, std::vector<CornerAttributes> uvs, std::shared_ptr<const EnvironmentMap> environment)
    : settings_(std::move(settings)) {
    for (Light& l : lights)
        if (l.type == LightType::World) l.env = environment.get();
    if (!accel) throw std::invalid_argument("accel is null");
    if (settings_.samples < 1) throw std::invalid_argument("samples must be >= 1, got " + std::to_string(settings_.samples));
    if (settings_.integrator.max_bounces < 0)
        throw std::invalid_argument("max_bounces must be >= 0, got " + std::to_string(settings_.integrator.max_bounces));
    if (!(settings_.filter_width > 0.0f) || !std::isfinite(settings_.filter_width))
        throw std::invalid_argument("filter_width must be > 0, got " + std::to_string(settings_.filter_width));
    if (settings_.threads < 0) throw std::invalid_argument("threads must be >= 0");
    if (settings_.tile_size < 1) throw std::invalid_argument("tile_size must be >= 1");
    if (!(settings_.adaptive_threshold >= 0.0f) || !std::isfinite(settings_.adaptive_threshold))
        throw std::invalid_argument("adaptive_threshold must be >= 0, got " + std::to_string(settings_.adaptive_threshold));
    if (settings_.adaptive_min_samples < 0)
        throw std::invalid_argument("adaptive_min_samples must be >= 0, got " + std::to_string(settings_.adaptive_min_samples));
    if (!(settings_.time_limit >= 0.0) || !std::isfinite(settings_.time_limit))
        throw std::invalid_argument("time_limit must be >= 0 seconds, got " + std::to_string(settings_.time_limit));
    const CameraParams& cp = camera.params();
    if (cp.width < 1 || cp.height < 1) throw std::invalid_argument("camera width and height must be >= 1");
    const Scene& scene = accel->scene();
    if (normals.size() > scene.geometries.size()) throw std::invalid_argument("normals: more entries than geometries");
    for (size_t g = 0; g < normals.size(); ++g) {
        const CornerNormals& cn = normals[g];
        if (cn.steps == 0) continue;
        const MotionGeometry& geom = scene.geometries[g];
        if (geom.type != GeometryType::Triangles)
            throw std::invalid_argument("normals[" + std::to_string(g) + "]: geometry is not a triangle mesh");
        if (cn.steps != 1 && cn.steps != geom.steps)
            throw std::invalid_argument("normals[" + std::to_string(g) + "]: steps must be 1 or the geometry's " +
                                        std::to_string(geom.steps) + ", got " + std::to_string(cn.steps));
        if (cn.normals.size() != size_t(cn.steps) * geom.num_prims * 3)
            throw std::invalid_argument("normals[" + std::to_string(g) + "]: need [steps, " +
                                        std::to_string(geom.num_prims) + ", 3, 3] values");
    }
    if (uvs.size() > scene.geometries.size()) throw std::invalid_argument("uvs: more entries than geometries");
    for (size_t g = 0; g < uvs.size(); ++g)
        if (!uvs[g].uv.empty() && uvs[g].uv.size() != size_t(scene.geometries[g].num_prims) * 6)
            throw std::invalid_argument("uvs[" + std::to_string(g) + "]: need [" +
                                        std::to_string(scene.geometries[g].num_prims) + ", 3, 2] values");
    for (size_t g = 0; g < uvs.size(); ++g)
        if (uvs[g].channels < 0 || uvs[g].attributes.size() != size_t(scene.geometries[g].num_prims) * 3 * size_t(uvs[g].channels))
            throw std::invalid_argument("attributes[" + std::to_string(g) + "]: need [" +
                                        std::to_string(scene.geometries[g].num_prims) + ", 3, channels] values");
    for (size_t i = 0; i < materials.materials.size(); ++i)
        for (const ClosureDesc& c : materials.materials[i].closures) {
            const std::string what = "materials[" + std::to_string(i) + "] closure '" + std::to_string(int(c.kind)) + "'";
            for (const TextureInput& in : c.inputs) in.program.validate(textures.size(), (what + " input").c_str());
            for (const WeightFactor& f : c.factors) f.program.validate(textures.size(), (what + " factor").c_str());
        }
    environment_ = std::move(environment);
    impl_ = std::make_unique<Impl>(std::move(accel), std::move(camera), std::move(materials), std::move(lights), settings_,
                                   std::move(normals), std::move(textures), std::move(uvs));
    const size_t n = size_t(impl_->width) * size_t(impl_->height);
    impl_->rgba.assign(n * 4, 0.0f);
    impl_->tiles_x = (impl_->width + settings_.tile_size - 1) / settings_.tile_size;
    impl_->tiles_y = (impl_->height + settings_.tile_size - 1) / settings_.tile_size;
    impl_->tile_samples.assign(size_t(impl_->tiles_x) * impl_->tiles_y, 0);
    impl_->adaptive = AdaptiveSchedule::from_settings(settings_.adaptive_threshold, settings_.adaptive_min_samples);
    if (impl_->adaptive.use) {
        impl_->half.assign(n * 3, 0.0f);
        impl_->pixel_samples.assign(n, 0);
        impl_->converged.assign(n, 0);
        impl_->tile_active.resize(impl_->tile_samples.size());
        for (int t = 0; t < int(impl_->tile_active.size()); ++t) {
            const int x0 = (t % impl_->tiles_x) * settings_.tile_size, y0 = (t / impl_->tiles_x) * settings_.tile_size;
            impl_->tile_active[t] = (std::min(impl_->width, x0 + settings_.tile_size) - x0) *
                                    (std::min(impl_->height, y0 + settings_.tile_size) - y0);
        }
    }
    if (settings_.aovs) {
        impl_->depth.assign(n, 0.0f);
        impl_->depth_n.assign(n, 0u);
        impl_->normal.assign(n * 3, 0.0f);
        impl_->albedo.assign(n * 3, 0.0f);
    }
    if (settings_.integrator.denoising_features) {
        impl_->feature_albedo.assign(n * 3, 0.0f);
        impl_->feature_normal.assign(n * 3, 0.0f);
        // Cycles' worldtocamera is the camera of the frame: here the middle of the shutter.
        const Affine m = impl_->camera.transform_at(0.5f);
        impl_->camera_x = normalize(m.column(0));
        impl_->camera_y = normalize(m.column(1));
        impl_->camera_z = -normalize(m.column(2));  // Blender cameras look down their -Z
    }
}

Renderer::~Renderer() = default;

bool Renderer::render_pass(int count, double max_seconds, const std::atomic<bool>* stop) {
    Impl& im = *impl_;
    if (settings_.time_limit > 0.0 && seconds_ >= settings_.time_limit) time_up_ = true;
    if (finished()) return true;
    // The round count every tile has reached (converged tiles included).
    const int base = *std::min_element(im.tile_samples.begin(), im.tile_samples.end());
    if (round_end_ <= base) {
        round_end_ = std::min(settings_.samples, base + std::max(count, 1));
        // A round never passes a check count: the whole image is checked at exactly that count.
        if (im.adaptive.use) round_end_ = std::min(round_end_, im.adaptive.next_check(base));
    }
    if (settings_.time_limit > 0.0) max_seconds = std::min(max_seconds, settings_.time_limit - seconds_);
    const auto t0 = std::chrono::steady_clock::now();
    const auto deadline = std::isfinite(max_seconds) && max_seconds < 1e6
                              ? t0 + std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                                         std::chrono::duration<double>(std::max(max_seconds, 0.0)))
                              : std::chrono::steady_clock::time_point::max();
    const int W = im.width, H = im.height, ts = settings_.tile_size;
    const int tx = im.tiles_x, ntiles = im.tiles_x * im.tiles_y;
    const int s1 = round_end_;
    const bool aovs = settings_.aovs;
    const bool features = settings_.integrator.denoising_features;
    const bool dof = im.camera.params().aperture_size > 0.0f;
    const bool adaptive = im.adaptive.use;
    std::atomic<bool> started{false};
    im.arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<int>(0, ntiles, 1), [&](const tbb::blocked_range<int>& r) {
            uint64_t rays = 0;
            for (int tile = r.begin(); tile != r.end(); ++tile) {
                const int s0 = im.tile_samples[tile];
                if (s0 >= s1) continue;
                // Out of time or stopped: leave the tile for the next call (but always make some progress).
                if (started.exchange(true) &&
                    ((stop && stop->load(std::memory_order_relaxed)) || std::chrono::steady_clock::now() > deadline))
                    continue;
                const int x0 = (tile % tx) * ts, y0 = (tile / tx) * ts;
                const int x1 = std::min(W, x0 + ts), y1 = std::min(H, y0 + ts);
                for (int y = y0; y < y1; ++y) {      // y: row from the top
                    for (int x = x0; x < x1; ++x) {
                        const size_t px = size_t(y) * W + x;
                        const PixelSampler sampler(PixelSampler::pixel_hash(uint32_t(x), uint32_t(y), settings_.seed));
                        float* acc = &im.rgba[px * 4];
                        // Adaptive: a converged pixel stops; the others take this round's samples from
                        // their own count on (a pixel woken by the dilation lags the round, as in Cycles).
                        int p0 = s0, p1 = s1;
                        if (adaptive) {
                            if (im.converged[px]) continue;
                            p0 = im.pixel_samples[px];
                            p1 = p0 + (s1 - s0);
                            im.pixel_samples[px] = p1;
                        }
                        for (int s = p0; s < p1; ++s) {
                            const Sample2 uf = sampler.get2(uint32_t(s), dims::kFilter);
                            const Sample2 ut = sampler.get2(uint32_t(s), dims::kTime);
                            float time = im.shutter.time(ut.x);
                            if (settings_.rolling_shutter) {
                                // Cycles camera.h: the top row is early; y counts rows from the bottom.
                                const float t_rs = 1.0f - float(H - 1 - y) / float(H);
                                const float d = settings_.rolling_shutter_duration;
                                time = d != 0.0f ? (time - 0.5f) * d + (t_rs - 0.5f) * (1.0f - d) + 0.5f : t_rs;
                                time = std::clamp(time, 0.0f, 1.0f);
                            }
                            // Raster y counts from the bottom edge (Cycles); row y from the top.
                            const float rx = float(x) + 0.5f + im.filter.sample(uf.x);
                            const float ry = float(H - 1 - y) + 0.5f + im.filter.sample(uf.y);
                            Sample2 ul{0.5f, 0.5f};
                            if (dof) ul = sampler.get2(uint32_t(s), dims::kLens);
                            const Ray ray = im.camera.generate_ray(rx, ry, time, ul.x, ul.y);
                            RayDifferential diff;
                            const RayDifferential* dp = nullptr;
                            if (im.textured) {  // the rays one pixel right and one pixel down
                                const Ray rdx = im.camera.generate_ray(rx + 1.0f, ry, time, ul.x, ul.y);
                                const Ray rdy = im.camera.generate_ray(rx, ry - 1.0f, time, ul.x, ul.y);
                                // pbrt-v4's scale: the samples of a pixel resolve the rest of its footprint
                                const float k = std::max(0.125f, 1.0f / std::sqrt(float(settings_.samples)));
                                diff = {(rdx.org - ray.org) * k, (rdy.org - ray.org) * k, (rdx.dir - ray.dir) * k,
                                        (rdy.dir - ray.dir) * k};
                                dp = &diff;
                            }
                            const PathSample ps = im.integrator.trace(ray, sampler, uint32_t(s), dp);
                            rays += ps.rays;
                            acc[0] += ps.L.x; acc[1] += ps.L.y; acc[2] += ps.L.z; acc[3] += ps.alpha;
                            if (adaptive && adaptive_half_sample(uint32_t(s))) {
                                float* h = &im.half[px * 3];
                                h[0] += 2.0f * ps.L.x; h[1] += 2.0f * ps.L.y; h[2] += 2.0f * ps.L.z;
                            }
                            if (aovs && ps.hit) {
                                im.depth[px] += im.camera.depth(ps.first_position, time);
                                im.depth_n[px] += 1;
                                for (int c = 0; c < 3; ++c) {
                                    im.normal[px * 3 + c] += ps.first_normal[c];
                                    im.albedo[px * 3 + c] += ps.first_albedo[c];
                                }
                            }
                            if (features) {
                                const Vec3f n = ps.feature_normal;
                                const Vec3f nc(dot(n, im.camera_x), dot(n, im.camera_y), dot(n, im.camera_z));
                                for (int c = 0; c < 3; ++c) {
                                    im.feature_albedo[px * 3 + c] += ps.feature_albedo[c];
                                    im.feature_normal[px * 3 + c] += nc[c];
                                }
                            }
                        }
                    }
                }
                im.tile_samples[tile] = s1;
            }
            rays_.fetch_add(rays, std::memory_order_relaxed);
        });
    });
    const int reached = *std::min_element(im.tile_samples.begin(), im.tile_samples.end());
    if (adaptive && reached == s1 && im.adaptive.check_after(s1) && im.last_check < s1) adaptive_check(s1);
    samples_done_ = reached;
    if (adaptive) {
        samples_done_ = settings_.samples;  // a tile whose pixels all converged is done
        for (size_t t = 0; t < im.tile_samples.size(); ++t)
            if (im.tile_active[t] > 0) samples_done_ = std::min(samples_done_, im.tile_samples[t]);
    }
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (settings_.time_limit > 0.0 && seconds_ >= settings_.time_limit) time_up_ = true;
    return reached >= s1;
}

void Renderer::adaptive_check(int count) {
    Impl& im = *impl_;
    const int W = im.width, H = im.height, ts = settings_.tile_size;
    const size_t n = size_t(W) * H;
    // Cycles' convergence check: a converged pixel stays so (no reset); the others are tested.
    im.arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 4096), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t px = r.begin(); px != r.end(); ++px)
                if (!im.converged[px])
                    im.converged[px] = adaptive_pixel_converged(&im.rgba[px * 4], &im.half[px * 3], im.pixel_samples[px],
                                                                im.adaptive.threshold, settings_.adaptive_bright_linear);
        });
    });
    adaptive_dilate(im.converged, W, H);
    std::fill(im.tile_active.begin(), im.tile_active.end(), 0);
    size_t active = 0;
    for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
            if (!im.converged[size_t(y) * W + x]) {
                ++im.tile_active[size_t(y / ts) * im.tiles_x + x / ts];
                ++active;
            }
    im.last_check = count;
    im.all_converged = active == 0;
}

bool Renderer::finished() const {
    return samples_done_ >= settings_.samples || impl_->all_converged || time_up_;
}

size_t Renderer::active_pixels() const {
    const Impl& im = *impl_;
    if (finished()) return 0;
    if (!im.adaptive.use) return size_t(im.width) * im.height;
    size_t active = 0;
    for (int a : im.tile_active) active += size_t(a);
    return active;
}

int Renderer::concurrency() const { return impl_->arena.max_concurrency(); }

double Renderer::progress() const {
    const Impl& im = *impl_;
    if (im.adaptive.use) {
        if (finished()) return 1.0;
        // A converged pixel counts as done; the others are at their tile's round.
        const int ts = settings_.tile_size;
        double done = 0.0;
        for (int t = 0; t < int(im.tile_samples.size()); ++t) {
            const int x0 = (t % im.tiles_x) * ts, y0 = (t / im.tiles_x) * ts;
            const int pixels = (std::min(im.width, x0 + ts) - x0) * (std::min(im.height, y0 + ts) - y0);
            done += double(pixels - im.tile_active[t]) * settings_.samples + double(im.tile_active[t]) * im.tile_samples[t];
        }
        return done / (double(im.width) * im.height * settings_.samples);
    }
    double done = 0.0;
    for (int t : im.tile_samples) done += t;
    if (time_up_) return 1.0;
    return done / (double(im.tile_samples.size()) * settings_.samples);
}

RenderImages Renderer::resolve(bool with_aovs) const {
    const Impl& im = *impl_;
    RenderImages out;
    out.width = im.width;
    out.height = im.height;
    const size_t n = size_t(im.width) * im.height;
    out.combined.resize(n * 4);
    const int ts = settings_.tile_size;
    auto samples_of = [&](size_t px) {
        if (im.adaptive.use) return im.pixel_samples[px];
        const int x = int(px % size_t(im.width)), y = int(px / size_t(im.width));
        return im.tile_samples[size_t(y / ts) * im.tiles_x + x / ts];
    };
    // Each pixel is divided by its own sample count.
    auto inv_samples = [&](size_t px) {
        const int t = samples_of(px);
        return t > 0 ? 1.0f / float(t) : 0.0f;
    };
    out.sample_count.resize(n);
    // Every progress call resolves the film while the render threads wait: spread it over them (rows of pixels;
    // each pixel's values are the same whichever thread writes them).
    impl_->arena.execute([&] {  // (impl_ is const here, its Impl is not: the arena's execute is non-const)
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 16384), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t i = r.begin(); i != r.end(); ++i) {
                const int t = samples_of(i);
                const float inv = t > 0 ? 1.0f / float(t) : 0.0f;
                out.sample_count[i] = float(t);
                for (int c = 0; c < 4; ++c) out.combined[i * 4 + c] = im.rgba[i * 4 + c] * inv;
            }
        });
    });
    if (with_aovs && settings_.aovs) {
        out.depth.resize(n);
        out.normal.resize(n * 3);
        out.albedo.resize(n * 3);
        for (size_t i = 0; i < n; ++i) {
            const float inv = inv_samples(i);
            out.depth[i] = im.depth_n[i] ? im.depth[i] / float(im.depth_n[i]) : std::numeric_limits<float>::infinity();
            for (int c = 0; c < 3; ++c) {
                out.normal[i * 3 + c] = im.normal[i * 3 + c] * inv;
                out.albedo[i * 3 + c] = im.albedo[i * 3 + c] * inv;
            }
        }
    }
    if (with_aovs && settings_.integrator.denoising_features) {
        out.denoising_albedo.resize(n * 3);
        out.denoising_normal.resize(n * 3);
        for (size_t i = 0; i < n; ++i) {
            const float inv = inv_samples(i);
            for (int c = 0; c < 3; ++c) {
                out.denoising_albedo[i * 3 + c] = im.feature_albedo[i * 3 + c] * inv;
                out.denoising_normal[i * 3 + c] = im.feature_normal[i * 3 + c] * inv;
            }
        }
    }
    return out;
}

void Renderer::render_all(const std::function<bool(float)>& progress) {
    while (!finished()) {
        int count = 1;
        if (samples_done_ > 0 && seconds_ > 0.0) {
            const double per_sample = seconds_ / samples_done_;
            count = int(std::clamp(0.25 / per_sample, 1.0, 64.0));
        }
        render_pass(count, 0.25);
        if (progress && !progress(float(this->progress()))) break;
    }
}

}  // namespace stbvh::render
