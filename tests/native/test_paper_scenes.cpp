// The paper-like benchmark scenes (native/bench/paper_scenes.h): midpoint refinement, step counts per
// scene, and the paper's figures as transcribed (each STBVH / BVH ratio as the paper prints it).
#include <gtest/gtest.h>

#include <fstream>
#include <map>

#include "../../native/bench/paper_scenes.h"

using namespace stbvh;
using namespace stbvh::bench;

TEST(PaperScenes, RefinementSharesMidpointsAndInterpolates) {
    // A unit square of two triangles: two levels give a 5 x 5 vertex grid and 32 triangles.
    const std::vector<uint32_t> square = {0, 1, 2, 0, 2, 3};
    const paper::Refinement r = paper::refine(square, 4, 2);
    EXPECT_EQ(r.indices.size() / 3, 32u);
    EXPECT_EQ(r.weights.size(), 25u);
    for (const auto& w : r.weights) {
        float sum = 0.0f;
        for (const auto& e : w) {
            EXPECT_GE(e.second, 0.0f);
            sum += e.second;
        }
        EXPECT_NEAR(sum, 1.0f, 1e-6f);
    }
    const std::vector<Vec3f> corners = {Vec3f(0, 0, 0), Vec3f(4, 0, 0), Vec3f(4, 4, 0), Vec3f(0, 4, 0)};
    const std::vector<Vec3f> p = r.apply(corners);
    std::map<std::pair<int, int>, int> grid;  // every grid point of spacing 1 exactly once
    for (const Vec3f& v : p) {
        EXPECT_FLOAT_EQ(v.x, std::round(v.x));
        EXPECT_FLOAT_EQ(v.y, std::round(v.y));
        ++grid[{int(v.x), int(v.y)}];
    }
    EXPECT_EQ(grid.size(), 25u);
    float area = 0.0f;
    for (size_t t = 0; t < r.indices.size(); t += 3)
        area += 0.5f * length(cross(p[r.indices[t + 1]] - p[r.indices[t]], p[r.indices[t + 2]] - p[r.indices[t]]));
    EXPECT_NEAR(area, 16.0f, 1e-4f);
}

TEST(PaperScenes, TrainHasNineAndThreeStepGroupsAndNoStaticGeometry) {
    const BenchScene bs = paper::train_scene();
    std::map<uint32_t, size_t> prims_by_steps;
    for (const MotionGeometry& g : bs.scene->geometries) prims_by_steps[g.steps] += g.num_prims;
    ASSERT_EQ(prims_by_steps.size(), 2u);
    EXPECT_EQ(prims_by_steps[9], 6u * 14400u + 48u * 576u);
    EXPECT_EQ(prims_by_steps[3], 10u * 1024u);
}

TEST(PaperScenes, CharacterScenesHaveThePapersStepCounts) {
    const std::string path = "../shared/scenes/Horse.glb";
    for (const char* base : {"", "../", "../../", "../../../"}) {  // the repository root, build/, build/tests/native
        std::ifstream f(std::string(base) + path);
        if (!f) continue;
        const std::string p = std::string(base) + path;
        const BenchScene c = paper::character_scene(p, "paper_character", 1.0f, 17);
        ASSERT_EQ(c.scene->geometries.size(), 2u);
        EXPECT_EQ(c.scene->geometries[0].steps, 17u);
        EXPECT_EQ(c.scene->geometries[0].num_prims, 984u * 64u);
        EXPECT_EQ(c.scene->geometries[1].steps, 15u);
        EXPECT_EQ(paper::character_scene(p, "paper_rotate2", 2.0f, 33).scene->geometries.size(), 1u);
        const BenchScene t = paper::translate_scene(p);
        const MotionGeometry& g = t.scene->geometries[0];
        ASSERT_EQ(g.steps, 6u);
        // Pure translation: every vertex moves by the same vector between steps.
        const Vec3f d0 = g.positions[g.num_vertices] - g.positions[0];
        for (uint32_t v = 0; v < g.num_vertices; v += 97)
            EXPECT_NEAR(length(g.positions[size_t(g.num_vertices) + v] - g.positions[v] - d0), 0.0f, 1e-4f);
        return;
    }
    GTEST_SKIP() << "Horse.glb not found under ../shared/scenes (the benchmark skips these scenes too)";
}

TEST(PaperScenes, PapersFiguresGiveThePapersRatios) {
    // Table 2's and Table 3's printed ratio columns (MB, SAH, build, render, peak), in the paper's row order.
    const std::pair<const char*, std::array<double, 5>> printed[] = {
        {"paper_character", {0.99, 1.07, 0.67, 0.92, 1.65}}, {"paper_translate", {0.54, 1.06, 0.87, 1.01, 0.75}},
        {"paper_rotate05", {1.01, 0.80, 0.64, 0.95, 1.97}},  {"paper_rotate2", {1.01, 1.19, 0.74, 0.91, 1.71}},
        {"paper_crowd", {0.11, 1.01, 4.16, 1.24, 0.21}},     {"paper_train", {0.86, 1.05, 0.61, 0.96, 1.21}}};
    for (const auto& [scene, ratio] : printed) {
        const paper::PaperRow* r = paper::paper_row(scene);
        ASSERT_NE(r, nullptr) << scene;
        const double* cols[] = {r->mb, r->sah, r->build_mprims, r->render_mrays, r->peak_mb};
        for (int c = 0; c < 5; ++c) EXPECT_NEAR(cols[c][1] / cols[c][0], ratio[c], 0.011) << scene << " column " << c;
    }
    EXPECT_EQ(paper::paper_row("circle"), nullptr);
}
