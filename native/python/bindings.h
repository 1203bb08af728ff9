#pragma once
/// \file Shared declarations of the pybind11 module `stbvh._native` (one binding file per area).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <memory>
#include <stdexcept>
#include <string>

#include "stbvh/builder/build_config.h"
#include "stbvh/bvh/accel.h"

namespace stbvh::python {

/// What Python holds for a built acceleration structure: the accel keeps its scene alive.
struct AccelHandle {
    std::shared_ptr<const Accel> accel;
    int threads = 0;  ///< default thread count for queries (0 = all)
};

/// Raised in Python as `stbvh.Cancelled` when a progress callback stopped a build.
struct Cancelled : std::runtime_error {
    using std::runtime_error::runtime_error;
};
/// Memory limits (memory_guard.cpp). The default limit of Scene.build is this fraction of physical memory.
inline constexpr double kDefaultMemoryFraction = 0.5;
/// Half of physical memory (0 if unknown = no limit).
size_t default_memory_limit();
/// The memory_limit keyword: None = default, 0 = no limit, else bytes; ValueError otherwise.
size_t read_memory_limit(const pybind11::object& value);
/// Raise MemoryError (estimate and limit in the message) if the scene's own arrays plus the build's estimated bytes
/// exceed `limit` (0 = no limit).
void check_build_memory(const Scene& scene, const BuildConfig& config, size_t limit);
/// Raise MemoryError if a render's scene arrays + acceleration structure + film exceed `limit` (0 = no limit).
void check_render_memory(const Accel& accel, int width, int height, bool aovs, bool denoising_features, size_t limit);
/// Raise MemoryError naming `phase` (call with the GIL held, from a std::bad_alloc handler).
[[noreturn]] void raise_out_of_memory(const std::string& phase);

/// Scene, build, Accel, intersect, occluded (module.cpp).
void bind_accel(pybind11::module_& m);
/// Renderer, camera, film, image output (render_binding.cpp).
void bind_render(pybind11::module_& m);
/// A progressive render on a native thread that Python polls (render_session.cpp).
void bind_render_session(pybind11::module_& m);
/// OpenImageDenoise's C API on one image, as the render session denoises (oidn_binding.cpp).
void bind_oidn(pybind11::module_& m);

}  // namespace stbvh::python
