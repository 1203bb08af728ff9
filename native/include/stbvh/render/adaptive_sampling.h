#pragma once
/// \file Cycles' adaptive sampling (intern/cycles/integrator/adaptive_sampling.cpp, scene/integrator.cpp,
/// kernel/film/adaptive_sampling.h): a half-sample buffer per pixel, the convergence test at fixed
/// sample counts, and the one-pixel x/y dilation of unconverged pixels.

#include <bit>
#include <cstdint>
#include <vector>

namespace stbvh::render {

/// The resolved schedule and threshold, as Cycles' Integrator::get_adaptive_sampling builds them.
struct AdaptiveSchedule {
    bool use = false;        ///< adaptive sampling on
    float threshold = 0.0f;  ///< the error bound the test compares against (5 x the user's threshold)
    int min_samples = 0;     ///< no check before this many samples (Cycles: at least 4)
    int step = 16;           ///< checks every `step` samples (a power of two)

    /// From the user's noise threshold (0 = off) and minimum samples (0 = Cycles' automatic:
    /// ceil(16 / threshold^0.3), at least 4).
    static AdaptiveSchedule from_settings(float threshold, int min_samples);
    /// True when the pixels are checked after `count` samples (Cycles' need_filter(count - 1)).
    bool check_after(int count) const;
    /// The smallest sample count > `count` after which a check happens (large when off).
    int next_check(int count) const;
};

/// True for the samples whose contribution the half buffer accumulates (Cycles' sample_is_class_A).
inline bool adaptive_half_sample(uint32_t sample) {
    return (std::popcount(sample & 0xaaaaaaaau) & 1) != 0;
}

/// Cycles' film_adaptive_sampling_convergence_check on one pixel: `sum` is the sum of all its
/// samples (RGB), `half` twice the sum of its half samples, `samples` its sample count.
/// `bright_linear`: Cycles 4.x's normalisation (R+G+B >= 1 divides by the intensity, not its root).
bool adaptive_pixel_converged(const float* sum, const float* half, int samples, float threshold, bool bright_linear);

/// Cycles' film_adaptive_sampling_filter_x then _y over a width x height image of flags
/// (1 = converged): every unconverged pixel makes its left/right, then up/down neighbours unconverged.
void adaptive_dilate(std::vector<uint8_t>& converged, int width, int height);

}  // namespace stbvh::render
