#pragma once
/// \file Embree 3 as an outside peer: the same stbvh::Scene built as an Embree scene with multi-segment
/// motion blur (rtcSetGeometryTimeStepCount / rtcSetGeometryTimeRange), its memory measured through
/// rtcSetDeviceMemoryMonitorFunction, and single-ray queries returning stbvh::Hit.
///
/// Used only in tests (the agreement oracle) and benchmarks (the peer); never in the renderer.
///
/// Mapping of an stbvh geometry to Embree geometries:
/// - triangles -> RTC_GEOMETRY_TYPE_TRIANGLE; vertex buffers of every step shared with the scene (the last
///   step, and the index buffer, are copied so that Embree's 16-byte loads past the end stay in bounds);
/// - curves -> RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE with FLOAT4 (xyz, radius) vertices per step and one
///   index (first vertex) per segment; segments whose two vertices are not consecutive get their own
///   vertex pair. Embree's round linear curve differs from stbvh's round cone slightly at joints and caps;
/// - Embree allows at most RTC_MAX_TIME_STEP_COUNT (129) steps: longer motions are split into several
///   Embree geometries over consecutive sub-ranges of the lifetime (each sharing the boundary step), all
///   reported with the stbvh geometry id. The segment rule is piecewise linear and continuous, so the
///   surface is the same (up to rounding of the local time);
/// - static geometry living only part of the shutter gets 2 identical steps, because Embree's static BVH
///   ignores time ranges; static geometry living the whole shutter stays static.

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "stbvh/math/ray.h"
#include "stbvh/motion/scene.h"

namespace stbvh::bench {

/// Settings of the Embree peer.
struct EmbreePeerOptions {
    bool robust = false;            ///< RTC_SCENE_FLAG_ROBUST (watertight-ish intersectors); default flags: NONE
    RTCBuildQuality quality = RTC_BUILD_QUALITY_MEDIUM;  ///< Embree's default build quality
    std::string device_config;      ///< rtcNewDevice config string (e.g. "threads=1,verbose=1")
    uint32_t max_steps_per_geometry = 129;  ///< split longer motions (RTC_MAX_TIME_STEP_COUNT)
};

/// Figures of the Embree build.
struct EmbreePeerStats {
    double build_seconds = 0.0;  ///< wall time of rtcCommitScene
    size_t bytes = 0;            ///< bytes Embree holds after the commit (memory monitor; shared buffers not counted)
    size_t peak_bytes = 0;       ///< largest bytes Embree held during the build
    size_t copied_bytes = 0;     ///< vertex/index copies this peer made for Embree (not in `bytes`)
    size_t embree_geometries = 0;///< Embree geometries created (chunks of long motions count separately)
};

/// An Embree 3 scene over an stbvh::Scene. Not copyable; queries are thread-safe.
class EmbreePeer {
   public:
    explicit EmbreePeer(std::shared_ptr<const Scene> scene, const EmbreePeerOptions& options = {})
        : scene_(std::move(scene)) {
        device_ = rtcNewDevice(options.device_config.empty() ? nullptr : options.device_config.c_str());
        if (!device_) throw std::runtime_error("embree: rtcNewDevice failed (error " +
                                               std::to_string(int(rtcGetDeviceError(nullptr))) + ")");
        rtcSetDeviceErrorFunction(device_, &EmbreePeer::on_error, this);
        rtcSetDeviceMemoryMonitorFunction(device_, &EmbreePeer::on_memory, this);
        rtc_scene_ = rtcNewScene(device_);
        rtcSetSceneFlags(rtc_scene_, options.robust ? RTC_SCENE_FLAG_ROBUST : RTC_SCENE_FLAG_NONE);
        rtcSetSceneBuildQuality(rtc_scene_, options.quality);
        const uint32_t max_steps = std::max(2u, std::min(options.max_steps_per_geometry, uint32_t(RTC_MAX_TIME_STEP_COUNT)));
        for (uint32_t gid = 0; gid < scene_->geometries.size(); ++gid) add_geometry(gid, max_steps);
        check_error("adding geometries");
        const auto t0 = std::chrono::steady_clock::now();
        rtcCommitScene(rtc_scene_);
        stats_.build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        check_error("rtcCommitScene");
        stats_.bytes = size_t(std::max<int64_t>(0, current_bytes_.load()));
        stats_.peak_bytes = size_t(std::max<int64_t>(0, peak_bytes_.load()));
        stats_.embree_geometries = geom_map_.size();
        for (const auto& c : copies_) stats_.copied_bytes += c.size() * sizeof(float);
    }
    ~EmbreePeer() {
        if (rtc_scene_) rtcReleaseScene(rtc_scene_);
        if (device_) rtcReleaseDevice(device_);
    }
    EmbreePeer(const EmbreePeer&) = delete;
    EmbreePeer& operator=(const EmbreePeer&) = delete;

