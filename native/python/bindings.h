#pragma once
/// \file Shared declarations of the pybind11 module `stbvh._native` (one binding file per area).

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <memory>
#include <stdexcept>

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

/// Scene, build, Accel, intersect, occluded (module.cpp).
void bind_accel(pybind11::module_& m);
/// Renderer, camera, film, image output (render_binding.cpp).
void bind_render(pybind11::module_& m);

}  // namespace stbvh::python
