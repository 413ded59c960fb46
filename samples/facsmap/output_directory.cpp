#include "output_directory.hpp"

#include "facsmap/core/error.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <charconv>
#include <optional>
#include <string>
#include <system_error>
#include <vector>

namespace facsmap::cli {

void checkOutputDirectory(const std::filesystem::path& directory) {
    namespace fs = std::filesystem;
    const fs::path absolute = fs::absolute(directory);
    // The nearest part of the path that exists must be a directory; what is below it does not exist yet.
    for (fs::path p = absolute; !p.empty(); p = p.parent_path()) {
        std::error_code error;
        const fs::file_status status = fs::status(p, error);
        if (fs::exists(status)) {
            if (!fs::is_directory(status)) {
                throw IoError(p, p == absolute ? "the output directory is a file"
                                               : "is not a directory, so the output directory " + directory.string() +
                                                     " cannot be made in it");
            }
            return;
        }
        if (p == p.parent_path()) {
            return;
        }
    }
}

namespace {

// Moves one staged file into place: a rename, or a copy where the two lie on different file systems.
void moveInto(const std::filesystem::path& from, const std::filesystem::path& to) {
    namespace fs = std::filesystem;
    std::error_code error;
    fs::create_directories(to.parent_path(), error);
    if (error) {
        throw IoError(to.parent_path(), "cannot create the directory: " + error.message());
    }
    fs::rename(from, to, error);
    if (!error) {
        return;
    }
    error.clear();
    fs::copy_file(from, to, fs::copy_options::overwrite_existing, error);
    if (error) {
        throw IoError(to, "cannot move the result into place: " + error.message());
    }
}

struct Leftover {
    std::string name; ///< what it stands for: "x" of ".x.partial-1-0" or of "x.tmp-1-2"
    pid_t pid = 0;
};

// The name and pid of "<name><marker><pid>-..." when the file name has that form.
std::optional<Leftover> leftover(const std::string& name, const std::string& marker, bool hidden) {
    const auto at = name.rfind(marker);
    if (at == std::string::npos || (hidden && (name.size() < 2 || name[0] != '.' || at < 2))) {
        return std::nullopt;
    }
    const char* begin = name.data() + at + marker.size();
    const char* end = name.data() + name.size();
    pid_t pid = 0;
    const auto [next, ec] = std::from_chars(begin, end, pid);
    if (ec != std::errc() || next == begin || next == end || *next != '-' || pid <= 0) {
        return std::nullopt;
    }
    return Leftover{hidden ? name.substr(1, at - 1) : name.substr(0, at), pid};
}

bool processGone(pid_t pid) { return ::kill(pid, 0) != 0 && errno == ESRCH; }

} // namespace

std::size_t removeStalePartials(const std::filesystem::path& folder,
                                const std::function<bool(const std::string& name)>& owned) {
    namespace fs = std::filesystem;
    std::error_code error;
    std::vector<fs::path> stale;
    for (const auto& entry : fs::directory_iterator(folder, error)) {
        const std::string name = entry.path().filename().string();
        std::optional<Leftover> left;
        if (entry.is_directory()) {
            left = leftover(name, ".partial-", true);
        } else if (entry.is_regular_file()) {
            left = leftover(name, ".tmp-", false);
        }
        if (left && (owned ? owned(left->name) : processGone(left->pid))) {
            stale.push_back(entry.path());
        }
    }
    std::size_t removed = 0;
    for (const fs::path& path : stale) {
        removed += fs::remove_all(path, error) > 0 ? 1 : 0;
    }
    return removed;
}

OutputLock::OutputLock(const std::filesystem::path& out) {
    file_ = out.parent_path() / ("." + out.filename().string() + ".lock");
    // The lock file is removed on release, so a process may lock a file that was just unlinked: it holds the lock
    // only when the path still names the file it locked (the usual flock + unlink pattern), else it tries again.
    for (int attempt = 0; attempt < 100; ++attempt) {
        const int fd = ::open(file_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
        if (fd < 0) {
            return; // a parent we cannot write to: no lock (the staging directory goes inside --out, see below)
        }
        if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
            const int cause = errno;
            ::close(fd);
            if (cause == EWOULDBLOCK) {
                throw IoError(out, "another facsmap process is writing it (lock " + file_.string() +
                                       "); wait for that one or choose another --out");
            }
            return; // a file system without flock: no lock
        }
        struct stat locked {};
        struct stat named {};
        if (::fstat(fd, &locked) == 0 && ::stat(file_.c_str(), &named) == 0 && locked.st_ino == named.st_ino &&
            locked.st_dev == named.st_dev) {
            fd_ = fd;
            partial_.emplace(file_);
            return;
        }
        ::close(fd);
    }
}

OutputLock::~OutputLock() {
    if (fd_ >= 0) {
        ::unlink(file_.c_str()); // while still locked: see the constructor
        ::close(fd_);
    }
}

namespace {

// The absolute --out ("dir/" and "." name the directory itself), checked by checkOutputDirectory.
std::filesystem::path checkedOutputPath(const std::filesystem::path& out) {
    std::filesystem::path path = std::filesystem::absolute(out).lexically_normal();
    if (!path.has_filename()) {
        path = path.parent_path();
    }
    checkOutputDirectory(path);
    return path;
}

} // namespace

StagedOutput::StagedOutput(const std::filesystem::path& out) : out_(checkedOutputPath(out)), lock_(out_) {
    namespace fs = std::filesystem;
    // With the lock held, every staging directory of this --out is a killed run's (without one, on a file system
    // without flock, it may be a live run's on another machine: left alone).
    if (lock_.held()) {
        const std::string outName = out_.filename().string();
        removeStalePartials(out_.parent_path(), [&](const std::string& name) { return name == outName; });
    }
    // Hidden, named by process and a per-process count: two runs never share one. Beside --out where its parent
    // lets us write (then --out is untouched until the commit), else inside --out.
    static std::atomic<unsigned> count{0};
    std::string name = ".";
    name += out_.filename().string();
    name += ".partial-";
    name += std::to_string(::getpid());
    name += '-';
    name += std::to_string(count.fetch_add(1));
    std::error_code error;
    staging_ = out_.parent_path() / name;
    fs::create_directories(staging_, error);
    if (error) {
        error.clear();
        staging_ = out_ / name;
        fs::create_directories(staging_, error);
    }
    if (error) {
        throw IoError(staging_, "cannot create the staging directory for " + out.string() + ": " + error.message());
    }
    partial_.emplace(staging_);
}

StagedOutput::~StagedOutput() {
    // Gone already after a commit. A destructor must not throw: a leftover hidden directory is the worst case.
    std::error_code ignored;
    std::filesystem::remove_all(staging_, ignored);
}

void StagedOutput::commit(const std::vector<std::string>& last) {
    // Under the partial-output lock: an interrupt sees the staged results either all in place or all staged.
    partial_->publish([&] { moveStagedIntoPlace(last); });
}

void StagedOutput::moveStagedIntoPlace(const std::vector<std::string>& last) {
    namespace fs = std::filesystem;
    // A new --out: the staging directory becomes it in one rename (all results appear at once, and a run of 10,000
    // small files does not pay 10,000 renames).
    if (!fs::exists(out_) && staging_.parent_path() == out_.parent_path()) {
        std::error_code error;
        fs::rename(staging_, out_, error);
        if (!error) {
            return;
        }
    }
    std::vector<fs::path> files;
    for (const auto& entry : fs::recursive_directory_iterator(staging_)) {
        if (entry.is_regular_file()) {
            files.push_back(fs::relative(entry.path(), staging_));
        }
    }
    // Deterministic order; the `last` names after everything else.
    std::sort(files.begin(), files.end());
    std::stable_partition(files.begin(), files.end(), [&](const fs::path& f) {
        return std::find(last.begin(), last.end(), f.string()) == last.end();
    });
    // Everything that could stop the moves half way is checked first: a directory where a result goes, or a file
    // where a result's directory goes (a run's results then stay all out, not half in).
    for (const fs::path& file : files) {
        if (fs::is_directory(out_ / file)) {
            throw IoError(out_ / file, "is a directory, in the way of this run's result of that name");
        }
        for (fs::path dir = (out_ / file).parent_path(); dir != out_.parent_path(); dir = dir.parent_path()) {
            if (fs::exists(dir) && !fs::is_directory(dir)) {
                throw IoError(dir, "is a file, in the way of this run's results in a directory of that name");
            }
        }
    }
    fs::create_directories(out_);
    for (const fs::path& file : files) {
        moveInto(staging_ / file, out_ / file);
    }
    std::error_code ignored;
    fs::remove_all(staging_, ignored);
}

} // namespace facsmap::cli
