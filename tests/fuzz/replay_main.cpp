// The fuzz targets in the plain and sanitizer builds: runs LLVMFuzzerTestOneInput on every file under the given
// folders (the seed corpora and tests/fuzz/regressions/, where every input the fuzzer ever broke facsmap with is
// kept), so a fixed crash stays fixed without clang. A crash aborts; a folder without any file fails.
// Usage: fuzz_replay_<target> FOLDER...

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size);

int main(int argc, char** argv) {
    namespace fs = std::filesystem;
    std::size_t inputs = 0;
    for (int a = 1; a < argc; ++a) {
        std::vector<fs::path> files;
        if (fs::is_directory(argv[a])) {
            for (const auto& entry : fs::recursive_directory_iterator(argv[a])) {
                if (entry.is_regular_file()) files.push_back(entry.path());
            }
        }
        if (files.empty()) {
            std::fprintf(stderr, "fuzz replay: %s holds no input\n", argv[a]);
            return 1;
        }
        std::sort(files.begin(), files.end());
        for (const fs::path& file : files) {
            std::ifstream in(file, std::ios::binary);
            const std::vector<std::uint8_t> bytes{std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
            LLVMFuzzerTestOneInput(bytes.data(), bytes.size());
            ++inputs;
        }
    }
    std::printf("fuzz replay: %zu inputs, no crash\n", inputs);
    return 0;
}
