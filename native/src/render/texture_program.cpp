// Texture programs: Cycles' SVM math, mix, invert, normal map and bump nodes over a few registers.
#include "stbvh/render/texture_program.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "stbvh/render/principled.h"
#include "stbvh/render/texture.h"

namespace stbvh::render {

namespace {

inline float saturate(float x) { return std::clamp(x, 0.0f, 1.0f); }
inline Vec3f saturate(Vec3f c) { return {saturate(c.x), saturate(c.y), saturate(c.z)}; }
inline Vec3f safe_normalize(Vec3f v) {
    const float l = length(v);
    return l > 0.0f && std::isfinite(l) ? v / l : Vec3f(0.0f);
}

/// Cycles' svm_math (kernel/svm/math_util.h), with its safe_* conventions.
float math_op(MathOp op, float a, float b, float c) {
    switch (op) {
        case MathOp::Add: return a + b;
        case MathOp::Subtract: return a - b;
        case MathOp::Multiply: return a * b;
        case MathOp::Divide: return b != 0.0f ? a / b : 0.0f;
        case MathOp::Power: return (a < 0.0f && b != std::floor(b)) ? 0.0f : std::pow(a, b);
        case MathOp::Minimum: return std::fmin(a, b);
        case MathOp::Maximum: return std::fmax(a, b);
        case MathOp::Clamp: return std::fmin(std::fmax(a, b), c);  // Clamp node (Min Max): a in [b, c]
        case MathOp::MultiplyAdd: return a * b + c;
        case MathOp::Absolute: return std::fabs(a);
        case MathOp::Modulo: return b != 0.0f ? std::fmod(a, b) : 0.0f;
        case MathOp::Floor: return std::floor(a);
        case MathOp::Ceil: return std::ceil(a);
        case MathOp::Fraction: return a - std::floor(a);
        case MathOp::Sqrt: return a > 0.0f ? std::sqrt(a) : 0.0f;
        case MathOp::LessThan: return a < b ? 1.0f : 0.0f;
        case MathOp::GreaterThan: return a > b ? 1.0f : 0.0f;
        case MathOp::Sine: return std::sin(a);
        case MathOp::Cosine: return std::cos(a);
        case MathOp::Round: return std::floor(a + 0.5f);
        case MathOp::Logarithm: return (a > 0.0f && b > 0.0f) ? std::log(a) / std::log(b) : 0.0f;
        case MathOp::Exponent: return std::exp(a);
    }
    return 0.0f;
}

/// Cycles' svm_mix (kernel/svm/color_util.h); a clamped factor is a Math op before it.
Vec3f mix_blend(MixBlend blend, float t, Vec3f c1, Vec3f c2) {
    const float tm = 1.0f - t;
    switch (blend) {
        case MixBlend::Mix: return lerp(c1, c2, t);
        case MixBlend::Add: return lerp(c1, c1 + c2, t);
        case MixBlend::Multiply: return lerp(c1, c1 * c2, t);
        case MixBlend::Subtract: return lerp(c1, c1 - c2, t);
        case MixBlend::Screen: return Vec3f(1.0f) - (Vec3f(tm) + t * (Vec3f(1.0f) - c2)) * (Vec3f(1.0f) - c1);
        case MixBlend::Divide: {
            Vec3f o = c1;
            for (int i = 0; i < 3; ++i)
                if (c2[i] != 0.0f) o[i] = tm * o[i] + t * o[i] / c2[i];
            return o;
        }
        case MixBlend::Difference: return lerp(c1, abs(c1 - c2), t);
        case MixBlend::Darken: return lerp(c1, min(c1, c2), t);
        case MixBlend::Lighten: return lerp(c1, max(c1, c2), t);
        case MixBlend::Overlay: {
            Vec3f o = c1;
            for (int i = 0; i < 3; ++i)
                o[i] = o[i] < 0.5f ? o[i] * (tm + 2.0f * t * c2[i]) : 1.0f - (tm + 2.0f * t * (1.0f - c2[i])) * (1.0f - o[i]);
            return o;
        }
        case MixBlend::LinearLight: return c1 + t * (2.0f * c2 + Vec3f(-1.0f));
        case MixBlend::SoftLight: {
            const Vec3f scr = Vec3f(1.0f) - (Vec3f(1.0f) - c2) * (Vec3f(1.0f) - c1);
            return c1 * tm + t * ((Vec3f(1.0f) - c1) * c2 * c1 + c1 * scr);
        }
        case MixBlend::Dodge:
        case MixBlend::Burn: return lerp(c1, c2, t);  // not emitted by the add-on (reported there)
    }
    return c1;
}

struct Registers {
    std::array<Vec3f, kTextureRegisters> r{};
    Vec3f get(int i) const { return i >= 0 ? r[size_t(i)] : Vec3f(0.0f); }
};

void run_ops(const TextureOp* ops, size_t n, const ShadingContext& ctx, const TextureSet& textures, Registers& R);

/// Re-run the `count` ops before `ops[i]` at the context moved by d; the register file afterwards.
Registers rerun_moved(const TextureOp* ops, size_t i, const ShadingContext& ctx, const TextureSet& textures,
                      const Registers& R, Vec3f d) {
    Registers moved = R;
    const size_t count = std::min<size_t>(size_t(ops[i].count), i);
    run_ops(ops + (i - count), count, ctx.moved(d), textures, moved);
    return moved;
}

void run_ops(const TextureOp* ops, size_t n, const ShadingContext& ctx, const TextureSet& textures, Registers& R) {
    for (size_t i = 0; i < n; ++i) {
        const TextureOp& op = ops[i];
        const Vec3f a = R.get(op.a), b = R.get(op.b), c = R.get(op.c);
        Vec3f out(0.0f);
        switch (op.code) {
            case TexOpCode::Const: out = {op.f[0], op.f[1], op.f[2]}; break;
            case TexOpCode::Attribute: out = ctx.attribute(op.index, ctx.b1, ctx.b2); break;
            case TexOpCode::Position: out = ctx.P; break;
            case TexOpCode::Normal: out = ctx.N; break;
            case TexOpCode::Transform: {
                const auto& f = op.f;
                out = {f[0] * a.x + f[1] * a.y + f[2] * a.z + f[9], f[3] * a.x + f[4] * a.y + f[5] * a.z + f[10],
                       f[6] * a.x + f[7] * a.y + f[8] * a.z + f[11]};
                if (op.sub & 1) out = safe_normalize(out);
                break;
            }
            case TexOpCode::Math: {
                float x = math_op(MathOp(op.sub), a.x, b.x, c.x);
                if (!std::isfinite(x)) x = 0.0f;
                out = Vec3f(op.clamp ? saturate(x) : x);
                break;
            }
            case TexOpCode::Mix: out = mix_blend(MixBlend(op.sub), a.x, b, c); if (op.clamp) out = saturate(out); break;
            case TexOpCode::Invert: out = lerp(b, Vec3f(1.0f) - b, a.x); break;
            case TexOpCode::Separate: out = Vec3f(a[std::min<int>(op.sub, 2)]); break;
            case TexOpCode::Combine: out = {a.x, b.x, c.x}; break;
            case TexOpCode::Luminance: out = Vec3f(rgb_luminance(a)); break;
            case TexOpCode::Average: out = Vec3f((a.x + a.y + a.z) / 3.0f); break;
            case TexOpCode::Image: {
                float dudx = 0, dvdx = 0, dudy = 0, dvdy = 0;
                if (op.count > 0 && (dot(ctx.dPdx, ctx.dPdx) > 0.0f || dot(ctx.dPdy, ctx.dPdy) > 0.0f)) {
                    const Vec3f ax = rerun_moved(ops, i, ctx, textures, R, ctx.dPdx).get(op.a);
                    const Vec3f ay = rerun_moved(ops, i, ctx, textures, R, ctx.dPdy).get(op.a);
                    dudx = ax.x - a.x, dvdx = ax.y - a.y, dudy = ay.x - a.x, dvdy = ay.y - a.y;
                }
                const TexelValue t = textures.lookup(op.index, a.x, a.y, dudx, dvdx, dudy, dvdy);
                out = t.color;
                if (op.dst + 1 < kTextureRegisters) R.r[size_t(op.dst + 1)] = Vec3f(t.alpha);
                break;
            }
            case TexOpCode::NormalMap: {
                // Cycles' svm_node_normal_map (tangent space): the unnormalized smooth normal and the
                // MikkTSpace tangent and sign, then strength blends towards the shading normal.
                const Vec3f col = 2.0f * (a + Vec3f(-0.5f));
                Vec3f T = ctx.attribute(op.index, ctx.b1, ctx.b2);
                float sign = ctx.attribute(op.index + 3, ctx.b1, ctx.b2).x < 0.0f ? -1.0f : 1.0f;
                if (ctx.object_tangents) {  // as the export does for baked meshes: M t, the sign flipped in a mirror
                    T = ctx.object_to_world.vector(T);
                    if (ctx.object_to_world.determinant() < 0.0f) sign = -sign;
                }
                const Vec3f Nn = ctx.backfacing ? -ctx.N : ctx.N;  // as the mesh is oriented
                const Vec3f Tp = safe_normalize(T - Nn * dot(Nn, T));  // tangents follow the (moving) normal
                const Vec3f B = sign * cross(Nn, Tp);
                Vec3f Nm = safe_normalize(col.x * Tp + col.y * B + col.z * Nn);
                if (ctx.backfacing) Nm = -Nm;
                const float strength = b.x;
                if (strength != 1.0f) Nm = safe_normalize(ctx.N + (Nm - ctx.N) * std::max(strength, 0.0f));
                out = dot(Nm, Nm) > 0.0f && dot(Tp, Tp) > 0.0f ? Nm : ctx.N;
                break;
            }
            case TexOpCode::Bump: {
                // Cycles' svm_node_set_bump: heights at P, P + dPdx, P + dPdy.
                const Vec3f n_in = op.c >= 0 ? c : ctx.N;
                // Filter width f0 (Cycles 4.3+): heights at P + w·dP; the gradient is the same up to w
                // (Cycles scales |det| by w instead: the same direction). f0 <= 0: 1, the 3.x offset.
                const float w = op.f[0] > 0.0f ? op.f[0] : 1.0f;
                const Vec3f dx = ctx.bump_dx * w, dy = ctx.bump_dy * w;
                const float hc = R.get(op.sub).x;
                const float hx = rerun_moved(ops, i, ctx, textures, R, dx).get(op.sub).x;
                const float hy = rerun_moved(ops, i, ctx, textures, R, dy).get(op.sub).x;
                const Vec3f Rx = cross(dy, n_in), Ry = cross(n_in, dx);
                const float det = dot(dx, Rx);
                const Vec3f surfgrad = (hx - hc) * Rx + (hy - hc) * Ry;
                const float scale = op.clamp ? -b.x : b.x;
                const float strength = std::max(a.x, 0.0f);
                Vec3f n = safe_normalize(std::fabs(det) * n_in - scale * (det < 0.0f ? -1.0f : 1.0f) * surfgrad);
                out = dot(n, n) > 0.0f ? safe_normalize(strength * n + (1.0f - strength) * n_in) : n_in;
                break;
            }
        }
        if (!is_finite(out)) out = Vec3f(0.0f);
        if (op.dst >= 0 && op.dst < kTextureRegisters) R.r[size_t(op.dst)] = out;
    }
}

}  // namespace

Vec3f ShadingContext::attribute(int offset, float u1, float u2) const {
    const float u0 = 1.0f - u1 - u2;
    if (offset < 0) {
        if (!uv) return Vec3f(0.0f);
        return {uv[0] * u0 + uv[2] * u1 + uv[4] * u2, uv[1] * u0 + uv[3] * u1 + uv[5] * u2, 0.0f};
    }
    if (!attributes || offset >= channels) return Vec3f(0.0f);
    Vec3f out(0.0f);
    for (int k = 0; k < 3 && offset + k < channels; ++k) {
        const float* a = attributes + offset + k;
        out[k] = a[0] * u0 + a[channels] * u1 + a[2 * channels] * u2;
    }
    return out;
}

ShadingContext ShadingContext::moved(Vec3f d) const {
    ShadingContext c = *this;
    c.P = P + d;
    c.b1 = b1 + dot(grad_b1, d);  // linear extrapolation across the edge, as Cycles' attribute derivatives
    c.b2 = b2 + dot(grad_b2, d);
    c.dPdx = c.dPdy = c.bump_dx = c.bump_dy = Vec3f(0.0f);  // nested lookups read the finest level
    return c;
}

void TextureProgram::validate(size_t textures, const char* what) const {
    auto bad = [&](size_t i, const std::string& msg) {
        throw std::invalid_argument(std::string(what) + " op " + std::to_string(i) + ": " + msg);
    };
    if (out < 0 || out >= kTextureRegisters) bad(ops.size(), "output register out of range");
    for (size_t i = 0; i < ops.size(); ++i) {
        const TextureOp& op = ops[i];
        if (uint8_t(op.code) > uint8_t(TexOpCode::Bump)) bad(i, "unknown op code");
        for (int r : {int(op.dst), int(op.a), int(op.b), int(op.c)})
            if (r < -1 || r >= kTextureRegisters) bad(i, "register " + std::to_string(r) + " out of range");
        if (op.dst < 0) bad(i, "no destination register");
        if (op.count < 0 || size_t(op.count) > i) bad(i, "re-run count " + std::to_string(op.count) + " out of range");
        if (op.code == TexOpCode::Image && (op.index < 0 || size_t(op.index) >= textures))
            bad(i, "texture index " + std::to_string(op.index) + " out of range");
        if (op.code == TexOpCode::Math && op.sub > uint8_t(MathOp::Exponent)) bad(i, "unknown math op");
        if (op.code == TexOpCode::Mix && op.sub > uint8_t(MixBlend::LinearLight)) bad(i, "unknown blend type");
        if (op.code == TexOpCode::Bump && op.sub >= kTextureRegisters) bad(i, "height register out of range");
        for (float f : op.f)
            if (!std::isfinite(f)) bad(i, "constants must be finite");
    }
}

Vec3f run_texture_program(const TextureProgram& program, const ShadingContext& ctx, const TextureSet& textures) {
    Registers R;
    run_ops(program.ops.data(), program.ops.size(), ctx, textures, R);
    return R.get(program.out);
}

}  // namespace stbvh::render
