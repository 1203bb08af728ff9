#pragma once
/// \file Progressive renderer: passes of a few samples per pixel over tiles in parallel (TBB, in a
/// task arena of `threads`), accumulating into a film. Each pixel sums its samples in sample-index
/// order, so the image for a seed does not depend on the thread count or the pass sizes.
/// With an adaptive threshold, Cycles' adaptive sampling stops converged pixels: the whole image is
/// checked after fixed sample counts (never at pass boundaries), so that guarantee still holds.

#include <atomic>
#include <cstdint>
#include <functional>
#include <limits>
#include <memory>
#include <vector>

#include "stbvh/render/adaptive_sampling.h"
#include "stbvh/render/camera.h"
#include "stbvh/render/film_filter.h"
#include "stbvh/render/integrator.h"
#include "stbvh/render/shutter.h"

namespace stbvh::render {

/// Everything that defines a render besides the acceleration structure.
struct RenderSettings {
    int samples = 16;                  ///< samples per pixel (with adaptive sampling: the most a pixel gets)
    /// Cycles' Noise Threshold (> 0: adaptive sampling on; 0 = off, every pixel gets `samples`)
    float adaptive_threshold = 0.0f;
    int adaptive_min_samples = 0;      ///< Cycles' Min Samples: 0 = automatic (ceil(16 / threshold^0.3)), at least 4
    /// Cycles 4.x's error normalisation: a pixel with R+G+B >= 1 divides its error by the intensity,
    /// not by its square root (false: Cycles 3.x, always the square root)
    bool adaptive_bright_linear = false;
    double time_limit = 0.0;           ///< Cycles' Time Limit: seconds of render passes, 0 = none
    uint32_t seed = 0;                 ///< sampler seed
    int threads = 0;                   ///< 0 = all hardware threads
    FilterType filter = FilterType::BlackmanHarris;
    float filter_width = 1.5f;         ///< pixels (ignored by box, which is 1 wide as in Blender)
    std::vector<float> shutter_curve;  ///< empty = uniform shutter
    bool rolling_shutter = false;      ///< Cycles' TOP rolling shutter: rows read out top to bottom
    float rolling_shutter_duration = 0.1f;  ///< 0 = pure rolling, 1 = no rolling effect (Cycles' blend)
    bool aovs = false;                 ///< also accumulate depth, normal, albedo
    bool texture_differentials = true; ///< texture lookups filter over the pixel footprint (MIP level); false: finest level
    int tile_size = 16;                ///< pixels per tile side
    IntegratorSettings integrator;
};

/// The film in resolved form: rows top-down.
struct RenderImages {
    int width = 0, height = 0;    ///< pixels
    std::vector<float> combined;  ///< [h][w][4] linear RGBA
    std::vector<float> depth;     ///< [h][w] mean planar camera depth of hitting samples (inf where none)
    std::vector<float> normal;    ///< [h][w][3] mean world-space normal of the first hits (facing the camera)
    std::vector<float> albedo;    ///< [h][w][3] mean first-hit albedo (0 for misses)
    /// [h][w][3] Cycles' Denoising Albedo, mean over the samples (with integrator.denoising_features)
    std::vector<float> denoising_albedo;
    /// [h][w][3] Cycles' Denoising Normal, mean over the samples: camera space, x right, y up, z forward
    /// (the camera in the middle of the shutter), so a surface facing the camera has z < 0
    std::vector<float> denoising_normal;
    std::vector<float> sample_count;  ///< [h][w] samples each pixel got (Cycles' Sample Count pass)
};

/// A progressive render in progress.
class Renderer {
   public:
    /// Validates settings (throws std::invalid_argument) and allocates the film.
    /// `normals`: optional corner shading normals per geometry id (validated by the caller).
    /// `textures` and `uvs` (per geometry id, [prims][3][2]) feed textured material parameters.
    Renderer(std::shared_ptr<const Accel> accel, Camera camera, MaterialTable materials, std::vector<Light> lights,
             RenderSettings settings, std::vector<CornerNormals> normals = {}, TextureSet textures = {},
             std::vector<CornerAttributes> uvs = {}, std::shared_ptr<const EnvironmentMap> environment = nullptr);
    /// Frees the film.
    ~Renderer();

    /// Bring every tile to `samples_done() + count` samples per pixel (capped at the target), tile
    /// by tile in parallel. Once `max_seconds` have passed, tiles not yet started are left for the
    /// next call (at least one tile is always rendered), so a call returns promptly even when one
    /// sample of the whole image takes long. `stop`, when given and set (from any thread), ends the
    /// call the same way: tiles not yet started are left. Returns true when that sample count is complete.
    bool render_pass(int count, double max_seconds = std::numeric_limits<double>::infinity(),
                     const std::atomic<bool>* stop = nullptr);
    /// Samples per pixel that every pixel has (the minimum over tiles; a tile whose pixels have all
    /// converged counts as done: the target).
    int samples_done() const { return samples_done_; }
    /// True when nothing is left to render: every pixel has its target or has converged, or the
    /// time limit has passed.
    bool finished() const;
    /// Fraction of all pixel samples of the target done so far (a converged pixel counts as done;
    /// 1 once finished).
    double progress() const;
    /// Pixels not yet converged (all of them without adaptive sampling, until the target is reached).
    size_t active_pixels() const;
    /// Target samples per pixel.
    int samples_target() const { return settings_.samples; }
    /// Resolve the film (mean of samples so far). `with_aovs` also fills the AOV images and the
    /// denoising features (each when the settings asked for them).
    RenderImages resolve(bool with_aovs) const;
    /// Rays traced so far (camera, bounce and shadow rays).
    uint64_t rays_traced() const { return rays_.load(); }
    /// Threads the render uses (the task arena's concurrency).
    int concurrency() const;
    /// Seconds spent in render passes.
    double seconds() const { return seconds_; }
    /// Render until finished() in passes; `progress(fraction)` after each pass may return
    /// false to stop. For C++ callers (tools, tests).
    void render_all(const std::function<bool(float)>& progress = {});

   private:
    struct Impl;
    std::shared_ptr<const EnvironmentMap> environment_;  ///< world map the lights point to
    std::unique_ptr<Impl> impl_;
    RenderSettings settings_;
    int samples_done_ = 0;
    int round_end_ = 0;  ///< sample count the current round of tiles is brought to
    bool time_up_ = false;  ///< the time limit has passed
    /// After a round reaching a check count: Cycles' convergence test and dilation over the image.
    void adaptive_check(int count);
    std::atomic<uint64_t> rays_{0};
    double seconds_ = 0.0;
};

}  // namespace stbvh::render
