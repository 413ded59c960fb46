#include "facsmap/batch/done_record.hpp"

#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/checksum.hpp"
#include "facsmap/core/error.hpp"

#include "whole_file.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>

namespace facsmap {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

std::uint64_t parseHex(const std::string& text) {
    if (text.size() != 16) {
        throw std::invalid_argument("checksum");
    }
    return std::stoull(text, nullptr, 16);
}

} // namespace

const JobRecord* DoneRecord::find(const std::string& job) const {
    const auto it = std::find_if(jobs.begin(), jobs.end(), [&](const JobRecord& r) { return r.job == job; });
    return it == jobs.end() ? nullptr : &*it;
}

void DoneRecord::put(JobRecord record) {
    drop(record.job);
    jobs.push_back(std::move(record));
}

void DoneRecord::drop(const std::string& job) {
    jobs.erase(std::remove_if(jobs.begin(), jobs.end(), [&](const JobRecord& r) { return r.job == job; }), jobs.end());
}

DoneRecord readDoneRecord(const fs::path& file) {
    const std::optional<std::string> content = detail::readWholeFile(file);
    if (!content) {
        return {};
    }
    // Anything unexpected means "not done": the jobs rerun and the record is rewritten whole.
    try {
        const Json root = Json::parse(*content);
        DoneRecord record;
        for (const Json& job : root.at("jobs")) {
            JobRecord r{job.at("job").get<std::string>(), job.at("key").get<std::string>(), {}};
            for (const auto& [path, checksum] : job.at("files").items()) {
                r.files.push_back(RecordedFile{path, parseHex(checksum.get<std::string>())});
            }
            record.jobs.push_back(std::move(r));
        }
        return record;
    } catch (const std::exception&) {
        return {};
    }
}

void writeDoneRecord(const fs::path& file, const DoneRecord& record) {
    // In job-name order: the file depends on what was done, not on the order the jobs were redone in.
    std::vector<const JobRecord*> sorted;
    for (const JobRecord& job : record.jobs) {
        sorted.push_back(&job);
    }
    std::sort(sorted.begin(), sorted.end(), [](const JobRecord* a, const JobRecord* b) { return a->job < b->job; });
    Json jobs = Json::array();
    for (const JobRecord* jobPointer : sorted) {
        const JobRecord& job = *jobPointer;
        Json files = Json::object();
        for (const RecordedFile& f : job.files) {
            files[f.path] = checksumHex(f.checksum);
        }
        jobs.push_back(Json{{"job", job.job}, {"key", job.key}, {"files", files}});
    }
    const std::string text = Json{{"jobs", jobs}}.dump(1) + "\n";
    writeFileAtomically(file, [&](std::ostream& os) { os << text; });
}

std::vector<RecordedFile> checksumFiles(const fs::path& folder, const std::string& sub,
                                        const std::vector<std::string>& skip) {
    std::vector<RecordedFile> files;
    auto add = [&](const fs::directory_entry& entry) {
        if (!entry.is_regular_file()) {
            return;
        }
        const std::string relative = fs::relative(entry.path(), folder).generic_string();
        if (std::find(skip.begin(), skip.end(), relative) == skip.end()) {
            files.push_back(RecordedFile{relative, fileChecksum(entry.path())});
        }
    };
    if (sub.empty()) {
        for (const auto& entry : fs::directory_iterator(folder)) {
            add(entry);
        }
    } else {
        for (const auto& entry : fs::recursive_directory_iterator(folder / sub)) {
            add(entry);
        }
    }
    std::sort(files.begin(), files.end(), [](const RecordedFile& a, const RecordedFile& b) { return a.path < b.path; });
    return files;
}

bool filesIntact(const fs::path& folder, const JobRecord& record) {
    for (const RecordedFile& f : record.files) {
        std::error_code error;
        if (!fs::is_regular_file(folder / f.path, error)) {
            return false;
        }
        try {
            if (fileChecksum(folder / f.path) != f.checksum) {
                return false;
            }
        } catch (const IoError&) {
            return false;
        }
    }
    return true;
}

} // namespace facsmap
