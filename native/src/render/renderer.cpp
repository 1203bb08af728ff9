// Progressive tiled rendering with TBB; per-pixel sums in sample order (thread-count independent).
#include "stbvh/render/renderer.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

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
    Integrator integrator;
    PixelFilter filter;
    Shutter shutter;
    tbb::task_arena arena;
    int width, height;
    std::vector<float> rgba;       // sums
    std::vector<float> depth;      // sums of planar depth of hitting samples
    std::vector<uint32_t> depth_n; // hitting samples
    std::vector<float> normal, albedo;

    Impl(std::shared_ptr<const Accel> a, Camera cam, MaterialTable mats, std::vector<Light> ls,
         const RenderSettings& s)
        : accel(std::move(a)),
          camera(std::move(cam)),
          materials(std::move(mats)),
          lights(std::move(ls), accel->scene(), materials),
          integrator(*accel, materials, lights, s.integrator),
          filter(s.filter, s.filter_width),
          shutter(s.shutter_curve),
          arena(s.threads > 0 ? s.threads : tbb::task_arena::automatic),
          width(camera.params().width),
          height(camera.params().height) {}
};

Renderer::Renderer(std::shared_ptr<const Accel> accel, Camera camera, MaterialTable materials,
                   std::vector<Light> lights, RenderSettings settings)
    : settings_(std::move(settings)) {
    if (!accel) throw std::invalid_argument("accel is null");
    if (settings_.samples < 1) throw std::invalid_argument("samples must be >= 1, got " + std::to_string(settings_.samples));
    if (settings_.integrator.max_bounces < 0)
        throw std::invalid_argument("max_bounces must be >= 0, got " + std::to_string(settings_.integrator.max_bounces));
    if (!(settings_.filter_width > 0.0f) || !std::isfinite(settings_.filter_width))
        throw std::invalid_argument("filter_width must be > 0, got " + std::to_string(settings_.filter_width));
    if (settings_.threads < 0) throw std::invalid_argument("threads must be >= 0");
    if (settings_.tile_size < 1) throw std::invalid_argument("tile_size must be >= 1");
    const CameraParams& cp = camera.params();
    if (cp.width < 1 || cp.height < 1) throw std::invalid_argument("camera width and height must be >= 1");
    impl_ = std::make_unique<Impl>(std::move(accel), std::move(camera), std::move(materials), std::move(lights), settings_);
    const size_t n = size_t(impl_->width) * size_t(impl_->height);
    impl_->rgba.assign(n * 4, 0.0f);
    if (settings_.aovs) {
        impl_->depth.assign(n, 0.0f);
        impl_->depth_n.assign(n, 0u);
        impl_->normal.assign(n * 3, 0.0f);
        impl_->albedo.assign(n * 3, 0.0f);
    }
}

Renderer::~Renderer() = default;

int Renderer::render_pass(int count) {
    const int s0 = samples_done_;
    const int s1 = std::min(settings_.samples, s0 + std::max(count, 0));
    if (s1 <= s0) return samples_done_;
    const auto t0 = std::chrono::steady_clock::now();
    Impl& im = *impl_;
    const int W = im.width, H = im.height, ts = settings_.tile_size;
    const int tx = (W + ts - 1) / ts, ty = (H + ts - 1) / ts;
    const bool aovs = settings_.aovs;
    im.arena.execute([&] {
        tbb::parallel_for(tbb::blocked_range<int>(0, tx * ty, 1), [&](const tbb::blocked_range<int>& r) {
            uint64_t rays = 0;
            for (int tile = r.begin(); tile != r.end(); ++tile) {
                const int x0 = (tile % tx) * ts, y0 = (tile / tx) * ts;
                const int x1 = std::min(W, x0 + ts), y1 = std::min(H, y0 + ts);
                for (int y = y0; y < y1; ++y) {      // y: row from the top
                    for (int x = x0; x < x1; ++x) {
                        const size_t px = size_t(y) * W + x;
                        const PixelSampler sampler(PixelSampler::pixel_hash(uint32_t(x), uint32_t(y), settings_.seed));
                        float* acc = &im.rgba[px * 4];
                        for (int s = s0; s < s1; ++s) {
                            const Sample2 uf = sampler.get2(uint32_t(s), dims::kFilter);
                            const Sample2 ut = sampler.get2(uint32_t(s), dims::kTime);
                            const float time = im.shutter.time(ut.x);
                            // Raster y counts from the bottom edge (Cycles); row y from the top.
                            const float rx = float(x) + 0.5f + im.filter.sample(uf.x);
                            const float ry = float(H - 1 - y) + 0.5f + im.filter.sample(uf.y);
                            const Ray ray = im.camera.generate_ray(rx, ry, time);
                            const PathSample ps = im.integrator.trace(ray, sampler, uint32_t(s));
                            rays += ps.rays;
                            acc[0] += ps.L.x; acc[1] += ps.L.y; acc[2] += ps.L.z; acc[3] += ps.alpha;
                            if (aovs && ps.hit) {
                                im.depth[px] += im.camera.depth(ps.first_position, time);
                                im.depth_n[px] += 1;
                                for (int c = 0; c < 3; ++c) {
                                    im.normal[px * 3 + c] += ps.first_normal[c];
                                    im.albedo[px * 3 + c] += ps.first_albedo[c];
                                }
                            }
                        }
                    }
                }
            }
            rays_.fetch_add(rays, std::memory_order_relaxed);
        });
    });
    samples_done_ = s1;
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return samples_done_;
}

RenderImages Renderer::resolve(bool with_aovs) const {
    const Impl& im = *impl_;
    RenderImages out;
    out.width = im.width;
    out.height = im.height;
    const size_t n = size_t(im.width) * im.height;
    out.combined.resize(n * 4);
    const float inv = samples_done_ > 0 ? 1.0f / float(samples_done_) : 0.0f;
    for (size_t i = 0; i < n * 4; ++i) out.combined[i] = im.rgba[i] * inv;
    if (with_aovs && settings_.aovs) {
        out.depth.resize(n);
        out.normal.resize(n * 3);
        out.albedo.resize(n * 3);
        for (size_t i = 0; i < n; ++i) {
            out.depth[i] = im.depth_n[i] ? im.depth[i] / float(im.depth_n[i]) : std::numeric_limits<float>::infinity();
            for (int c = 0; c < 3; ++c) {
                out.normal[i * 3 + c] = im.normal[i * 3 + c] * inv;
                out.albedo[i * 3 + c] = im.albedo[i * 3 + c] * inv;
            }
        }
    }
    return out;
}

void Renderer::render_all(const std::function<bool(float)>& progress) {
    while (samples_done_ < settings_.samples) {
        int count = 1;
        if (samples_done_ > 0 && seconds_ > 0.0) {
            const double per_sample = seconds_ / samples_done_;
            count = int(std::clamp(0.25 / per_sample, 1.0, 64.0));
        }
        render_pass(count);
        if (progress && !progress(float(samples_done_) / float(settings_.samples))) break;
    }
}

}  // namespace stbvh::render
