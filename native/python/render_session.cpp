// A progressive render on its own native thread that Python polls: render_start(...) returns a RenderSession.
// The thread reads the images, makes the renderer and renders; no Python runs on it (Blender's main thread
// may run Python without the GIL inside its operators, e.g. undo, so any Python on another thread can corrupt
// the interpreter). It publishes each pass's resolved film under a mutex; latest() copies it into numpy on
// the caller's thread.

#include <pybind11/stl.h>

#include <atomic>
#include <mutex>
#include <string>
#include <thread>

#include "bindings.h"
#include "render_setup.h"

namespace py = pybind11;

namespace stbvh::python {
namespace {

/// One renderer, refined pass by pass on a native thread until it finishes or is stopped.
class RenderSession {
   public:
    RenderSession(RenderSetup setup, std::vector<std::pair<int, int>> coarse)
        : setup_(std::move(setup)), coarse_(std::move(coarse)) {
        thread_ = std::thread([this] { run(); });
    }
    ~RenderSession() { stop(); }
    RenderSession(const RenderSession&) = delete;
    RenderSession& operator=(const RenderSession&) = delete;

    /// Ask the thread to stop after its current pass (at most pass_seconds) and join it.
    void stop() {
        stop_ = true;
        if (thread_.joinable()) thread_.join();
    }
    bool done() const { return done_.load(); }

    /// (version, combined float32 [h, w, 4] rows top-down or None before the first pass, fraction of the full
    /// image's samples done); a coarse pass's image is smaller, with fraction 0.
    py::tuple latest() const {
        std::lock_guard<std::mutex> lock(mutex_);
        py::object image = py::none();
        if (version_ > 0) image = to_array(images_.combined, images_.height, images_.width, 4);
        return py::make_tuple(version_, image, fraction_);
    }
    /// The denoising guides of the latest image ({"albedo", "normal"} float32 [H, W, 3]), None without them.
    py::object features() const {
        std::lock_guard<std::mutex> lock(mutex_);
        if (version_ == 0 || images_.denoising_albedo.empty()) return py::none();
        py::dict d;
        d["albedo"] = to_array(images_.denoising_albedo, images_.height, images_.width, 3);
        d["normal"] = to_array(images_.denoising_normal, images_.height, images_.width, 3);
        return d;
    }
    int samples() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return samples_;
    }
    /// What stopped the render early (an image that cannot be read, out of memory), or None.
    py::object error() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return error_.empty() ? py::object(py::none()) : py::object(py::str(error_));
    }

   private:
    /// Render `r` in passes until it finishes or stop(), publishing each pass; `full`: the final image (its
    /// samples and fraction are reported), else a coarse pass.
    void refine(render::Renderer& r, bool full) {
        while (!stop_ && !r.finished()) {
            r.render_pass(samples_per_pass(r, setup_.pass_seconds), setup_.pass_seconds);
            render::RenderImages img = r.resolve(full && setup_.settings.integrator.denoising_features);
            std::lock_guard<std::mutex> lock(mutex_);
            images_ = std::move(img);
            ++version_;
            if (full) {
                fraction_ = r.progress();
                samples_ = r.samples_done();
            }
        }
    }

    void run() {
        try {
            for (const auto& [w, h] : coarse_) {  // one sample each, smallest first (Cycles' resolution divider)
                if (stop_) break;
                refine(*setup_.make_preview_renderer(w, h), false);
            }
            if (!stop_) {
                renderer_ = setup_.make_renderer();  // reads the images: here, off the caller's thread
                refine(*renderer_, true);
            }
        } catch (const std::bad_alloc&) {
            std::lock_guard<std::mutex> lock(mutex_);
            error_ = "out of memory in the render set-up or a pass";
        } catch (const std::exception& e) {
            std::lock_guard<std::mutex> lock(mutex_);
            error_ = e.what();
        }
        done_ = true;
    }

    RenderSetup setup_;
    std::vector<std::pair<int, int>> coarse_;  ///< (width, height) of the coarse passes before the full image
    std::unique_ptr<render::Renderer> renderer_;
    std::atomic<bool> stop_{false}, done_{false};
    mutable std::mutex mutex_;
    render::RenderImages images_;
    uint64_t version_ = 0;
    double fraction_ = 0.0;
    int samples_ = 0;
    std::string error_;
    std::thread thread_;
};

}  // namespace

void bind_render_session(py::module_& m) {
    py::class_<RenderSession>(m, "RenderSession", py::module_local(),
                              "A progressive render on a native thread (stbvh.rendering.render_start); dropping it "
                              "stops the render.")
        .def_property_readonly("done", &RenderSession::done, "Whether the render has ended (finished or stopped).")
        .def_property_readonly("samples", &RenderSession::samples, "Samples every pixel has so far.")
        .def_property_readonly("error", &RenderSession::error, "What ended the render early, or None.")
        .def("latest", &RenderSession::latest,
             "(version, combined float32 [H, W, 4] rows top-down or None, fraction of the samples done).")
        .def("features", &RenderSession::features,
             "The latest image's denoising guides {albedo, normal} (settings denoising_features), or None.")
        .def("stop", &RenderSession::stop, py::call_guard<py::gil_scoped_release>(),
             "Stop after the current pass and join the thread.");
    m.def(
        "render_start",
        [](const py::object& accel, const py::dict& camera, const py::object& transforms, const py::object& base_color,
           const py::object& emission, const py::object& lights, const py::dict& settings,
           const py::object& shutter_curve, const py::object& normals, const py::object& closures,
           const py::object& textures, const py::object& uvs, const py::object& environment,
           const py::object& attributes, const std::vector<std::pair<int, int>>& coarse) {
            for (const auto& [w, h] : coarse)
                if (w < 1 || h < 1 || w > 65536 || h > 65536)
                    throw py::value_error("coarse sizes must be 1 to 65536 pixels a side, got " + std::to_string(w) +
                                          " x " + std::to_string(h));
            return std::make_unique<RenderSession>(setup_render(accel, camera, transforms, base_color, emission, lights,
                                                                settings, shutter_curve, normals, closures, textures,
                                                                uvs, environment, attributes),
                                                   coarse);
        },
        py::arg("accel"), py::arg("camera"), py::arg("transforms"), py::arg("base_color"), py::arg("emission"),
        py::arg("lights"), py::arg("settings"), py::arg("shutter_curve") = py::none(), py::arg("normals") = py::none(),
        py::arg("closures") = py::none(), py::arg("textures") = py::none(), py::arg("uvs") = py::none(),
        py::arg("environment") = py::none(), py::arg("attributes") = py::none(),
        py::arg("coarse") = std::vector<std::pair<int, int>>{},
        "render_native's arguments but progress: start the render on a native thread and return its RenderSession\n"
        "(use stbvh.rendering.render_start, which checks its arguments). coarse: (width, height) of one-sample\n"
        "passes rendered first (the viewport's start resolution divider).");
}

}  // namespace stbvh::python
