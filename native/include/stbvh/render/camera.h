#pragma once
/// \file Blender/Cycles camera: perspective and orthographic projection with sensor fit, lens shift,
/// pixel aspect and planar clipping (Cycles 3.4 `blender_camera_viewplane`), and camera motion as a
/// transform per step over the shutter, interpolated decomposed (slerp rotations).

#include <algorithm>
#include <cmath>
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
    // Depth of field (Cycles `blender_camera_sync`): off while aperture_size is 0.
    float aperture_size = 0.0f;      ///< aperture radius in scene units: lens/(2 fstop) (ortho: 1/(2 fstop))
    float focus_distance = 10.0f;    ///< distance of the plane in focus along the view axis
    int aperture_blades = 0;         ///< 0 = round, else polygon corners (>= 3)
    float aperture_rotation = 0.0f;  ///< polygon rotation in radians
    float aperture_ratio = 1.0f;     ///< anamorphic ratio: the bokeh's x is divided by it
};

/// A point on the aperture (unit size) for uniform u: the disk, or a regular polygon with
/// `blades` corners (Cycles `camera_sample_aperture` / `regular_polygon_sample`).
inline void sample_aperture(int blades, float rotation, float inv_ratio, float ux, float uy, float& px, float& py) {
    if (blades < 3) {
        const float ox = 2.0f * ux - 1.0f, oy = 2.0f * uy - 1.0f;
        if (ox == 0.0f && oy == 0.0f) { px = py = 0.0f; }
        else if (std::fabs(ox) > std::fabs(oy)) {
            const float th = float(M_PI / 4) * (oy / ox);
            px = ox * std::cos(th); py = ox * std::sin(th);
        } else {
            const float th = float(M_PI / 2) - float(M_PI / 4) * (ox / oy);
            px = oy * std::cos(th); py = oy * std::sin(th);
        }
    } else {
        const int corner = std::min(int(ux * float(blades)), blades - 1);
        float u = ux * float(blades) - float(corner);
        u = std::sqrt(u);
        const float v = uy * u;
        u = 1.0f - u;
        const float angle = float(M_PI) / float(blades);
        const float x = (u + v) * std::cos(angle), y = (u - v) * std::sin(angle);
        const float rot = rotation + float(corner) * 2.0f * angle;
        const float cr = std::cos(rot), sr = std::sin(rot);
        px = cr * x - sr * y;
        py = sr * x + cr * y;
    }
    px *= inv_ratio;
}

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
    /// planar clip depths. `lens` (uniform in [0, 1)^2) picks the point on the aperture when depth
    /// of field is on: rays from it converge on the plane at focus_distance (Cycles camera.h).
    Ray generate_ray(float raster_x, float raster_y, float time, float lens_u = 0.5f, float lens_v = 0.5f) const {
        const Affine m = transform_at(time);
        const Vec3f p = plane_point(raster_x, raster_y);
        Vec3f org_c, dir_c;  // camera space (looking down -Z)
        if (params_.type == CameraType::Perspective) {
            org_c = Vec3f(0.0f);
            dir_c = p;  // z = -1
        } else {
            org_c = Vec3f(p.x, p.y, 0.0f);
            dir_c = Vec3f(0.0f, 0.0f, -1.0f);
        }
        if (params_.aperture_size > 0.0f) {
            float ax, ay;
            sample_aperture(params_.aperture_blades, params_.aperture_rotation, 1.0f / params_.aperture_ratio, lens_u,
                            lens_v, ax, ay);
            const Vec3f focus = org_c + dir_c * params_.focus_distance;  // dir_c.z = -1: depth focus_distance
            org_c = org_c + Vec3f(ax * params_.aperture_size, ay * params_.aperture_size, 0.0f);
            dir_c = focus - org_c;
        }
        Ray r;
        r.time = time;
        r.org = m.point(org_c);
        const float len = length(dir_c);
        r.dir = normalize(m.vector(dir_c));
        // Planar clipping: depth = t * |dir_c.z| / |dir_c| along the unit direction.
        const float depth_per_t = std::fabs(dir_c.z) / len;
        r.tnear = params_.clip_start / depth_per_t;
        r.tfar = params_.clip_end / depth_per_t;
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
