// libFuzzer target: the batch manifest parser (relative paths resolved against a folder that exists), then the
// shards of what it parsed.
#include "fuzz_support.hpp"

#include "facsmap/batch/manifest.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    facsmap::fuzz::refusalsOnly([&] {
        const facsmap::BatchManifest manifest =
            facsmap::parseManifest(std::string(facsmap::fuzz::text(data, size)), "fuzz.json", "/tmp");
        for (const unsigned count : {1U, 3U}) {
            for (unsigned index = 0; index < count; ++index) {
                (void)facsmap::shardTargets(manifest, facsmap::Shard{index, count});
            }
        }
    });
    return 0;
}
