#pragma once
/// \file The paper's Tables 2 and 3 on our scenes (bench_accel --paper): per scene and method the columns
/// the paper prints (MB, MBSAH, build Mprim/s, render Mray/s, peak build MB), then the ratios as the paper
/// shows them (STBVH / BVH, where the paper's BVH is Embree's per-segment BVHs: our Embree 3 peer, and our
/// own per_segment build), beside the paper's ratios and figures for the matching scenes.

#include <cstdio>
#include <string>
#include <vector>

#include "paper_scenes.h"

namespace stbvh::bench::paper {

/// One method's figures on one scene.
struct MethodFigures {
    std::string method;
    double mb = 0, sah = -1, build_mprims = 0, render_mrays = 0, peak_mb = 0;
};

/// One scene's figures: methods in the order Embree 3, stbvh w4, stbvh w8, per_segment w8, and the medians
/// over runs of the per-run render-speed ratios (each measured side by side in one interleaved run).
struct SceneFigures {
    std::string scene, description;
    size_t prims = 0, rays = 0;
    std::vector<MethodFigures> methods;
    double render_w4_embree = 0, render_w8_embree = 0, render_w4_ps = 0, render_w8_ps = 0;
};

inline std::string fixed(double v, const char* fmt = "%.2f") {
    if (v < 0) return "—";
    char buf[32];
    std::snprintf(buf, sizeof buf, fmt, v);
    return buf;
}

inline std::string ratio(double num, double den) { return num < 0 || den <= 0 ? "—" : fixed(num / den) + "×"; }

/// Markdown: the figures table, the ratios beside the paper's, and the paper's own figures.
inline void print_tables(const std::vector<SceneFigures>& scenes, int runs, int repeat) {
    std::printf("\n== paper tables (Woop et al. 2017, Tables 2 and 3) on our scenes\n\n");
    std::printf("Figures per method. MB: 2^20 bytes after the build; MBSAH: the tree's SAH cost relative to the scene's box over the whole time range, one scale for every method (Embree does not report one); "
                "build: million primitives (triangles) per second, all threads; render: million incoherent rays per "
                "second (uniform directions and times, from the surfaces; from outside for circle), one thread, each slice of the "
                "rays the best of %d, median of %d runs; peak: the largest bytes held during the build.\n\n",
                repeat, runs);
    std::printf("| scene | primitives | rays | method | MB | MBSAH | build Mprim/s | render Mray/s | peak build MB |\n");
    std::printf("|---|---:|---:|---|---:|---:|---:|---:|---:|\n");
    for (const SceneFigures& s : scenes)
        for (const MethodFigures& m : s.methods)
            std::printf("| %s | %zu | %zu | %s | %s | %s | %s | %s | %s |\n", s.scene.c_str(), s.prims, s.rays, m.method.c_str(),
                        fixed(m.mb).c_str(), fixed(m.sah).c_str(), fixed(m.build_mprims, "%.3f").c_str(), fixed(m.render_mrays, "%.3f").c_str(),
                        fixed(m.peak_mb).c_str());
    std::printf("\nRatios as the paper shows them, STBVH / BVH (below 1 is smaller for MB and peak, better for MBSAH; "
                "above 1 is faster for build and render); ours as w8 (w4). BVH is Embree 3's per-segment BVHs (the paper's "
                "baseline) or our per_segment w8; the paper's row is Embree's STBVH against Embree's per-segment BVHs on "
                "a 22-core Xeon E5-2699 v4. Render ratios are medians of per-run ratios.\n\n");
    std::printf("| scene | BVH | MB | MBSAH | build | render | peak build MB |\n|---|---|---:|---:|---:|---:|---:|\n");
    for (const SceneFigures& s : scenes) {
        const MethodFigures &e = s.methods[0], &w4 = s.methods[1], &w8 = s.methods[2], &ps = s.methods[3];
        auto pair = [](const std::string& a, const std::string& b) { return a + " (" + b + ")"; };
        std::printf("| %s | Embree 3 | %s | — | %s | %s | %s |\n", s.scene.c_str(), pair(ratio(w8.mb, e.mb), ratio(w4.mb, e.mb)).c_str(),
                    pair(ratio(w8.build_mprims, e.build_mprims), ratio(w4.build_mprims, e.build_mprims)).c_str(),
                    pair(fixed(s.render_w8_embree) + "×", fixed(s.render_w4_embree) + "×").c_str(),
                    pair(ratio(w8.peak_mb, e.peak_mb), ratio(w4.peak_mb, e.peak_mb)).c_str());
        std::printf("| %s | per_segment w8 | %s | %s | %s | %s | %s |\n", s.scene.c_str(),
                    pair(ratio(w8.mb, ps.mb), ratio(w4.mb, ps.mb)).c_str(), pair(ratio(w8.sah, ps.sah), ratio(w4.sah, ps.sah)).c_str(),
                    pair(ratio(w8.build_mprims, ps.build_mprims), ratio(w4.build_mprims, ps.build_mprims)).c_str(),
                    pair(fixed(s.render_w8_ps) + "×", fixed(s.render_w4_ps) + "×").c_str(),
                    pair(ratio(w8.peak_mb, ps.peak_mb), ratio(w4.peak_mb, ps.peak_mb)).c_str());
        if (const PaperRow* p = paper_row(s.scene))
            std::printf("| %s | paper: %s | %s | %s | %s | %s | %s |\n", s.scene.c_str(), p->scene, ratio(p->mb[1], p->mb[0]).c_str(),
                        ratio(p->sah[1], p->sah[0]).c_str(), ratio(p->build_mprims[1], p->build_mprims[0]).c_str(),
                        ratio(p->render_mrays[1], p->render_mrays[0]).c_str(), ratio(p->peak_mb[1], p->peak_mb[0]).c_str());
    }
    std::printf("\nThe paper's figures for the matching scenes (BVH / STBVH; Table 2: MB, SAH cost, build Mprim/s, render "
                "Mray/s of diffuse path tracing at 1920x1080 or 1440x1440; Table 3: peak build MB). Intel Xeon E5-2699 v4 "
                "(Broadwell, 22 cores, 2.2 GHz), 32 GB, Intel C++ 17.0.2, Linux; their scenes hold 0.1M-10.4M primitives.\n\n");
    std::printf("| our scene | paper scene | MB | SAH | build Mprim/s | render Mray/s | peak build MB |\n|---|---|---:|---:|---:|---:|---:|\n");
    for (const SceneFigures& s : scenes)
        if (const PaperRow* p = paper_row(s.scene))
            std::printf("| %s | %s | %g / %g | %g / %g | %g / %g | %g / %g | %g / %g |\n", s.scene.c_str(), p->scene, p->mb[0], p->mb[1],
                        p->sah[0], p->sah[1], p->build_mprims[0], p->build_mprims[1], p->render_mrays[0], p->render_mrays[1],
                        p->peak_mb[0], p->peak_mb[1]);
    std::printf("\n");
}

}  // namespace stbvh::bench::paper
