#pragma once
/// \file The renderer's set-up from the checked Python arguments (render_binding.cpp), shared by the blocking
/// render (render_native) and the render session on a native thread (render_session.cpp).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <array>
#include <memory>
#include <optional>
#include <vector>

#include "stbvh/render/linear_texture_copy.h"
#include "stbvh/render/environment.h"
#include "stbvh/render/renderer.h"
#include "stbvh/render/texture.h"

namespace stbvh::python {

/// What a renderer is made of, converted from Python; `make_renderer` then reads the images and makes it, on
/// any thread and without the GIL (the render session does it on its own thread, so that reading textures
/// never blocks Blender's main thread).
struct RenderSetup {
    std::shared_ptr<const Accel> accel;
    render::CameraParams camera;  ///< width and height: the full image's
    std::vector<render::Affine> camera_transforms;
    render::MaterialTable materials;
    std::vector<render::Light> lights;
    std::vector<render::CornerNormals> normals;
    std::vector<render::TextureDesc> textures;
    bool linear_mips = false;  ///< Texture Filtering: linear copies and filtered lookups
    std::vector<render::CornerAttributes> uvs;  ///< UVs and corner attributes per geometry id
    std::optional<render::TextureDesc> environment;
    std::array<float, 9> environment_rotation{};
    render::RenderSettings settings;
    int width = 0, height = 0;
    double pass_seconds = 0.0;     ///< the longest a pass may take before the caller looks again
    double texture_seconds = 0.0;  ///< reading the images and finding or making their linear copies (make_renderer)
    render::LinearCopyTimes copies_before;  ///< the process's linear-copy counters before make_renderer

    /// Read the images and make the renderer (once: the parts are moved into it). Throws std::invalid_argument
    /// naming a bad image or setting, std::bad_alloc when out of memory.
    std::unique_ptr<render::Renderer> make_renderer();
    /// A renderer of one sample at `width` x `height` without AOVs (the viewport's coarse first passes, Cycles'
    /// start resolution divider); the parts are copied, so make_renderer() can follow. Throws as it does.
    std::unique_ptr<render::Renderer> make_preview_renderer(int width, int height) const;
};

/// Convert render_native's arguments (checked by stbvh/rendering.py); ValueError or MemoryError (the
/// render's memory estimate over the limit) on what is wrong. Call with the GIL held.
RenderSetup setup_render(const pybind11::object& accel, const pybind11::dict& camera, const pybind11::object& transforms,
                         const pybind11::object& base_color, const pybind11::object& emission,
                         const pybind11::object& light_rows, const pybind11::dict& settings,
                         const pybind11::object& shutter_curve, const pybind11::object& normals,
                         const pybind11::object& closures, const pybind11::object& textures,
                         const pybind11::object& uvs, const pybind11::object& environment,
                         const pybind11::object& attributes);

/// Samples for the next pass: about `pass_seconds` of work at the throughput so far (1 to begin with).
int samples_per_pass(const render::Renderer& r, double pass_seconds);

/// A float image [h, w] or [h, w, c] copied from `v` (h * w * c values; ValueError otherwise).
pybind11::array_t<float> to_array(const std::vector<float>& v, int h, int w, int c);

}  // namespace stbvh::python