    /// Closest hit (rtcIntersect1); fills geom_id (stbvh id), prim_id, t, u, v, Ng (Embree's, unnormalized).
    bool intersect(const Ray& ray, Hit& hit) const {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRayHit rh;
        to_rtc(ray, rh.ray);
        rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.primID = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
        rtcIntersect1(rtc_scene_, &ctx, &rh);
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
            hit = Hit{};
            return false;
        }
        hit.t = rh.ray.tfar;
        hit.u = rh.hit.u;
        hit.v = rh.hit.v;
        hit.geom_id = geom_map_[rh.hit.geomID];
        hit.prim_id = rh.hit.primID;
        hit.Ng = Vec3f(rh.hit.Ng_x, rh.hit.Ng_y, rh.hit.Ng_z);
        return true;
    }
    /// Any hit (rtcOccluded1).
    bool occluded(const Ray& ray) const {
        RTCIntersectContext ctx;
        rtcInitIntersectContext(&ctx);
        RTCRay r;
        to_rtc(ray, r);
        rtcOccluded1(rtc_scene_, &ctx, &r);
        return r.tfar < 0.0f;  // Embree sets tfar = -inf on a hit
    }
    /// Figures of the build.
    const EmbreePeerStats& stats() const { return stats_; }
    /// The stbvh scene this peer was built over.
    const Scene& scene() const { return *scene_; }
    /// The Embree scene handle (for tests that want to call Embree directly).
    RTCScene rtc_scene() const { return rtc_scene_; }

   private:
    static void to_rtc(const Ray& ray, RTCRay& r) {
        r.org_x = ray.org.x; r.org_y = ray.org.y; r.org_z = ray.org.z;
        r.dir_x = ray.dir.x; r.dir_y = ray.dir.y; r.dir_z = ray.dir.z;
        r.tnear = ray.tnear;
        r.tfar = ray.tfar;
        r.time = ray.time;
        r.mask = 0xFFFFFFFFu;
        r.id = 0;
        r.flags = 0;
    }

    /// Keep a float copy alive for Embree and return its data (padded by 4 floats for 16-byte loads).
    float* keep(std::vector<float> v) {
        v.resize(v.size() + 4, 0.0f);
        copies_.push_back(std::move(v));
        return copies_.back().data();
    }

    void add_geometry(uint32_t gid, uint32_t max_steps) {
        const MotionGeometry& g = scene_->geometries[gid];
        if (g.num_prims == 0) return;
        if (g.steps == 1) {
            const bool full = g.time_range.lower <= 0.0f && g.time_range.upper >= 1.0f;
            add_chunk(gid, 0, full ? 1 : 2, g.time_range, /*repeat_static=*/!full);
            return;
        }
        // Chunks of at most max_steps steps over consecutive sub-ranges; chunk c covers steps [k0, k1].
        const uint32_t segs = g.segments(), max_segs = max_steps - 1;
        const uint32_t chunks = (segs + max_segs - 1) / max_segs;
        for (uint32_t c = 0; c < chunks; ++c) {
            const uint32_t k0 = c * max_segs, k1 = std::min(segs, k0 + max_segs);
            auto step_time = [&](uint32_t k) {
                if (k == 0) return g.time_range.lower;
                if (k == segs) return g.time_range.upper;
                return g.time_range.lower + float(k) * (g.time_range.upper - g.time_range.lower) / float(segs);
            };
            add_chunk(gid, k0, k1 - k0 + 1, TimeRange(step_time(k0), step_time(k1)), false);
        }
    }

