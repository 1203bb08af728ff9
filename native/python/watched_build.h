#pragma once
/// \file Building with a Python progress callback that can cancel (Scene.build(progress=...)), and building
/// on a native thread that a caller polls (Scene.build_async).

#include <pybind11/pybind11.h>

#include <atomic>
#include <exception>
#include <memory>
#include <thread>
#include <vector>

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

/// Builds running one after another on their own native thread, never touching Python: Scene.build_async's
/// and build_batch_async's job. The caller polls `done()` (Blender's main thread, between redraws) and takes
/// `take()` once done; `cancel()` stops it. The destructor cancels and joins, so a job dropped early never
/// outlives what it builds.
class BuildJob {
   public:
    BuildJob(std::vector<std::shared_ptr<const Scene>> scenes, BuildConfig config);
    ~BuildJob();
    BuildJob(const BuildJob&) = delete;
    BuildJob& operator=(const BuildJob&) = delete;
    /// Whether every build has ended (built, failed or cancelled).
    bool done() const { return done_.load(); }
    /// References placed in leaves over the expected total, in [0, 1).
    double fraction() const;
    /// Ask the builds to stop and wait for them (call without the GIL).
    void cancel();
    /// Wait for the end (call without the GIL) and return the results once, in the scenes' order; rethrows
    /// the first build's exception (BuildCancelled, std::invalid_argument, std::bad_alloc).
    std::vector<std::unique_ptr<Accel>> take();
    const std::vector<std::shared_ptr<const Scene>>& scenes() const { return scenes_; }
    const BuildConfig& config() const { return config_; }

   private:
    std::vector<std::shared_ptr<const Scene>> scenes_;
    BuildConfig config_;
    BuildProgress watch_;
    double expected_ = 1.0;
    std::atomic<bool> done_{false};
    std::vector<std::unique_ptr<Accel>> results_;
    bool taken_ = false;
    std::exception_ptr error_;
    std::thread thread_;
};

}  // namespace stbvh::python
