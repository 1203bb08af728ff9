#pragma once
/// \file What a running build shares with whoever watches it: how far it is, and a request to stop.

#include <atomic>
#include <cstddef>
#include <stdexcept>

namespace stbvh {

/// Progress of one build: primitive references placed in leaves so far, and a cancel request that the
/// builder checks at every inner node. Owned by the watcher; the build only holds a pointer (BuildConfig).
struct BuildProgress {
    std::atomic<size_t> prims_done{0};  ///< references written to leaves (temporal splits duplicate some)
    std::atomic<bool> cancel{false};    ///< set by the watcher; the build then throws BuildCancelled
};

/// Thrown out of a build whose BuildProgress::cancel was set; nothing of the partial tree survives.
struct BuildCancelled : std::runtime_error {
    BuildCancelled() : std::runtime_error("build cancelled") {}
};

}  // namespace stbvh
