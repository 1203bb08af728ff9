// The pybind11 module stbvh._native: Scene (add_triangles, add_curves, build), Accel (stats, intersect,
// occluded). Arguments are checked and converted first; the long C++ loops run with the GIL released.

#include <pybind11/stl.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <sstream>

#include "bindings.h"
#include "stbvh/builder/add_instance.h"
#include "stbvh/builder/build_accel.h"
#include "watched_build.h"
#include "stbvh/builder/memory_estimate.h"

namespace py = pybind11;

namespace stbvh::python {
namespace {

using FloatArray = py::array_t<float, py::array::c_style | py::array::forcecast>;
using IndexArray = py::array_t<int64_t, py::array::c_style | py::array::forcecast>;

[[noreturn]] void fail(const std::string& msg) { throw py::value_error(msg); }

std::string shape_of(const py::array& a) {
    std::ostringstream s;
    s << "(";
    for (py::ssize_t i = 0; i < a.ndim(); ++i) s << (i ? ", " : "") << a.shape(i);
    s << (a.ndim() == 1 ? ",)" : ")");
    return s.str();
}

/// Convert to float32, or fail naming the argument.
FloatArray as_float(const py::object& o, const char* name) {
    if (o.is_none()) fail(std::string(name) + " must be an array, got None");
    try {
        return FloatArray::ensure(o) ? FloatArray(o) : FloatArray(py::array(o));
    } catch (const py::error_already_set&) {
        fail(std::string(name) + " must be convertible to a float32 array");
    }
}

IndexArray as_index(const py::object& o, const char* name) {
    if (o.is_none()) fail(std::string(name) + " must be an array, got None");
    py::array a = py::array::ensure(o);
    if (!a) fail(std::string(name) + " must be an integer array");
    if (a.dtype().kind() != 'i' && a.dtype().kind() != 'u')
        fail(std::string(name) + " must have an integer dtype, got " + std::string(py::str(a.dtype())));
    return IndexArray(a);
}

/// positions: [steps, V, 3] or [V, 3] (one step); finite.
void read_positions(const py::object& obj, MotionGeometry& g) {
    FloatArray p = as_float(obj, "positions");
    if (p.ndim() == 2) p = p.reshape({py::ssize_t(1), p.shape(0), p.shape(1)});
    if (p.ndim() != 3 || p.shape(2) != 3)
        fail("positions must have shape [steps, vertices, 3] or [vertices, 3], got " + shape_of(p));
    if (p.shape(0) < 1) fail("positions: steps must be >= 1, got 0");
    if (p.shape(1) < 1) fail("positions: need at least one vertex, got 0");
    if (p.shape(1) > 0xFFFFFFF0LL) fail("positions: too many vertices");
    g.steps = uint32_t(p.shape(0));
    g.num_vertices = uint32_t(p.shape(1));
    const float* d = p.data();
    const size_t n = size_t(g.steps) * g.num_vertices;
    g.positions.resize(n);
    for (size_t i = 0; i < n; ++i) {
        const Vec3f v(d[3 * i], d[3 * i + 1], d[3 * i + 2]);
        if (!is_finite(v)) {
            std::ostringstream s;
            s << "positions must be finite: positions[" << i / g.num_vertices << ", " << i % g.num_vertices << "] = ("
              << v.x << ", " << v.y << ", " << v.z << ")";
            fail(s.str());
        }
        g.positions[i] = v;
    }
}

/// indices: [count, k] with every value in [0, vertices).
void read_indices(const py::object& obj, const char* name, uint32_t k, MotionGeometry& g) {
    IndexArray a = as_index(obj, name);
    if (a.ndim() != 2 || a.shape(1) != k)
        fail(std::string(name) + " must have shape [count, " + std::to_string(k) + "], got " + shape_of(a));
    const int64_t* d = a.data();
    const size_t n = size_t(a.shape(0)) * k;
    g.num_prims = uint32_t(a.shape(0));
    g.indices.resize(n);
    for (size_t i = 0; i < n; ++i) {
        if (d[i] < 0 || d[i] >= int64_t(g.num_vertices)) {
            std::ostringstream s;
            s << name << " must index vertices in [0, " << g.num_vertices << "): " << name << "[" << i / k << ", "
              << i % k << "] = " << d[i];
            fail(s.str());
        }
        g.indices[i] = uint32_t(d[i]);
    }
}

void read_time_range(const py::object& obj, MotionGeometry& g) {
    std::pair<double, double> r;
    try {
        r = obj.cast<std::pair<double, double>>();
    } catch (const py::cast_error&) {
        fail("time_range must be a pair (t_begin, t_end)");
    }
    if (!std::isfinite(r.first) || !std::isfinite(r.second) || r.first < 0.0 || r.second > 1.0 || !(r.first < r.second)) {
        std::ostringstream s;
        s << "time_range must satisfy 0 <= t_begin < t_end <= 1, got (" << r.first << ", " << r.second << ")";
        fail(s.str());
    }
    g.time_range = TimeRange(float(r.first), float(r.second));
}

void read_materials(const py::object& obj, MotionGeometry& g) {
    if (obj.is_none()) return;
    IndexArray a = as_index(obj, "materials");
    if (a.ndim() != 1 || a.shape(0) != py::ssize_t(g.num_prims))
        fail("materials must have shape [" + std::to_string(g.num_prims) + "], got " + shape_of(a));
    g.material_ids.resize(g.num_prims);
    for (size_t i = 0; i < g.num_prims; ++i) {
        if (a.data()[i] < 0 || a.data()[i] > 0x7FFFFFFF)
            fail("materials must be >= 0: materials[" + std::to_string(i) + "] = " + std::to_string(a.data()[i]));
        g.material_ids[i] = uint32_t(a.data()[i]);
    }
}

/// radii: [V] (same at every step) or [steps, V]; finite and >= 0.
void read_radii(const py::object& obj, MotionGeometry& g) {
    FloatArray r = as_float(obj, "radii");
    const size_t V = g.num_vertices, S = g.steps;
    bool per_step;
    if (r.ndim() == 1 && size_t(r.shape(0)) == V) per_step = false;
    else if (r.ndim() == 2 && size_t(r.shape(0)) == S && size_t(r.shape(1)) == V) per_step = true;
    else fail("radii must have shape [vertices] or [steps, vertices] = [" + std::to_string(V) + "] or [" +
              std::to_string(S) + ", " + std::to_string(V) + "], got " + shape_of(r));
    g.radii.resize(S * V);
    for (size_t k = 0; k < S; ++k)
        for (size_t v = 0; v < V; ++v) {
            const float x = r.data()[per_step ? k * V + v : v];
            if (!std::isfinite(x) || x < 0.0f)
                fail("radii must be finite and >= 0: radii[" + std::to_string(per_step ? k * V + v : v) +
                     "] = " + std::to_string(x));
            g.radii[k * V + v] = x;
        }
}

/// normals: shading normals per triangle corner, [P, 3, 3] or [steps, P, 3, 3]; finite.
void read_corner_normals(const py::object& obj, MotionGeometry& g) {
    if (obj.is_none()) return;
    FloatArray a = as_float(obj, "normals");
    if (a.ndim() == 3) a = a.reshape({py::ssize_t(1), a.shape(0), a.shape(1), a.shape(2)});
    const std::string P = std::to_string(g.num_prims);
    if (a.ndim() != 4 || a.shape(1) != py::ssize_t(g.num_prims) || a.shape(2) != 3 || a.shape(3) != 3)
        fail("normals must have shape [" + P + ", 3, 3] or [steps, " + P + ", 3, 3], got " + shape_of(a));
    if (a.shape(0) != 1 && a.shape(0) != py::ssize_t(g.steps))
        fail("normals: steps must be 1 or the geometry's " + std::to_string(g.steps) + ", got " + std::to_string(a.shape(0)));
    g.normal_steps = uint32_t(a.shape(0));
    g.corner_normals.resize(size_t(a.size() / 3));
    const float* d = a.data();
    for (size_t i = 0; i < g.corner_normals.size(); ++i) {
        const Vec3f n(d[3 * i], d[3 * i + 1], d[3 * i + 2]);
        if (!is_finite(n)) fail("normals must be finite: element " + std::to_string(i / 3) + " corner " + std::to_string(i % 3));
        g.corner_normals[i] = n;
    }
}

/// M transforms of `rows` x 4 floats (rows 4: last row 0 0 0 1) at `d`; finite. `name` names them in errors.
std::vector<AffineTransform> read_transform_rows(const float* d, size_t M, size_t rows, const std::string& name) {
    std::vector<AffineTransform> out(M);
    for (size_t k = 0; k < M; ++k) {
        const float* m = d + k * rows * 4;
        for (size_t i = 0; i < rows * 4; ++i)
            if (!std::isfinite(m[i])) fail("transforms must be finite: " + name + "[" + std::to_string(k) + "]");
        if (rows == 4 && (m[12] != 0.0f || m[13] != 0.0f || m[14] != 0.0f || m[15] != 1.0f))
            fail("transforms must be affine (last row 0 0 0 1): " + name + "[" + std::to_string(k) + "]");
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 4; ++c) out[k].m[r][c] = m[r * 4 + c];
    }
    return out;
}

/// uvs: float [P, 3, 2] texture coordinates per triangle corner (optional); finite.
void read_corner_uvs(const py::object& obj, MotionGeometry& g) {
    if (obj.is_none()) return;
    FloatArray a = as_float(obj, "uvs");
    const std::string P = std::to_string(g.num_prims);
    if (a.ndim() != 3 || a.shape(0) != py::ssize_t(g.num_prims) || a.shape(1) != 3 || a.shape(2) != 2)
        fail("uvs must have shape [" + P + ", 3, 2], got " + shape_of(a));
    const float* d = a.data();
    for (py::ssize_t i = 0; i < a.size(); ++i)
        if (!std::isfinite(d[i])) fail("uvs must be finite: element " + std::to_string(i / 6));
    g.corner_uvs.assign(d, d + a.size());
}

/// attributes: float [P, 3, C] per-corner channels texture programs read (optional); finite.
void read_corner_attributes(const py::object& obj, MotionGeometry& g) {
    if (obj.is_none()) return;
    FloatArray a = as_float(obj, "attributes");
    const std::string P = std::to_string(g.num_prims);
    if (a.ndim() != 3 || a.shape(0) != py::ssize_t(g.num_prims) || a.shape(1) != 3 || a.shape(2) < 1)
        fail("attributes must have shape [" + P + ", 3, C] with C >= 1, got " + shape_of(a));
    const float* d = a.data();
    for (py::ssize_t i = 0; i < a.size(); ++i)
        if (!std::isfinite(d[i])) fail("attributes must be finite: element " + std::to_string(i / (3 * a.shape(2))));
    g.corner_attributes.assign(d, d + a.size());
    g.attribute_channels = uint32_t(a.shape(2));
}

/// transforms: instance-to-world [M, 4, 4] (last row 0 0 0 1), [M, 3, 4], or one [4, 4] / [3, 4]; finite.
std::vector<AffineTransform> read_transforms(const py::object& obj) {
    FloatArray a = as_float(obj, "transforms");
    if (a.ndim() == 2) a = a.reshape({py::ssize_t(1), a.shape(0), a.shape(1)});
    if (a.ndim() != 3 || (a.shape(1) != 4 && a.shape(1) != 3) || a.shape(2) != 4)
        fail("transforms must have shape [M, 4, 4] or [M, 3, 4] (or one [4, 4]), got " + shape_of(a));
    if (a.shape(0) < 1) fail("transforms: need at least one sample, got 0");
    return read_transform_rows(a.data(), size_t(a.shape(0)), size_t(a.shape(1)), "transforms");
}

/// The Accel of a `prototype` argument (a ValueError for anything else).
std::shared_ptr<const Accel> read_prototype(const py::object& prototype) {
    try {
        return prototype.cast<AccelHandle&>().accel;
    } catch (const py::cast_error&) {
        fail("prototype must be an stbvh.Accel (from Scene.build)");
    }
}

/// The Python-side scene: geometries are added here; building freezes a snapshot shared with the accel.
class PyScene {
   public:
    uint32_t add(MotionGeometry&& g) {
        g.finalize();
        if (scene_.use_count() > 1) scene_ = std::make_shared<Scene>(*scene_);  // built accels keep their copy
        scene_->geometries.push_back(std::move(g));
        return uint32_t(scene_->geometries.size() - 1);
    }
    uint32_t add_instance(std::shared_ptr<const Accel> prototype, const std::vector<AffineTransform>& xs, TimeRange range) {
        if (scene_.use_count() > 1) scene_ = std::make_shared<Scene>(*scene_);
        return stbvh::add_instance(*scene_, std::move(prototype), xs, range);
    }
    std::shared_ptr<Scene> scene_ = std::make_shared<Scene>();
};

/// All ray kinds a geometry can be visible to (Python's VISIBLE_CAMERA | VISIBLE_SHADOW | VISIBLE_INDIRECT).
constexpr int kVisibleAll = kCameraRay | kShadowRay | kIndirectRay;

void read_visibility(int visibility, MotionGeometry& g) {
    if (visibility < 0 || visibility > kVisibleAll)
        fail("visibility must be a combination of VISIBLE_CAMERA (1), VISIBLE_SHADOW (2) and VISIBLE_INDIRECT (4), "
             "got " + std::to_string(visibility));
    g.visibility = uint32_t(visibility);
}

BuildConfig read_config(const py::dict& kw, std::string method, int width, int threads) {
    BuildConfig c;
    try {
        c.method = parse_build_method(method);
    } catch (const std::invalid_argument& e) {
        fail(e.what());
    }
    c.width = width;
    c.threads = threads;
    for (auto item : kw) {
        const std::string key = py::str(item.first);
        const py::handle v = item.second;
        try {
            if (key == "theta") c.theta = v.cast<float>();
            else if (key == "lambda" || key == "lambda_") c.lambda = v.cast<float>();
            else if (key == "traversal_cost") c.traversal_cost = v.cast<float>();
            else if (key == "intersection_cost") c.intersection_cost = v.cast<float>();
            else if (key == "min_leaf_size") c.min_leaf_size = v.cast<int>();
            else if (key == "sah_block_size") c.sah_block_size = v.cast<int>();
            else if (key == "max_leaf_size") c.max_leaf_size = v.cast<int>();
            else if (key == "max_bins") c.max_bins = v.cast<int>();
            else if (key == "max_depth") c.max_depth = v.cast<int>();
            else if (key == "temporal_splits") c.temporal_splits = v.cast<bool>();
            else if (key == "sequential_temporal") c.sequential_temporal = v.cast<bool>();
            else if (key == "sequential_min_refs") c.sequential_min_refs = v.cast<int>();
            else if (key == "kway_temporal") c.kway_temporal = v.cast<int>();
            else if (key == "kway_theta") c.kway_theta = v.cast<float>();
            else if (key == "inline_static_triangles") c.inline_static_triangles = v.cast<bool>();
            else if (key == "count_linear_motion_once") c.count_linear_motion_once = v.cast<bool>();
            else if (key == "inline_two_step_triangles") c.inline_two_step_triangles = v.cast<bool>();
            else if (key == "spatial_splits") c.spatial_splits = v.cast<bool>();
            else if (key == "spatial_budget") c.spatial_budget = v.cast<float>();
            else if (key == "spatial_alpha") c.spatial_alpha = v.cast<float>();
            else if (key == "spatial_node_overlap") c.spatial_node_overlap = v.cast<float>();
            else if (key == "spatial_min_refs") c.spatial_min_refs = v.cast<int>();
            else if (key == "parallel_threshold") c.parallel_threshold = v.cast<int>();
            else fail("unknown build setting '" + key + "'");
        } catch (const py::cast_error&) {
            fail("build setting '" + key + "' has the wrong type");
        }
    }
    if (threads < 0) fail("threads must be >= 0 (0 = all), got " + std::to_string(threads));
    return c;
}

py::dict stats_dict(const Accel& a, const BuildConfig& c) {
    const AccelStats& s = a.stats();
    py::dict d;
    d["method"] = build_method_name(c.method);
    d["width"] = c.width;
    d["bytes"] = s.bytes;
    d["geometry_bytes"] = s.geometry_bytes;
    d["nodes"] = s.nodes;
    d["static_nodes"] = s.static_nodes;
    d["spatial_nodes"] = s.spatial_nodes;
    d["temporal_nodes"] = s.temporal_nodes;
    d["leaves"] = s.leaves;
    d["leaf_refs"] = s.leaf_refs;
    d["trees"] = s.trees;
    d["sah_cost"] = s.sah_cost;
    d["build_seconds"] = s.build_seconds;
    d["peak_build_bytes"] = s.peak_build_bytes;
    d["peak_reference_bytes"] = s.peak_reference_bytes;
    d["primitives"] = s.primitives;
    d["segments"] = s.segments;
    d["prototypes"] = s.prototypes;
    d["instances"] = s.instances;
    d["transform_samples"] = s.transform_samples;
    d["instance_bytes"] = s.instance_bytes;
    d["prototype_bytes"] = s.prototype_bytes;
    d["total_bytes"] = s.bytes + s.geometry_bytes + s.prototype_bytes;
    return d;
}

/// The Python stbvh.Accel of a finished build, with its `stats`.
py::object accel_object(std::unique_ptr<Accel> accel, const BuildConfig& c, const Scene& scene, int threads) {
    AccelHandle h{std::shared_ptr<const Accel>(std::move(accel)), threads};
    py::object obj = py::cast(std::move(h));
    obj.attr("stats") = stats_dict(*obj.cast<AccelHandle&>().accel, c);
    obj.attr("stats")["estimated_build_bytes"] = estimate_build_bytes(scene, c);
    obj.attr("stats")["estimated_scene_bytes"] = estimate_scene_bytes(scene);
    return obj;
}

/// Scene.build_async's and build_batch_async's job as Python holds it: the native job, the accels' default
/// thread count, and whether result() is one Accel (Scene.build_async) or a list.
struct PyBuildJob {
    std::unique_ptr<BuildJob> job;
    int threads = 0;
    bool single = true;
};

/// Start the builds of `scenes` (each checked against the memory limit first) on a native thread.
PyBuildJob start_builds(std::vector<std::shared_ptr<const Scene>> scenes, const std::string& method, int width,
                        int threads, const py::kwargs& kw, bool single) {
    py::dict settings = py::reinterpret_steal<py::dict>(PyDict_Copy(kw.ptr()));
    const size_t memory_limit = read_memory_limit(settings.attr("pop")("memory_limit", py::none()));
    const BuildConfig c = read_config(settings, method, width, threads);
    for (const auto& scene : scenes) check_build_memory(*scene, c, memory_limit);
    return PyBuildJob{std::make_unique<BuildJob>(std::move(scenes), c), threads, single};
}

/// Checked ray batch.
struct RayBatch {
    std::vector<Ray> rays;
};

FloatArray per_ray_scalar(const py::object& o, const char* name, size_t n) {
    FloatArray a = as_float(o, name);
    if (a.ndim() == 0) {
        FloatArray b{py::ssize_t(n)};
        std::fill(b.mutable_data(), b.mutable_data() + n, *a.data());
        return b;
    }
    if (a.ndim() != 1 || size_t(a.shape(0)) != n)
        fail(std::string(name) + " must be a scalar or have shape [" + std::to_string(n) + "], got " + shape_of(a));
    return a;
}

RayBatch read_rays(const py::object& origins, const py::object& directions, const py::object& times,
                   const py::object& tnear, const py::object& tfar) {
    FloatArray o = as_float(origins, "origins"), d = as_float(directions, "directions");
    if (o.ndim() != 2 || o.shape(1) != 3) fail("origins must have shape [N, 3], got " + shape_of(o));
    const size_t n = size_t(o.shape(0));
    if (d.ndim() != 2 || d.shape(1) != 3 || size_t(d.shape(0)) != n)
        fail("directions must have shape [" + std::to_string(n) + ", 3], got " + shape_of(d));
    FloatArray t = per_ray_scalar(times, "times", n);
    FloatArray tn = per_ray_scalar(tnear, "tnear", n), tf = per_ray_scalar(tfar, "tfar", n);
    RayBatch b;
    b.rays.resize(n);
    for (size_t i = 0; i < n; ++i) {
        Ray& r = b.rays[i];
        r.org = Vec3f(o.data()[3 * i], o.data()[3 * i + 1], o.data()[3 * i + 2]);
        r.dir = Vec3f(d.data()[3 * i], d.data()[3 * i + 1], d.data()[3 * i + 2]);
        r.time = t.data()[i];
        r.tnear = tn.data()[i];
        r.tfar = tf.data()[i];
        if (!is_finite(r.org)) fail("origins must be finite: origins[" + std::to_string(i) + "]");
        if (!is_finite(r.dir) || dot(r.dir, r.dir) == 0.0f)
            fail("directions must be finite and non-zero: directions[" + std::to_string(i) + "]");
        if (!(r.time >= 0.0f && r.time <= 1.0f))
            fail("times must lie in [0, 1]: times[" + std::to_string(i) + "] = " + std::to_string(r.time));
        if (!(r.tnear >= 0.0f) || std::isnan(r.tfar) || r.tfar < r.tnear)
            fail("need 0 <= tnear <= tfar: ray " + std::to_string(i));
    }
    return b;
}

template <class Fn>
void for_each_ray(size_t n, int threads, Fn&& fn) {
    auto loop = [&] {
        tbb::parallel_for(tbb::blocked_range<size_t>(0, n, 256), [&](const tbb::blocked_range<size_t>& r) {
            for (size_t i = r.begin(); i != r.end(); ++i) fn(i);
        });
    };
    if (threads > 0) {
        tbb::task_arena arena(threads);
        arena.execute(loop);
    } else {
        loop();
    }
}

}  // namespace

