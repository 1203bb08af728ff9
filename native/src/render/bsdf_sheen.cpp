// Cycles 4's microfiber sheen setup (bsdf_sheen.h, bsdf_sheen_setup).
#include "stbvh/render/bsdf_sheen.h"

#include <algorithm>

#include "stbvh/render/cycles_tables.h"

namespace stbvh::render {

bool SheenBsdf::setup(float roughness, float cos_no, SheenBsdf& out, float& albedo) {
    namespace ct = cycles_tables;
    const float r = std::clamp(roughness, 1e-3f, 1.0f);
    out.a = ct::lookup(ct::kTable_sheen_ltc, cos_no, r, 32, 32);
    out.b = ct::lookup(ct::kTable_sheen_ltc + 32 * 32, cos_no, r, 32, 32);
    albedo = ct::lookup(ct::kTable_sheen_ltc + 2 * 32 * 32, cos_no, r, 32, 32);
    return !(std::fabs(out.a) < 1e-5f || albedo < 1e-5f);
}

}  // namespace stbvh::render
