#pragma once
/// \file Building with a Python progress callback that can cancel (Scene.build(progress=...)), and building
/// on a native thread that a caller polls (Scene.build_async).

#include <pybind11/pybind11.h>

#include <atomic>
#include <exception>
#include <memory>
#include <thread>

#include "stbvh/builder/build_config.h"
#include "stbvh/builder/build_progress.h"
#include "stbvh/bvh/accel.h"

namespace stbvh::python {

/// Build `config.method` over `scene`. Without a callback (None) the build runs on this thread with the GIL
/// released. With one, `progress(fraction in [0, 1))` is called about every 50 ms with the GIL held; a
/// return value of False (not None) cancels the build, which then throws BuildCancelled. An exception from
/// the callback cancels the build and propagates once the build has stopped.
std::unique_ptr<Accel> build_watched(std::shared_ptr<const Scene> scene, BuildConfig config,
                                     const pybind11::object& progress);

}  // namespace stbvh::python

namespace stbvh::python {

/// A build running on its own native thread, never touching Python: Scene.build_async's job. The
/// caller polls `done()` (Blender's main thread, between redraws) and takes `take()` once done; `cancel()`
/// stops it. The destructor cancels and joins, so a job dropped early never outlives what it builds.
class BuildJob {
   public:
    BuildJob(std::shared_ptr<const Scene> scene, BuildConfig config);
    ~BuildJob();
    BuildJob(const BuildJob&) = delete;
    BuildJob& operator=(const BuildJob&) = delete;
    /// Whether the build has ended (built, failed or cancelled).
    bool done() const { return done_.load(); }
    /// References placed in leaves over the expected total, in [0, 1).
    double fraction() const;
    /// Ask the build to stop and wait for it (call without the GIL).
    void cancel();
    /// Wait for the end (call without the GIL) and return the result once; rethrows the build's exception
    /// (BuildCancelled, std::invalid_argument, std::bad_alloc).
    std::unique_ptr<Accel> take();
    const std::shared_ptr<const Scene>& scene() const { return scene_; }
    const BuildConfig& config() const { return config_; }

   private:
    std::shared_ptr<const Scene> scene_;
    BuildConfig config_;
    BuildProgress watch_;
    std::atomic<bool> done_{false};
    std::unique_ptr<Accel> result_;
    std::exception_ptr error_;
    std::thread thread_;
};

}  // namespace stbvh::python
