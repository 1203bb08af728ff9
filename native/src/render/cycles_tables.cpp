// Cycles 4.5's BSDF tables and its linear lookup (kernel/util/lookup_table.h).
#include "stbvh/render/cycles_tables.h"

#include <algorithm>

namespace stbvh::render::cycles_tables {

#include "cycles_tables_data.inc"

float lookup(const float* table, float x, int size) {
    x = std::clamp(x, 0.0f, 1.0f) * float(size - 1);
    const int index = std::min(int(x), size - 1);
    const int nindex = std::min(index + 1, size - 1);
    const float t = x - float(index);
    const float d0 = table[index];
    if (t == 0.0f) return d0;
    return (1.0f - t) * d0 + t * table[nindex];
}

float lookup(const float* table, float x, float y, int xsize, int ysize) {
    y = std::clamp(y, 0.0f, 1.0f) * float(ysize - 1);
    const int index = std::min(int(y), ysize - 1);
    const int nindex = std::min(index + 1, ysize - 1);
    const float t = y - float(index);
    const float d0 = lookup(table + xsize * index, x, xsize);
    if (t == 0.0f) return d0;
    return (1.0f - t) * d0 + t * lookup(table + xsize * nindex, x, xsize);
}

float lookup(const float* table, float x, float y, float z, int xsize, int ysize, int zsize) {
    z = std::clamp(z, 0.0f, 1.0f) * float(zsize - 1);
    const int index = std::min(int(z), zsize - 1);
    const int nindex = std::min(index + 1, zsize - 1);
    const float t = z - float(index);
    const float d0 = lookup(table + xsize * ysize * index, x, y, xsize, ysize);
    if (t == 0.0f) return d0;
    return (1.0f - t) * d0 + t * lookup(table + xsize * ysize * nindex, x, y, xsize, ysize);
}

}  // namespace stbvh::render::cycles_tables
