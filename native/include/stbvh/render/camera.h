#pragma once
/// \file Blender/Cycles camera: perspective and orthographic projection with sensor fit, lens shift,
/// pixel aspect and planar clipping (Cycles 3.4 `blender_camera_viewplane`), and camera motion as a
/// transform per step over the shutter, interpolated decomposed (slerp rotations).

#include <stdexcept>
#include <vector>

#include "stbvh/math/ray.h"
#include "stbvh/render/transform.h"

namespace stbvh::render {

/// Projection type.
enum class CameraType { Perspective, Orthographic };
/// Which sensor side the frame fits (Blender `sensor_fit`).
enum class SensorFit { Auto, Horizontal, Vertical };

/// The camera settings of a Blender camera plus the render resolution.
struct CameraParams {
    CameraType type = CameraType::Perspective;
    float lens_mm = 50.0f;        ///< focal length (perspective)
    float sensor_width = 36.0f;   ///< mm
    float sensor_height = 24.0f;  ///< mm (used by VERTICAL fit only, as in Blender)
    SensorFit sensor_fit = SensorFit::Auto;
    float shift_x = 0.0f, shift_y = 0.0f;  ///< lens shift in units of the fitted frame side
    float clip_start = 0.1f, clip_end = 100.0f;  ///< planar clipping depths
    float ortho_scale = 6.0f;                    ///< frame size of the fitted side (orthographic)
    int width = 64, height = 64;                 ///< pixels
    float pixel_aspect_x = 1.0f, pixel_aspect_y = 1.0f;
};

/// A camera with motion: `steps` camera-to-world transforms (Blender convention: the camera looks
/// down its local -Z with +Y up) equidistant over the shutter [0, 1]. Scale is dropped, as Cycles does.
class Camera {
   public:
    /// Build from parameters and at least one transform; throws std::invalid_argument otherwise.
    Camera(const CameraParams& params, const std::vector<Affine>& transforms) : params_(params) {
        if (transforms.empty()) throw std::invalid_argument("camera needs at least one transform");
        for (const Affine& a : transforms) {
            DecomposedTransform d = DecomposedTransform::from(a);
            d.scale = Vec3f(1.0f);
            steps_.push_back(d);
        }
        const float X = float(params.width) * params.pixel_aspect_x;
        const float Y = float(params.height) * params.pixel_aspect_y;
        const bool horizontal = params.sensor_fit == SensorFit::Horizontal ||
                                (params.sensor_fit == SensorFit::Auto && X > Y);
        const float sensor = params.sensor_fit == SensorFit::Vertical ? params.sensor_height : params.sensor_width;
        float hx, hy;  // half extents in units of the fitted side
        if (horizontal) { hx = 0.5f; hy = 0.5f * Y / X; }
        else { hx = 0.5f * X / Y; hy = 0.5f; }
        const float k = params.type == CameraType::Perspective ? sensor / params.lens_mm : params.ortho_scale;
        x0_ = (-hx + params.shift_x) * k; x1_ = (hx + params.shift_x) * k;
        y0_ = (-hy + params.shift_y) * k; y1_ = (hy + params.shift_y) * k;
    }

    /// The parameters it was built from.
    const CameraParams& params() const { return params_; }

    /// Camera-to-world transform at shutter time t in [0, 1].
    Affine transform_at(float t) const {
        if (steps_.size() == 1) return steps_[0].compose();
        const float s = t * float(steps_.size() - 1);
        const float maxi = float(steps_.size() - 2);
        float i = std::floor(s);
        i = i < 0.0f ? 0.0f : (i > maxi ? maxi : i);
        return interpolate(steps_[size_t(i)], steps_[size_t(i) + 1], s - i).compose();
    }

    /// Point on the camera-space image plane (z = -1 for perspective; the near plane's x, y for
    /// orthographic) for a raster position (x right, y up from the bottom edge, in pixels).
    Vec3f plane_point(float raster_x, float raster_y) const {
        const float u = raster_x / float(params_.width), v = raster_y / float(params_.height);
        return {x0_ + u * (x1_ - x0_), y0_ + v * (y1_ - y0_), -1.0f};
    }

    /// World-space ray through a raster position at time t: unit direction, tnear/tfar at the
    /// planar clip depths.
    Ray generate_ray(float raster_x, float raster_y, float time) const {
        const Affine m = transform_at(time);
        const Vec3f p = plane_point(raster_x, raster_y);
        Ray r;
        r.time = time;
        if (params_.type == CameraType::Perspective) {
            const float len = length(p);
            r.org = m.column(3);
            r.dir = normalize(m.vector(p));
            r.tnear = params_.clip_start * len;
            r.tfar = params_.clip_end * len;
        } else {
            r.org = m.point(Vec3f(p.x, p.y, 0.0f));
            r.dir = normalize(m.vector(Vec3f(0.0f, 0.0f, -1.0f)));
            r.tnear = params_.clip_start;
            r.tfar = params_.clip_end;
        }
        return r;
    }

    /// Planar depth (distance along the camera's -Z) of a world point at time t.
    float depth(Vec3f p, float time) const {
        const Affine m = transform_at(time);
        const Vec3f fwd = normalize(m.column(2));
        return -dot(p - m.column(3), fwd);
    }

   private:
    CameraParams params_;
    std::vector<DecomposedTransform> steps_;
    float x0_ = -1, x1_ = 1, y0_ = -1, y1_ = 1;
};

}  // namespace stbvh::render
