#include "facsmap/rig/rig_file.hpp"

#include "facsmap/core/checksum.hpp"

#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstring>
#include <fstream>
#include <memory>
#include <string_view>
#include <type_traits>

#if defined(__unix__) || defined(__APPLE__)
#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#define FACSMAP_RIG_MMAP 1
#else
#define FACSMAP_RIG_MMAP 0
#endif

namespace facsmap {
namespace {

static_assert(std::endian::native == std::endian::little, "the .facsrig writer assumes a little-endian host");

// BTRI and BPTS are bulk copies: the in-memory layouts must be the file's packed records.
static_assert(sizeof(Triangle) == 12 && std::is_trivially_copyable_v<Triangle>);
static_assert(sizeof(BoundPoint) == 20 && std::is_trivially_copyable_v<BoundPoint> && offsetof(BoundPoint, b1) == 4 &&
              offsetof(BoundPoint, b2) == 8 && offsetof(BoundPoint, offset) == 12 &&
              offsetof(BoundPoint, weight) == 16);

constexpr char kMagic[8] = {'F', 'A', 'C', 'S', 'R', 'I', 'G', '\0'};
constexpr std::size_t kHeaderBytes = 32;

std::uint32_t tag(const char (&name)[5]) {
    std::uint32_t value = 0;
    std::memcpy(&value, name, 4);
    return value;
}

class Writer {
  public:
    template <typename T> void pod(const T& value) {
        const auto* bytes = reinterpret_cast<const std::uint8_t*>(&value);
        out_.insert(out_.end(), bytes, bytes + sizeof(T));
    }
    void bytes(const void* data, std::size_t size) {
        const auto* p = static_cast<const std::uint8_t*>(data);
        out_.insert(out_.end(), p, p + size);
    }
    void string(const std::string& s) {
        pod(static_cast<std::uint32_t>(s.size()));
        bytes(s.data(), s.size());
    }
    template <typename Matrix> void matrix(const Matrix& m) {
        pod(static_cast<std::uint64_t>(m.rows()));
        pod(static_cast<std::uint64_t>(m.cols()));
        // Row-major storage (Positions, TexCoords): one bulk copy.
        bytes(m.data(), static_cast<std::size_t>(m.size()) * sizeof(double));
    }
    std::vector<std::uint8_t>& data() { return out_; }