void bind_accel(py::module_& m) {
    py::register_local_exception<Cancelled>(m, "Cancelled");  // local: two kernel variants may be loaded
    m.attr("VISIBLE_CAMERA") = int(kCameraRay);
    m.attr("VISIBLE_SHADOW") = int(kShadowRay);
    m.attr("VISIBLE_INDIRECT") = int(kIndirectRay);
    m.attr("VISIBLE_ALL") = kVisibleAll;
    py::class_<PyScene>(m, "Scene", py::module_local(), "Geometry with per-geometry motion steps; build() makes an acceleration structure.")
        .def(py::init<>())
        .def(
            "add_triangles",
            [](PyScene& s, const py::object& positions, const py::object& triangles, const py::object& time_range,
               const py::object& materials, const py::object& normals, int visibility, const py::object& uvs,
               const py::object& attributes) {
                MotionGeometry g;
                g.type = GeometryType::Triangles;
                read_positions(positions, g);
                read_indices(triangles, "triangles", 3, g);
                read_time_range(time_range, g);
                read_materials(materials, g);
                read_corner_normals(normals, g);
                read_visibility(visibility, g);
                read_corner_uvs(uvs, g);
                read_corner_attributes(attributes, g);
                return s.add(std::move(g));
            },
            py::arg("positions"), py::arg("triangles"), py::arg("time_range") = py::make_tuple(0.0, 1.0),
            py::arg("materials") = py::none(), py::arg("normals") = py::none(), py::arg("visibility") = kVisibleAll,
            py::arg("uvs") = py::none(), py::arg("attributes") = py::none(),
            "Add a triangle mesh: positions float32 [steps, V, 3] equidistant over time_range, triangles int [count, 3],\n"
            "materials int [count] (optional), normals float [P, 3, 3] or [steps, P, 3, 3] (optional shading normals per\n"
            "corner, used by render; what a prototype's instances are shaded with), visibility: the ray kinds that see\n"
            "it (bits VISIBLE_CAMERA 1, VISIBLE_SHADOW 2, VISIBLE_INDIRECT 4; default all), uvs float [P, 3, 2] (optional\n"
            "texture coordinates per corner, used by render when its own uvs do not name the geometry; what a\n"
            "prototype's instances are textured with), attributes float [P, 3, C] (optional corner channels of the\n"
            "render's attribute layout, used for instance hits of a prototype: tangents in its object space, turned\n"
            "to world space with the instance's transform at the ray time). Returns the geometry id.")
        .def(
            "add_instance",
            [](PyScene& s, const py::object& prototype, const py::object& transforms, const py::object& time_range) {
                std::shared_ptr<const Accel> proto = read_prototype(prototype);
                const std::vector<AffineTransform> xs = read_transforms(transforms);
                MotionGeometry range_only;
                read_time_range(time_range, range_only);
                try {
                    return s.add_instance(std::move(proto), xs, range_only.time_range);
                } catch (const std::invalid_argument& e) {
                    fail(e.what());
                }
            },
            py::arg("prototype"), py::arg("transforms"), py::arg("time_range") = py::make_tuple(0.0, 1.0),
            "Add an instance of a built prototype (an Accel, shared by all its instances, holding no instances itself):\n"
            "transforms float [M, 4, 4] instance-to-world samples equidistant over time_range (M >= 1), interpolated as\n"
            "Cycles does (decomposed; slerped rotation). Returns the geometry id, which hits report as inst_id.")
        .def(
            "add_instances",
            [](PyScene& s, const py::object& prototype, const py::object& transforms, const py::object& time_range) {
                std::shared_ptr<const Accel> proto = read_prototype(prototype);
                FloatArray a = as_float(transforms, "transforms");
                if (a.ndim() != 4 || (a.shape(2) != 4 && a.shape(2) != 3) || a.shape(3) != 4)
                    fail("transforms must have shape [K, M, 4, 4] or [K, M, 3, 4], got " + shape_of(a));
                if (a.shape(1) < 1) fail("transforms: need at least one sample per instance, got 0");
                MotionGeometry range_only;
                read_time_range(time_range, range_only);
                const size_t K = size_t(a.shape(0)), M = size_t(a.shape(1)), rows = size_t(a.shape(2));
                const uint32_t first = uint32_t(s.scene_->geometries.size());
                for (size_t k = 0; k < K; ++k) {
                    const std::string name = "transforms[" + std::to_string(k) + "]";
                    const std::vector<AffineTransform> xs = read_transform_rows(a.data() + k * M * rows * 4, M, rows, name);
                    try {
                        s.add_instance(proto, xs, range_only.time_range);
                    } catch (const std::invalid_argument& e) {
                        fail(name + ": " + e.what());
                    }
                }
                return first;
            },
            py::arg("prototype"), py::arg("transforms"), py::arg("time_range") = py::make_tuple(0.0, 1.0),
            "Add K instances of one built prototype at once: transforms float [K, M, 4, 4] (M samples each, as\n"
            "add_instance). Returns the geometry id of the first; the others follow it consecutively.")
        .def(
            "add_curves",
            [](PyScene& s, const py::object& positions, const py::object& segments, const py::object& radii,
               const py::object& time_range, const py::object& materials, int visibility) {
                MotionGeometry g;
                g.type = GeometryType::Curves;
                read_positions(positions, g);
                read_indices(segments, "segments", 2, g);
                read_radii(radii, g);
                read_time_range(time_range, g);
                read_materials(materials, g);
                read_visibility(visibility, g);
                return s.add(std::move(g));
            },
            py::arg("positions"), py::arg("segments"), py::arg("radii"),
            py::arg("time_range") = py::make_tuple(0.0, 1.0), py::arg("materials") = py::none(),
            py::arg("visibility") = kVisibleAll,
            "Add line-segment curves (round cones): positions [steps, V, 3], segments int [count, 2] (vertex pairs),\n"
            "radii [V] or [steps, V]. Returns the geometry id.")
        .def_property_readonly("num_geometries", [](const PyScene& s) { return s.scene_->geometries.size(); })
        .def_property_readonly("num_primitives", [](const PyScene& s) { return s.scene_->num_prims(); })
        .def(
            "build",
            [](PyScene& s, const std::string& method, int width, int threads, const py::object& progress,
               const py::kwargs& kw) {
                py::dict settings = py::reinterpret_steal<py::dict>(PyDict_Copy(kw.ptr()));
                const size_t memory_limit = read_memory_limit(settings.attr("pop")("memory_limit", py::none()));
                const BuildConfig c = read_config(settings, method, width, threads);
                if (!progress.is_none() && !PyCallable_Check(progress.ptr()))
                    fail("progress must be callable or None");
                std::shared_ptr<const Scene> scene = s.scene_;
                check_build_memory(*scene, c, memory_limit);
                std::unique_ptr<Accel> accel;
                try {
                    accel = build_watched(scene, c, progress);
                } catch (const std::invalid_argument& e) {
                    fail(e.what());
                } catch (const BuildCancelled&) {
                    throw Cancelled("build cancelled by the progress callback");
                } catch (const std::bad_alloc&) {
                    raise_out_of_memory("Scene.build");
                }
                return accel_object(std::move(accel), c, *scene, threads);
            },
            py::arg("method") = "stbvh", py::arg("width") = 8, py::arg("threads") = 0,
            py::arg("progress") = py::none(),
            "Build an acceleration structure: method 'stbvh' | 'per_segment' | 'brute', width 4 | 8, threads (0 = all),\n"
            "progress (None, or progress(fraction) called about every 50 ms; returning False raises stbvh.Cancelled),\n"
            "and BuildConfig fields as keywords (theta, lambda, traversal_cost, intersection_cost, min_leaf_size,\n"
            "max_leaf_size, max_bins, max_depth, temporal_splits, kway_temporal, kway_theta, inline_static_triangles,\n"
            "inline_two_step_triangles, count_linear_motion_once, spatial_splits, spatial_budget, spatial_alpha,\n"
            "spatial_node_overlap, spatial_min_refs, sequential_temporal, sequential_min_refs, parallel_threshold).\n"
            "memory_limit: bytes (0 = none; default half of physical memory): a\n"
            "scene whose own arrays plus estimated build bytes exceed it is refused with MemoryError; running out of memory while building\n"
            "raises MemoryError too.")
        .def(
            "build_async",
            [](PyScene& s, const std::string& method, int width, int threads, const py::kwargs& kw) {
                return start_builds({s.scene_}, method, width, threads, kw, true);
            },
            py::arg("method") = "stbvh", py::arg("width") = 8, py::arg("threads") = 0,
            "Start build() on a native thread and return a BuildJob at once (same arguments but progress). No\n"
            "Python runs on that thread: poll job.done (e.g. from Blender's main thread) and take job.result().");

    m.def(
        "build_batch_async",
        [](const std::vector<PyScene*>& scenes, const std::string& method, int width, int threads,
           const py::kwargs& kw) {
            std::vector<std::shared_ptr<const Scene>> shared;
            for (const PyScene* s : scenes) {
                if (s == nullptr) fail("scenes must be stbvh.Scene objects");
                shared.push_back(s->scene_);
            }
            return start_builds(std::move(shared), method, width, threads, kw, false);
        },
        py::arg("scenes"), py::arg("method") = "stbvh", py::arg("width") = 8, py::arg("threads") = 0,
        "Build a list of Scenes one after another on one native thread (Scene.build's arguments but progress);\n"
        "returns a BuildJob at once whose result() is the list of Accels, in order.");

    py::class_<PyBuildJob>(m, "BuildJob", py::module_local(),
                           "A build running on a native thread (Scene.build_async); dropping it cancels the build.")
        .def_property_readonly("done", [](const PyBuildJob& j) { return j.job->done(); },
                               "Whether the build has ended (built, failed or cancelled).")
        .def_property_readonly("fraction", [](const PyBuildJob& j) { return j.job->fraction(); },
                               "About how much of the build is done, in [0, 1).")
        .def(
            "cancel",
            [](PyBuildJob& j) {
                py::gil_scoped_release release;
                j.job->cancel();
            },
            "Stop the build and wait for its thread; result() then raises stbvh.Cancelled.")
        .def(
            "result",
            [](PyBuildJob& j) -> py::object {
                std::vector<std::unique_ptr<Accel>> accels;
                try {
                    py::gil_scoped_release release;
                    accels = j.job->take();
                } catch (const std::invalid_argument& e) {
                    fail(e.what());
                } catch (const BuildCancelled&) {
                    throw Cancelled("build cancelled");
                } catch (const std::bad_alloc&) {
                    raise_out_of_memory("Scene.build_async");
                }
                py::list out;
                for (size_t i = 0; i < accels.size(); ++i)
                    out.append(accel_object(std::move(accels[i]), j.job->config(), *j.job->scenes()[i], j.threads));
                if (j.single) return out[0];
                return out;
            },
            "Wait for the builds (GIL released) and return the stbvh.Accel (Scene.build_async) or the list of them\n"
            "(build_batch_async), once; raises as build() does.");

    py::class_<AccelHandle>(m, "Accel", py::module_local(), py::dynamic_attr(), "A built acceleration structure; `stats` holds its figures.")
        .def(
            "intersect",
            [](const AccelHandle& h, const py::object& origins, const py::object& directions, const py::object& times,
               const py::object& tnear, const py::object& tfar, int threads) {
                RayBatch b = read_rays(origins, directions, times, tnear, tfar);
                const size_t n = b.rays.size();
                py::array_t<float> t(n), u(n), v(n), ng({py::ssize_t(n), py::ssize_t(3)});
                py::array_t<int32_t> gid(n), pid(n), iid(n);
                float *pt = t.mutable_data(), *pu = u.mutable_data(), *pv = v.mutable_data(), *png = ng.mutable_data();
                int32_t *pg = gid.mutable_data(), *pp = pid.mutable_data(), *pi = iid.mutable_data();
                {
                    py::gil_scoped_release release;
                    const Accel& a = *h.accel;
                    for_each_ray(n, threads ? threads : h.threads, [&](size_t i) {
                        Hit hit;
                        const bool any = a.intersect(b.rays[i], hit);
                        pt[i] = any ? hit.t : INFINITY;
                        pu[i] = hit.u, pv[i] = hit.v;
                        pg[i] = any ? int32_t(hit.geom_id) : -1;
                        pp[i] = any ? int32_t(hit.prim_id) : -1;
                        pi[i] = any && hit.inst_id != kInvalidId ? int32_t(hit.inst_id) : -1;
                        png[3 * i] = hit.Ng.x, png[3 * i + 1] = hit.Ng.y, png[3 * i + 2] = hit.Ng.z;
                    });
                }
                py::dict d;
                d["t"] = t, d["u"] = u, d["v"] = v, d["geom_id"] = gid, d["prim_id"] = pid, d["inst_id"] = iid, d["Ng"] = ng;
                return d;
            },
            py::arg("origins"), py::arg("directions"), py::arg("times"), py::arg("tnear") = 0.0f,
            py::arg("tfar") = INFINITY, py::arg("threads") = 0,
            "Closest hits: origins/directions float32 [N, 3], times [N] in [0, 1]. Returns a dict of arrays t (inf = miss),\n"
            "u, v, geom_id, prim_id (-1 = miss; inside the prototype for instance hits), inst_id (the instance's geometry id,\n"
            "-1 = not an instance), Ng [N, 3] (unnormalized geometric normal, world space).")
        .def(
            "occluded",
            [](const AccelHandle& h, const py::object& origins, const py::object& directions, const py::object& times,
               const py::object& tnear, const py::object& tfar, int threads) {
                RayBatch b = read_rays(origins, directions, times, tnear, tfar);
                const size_t n = b.rays.size();
                py::array_t<bool> mask(n);
                bool* pm = mask.mutable_data();
                {
                    py::gil_scoped_release release;
                    const Accel& a = *h.accel;
                    for_each_ray(n, threads ? threads : h.threads, [&](size_t i) { pm[i] = a.occluded(b.rays[i]); });
                }
                return mask;
            },
            py::arg("origins"), py::arg("directions"), py::arg("times"), py::arg("tnear") = 0.0f,
            py::arg("tfar") = INFINITY, py::arg("threads") = 0, "Any-hit test per ray: bool [N].");
}

}  // namespace stbvh::python

#ifndef STBVH_MODULE_NAME
#define STBVH_MODULE_NAME _native
#endif

// One module per instruction-set variant (_native_baseline, _native_avx2); stbvh/__init__.py picks one.
PYBIND11_MODULE(STBVH_MODULE_NAME, m) {
    m.doc() = "Native core of stbvh: spatial-temporal BVH build, traversal and rendering.";
    stbvh::python::bind_accel(m);
    stbvh::python::bind_render(m);
    stbvh::python::bind_render_session(m);
    stbvh::python::bind_oidn(m);
}
