// check_scene: what build_accel proves about a scene before any builder sees it (the Python binding checks the
// same things earlier with its own messages; this is the line of defence for C++ callers and fuzzers).

#include "stbvh/motion/scene_check.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace stbvh {
namespace {

[[noreturn]] void fail(size_t g, const std::string& what) {
    throw std::invalid_argument("geometry " + std::to_string(g) + ": " + what);
}

}  // namespace

void check_scene(const Scene& scene) {
    for (size_t gi = 0; gi < scene.geometries.size(); ++gi) {
        const MotionGeometry& g = scene.geometries[gi];
        if (g.type != GeometryType::Triangles && g.type != GeometryType::Curves) continue;  // other kinds check themselves
        if (g.steps < 1) fail(gi, "steps must be >= 1, got 0");
        const TimeRange r = g.time_range;
        if (!(r.lower >= 0.0f && r.upper <= 1.0f && r.lower < r.upper))
            fail(gi, "time_range must satisfy 0 <= t_begin < t_end <= 1");
        const size_t n = size_t(g.steps) * g.num_vertices;
        if (g.positions.size() != n)
            fail(gi, "positions hold " + std::to_string(g.positions.size()) + " vertices, need steps * vertices = " +
                         std::to_string(n));
        if (g.indices.size() != size_t(g.num_prims) * g.verts_per_prim())
            fail(gi, "indices hold " + std::to_string(g.indices.size()) + " values, need " +
                         std::to_string(size_t(g.num_prims) * g.verts_per_prim()));
        if (!g.material_ids.empty() && g.material_ids.size() != g.num_prims) fail(gi, "material_ids must be empty or one per primitive");
        for (size_t i = 0; i < n; ++i)
            if (!is_finite(g.positions[i])) {
                std::ostringstream s;
                s << "positions must be finite: positions[" << i / g.num_vertices << ", " << i % g.num_vertices
                  << "] = (" << g.positions[i].x << ", " << g.positions[i].y << ", " << g.positions[i].z << ")";
                fail(gi, s.str());
            }
        for (size_t i = 0; i < g.indices.size(); ++i)
            if (g.indices[i] >= g.num_vertices)
                fail(gi, "indices[" + std::to_string(i) + "] = " + std::to_string(g.indices[i]) + " is not below " +
                             std::to_string(g.num_vertices) + " vertices");
        if (g.type == GeometryType::Curves) {
            if (g.radii.size() != n) fail(gi, "radii must hold steps * vertices values");
            for (size_t i = 0; i < n; ++i)
                if (!(std::isfinite(g.radii[i]) && g.radii[i] >= 0.0f))
                    fail(gi, "radii must be finite and >= 0: radii[" + std::to_string(i) + "]");
        }
    }
}

}  // namespace stbvh
