#pragma once
/// \file Building with a Python progress callback that can cancel (Scene.build(progress=...)).

#include <pybind11/pybind11.h>

#include <memory>

#include "stbvh/builder/build_config.h"
#include "stbvh/bvh/accel.h"

namespace stbvh::python {

/// Build `config.method` over `scene`. Without a callback (None) the build runs on this thread with the GIL
/// released. With one, `progress(fraction in [0, 1))` is called about every 50 ms with the GIL held; a
/// return value of False (not None) cancels the build, which then throws BuildCancelled. An exception from
/// the callback cancels the build and propagates once the build has stopped.
std::unique_ptr<Accel> build_watched(std::shared_ptr<const Scene> scene, BuildConfig config,
                                     const pybind11::object& progress);

}  // namespace stbvh::python
