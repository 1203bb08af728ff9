// Placeholder until the renderer lands (issue 3): the module must link.
#include "bindings.h"

namespace stbvh::python {
void bind_render(pybind11::module_&) {}
}  // namespace stbvh::python
