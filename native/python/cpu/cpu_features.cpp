// stbvh._cpu: which instruction-set level this CPU (and its operating system) supports, so that stbvh/__init__.py
// imports a compiled variant that never executes an instruction the CPU lacks. Compiled for plain x86-64 (no
// -march), with the CPython C API only: it must load on any x86-64 machine.

#define PY_SSIZE_T_CLEAN
#include <Python.h>

namespace {

/// "avx2" if every feature of x86-64-v3 is there (AVX, AVX2, FMA, BMI1/2, F16C, LZCNT, MOVBE; libgcc checks
/// that the OS saves the AVX registers), "baseline" if x86-64-v2 is (SSE3, SSSE3, SSE4.1, SSE4.2, POPCNT), else
/// "none"; "unknown" on other architectures.
const char* cpu_level() {
#if defined(__x86_64__) && defined(__GNUC__)
    __builtin_cpu_init();
    const bool v2 = __builtin_cpu_supports("sse3") && __builtin_cpu_supports("ssse3") && __builtin_cpu_supports("sse4.1") &&
                    __builtin_cpu_supports("sse4.2") && __builtin_cpu_supports("popcnt");
    const bool v3 = v2 && __builtin_cpu_supports("avx") && __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
                    __builtin_cpu_supports("bmi") && __builtin_cpu_supports("bmi2") && __builtin_cpu_supports("f16c") &&
                    __builtin_cpu_supports("lzcnt") && __builtin_cpu_supports("movbe");
    return v3 ? "avx2" : v2 ? "baseline" : "none";
#else
    return "unknown";
#endif
}

PyObject* level(PyObject*, PyObject*) { return PyUnicode_FromString(cpu_level()); }

PyMethodDef methods[] = {
    {"level", level, METH_NOARGS,
     "Instruction-set level of this CPU: 'avx2' (x86-64-v3), 'baseline' (x86-64-v2), 'none' or 'unknown'."},
    {nullptr, nullptr, 0, nullptr}};

PyModuleDef module = {PyModuleDef_HEAD_INIT, "_cpu", "CPU feature check of stbvh (picks the compiled kernels).", -1, methods,
                      nullptr, nullptr, nullptr, nullptr};

}  // namespace

PyMODINIT_FUNC PyInit__cpu() { return PyModule_Create(&module); }
