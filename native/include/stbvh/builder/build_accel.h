#pragma once
/// \file Entry point: build the acceleration structure a config asks for.

#include <memory>

#include "stbvh/builder/build_config.h"
#include "stbvh/bvh/accel.h"

namespace stbvh {

/// Build an acceleration structure of `config.method` over `scene` (validated by the caller).
/// Throws std::invalid_argument for bad settings; never aborts.
std::unique_ptr<Accel> build_accel(std::shared_ptr<const Scene> scene, const BuildConfig& config);

}  // namespace stbvh
