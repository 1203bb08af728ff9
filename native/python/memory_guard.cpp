// Memory limits of the Python API: Scene.build refuses a scene whose estimated bytes (its own arrays + the build)
// exceed the limit, render one whose scene + tree + film exceed it, and std::bad_alloc anywhere in build or
// render becomes MemoryError naming the phase (the process lives).

#include <unistd.h>

#include <cstdio>
#include <string>

#include "bindings.h"
#include "stbvh/builder/memory_estimate.h"

namespace py = pybind11;

namespace stbvh::python {
namespace {

std::string mib(size_t bytes) {
    char s[64];
    std::snprintf(s, sizeof(s), "%.1f MiB", double(bytes) / (1024.0 * 1024.0));
    return s;
}

}  // namespace

size_t default_memory_limit() {
    const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGE_SIZE);
    if (pages <= 0 || page <= 0) return 0;
    return size_t(double(pages) * double(page) * kDefaultMemoryFraction);
}

size_t read_memory_limit(const py::object& value) {
    if (value.is_none()) return default_memory_limit();
    if (py::isinstance<py::bool_>(value) || !py::isinstance<py::int_>(value))
        throw py::value_error("memory_limit must be an int of bytes (0 = no limit) or None (default), got " +
                              std::string(py::repr(value)));
    const long long v = value.cast<long long>();
    if (v < 0) throw py::value_error("memory_limit must be >= 0 bytes (0 = no limit), got " + std::to_string(v));
    return size_t(v);
}

void check_build_memory(const Scene& scene, const BuildConfig& config, size_t limit) {
    if (limit == 0) return;
    const size_t scene_bytes = estimate_scene_bytes(scene), build = estimate_build_bytes(scene, config);
    const size_t estimate = scene_bytes + build;
    if (estimate <= limit) return;
    PyErr_SetString(PyExc_MemoryError,
                    ("Scene.build refused: the build needs an estimated " + mib(estimate) + " (" +
                     std::to_string(estimate) + " bytes: scene data " + std::to_string(scene_bytes) + " + build " +
                     std::to_string(build) + "), over the memory limit of " + mib(limit) + " (" +
                     std::to_string(limit) + " bytes); raise memory_limit= (0 = no limit) or simplify the scene")
                        .c_str());
    throw py::error_already_set();
}

void check_render_memory(const Accel& accel, int width, int height, bool aovs, bool denoising_features, size_t limit) {
    if (limit == 0) return;
    const AccelStats& st = accel.stats();
    const size_t scene_bytes = estimate_scene_bytes(accel.scene()), tree = st.bytes + st.prototype_bytes;
    const size_t film = estimate_film_bytes(width, height, aovs, denoising_features);
    const size_t estimate = scene_bytes + tree + film;
    if (estimate <= limit) return;
    PyErr_SetString(PyExc_MemoryError,
                    ("render refused: the render needs an estimated " + mib(estimate) + " (" + std::to_string(estimate) +
                     " bytes: film " + std::to_string(width) + " x " + std::to_string(height) + " " +
                     std::to_string(film) + " + scene data " + std::to_string(scene_bytes) +
                     " + acceleration structure " + std::to_string(tree) + "), over the memory limit of " + mib(limit) +
                     " (" + std::to_string(limit) + " bytes); raise settings['memory_limit'] (0 = no limit) or lower the resolution")
                        .c_str());
    throw py::error_already_set();
}

void raise_out_of_memory(const std::string& phase) {
    PyErr_SetString(PyExc_MemoryError, ("out of memory during " + phase +
                                        " (std::bad_alloc); nothing was kept, a smaller scene can be built").c_str());
    throw py::error_already_set();
}

}  // namespace stbvh::python