  private:
    std::vector<std::uint8_t> out_;
};

class Reader {
  public:
    Reader(const std::filesystem::path& file, const std::uint8_t* data, std::size_t begin, std::size_t end)
        : file_(file), data_(data), at_(begin), end_(end) {}
    std::size_t offset() const { return at_; }
    bool done() const { return at_ >= end_; }
    void skipTo(std::size_t offset) { at_ = offset; }
    void need(std::size_t size, const char* what) const {
        if (size > end_ - at_) {
            throw IoError::atByte(file_, at_,
                                  std::string("truncated ") + what + " (needs " + std::to_string(size) + " bytes, " +
                                      std::to_string(end_ - at_) + " left)");
        }
    }
    // `count` items of `itemBytes` each, at least: compared by division, since count * itemBytes overflows for a
    // damaged count (fuzz_rig_payload found one that passed need() and asked for exabytes).
    void needItems(std::uint64_t count, std::size_t itemBytes, const char* what) const {
        if (count > (end_ - at_) / itemBytes) {
            truncated(what, count, itemBytes);
        }
    }
    template <typename T> T pod(const char* what) {
        need(sizeof(T), what);
        T value;
        std::memcpy(&value, data_ + at_, sizeof(T));
        at_ += sizeof(T);
        return value;
    }
    std::string string(const char* what) {
        const auto size = pod<std::uint32_t>(what);
        need(size, what);
        std::string s(reinterpret_cast<const char*>(data_ + at_), size);
        at_ += size;
        return s;
    }
    template <typename Matrix> Matrix matrix(const char* what, Eigen::Index columns) {
        const std::size_t where = at_;
        const auto rows = pod<std::uint64_t>(what);
        const auto cols = pod<std::uint64_t>(what);
        if (cols != static_cast<std::uint64_t>(columns) && !(rows == 0 && cols == 0)) {
            throw IoError::atByte(file_, where,
                                  std::string(what) + ": " + std::to_string(cols) + " columns, expected " +
                                      std::to_string(columns));
        }
        const std::size_t rowBytes = sizeof(double) * static_cast<std::size_t>(columns);
        needItems(rows, rowBytes, what);
        Matrix m(static_cast<Eigen::Index>(rows), columns);
        bulk(m.data(), static_cast<std::size_t>(m.size()) * sizeof(double));
        return m;
    }
    template <typename T> std::vector<T> array(const char* what) {
        const auto count = pod<std::uint64_t>(what);
        needItems(count, sizeof(T), what);
        std::vector<T> values(count);
        bulk(values.data(), count * sizeof(T));
        return values;
    }
    // Raw copy of `size` bytes the caller has checked with need(). An empty array has no storage (a null data()),
    // which memcpy must not be given even for 0 bytes.
    void bulk(void* destination, std::size_t size) {
        if (size > 0) std::memcpy(destination, data_ + at_, size);
        at_ += size;
    }
    // `count` items of `itemBytes` each do not fit in what is left (the product is not formed: it may overflow).
    [[noreturn]] void truncated(const char* what, std::uint64_t count, std::size_t itemBytes) const {
        throw IoError::atByte(file_, at_,
                              std::string("truncated ") + what + " (" + std::to_string(count) + " items of " +
                                  std::to_string(itemBytes) + " bytes, " + std::to_string(end_ - at_) + " bytes left)");
    }
    [[noreturn]] void fail(std::size_t where, const std::string& problem) const {
        throw IoError::atByte(file_, where, problem);
    }

  private:
    const std::filesystem::path& file_;
    const std::uint8_t* data_;
    std::size_t at_;
    std::size_t end_;
};

// The whole file, read-only. POSIX: a populated private mapping of the page cache. Copying the file into a fresh
// buffer first cost more than everything else together (page faults on tens of MB of new memory, measured ~4x the
// parse); elsewhere: one read into an uninitialised buffer.
class FileBytes {
  public:
    explicit FileBytes(const std::filesystem::path& file) {
#if FACSMAP_RIG_MMAP
        const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
        if (fd < 0) {
            throw IoError(file, "cannot open rig file for reading");
        }
        struct stat info {};
        if (::fstat(fd, &info) != 0) {
            ::close(fd);
            throw IoError(file, "cannot stat rig file");
        }
        size_ = static_cast<std::size_t>(info.st_size);
        if (size_ > 0) {
#ifdef MAP_POPULATE
            constexpr int flags = MAP_PRIVATE | MAP_POPULATE;
#else
            constexpr int flags = MAP_PRIVATE;
#endif
            void* mapped = ::mmap(nullptr, size_, PROT_READ, flags, fd, 0);
            if (mapped == MAP_FAILED) {
                ::close(fd);
                throw IoError(file, "cannot map rig file for reading");
            }
            mapped_ = mapped;
            data_ = static_cast<const std::uint8_t*>(mapped);
        }
        ::close(fd);
#else
        std::ifstream in(file, std::ios::binary | std::ios::ate);
        if (!in) {
            throw IoError(file, "cannot open rig file for reading");
        }
        size_ = static_cast<std::size_t>(in.tellg());
        buffer_.reset(new std::uint8_t[std::max<std::size_t>(size_, 1)]); // uninitialised: the read fills it
        in.seekg(0);
        if (size_ > 0 && !in.read(reinterpret_cast<char*>(buffer_.get()), static_cast<std::streamsize>(size_))) {
            throw IoError(file, "read failed");
        }
        data_ = buffer_.get();
#endif
    }
    ~FileBytes() {
#if FACSMAP_RIG_MMAP
        if (mapped_ != nullptr) ::munmap(mapped_, size_);
#endif
    }
    FileBytes(const FileBytes&) = delete;
    FileBytes& operator=(const FileBytes&) = delete;
    const std::uint8_t* data() const { return data_; }
    std::size_t size() const { return size_; }

