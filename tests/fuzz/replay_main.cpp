// Replays fuzz inputs through a libFuzzer target without libFuzzer (any compiler): every file named on the
// command line, or every file in a named directory, is passed to LLVMFuzzerTestOneInput once. A finding
// aborts, so ctest fails. This is how tests/fuzz/regressions and tests/fuzz/corpus run in `./dev test`.

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);

namespace {

void replay(const std::filesystem::path& file) {
    std::ifstream in(file, std::ios::binary);
    const std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    LLVMFuzzerTestOneInput(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
}

}  // namespace

int main(int argc, char** argv) {
    size_t count = 0;
    for (int i = 1; i < argc; ++i) {
        const std::filesystem::path p(argv[i]);
        if (std::filesystem::is_directory(p)) {
            for (const auto& e : std::filesystem::directory_iterator(p))
                if (e.is_regular_file()) replay(e.path()), ++count;
        } else {
            replay(p), ++count;
        }
    }
    std::printf("replayed %zu inputs, no finding\n", count);
    return count > 0 ? 0 : 1;
}
