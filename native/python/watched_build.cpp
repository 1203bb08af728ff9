// A build that a Python callback can watch and cancel: the build runs on a worker thread with the GIL
// released; the calling thread wakes every 50 ms, takes the GIL and asks progress(fraction).

#include "watched_build.h"

#include <chrono>
#include <future>

#include "stbvh/builder/build_accel.h"

namespace py = pybind11;

namespace stbvh::python {

std::unique_ptr<Accel> build_watched(std::shared_ptr<const Scene> scene, BuildConfig config,
                                     const py::object& progress) {
    if (progress.is_none()) {
        py::gil_scoped_release release;
        return build_accel(std::move(scene), config);
    }
    // References placed in leaves over the expected total (per_segment builds one tree per segment;
    // temporal splits duplicate references, hence the clamp).
    const double total = double(std::max<size_t>(1, scene->num_prims())) *
                         (config.method == BuildMethod::PerSegment ? scene->max_segments() : 1);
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

}  // namespace stbvh::python
