#pragma once
/// \file Time intervals (a one-dimensional box over shutter time).

#include <algorithm>

namespace stbvh {

/// A time range [lower, upper] within the normalized shutter [0, 1].
/// Node masks treat it as half-open [lower, upper) with an upper of 1 widened (see `contains_time`).
struct TimeRange {
    float lower = 0.0f, upper = 1.0f;

    constexpr TimeRange() = default;
    constexpr TimeRange(float lo, float hi) : lower(lo), upper(hi) {}
    /// Length of the range (0 if empty).
    constexpr float size() const { return upper > lower ? upper - lower : 0.0f; }
    /// Centre time.
    constexpr float center() const { return 0.5f * (lower + upper); }
    /// True if the range has positive length.
    constexpr bool is_empty() const { return !(upper > lower); }
    /// Half-open membership [lower, upper), except that an upper of exactly 1 includes t = 1.
    constexpr bool contains_time(float t) const { return lower <= t && (t < upper || (upper == 1.0f && t == 1.0f)); }
    friend constexpr bool operator==(TimeRange a, TimeRange b) { return a.lower == b.lower && a.upper == b.upper; }
};

/// Intersection of two ranges (may be empty).
constexpr TimeRange intersect(TimeRange a, TimeRange b) {
    return {std::max(a.lower, b.lower), std::min(a.upper, b.upper)};
}
/// Smallest range containing both.
constexpr TimeRange merge(TimeRange a, TimeRange b) {
    return {std::min(a.lower, b.lower), std::max(a.upper, b.upper)};
}

}  // namespace stbvh