  private:
    const std::uint8_t* data_ = nullptr;
    std::size_t size_ = 0;
#if FACSMAP_RIG_MMAP
    void* mapped_ = nullptr;
#else
    std::unique_ptr<std::uint8_t[]> buffer_;
#endif
};

void checkConsistent(const Rig& rig) {
    const auto templateSize = static_cast<std::size_t>(rig.templateNeutral.rows());
    for (const Triangle& t : rig.binding.templateTriangles) {
        for (std::uint32_t v : t) {
            if (v >= templateSize)
                throw InvalidInput("rig: a binding triangle uses vertex " + std::to_string(v) + " beyond the template");
        }
    }
    if (!rig.binding.points.empty() && rig.binding.points.size() != rig.target.vertexCount()) {
        throw InvalidInput("rig: " + std::to_string(rig.binding.points.size()) + " bound points for " +
                           std::to_string(rig.target.vertexCount()) + " target vertices");
    }
    for (const BoundPoint& p : rig.binding.points) {
        if (p.triangle >= rig.binding.templateTriangles.size())
            throw InvalidInput("rig: bound point triangle out of range");
    }
    if (rig.shapeNames.size() != rig.shapeDisplacements.size()) {
        throw InvalidInput("rig: shape names and displacement sets differ in number");
    }
    for (std::size_t k = 0; k < rig.shapeDisplacements.size(); ++k) {
        if (static_cast<std::size_t>(rig.shapeDisplacements[k].rows()) != templateSize) {
            throw InvalidInput("rig: shape " + rig.shapeNames[k] + " has " +
                               std::to_string(rig.shapeDisplacements[k].rows()) + " displacements for " +
                               std::to_string(templateSize) + " template vertices");
        }
    }
    for (const ActionUnit& au : rig.actionUnits) {
        for (const AuShapeWeight& w : au.shapes) {
            if (w.shape >= rig.shapeNames.size())
                throw InvalidInput("rig: " + au.name + " uses shape index " + std::to_string(w.shape) +
                                   " out of range");
        }
    }
}

} // namespace

void writeRig(const std::filesystem::path& file, const Rig& rig) {
    checkConsistent(rig);
    rig.target.validate("rig target");
    Writer payload;
    std::uint32_t sections = 0;
    auto section = [&](const char(&name)[5], auto&& fill) {
        payload.pod(tag(name));
        payload.pod(std::uint32_t{0});
        const std::size_t sizeAt = payload.data().size();
        payload.pod(std::uint64_t{0});
        const std::size_t begin = payload.data().size();
        fill(payload);
        const std::uint64_t size = payload.data().size() - begin;
        std::memcpy(payload.data().data() + sizeAt, &size, sizeof(size));
        ++sections;
    };
    section("UNIT", [&](Writer& w) { w.string(rig.units); });
    section("TPOS", [&](Writer& w) { w.matrix(rig.target.positions); });
    section("TFAC", [&](Writer& w) {
        const auto& offsets = rig.target.faces.offsets();
        const auto& indices = rig.target.faces.indices();
        w.pod(static_cast<std::uint64_t>(offsets.size()));
        w.bytes(offsets.data(), offsets.size() * sizeof(std::uint32_t));
        w.pod(static_cast<std::uint64_t>(indices.size()));
        w.bytes(indices.data(), indices.size() * sizeof(std::uint32_t));
    });
    section("TNRM", [&](Writer& w) { w.matrix(rig.target.normals); });
    section("TUVS", [&](Writer& w) { w.matrix(rig.target.texcoords); });
    section("TMPL", [&](Writer& w) { w.matrix(rig.templateNeutral); });
    section("BTRI", [&](Writer& w) {
        w.pod(static_cast<std::uint64_t>(rig.binding.templateTriangles.size()));
        w.bytes(rig.binding.templateTriangles.data(), rig.binding.templateTriangles.size() * sizeof(Triangle));
    });
    section("BPTS", [&](Writer& w) {
        w.pod(static_cast<std::uint64_t>(rig.binding.points.size()));
        for (const BoundPoint& p : rig.binding.points) {
            w.pod(p.triangle);
            w.pod(p.b1);
            w.pod(p.b2);
            w.pod(p.offset);
            w.pod(p.weight);
        }
    });
    section("SHPN", [&](Writer& w) {
        w.pod(static_cast<std::uint64_t>(rig.shapeNames.size()));
        for (const std::string& name : rig.shapeNames) w.string(name);
    });
    section("SHPD", [&](Writer& w) {
        w.pod(static_cast<std::uint64_t>(rig.shapeDisplacements.size()));
        for (const Positions& d : rig.shapeDisplacements) w.matrix(d);
    });
    section("AUTB", [&](Writer& w) {
        w.pod(static_cast<std::uint64_t>(rig.actionUnits.size()));
        for (const ActionUnit& au : rig.actionUnits) {
            w.string(au.name);
            w.pod(static_cast<std::uint32_t>(au.shapes.size()));
            for (const AuShapeWeight& s : au.shapes) {
                w.pod(s.shape);
                w.pod(s.weight);
            }
        }
    });
    Writer header;
    header.bytes(kMagic, sizeof(kMagic));
    header.pod(kRigFileVersion);
    header.pod(sections);
    header.pod(static_cast<std::uint64_t>(payload.data().size()));
    header.pod(checksum64(payload.data()));
    writeFileAtomically(file, [&](std::ostream& out) {
        out.write(reinterpret_cast<const char*>(header.data().data()),
                  static_cast<std::streamsize>(header.data().size()));
        out.write(reinterpret_cast<const char*>(payload.data().data()),
                  static_cast<std::streamsize>(payload.data().size()));
    });
}

Rig readRig(const std::filesystem::path& file) {
    const FileBytes contents(file);
    const std::uint8_t* data = contents.data();
    const std::size_t size = contents.size();
    if (size < kHeaderBytes) {
        throw IoError::atByte(file, size, "truncated: " + std::to_string(size) + " bytes, the header alone has 32");
    }
    if (std::memcmp(data, kMagic, sizeof(kMagic)) != 0) {
        throw IoError::atByte(file, 0, "not a facsmap rig (bad magic)");
    }
    Reader header(file, data, 8, kHeaderBytes);
    const auto version = header.pod<std::uint32_t>("header");
    if (version != kRigFileVersion) {
        throw IoError::atByte(file, 8,
                              "unsupported rig version " + std::to_string(version) + " (this build reads " +
                                  std::to_string(kRigFileVersion) + ")");
    }
    const auto sections = header.pod<std::uint32_t>("header");
    const auto payloadBytes = header.pod<std::uint64_t>("header");
    const auto checksum = header.pod<std::uint64_t>("header");
    if (payloadBytes != size - kHeaderBytes) {
        throw IoError::atByte(file, size,
                              "truncated or padded: payload should be " + std::to_string(payloadBytes) +
                                  " bytes, the file has " + std::to_string(size - kHeaderBytes));
    }
    if (checksum64({data + kHeaderBytes, payloadBytes}) != checksum) {
        throw IoError::atByte(file, kHeaderBytes, "checksum mismatch: the payload is corrupt");
    }

    Rig rig;
    std::uint32_t seen = 0;
    Reader payload(file, data, kHeaderBytes, size);
    for (std::uint32_t s = 0; s < sections; ++s) {
        const auto id = payload.pod<std::uint32_t>("section header");
        payload.pod<std::uint32_t>("section header");
        const auto bytes = payload.pod<std::uint64_t>("section header");
        payload.need(bytes, "section");
        const std::size_t begin = payload.offset();
        Reader r(file, data, begin, begin + bytes);
        auto is = [&](const char(&name)[5]) { return id == tag(name); };
        if (is("UNIT")) {
            rig.units = r.string("UNIT");
        } else if (is("TPOS")) {
            rig.target.positions = r.matrix<Positions>("TPOS", 3);
        } else if (is("TFAC")) {
            const auto offsets = r.array<std::uint32_t>("TFAC offsets");
            const auto indices = r.array<std::uint32_t>("TFAC indices");
            if (offsets.empty() || offsets.front() != 0 || offsets.back() != indices.size()) {
                r.fail(begin, "TFAC: face offsets do not match the indices");
            }
            rig.target.faces.reserve(offsets.size() - 1, indices.size());
            for (std::size_t f = 0; f + 1 < offsets.size(); ++f) {
                if (offsets[f + 1] < offsets[f] + 3 || offsets[f + 1] > indices.size()) {
                    r.fail(begin, "TFAC: face " + std::to_string(f) + " is malformed");
                }
                rig.target.faces.add(std::span(indices.data() + offsets[f], offsets[f + 1] - offsets[f]));
            }
        } else if (is("TNRM")) {
            rig.target.normals = r.matrix<Positions>("TNRM", 3);
        } else if (is("TUVS")) {
            rig.target.texcoords = r.matrix<TexCoords>("TUVS", 2);
        } else if (is("TMPL")) {
            rig.templateNeutral = r.matrix<Positions>("TMPL", 3);
        } else if (is("BTRI")) {
            const auto count = r.pod<std::uint64_t>("BTRI");
            r.needItems(count, sizeof(Triangle), "BTRI");
            rig.binding.templateTriangles.resize(count);
            r.bulk(rig.binding.templateTriangles.data(), count * sizeof(Triangle));
        } else if (is("BPTS")) {
            const auto count = r.pod<std::uint64_t>("BPTS");
            r.needItems(count, 20, "BPTS");
            rig.binding.points.resize(count);
            r.bulk(rig.binding.points.data(), count * 20);
        } else if (is("SHPN")) {
            const auto count = r.pod<std::uint64_t>("SHPN");
            r.needItems(count, 4, "SHPN");
            for (std::uint64_t k = 0; k < count; ++k) rig.shapeNames.push_back(r.string("SHPN"));
        } else if (is("SHPD")) {
            const auto count = r.pod<std::uint64_t>("SHPD");
            r.needItems(count, 16, "SHPD");
            for (std::uint64_t k = 0; k < count; ++k) rig.shapeDisplacements.push_back(r.matrix<Positions>("SHPD", 3));
        } else if (is("AUTB")) {
            const auto count = r.pod<std::uint64_t>("AUTB");
            r.needItems(count, 8, "AUTB");
            for (std::uint64_t k = 0; k < count; ++k) {
                ActionUnit au;
                au.name = r.string("AUTB");
                const auto shapes = r.pod<std::uint32_t>("AUTB");
                r.needItems(shapes, 8, "AUTB");
                for (std::uint32_t q = 0; q < shapes; ++q) {
                    AuShapeWeight w;
                    w.shape = r.pod<std::uint32_t>("AUTB");
                    w.weight = r.pod<float>("AUTB");
                    au.shapes.push_back(w);
                }
                rig.actionUnits.push_back(std::move(au));
            }
        } else {
            // Unknown section (a later minor addition): skipped.
            payload.skipTo(begin + bytes);
            continue;
        }
        if (!r.done()) {
            r.fail(r.offset(),
                   "section has " + std::to_string(begin + bytes - r.offset()) + " unexpected trailing bytes");
        }
        ++seen;
        payload.skipTo(begin + bytes);
    }
    if (!payload.done()) {
        payload.fail(payload.offset(), "data after the last section");
    }
    if (seen < 11) {
        throw IoError::atByte(file, kHeaderBytes, "missing sections (" + std::to_string(seen) + " of 11 found)");
    }
    try {
        checkConsistent(rig);
        rig.target.validate("rig target");
    } catch (const InvalidInput& e) {
        throw IoError::atByte(file, kHeaderBytes, e.what());
    }
    return rig;
}

} // namespace facsmap
