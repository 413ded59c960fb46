#include "facsmap/core/partial_outputs.hpp"

#include <map>
#include <mutex>
#include <system_error>

namespace facsmap {
namespace {

struct Registry {
    std::mutex mutex;
    std::map<std::size_t, std::filesystem::path> paths;
    std::size_t next = 1;
};

Registry& registry() {
    static Registry* instance = new Registry; // never destroyed: a signal may arrive while statics are torn down
    return *instance;
}

} // namespace

PartialOutput::PartialOutput(std::filesystem::path path) {
    Registry& r = registry();
    const std::lock_guard lock(r.mutex);
    id_ = r.next++;
    r.paths.emplace(id_, std::move(path));
}

PartialOutput::~PartialOutput() {
    if (id_ == 0) {
        return;
    }
    Registry& r = registry();
    const std::lock_guard lock(r.mutex);
    r.paths.erase(id_);
}

PartialOutput::PartialOutput(PartialOutput&& other) noexcept : id_(other.id_) { other.id_ = 0; }

void PartialOutput::publish(const std::function<void()>& publish) {
    Registry& r = registry();
    const std::lock_guard lock(r.mutex);
    publish();
    r.paths.erase(id_);
    id_ = 0;
}

std::size_t removePartialOutputs() noexcept {
    Registry& r = registry();
    r.mutex.lock(); // kept: the process ends next (see the header)
    for (const auto& [id, path] : r.paths) {
        std::error_code ignored;
        std::filesystem::remove_all(path, ignored);
    }
    return r.paths.size();
}

} // namespace facsmap
