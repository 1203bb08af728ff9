// Cycles' adaptive sampling: schedule, convergence test and dilation (see the header).
#include "stbvh/render/adaptive_sampling.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace stbvh::render {

AdaptiveSchedule AdaptiveSchedule::from_settings(float threshold, int min_samples) {
    AdaptiveSchedule a;
    if (!(threshold > 0.0f)) return a;
    a.use = true;
    // Cycles: "Threshold 0.1 -> 32, 0.01 -> 64, 0.001 -> 128"; explicit values are raised to 4.
    a.min_samples = min_samples == 0 ? std::max(4, int(std::ceil(16.0f / std::pow(threshold, 0.3f))))
                                     : std::max(4, min_samples);
    // Cycles' "arbitrary factor that makes the threshold more similar to what it was before".
    a.threshold = threshold * 5.0f;
    a.step = 16;
    return a;
}

bool AdaptiveSchedule::check_after(int count) const {
    const int sample = count - 1;  // Cycles' need_filter takes the 0-based index of the last sample
    if (!use || sample <= min_samples) return false;
    return (sample & (step - 1)) == (step - 1);
}

int AdaptiveSchedule::next_check(int count) const {
    if (!use) return std::numeric_limits<int>::max();
    // Cycles' align_samples: the first check is at index (min_samples + 1) | (step - 1), then every step.
    const int first = ((min_samples + 1) | (step - 1)) + 1;
    if (count < first) return first;
    return (count | (step - 1)) + 1;
}

bool adaptive_pixel_converged(const float* I, const float* A, int samples, float threshold, bool bright_linear) {
    if (samples <= 0) return false;
    const float scale = 1.0f / float(samples);
    const float difference = (std::fabs(I[0] - A[0]) + std::fabs(I[1] - A[1]) + std::fabs(I[2] - A[2])) * scale;
    const float intensity = (I[0] + I[1] + I[2]) * scale;
    // Cycles 4.x: anything with R+G+B > 1 is highly exposed and is normalised by the intensity itself.
    const float normalize = bright_linear && intensity >= 1.0f ? intensity : std::sqrt(std::max(intensity, 0.0f));
    return difference / (0.0001f + normalize) < threshold;
}

void adaptive_dilate(std::vector<uint8_t>& c, int W, int H) {
    for (int y = 0; y < H; ++y) {  // film_adaptive_sampling_filter_x
        bool prev = false;
        for (int x = 0; x < W; ++x) {
            uint8_t& f = c[size_t(y) * W + x];
            if (!f) {
                if (x > 0 && !prev) c[size_t(y) * W + x - 1] = 0;
                prev = true;
            } else {
                if (prev) f = 0;
                prev = false;
            }
        }
    }
    for (int x = 0; x < W; ++x) {  // film_adaptive_sampling_filter_y
        bool prev = false;
        for (int y = 0; y < H; ++y) {
            uint8_t& f = c[size_t(y) * W + x];
            if (!f) {
                if (y > 0 && !prev) c[size_t(y - 1) * W + x] = 0;
                prev = true;
            } else {
                if (prev) f = 0;
                prev = false;
            }
        }
    }
}

}  // namespace stbvh::render