    /// One Embree geometry over global steps [k0, k0 + steps) of stbvh geometry `gid`, living in `range`.
    /// `repeat_static`: a static geometry given `steps` identical time steps.
    void add_chunk(uint32_t gid, uint32_t k0, uint32_t steps, TimeRange range, bool repeat_static) {
        const MotionGeometry& g = scene_->geometries[gid];
        const uint32_t V = g.num_vertices;
        RTCGeometry geom;
        if (g.type == GeometryType::Triangles) {
            geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE);
            rtcSetGeometryTimeStepCount(geom, steps);
            for (uint32_t k = 0; k < steps; ++k) {
                const uint32_t gk = repeat_static ? 0 : k0 + k;
                const float* src = &g.positions[size_t(gk) * V].x;
                if (gk + 1 == g.steps) {  // the last step of the array: copy with padding
                    src = keep(std::vector<float>(src, src + size_t(V) * 3));
                }
                rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, k, RTC_FORMAT_FLOAT3, src, 0,
                                           3 * sizeof(float), V);
            }
            std::vector<float> idx(size_t(g.num_prims) * 3);
            std::memcpy(idx.data(), g.indices.data(), idx.size() * sizeof(uint32_t));
            rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, keep(std::move(idx)), 0,
                                       3 * sizeof(uint32_t), g.num_prims);
        } else {
            geom = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_ROUND_LINEAR_CURVE);
            rtcSetGeometryTimeStepCount(geom, steps);
            bool consecutive = true;
            for (uint32_t p = 0; p < g.num_prims && consecutive; ++p)
                consecutive = g.vertex(p, 1) == g.vertex(p, 0) + 1;
            // Vertex order of the Embree buffer: the stbvh vertices, or one pair per segment.
            const uint32_t EV = consecutive ? V : 2 * g.num_prims;
            auto src_vertex = [&](uint32_t ev) { return consecutive ? ev : g.vertex(ev / 2, ev % 2); };
            for (uint32_t k = 0; k < steps; ++k) {
                const uint32_t gk = repeat_static ? 0 : k0 + k;
                std::vector<float> v4(size_t(EV) * 4);
                for (uint32_t ev = 0; ev < EV; ++ev) {
                    const uint32_t v = src_vertex(ev);
                    const Vec3f& p = g.position(gk, v);
                    v4[4 * ev + 0] = p.x; v4[4 * ev + 1] = p.y; v4[4 * ev + 2] = p.z;
                    v4[4 * ev + 3] = g.radius(gk, v);
                }
                rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_VERTEX, k, RTC_FORMAT_FLOAT4, keep(std::move(v4)), 0,
                                           4 * sizeof(float), EV);
            }
            std::vector<float> idx(g.num_prims);
            for (uint32_t p = 0; p < g.num_prims; ++p) {
                const uint32_t first = consecutive ? g.vertex(p, 0) : 2 * p;
                std::memcpy(&idx[p], &first, sizeof(uint32_t));
            }
            rtcSetSharedGeometryBuffer(geom, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT, keep(std::move(idx)), 0,
                                       sizeof(uint32_t), g.num_prims);
        }
        if (steps > 1) rtcSetGeometryTimeRange(geom, range.lower, range.upper);
        rtcCommitGeometry(geom);
        const uint32_t rtc_id = rtcAttachGeometry(rtc_scene_, geom);
        rtcReleaseGeometry(geom);
        if (geom_map_.size() <= rtc_id) geom_map_.resize(rtc_id + 1, kInvalidId);
        geom_map_[rtc_id] = gid;
    }

    void check_error(const char* where) {
        const RTCError e = rtcGetDeviceError(device_);
        if (e != RTC_ERROR_NONE || !error_.empty())
            throw std::runtime_error(std::string("embree error while ") + where + ": code " + std::to_string(int(e)) +
                                     " " + error_);
    }
    static void on_error(void* self, RTCError code, const char* str) {
        static_cast<EmbreePeer*>(self)->error_ += std::string(str ? str : "") + " (" + std::to_string(int(code)) + "); ";
    }
    static bool on_memory(void* self_ptr, ssize_t bytes, bool /*post*/) {
        auto* self = static_cast<EmbreePeer*>(self_ptr);
        const int64_t now = self->current_bytes_.fetch_add(int64_t(bytes)) + int64_t(bytes);
        int64_t peak = self->peak_bytes_.load();
        while (now > peak && !self->peak_bytes_.compare_exchange_weak(peak, now)) {}
        return true;
    }

    std::shared_ptr<const Scene> scene_;
    RTCDevice device_ = nullptr;
    RTCScene rtc_scene_ = nullptr;
    std::vector<uint32_t> geom_map_;           ///< Embree geometry id -> stbvh geometry id
    std::vector<std::vector<float>> copies_;   ///< buffers this peer owns (Embree shares them)
    std::atomic<int64_t> current_bytes_{0}, peak_bytes_{0};
    std::string error_;
    EmbreePeerStats stats_;
};

}  // namespace stbvh::bench
