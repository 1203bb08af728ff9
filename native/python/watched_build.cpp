// A build that a Python callback can watch and cancel: the build runs on a worker thread with the GIL
// released; the calling thread wakes every 50 ms, takes the GIL and asks progress(fraction). And a build job
// on its own thread that Python polls instead (no Python runs on that thread).

#include "watched_build.h"

#include <algorithm>
#include <chrono>
#include <future>
#include <utility>

#include "stbvh/builder/build_accel.h"

namespace py = pybind11;

namespace stbvh::python {

namespace {

/// The references a build places in leaves, about (per_segment builds one tree per segment; temporal splits
/// duplicate references, hence the callers' clamp below 1).
double expected_refs(const Scene& scene, const BuildConfig& config) {
    return double(std::max<size_t>(1, scene.num_prims())) *
           (config.method == BuildMethod::PerSegment ? scene.max_segments() : 1);
}

}  // namespace

std::unique_ptr<Accel> build_watched(std::shared_ptr<const Scene> scene, BuildConfig config,
                                     const py::object& progress) {
    if (progress.is_none()) {
        py::gil_scoped_release release;
        return build_accel(std::move(scene), config);
    }
    const double total = expected_refs(*scene, config);
    BuildProgress watch;
    config.progress = &watch;
    std::future<std::unique_ptr<Accel>> done;
    {
        py::gil_scoped_release release;
        done = std::async(std::launch::async, [scene, config] { return build_accel(scene, config); });
    }
    auto wait_for_build = [&] {
        py::gil_scoped_release release;
        done.wait();
    };
    while (true) {
        bool finished = false;
        {
            py::gil_scoped_release release;
            finished = done.wait_for(std::chrono::milliseconds(50)) == std::future_status::ready;
        }
        if (finished) break;
        const double fraction = std::min(0.99, double(watch.prims_done.load()) / total);
        try {
            const py::object answer = progress(fraction);
            if (!answer.is_none() && !answer.cast<bool>()) watch.cancel = true;
        } catch (...) {
            watch.cancel = true;  // stop the build before the exception leaves (it uses `watch`)
            wait_for_build();
            try {
                done.get();
            } catch (...) {  // the build's own outcome is irrelevant now
            }
            throw;
        }
    }
    return done.get();  // rethrows BuildCancelled, std::invalid_argument, std::bad_alloc from the build
}

BuildJob::BuildJob(std::vector<std::shared_ptr<const Scene>> scenes, BuildConfig config)
    : scenes_(std::move(scenes)), config_(std::move(config)) {
    config_.progress = &watch_;
    expected_ = 0.0;
    for (const auto& scene : scenes_) expected_ += expected_refs(*scene, config_);
    expected_ = std::max(1.0, expected_);
    thread_ = std::thread([this] {
        try {
            for (const auto& scene : scenes_) results_.push_back(build_accel(scene, config_));
        } catch (...) {
            error_ = std::current_exception();
        }
        done_.store(true);
    });
}

BuildJob::~BuildJob() { cancel(); }

double BuildJob::fraction() const { return std::min(0.99, double(watch_.prims_done.load()) / expected_); }

void BuildJob::cancel() {
    watch_.cancel = true;
    if (thread_.joinable()) thread_.join();
}

std::vector<std::unique_ptr<Accel>> BuildJob::take() {
    if (thread_.joinable()) thread_.join();
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
    if (taken_) throw std::invalid_argument("the build's result was taken already");
    taken_ = true;
    return std::move(results_);
}

}  // namespace stbvh::python
