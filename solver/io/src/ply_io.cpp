#include "facsmap/io/ply_io.hpp"

#include "facsmap/core/atomic_file.hpp"
#include "facsmap/core/error.hpp"
#include "text_file.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace facsmap {
namespace {

enum class Format { Ascii, BinaryLittleEndian, BinaryBigEndian };
enum class Scalar { Int8, UInt8, Int16, UInt16, Int32, UInt32, Float32, Float64 };

std::optional<Scalar> scalarNamed(std::string_view name) {
    if (name == "char" || name == "int8") return Scalar::Int8;
    if (name == "uchar" || name == "uint8") return Scalar::UInt8;
    if (name == "short" || name == "int16") return Scalar::Int16;
    if (name == "ushort" || name == "uint16") return Scalar::UInt16;
    if (name == "int" || name == "int32") return Scalar::Int32;
    if (name == "uint" || name == "uint32") return Scalar::UInt32;
    if (name == "float" || name == "float32") return Scalar::Float32;
    if (name == "double" || name == "float64") return Scalar::Float64;
    return std::nullopt;
}

std::size_t sizeOf(Scalar s) {
    switch (s) {
    case Scalar::Int8:
    case Scalar::UInt8:
        return 1;
    case Scalar::Int16:
    case Scalar::UInt16:
        return 2;
    case Scalar::Int32:
    case Scalar::UInt32:
    case Scalar::Float32:
        return 4;
    case Scalar::Float64:
        return 8;
    }
    return 0;
}

bool isInteger(Scalar s) { return s != Scalar::Float32 && s != Scalar::Float64; }

struct Property {
    std::string name;
    Scalar type = Scalar::Float32;
    bool isList = false;
    Scalar countType = Scalar::UInt8;
};

struct Element {
    std::string name;
    std::size_t count = 0;
    std::vector<Property> properties;
    std::size_t headerLine = 0;
};

struct Header {
    Format format = Format::Ascii;
    std::vector<Element> elements;
    std::size_t dataOffset = 0; // byte offset of the first data byte
    std::size_t dataLine = 0;   // line number of the first data line (ASCII)
};

std::vector<std::string_view> splitWords(std::string_view line) {
    std::vector<std::string_view> words;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
        const std::size_t start = i;
        while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
        if (i > start) words.push_back(line.substr(start, i - start));
    }
    return words;
}

Header parseHeader(std::string_view bytes, const std::filesystem::path& file) {
    Header header;
    std::size_t pos = 0;
    std::size_t line = 0;
    bool sawFormat = false;
    while (true) {
        if (pos >= bytes.size()) {
            throw IoError::atLine(file, line, "header ends without 'end_header'");
        }
        const std::size_t eol = bytes.find('\n', pos);
        const std::string_view text = bytes.substr(pos, eol == std::string_view::npos ? bytes.size() - pos : eol - pos);
        ++line;
        pos = eol == std::string_view::npos ? bytes.size() : eol + 1;
        const auto words = splitWords(text);
        if (line == 1) {
            if (words.size() != 1 || words[0] != "ply") {
                throw IoError::atLine(file, line, "not a PLY file (first line must be 'ply')");
            }
            continue;
        }
        if (words.empty() || words[0] == "comment" || words[0] == "obj_info") {
            continue;
        }
        if (words[0] == "format") {
            if (words.size() != 3) throw IoError::atLine(file, line, "malformed 'format' line");
            if (words[1] == "ascii")
                header.format = Format::Ascii;
            else if (words[1] == "binary_little_endian")
                header.format = Format::BinaryLittleEndian;
            else if (words[1] == "binary_big_endian")
                header.format = Format::BinaryBigEndian;
            else
                throw IoError::atLine(file, line, "unknown PLY format '" + std::string(words[1]) + "'");
            sawFormat = true;
        } else if (words[0] == "element") {
            if (words.size() != 3) throw IoError::atLine(file, line, "malformed 'element' line");
            Element element;
            element.name = std::string(words[1]);
            element.headerLine = line;
            const auto [ptr, ec] = std::from_chars(words[2].data(), words[2].data() + words[2].size(), element.count);
            if (ec != std::errc() || ptr != words[2].data() + words[2].size()) {
                throw IoError::atLine(file, line, "element count '" + std::string(words[2]) + "' is not a number");
            }
            header.elements.push_back(std::move(element));
        } else if (words[0] == "property") {
            if (header.elements.empty()) throw IoError::atLine(file, line, "'property' before any 'element'");
            Property property;
            if (words.size() == 5 && words[1] == "list") {
                const auto countType = scalarNamed(words[2]);
                const auto itemType = scalarNamed(words[3]);
                if (!countType || !itemType) throw IoError::atLine(file, line, "unknown property type in list");
                if (!isInteger(*countType))
                    throw IoError::atLine(file, line, "list count type must be an integer type");
                property.isList = true;
                property.countType = *countType;
                property.type = *itemType;
                property.name = std::string(words[4]);
            } else if (words.size() == 3) {
                const auto type = scalarNamed(words[1]);
                if (!type) throw IoError::atLine(file, line, "unknown property type '" + std::string(words[1]) + "'");
                property.type = *type;
                property.name = std::string(words[2]);
            } else {
                throw IoError::atLine(file, line, "malformed 'property' line");
            }
            header.elements.back().properties.push_back(std::move(property));
        } else if (words[0] == "end_header") {
            if (!sawFormat) throw IoError::atLine(file, line, "no 'format' line before 'end_header'");
            header.dataOffset = pos;
            header.dataLine = line + 1;
            return header;
        } else {
            throw IoError::atLine(file, line, "unknown header keyword '" + std::string(words[0]) + "'");
        }
    }
}

// Reads values one at a time from the data section, ASCII or binary, and says where it is for error messages.
class DataReader {
  public:
    DataReader(std::string_view bytes, const Header& header, const std::filesystem::path& file)
        : bytes_(bytes), pos_(header.dataOffset), line_(header.dataLine), file_(file), format_(header.format),
          swap_((header.format == Format::BinaryBigEndian) == (std::endian::native == std::endian::little)) {}

    double read(Scalar type, const char* what) {
        return format_ == Format::Ascii ? readAscii(what) : readBinary(type, what);
    }
    // A list count or an index: must be an integral value.
    long long readInteger(Scalar type, const char* what) {
        const double value = read(type, what);
        if (!(std::floor(value) == value) || std::abs(value) > 9.0e15) {
            fail(std::string(what) + " is not an integer");
        }
        return static_cast<long long>(value);
    }
    void skip(Scalar type, const char* what) {
        if (format_ == Format::Ascii) {
            (void)readAscii(what);
        } else {
            need(sizeOf(type), what);
            pos_ += sizeOf(type);
        }
    }
    [[noreturn]] void fail(const std::string& problem) const {
        if (format_ == Format::Ascii) {
            throw IoError::atLine(file_, line_, problem);
        }
        throw IoError::atByte(file_, itemStart_, problem);
    }
    void markItem() { itemStart_ = pos_; }

  private:
    void need(std::size_t n, const char* what) {
        if (bytes_.size() - pos_ < n) {
            throw IoError::atByte(file_, pos_,
                                  std::string("truncated data: ") + what + " needs " + std::to_string(n) +
                                      " bytes, file has " + std::to_string(bytes_.size() - pos_) + " left");
        }
    }
    template <typename T> T load() {
        T value;
        unsigned char raw[sizeof(T)];
        std::memcpy(raw, bytes_.data() + pos_, sizeof(T));
        if (swap_) {
            for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(raw[i], raw[sizeof(T) - 1 - i]);
        }
        std::memcpy(&value, raw, sizeof(T));
        pos_ += sizeof(T);
        return value;
    }
    double readBinary(Scalar type, const char* what) {
        need(sizeOf(type), what);
        switch (type) {
        case Scalar::Int8:
            return load<std::int8_t>();
        case Scalar::UInt8:
            return load<std::uint8_t>();
        case Scalar::Int16:
            return load<std::int16_t>();
        case Scalar::UInt16:
            return load<std::uint16_t>();
        case Scalar::Int32:
            return load<std::int32_t>();
        case Scalar::UInt32:
            return load<std::uint32_t>();
        case Scalar::Float32:
            return load<float>();
        case Scalar::Float64:
            return load<double>();
        }
        return 0.0;
    }
    double readAscii(const char* what) {
        while (pos_ < bytes_.size()) {
            const char c = bytes_[pos_];
            if (c == '\n') {
                ++line_;
            } else if (c != ' ' && c != '\t' && c != '\r') {
                break;
            }
            ++pos_;
        }
        if (pos_ >= bytes_.size()) {
            throw IoError::atLine(file_, line_,
                                  std::string("truncated data: end of file where ") + what + " was expected");
        }
        std::size_t end = pos_;
        while (end < bytes_.size() && bytes_[end] != ' ' && bytes_[end] != '\t' && bytes_[end] != '\r' &&
               bytes_[end] != '\n') {
            ++end;
        }
        const char* first = bytes_.data() + pos_;
        const char* last = bytes_.data() + end;
        if (*first == '+') ++first;
        double value = 0.0;
        const auto [ptr, ec] = std::from_chars(first, last, value);
        if (ec != std::errc() || ptr != last) {
            throw IoError::atLine(file_, line_,
                                  std::string(what) + ": '" + std::string(bytes_.data() + pos_, last) +
                                      "' is not a number");
        }
        pos_ = end;
        return value;
    }

    std::string_view bytes_;
    std::size_t pos_;
    std::size_t line_;
    std::size_t itemStart_ = 0;
    const std::filesystem::path& file_;
    Format format_;
    bool swap_;
};

int indexOf(const Element& element, std::initializer_list<std::string_view> names) {
    for (std::size_t i = 0; i < element.properties.size(); ++i) {
        for (std::string_view name : names) {
            if (element.properties[i].name == name) return static_cast<int>(i);
        }
    }
    return -1;
}

void skipItem(DataReader& reader, const Element& element) {
    for (const Property& property : element.properties) {
        if (property.isList) {
            const long long count = reader.readInteger(property.countType, "list count");
            if (count < 0) reader.fail("negative list count in element '" + element.name + "'");
            for (long long k = 0; k < count; ++k) reader.skip(property.type, "list item");
        } else {
            reader.skip(property.type, "property");
        }
    }
}

} // namespace

Mesh readPly(const std::filesystem::path& file) {
    const detail::FileBytes mapped(file);
    const std::string_view bytes = mapped.view();
    if (bytes.empty()) {
        throw IoError(file, "empty file");
    }
    const Header header = parseHeader(bytes, file);
    const Element* vertexElement = nullptr;
    for (const Element& element : header.elements) {
        if (element.name == "vertex") vertexElement = &element;
    }
    if (vertexElement == nullptr) {
        throw IoError(file, "no 'element vertex' in the header");
    }
    const int ix = indexOf(*vertexElement, {"x"});
    const int iy = indexOf(*vertexElement, {"y"});
    const int iz = indexOf(*vertexElement, {"z"});
    if (ix < 0 || iy < 0 || iz < 0) {
        throw IoError::atLine(file, vertexElement->headerLine, "element vertex lacks an x, y or z property");
    }
    for (int i : {ix, iy, iz}) {
        if (vertexElement->properties[static_cast<std::size_t>(i)].isList) {
            throw IoError::atLine(file, vertexElement->headerLine, "vertex coordinate declared as a list");
        }
    }
    const int inx = indexOf(*vertexElement, {"nx"});
    const int iny = indexOf(*vertexElement, {"ny"});
    const int inz = indexOf(*vertexElement, {"nz"});
    const bool hasNormals = inx >= 0 && iny >= 0 && inz >= 0;
    const int iu = indexOf(*vertexElement, {"u", "s", "texture_u"});
    const int iv = indexOf(*vertexElement, {"v", "t", "texture_v"});
    const bool hasTex = iu >= 0 && iv >= 0;
    const std::size_t vertexCount = vertexElement->count;
    if (vertexCount == 0) {
        throw IoError::atLine(file, vertexElement->headerLine, "element vertex has 0 vertices");
    }
    if (vertexCount >= std::numeric_limits<std::uint32_t>::max() || vertexCount > bytes.size()) {
        // Every vertex takes at least one byte: a larger count can only be a corrupt header.
        throw IoError::atLine(file, vertexElement->headerLine,
                              "element vertex count " + std::to_string(vertexCount) +
                                  " exceeds what the file can hold");
    }

    Mesh mesh;
    mesh.positions.resize(static_cast<Eigen::Index>(vertexCount), 3);
    if (hasNormals) mesh.normals.resize(static_cast<Eigen::Index>(vertexCount), 3);
    if (hasTex) mesh.texcoords.resize(static_cast<Eigen::Index>(vertexCount), 2);

    DataReader reader(bytes, header, file);
    std::vector<double> values;
    std::vector<std::uint32_t> polygon;
    for (const Element& element : header.elements) {
        if (&element == vertexElement) {
            values.resize(element.properties.size());
            for (std::size_t v = 0; v < vertexCount; ++v) {
                reader.markItem();
                for (std::size_t p = 0; p < element.properties.size(); ++p) {
                    const Property& property = element.properties[p];
                    if (property.isList) {
                        const long long count = reader.readInteger(property.countType, "list count");
                        if (count < 0) reader.fail("negative list count in vertex " + std::to_string(v));
                        for (long long k = 0; k < count; ++k) reader.skip(property.type, "list item");
                    } else {
                        values[p] = reader.read(property.type, "vertex property");
                    }
                }
                const auto row = static_cast<Eigen::Index>(v);
                mesh.positions(row, 0) = values[static_cast<std::size_t>(ix)];
                mesh.positions(row, 1) = values[static_cast<std::size_t>(iy)];
                mesh.positions(row, 2) = values[static_cast<std::size_t>(iz)];
                if (!mesh.positions.row(row).allFinite()) {
                    reader.fail("vertex " + std::to_string(v) + " has a non-finite coordinate");
                }
                if (hasNormals) {
                    mesh.normals(row, 0) = values[static_cast<std::size_t>(inx)];
                    mesh.normals(row, 1) = values[static_cast<std::size_t>(iny)];
                    mesh.normals(row, 2) = values[static_cast<std::size_t>(inz)];
                }
                if (hasTex) {
                    mesh.texcoords(row, 0) = values[static_cast<std::size_t>(iu)];
                    mesh.texcoords(row, 1) = values[static_cast<std::size_t>(iv)];
                }
            }
        } else if (element.name == "face") {
            const int list = indexOf(element, {"vertex_indices", "vertex_index"});
            if (list < 0 || !element.properties[static_cast<std::size_t>(list)].isList) {
                throw IoError::atLine(file, element.headerLine, "element face lacks a 'vertex_indices' list");
            }
            const Property& indices = element.properties[static_cast<std::size_t>(list)];
            if (!isInteger(indices.type)) {
                throw IoError::atLine(file, element.headerLine, "face indices must have an integer type");
            }
            if (element.count > bytes.size()) {
                throw IoError::atLine(file, element.headerLine, "element face count exceeds what the file can hold");
            }
            mesh.faces.reserve(element.count, element.count * 4);
            for (std::size_t f = 0; f < element.count; ++f) {
                reader.markItem();
                for (std::size_t p = 0; p < element.properties.size(); ++p) {
                    const Property& property = element.properties[p];
                    if (static_cast<int>(p) != list) {
                        if (property.isList) {
                            const long long count = reader.readInteger(property.countType, "list count");
                            if (count < 0) reader.fail("negative list count in face " + std::to_string(f));
                            for (long long k = 0; k < count; ++k) reader.skip(property.type, "list item");
                        } else {
                            reader.skip(property.type, "face property");
                        }
                        continue;
                    }
                    const long long count = reader.readInteger(property.countType, "face vertex count");
                    if (count < 3) {
                        reader.fail("face " + std::to_string(f) + " has " + std::to_string(count) +
                                    " vertices; a face needs at least 3");
                    }
                    polygon.clear();
                    for (long long k = 0; k < count; ++k) {
                        const long long index = reader.readInteger(property.type, "face vertex index");
                        if (index < 0 || static_cast<std::size_t>(index) >= vertexCount) {
                            reader.fail("face " + std::to_string(f) + " uses vertex " + std::to_string(index) +
                                        " but there are " + std::to_string(vertexCount) + " vertices");
                        }
                        polygon.push_back(static_cast<std::uint32_t>(index));
                    }
                    // A repeated corner makes the face degenerate by construction (as the OBJ reader says).
                    if (const auto v = repeatedCorner(polygon)) {
                        reader.fail("face " + std::to_string(f) + " uses vertex " + std::to_string(*v) + " twice");
                    }
                    mesh.faces.add(polygon);
                }
            }
        } else if (!element.properties.empty()) {
            // Every item of an element with a property takes at least one byte: a larger count is a corrupt header,
            // refused before billions of items are skipped one by one (fuzz_ply found such a header).
            if (element.count > bytes.size()) {
                throw IoError::atLine(file, element.headerLine,
                                      "element '" + element.name + "' count exceeds what the file can hold");
            }
            for (std::size_t i = 0; i < element.count; ++i) {
                reader.markItem();
                skipItem(reader, element);
            }
        } // an element without properties takes no bytes: nothing to skip, whatever its count
    }
    return mesh;
}

void writePly(const std::filesystem::path& file, const Mesh& mesh, const PlyWriteOptions& options) {
    mesh.validate(file.string());
    using Encoding = PlyWriteOptions::Encoding;
    const bool hasNormals = mesh.normals.rows() != 0;
    const bool hasTex = mesh.texcoords.rows() != 0;
    const bool hasColours = !options.colours.empty();
    const bool hasScalars = !options.scalars.empty();
    if ((hasColours && options.colours.size() != mesh.vertexCount()) ||
        (hasScalars && options.scalars.size() != mesh.vertexCount())) {
        throw InvalidInput(file.string() + ": " + std::to_string(options.colours.size()) + " colours and " +
                           std::to_string(options.scalars.size()) + " scalars for " +
                           std::to_string(mesh.vertexCount()) + " vertices (each must be 0 or one per vertex)");
    }
    std::size_t maxArity = 0;
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) maxArity = std::max(maxArity, mesh.faces.arity(f));
    const bool byteCount = maxArity <= 255;
    const char* real = options.doublePrecision ? "double" : "float";

    std::string out = "ply\nformat ";
    out += options.encoding == Encoding::Ascii                ? "ascii"
           : options.encoding == Encoding::BinaryLittleEndian ? "binary_little_endian"
                                                              : "binary_big_endian";
    out += " 1.0\ncomment " + (options.comment.empty() ? std::string("written by facsmap") : options.comment) +
           "\nelement vertex " + std::to_string(mesh.vertexCount()) + "\n";
    for (const char* name : {"x", "y", "z"}) out += std::string("property ") + real + " " + name + "\n";
    if (hasNormals) {
        for (const char* name : {"nx", "ny", "nz"}) out += std::string("property ") + real + " " + name + "\n";
    }
    if (hasTex) {
        for (const char* name : {"u", "v"}) out += std::string("property ") + real + " " + name + "\n";
    }
    if (hasColours) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
    if (hasScalars) out += "property float " + options.scalarName + "\n";
    if (!mesh.faces.empty()) {
        out += "element face " + std::to_string(mesh.faces.size()) + "\n";
        out += std::string("property list ") + (byteCount ? "uchar" : "uint") + " uint vertex_indices\n";
    }
    out += "end_header\n";

    const bool swap = (options.encoding == Encoding::BinaryBigEndian) == (std::endian::native == std::endian::little);
    auto putRaw = [&out, swap](const void* data, std::size_t n) {
        unsigned char raw[8];
        std::memcpy(raw, data, n);
        if (swap) {
            for (std::size_t i = 0; i < n / 2; ++i) std::swap(raw[i], raw[n - 1 - i]);
        }
        out.append(reinterpret_cast<const char*>(raw), n);
    };
    auto putReal = [&](double value) {
        if (options.encoding == Encoding::Ascii) {
            char buffer[32];
            const auto [ptr, ec] = options.doublePrecision
                                       ? std::to_chars(buffer, buffer + 32, value)
                                       : std::to_chars(buffer, buffer + 32, static_cast<float>(value));
            out.append(buffer, ptr);
            out += ' ';
        } else if (options.doublePrecision) {
            putRaw(&value, sizeof value);
        } else {
            const float single = static_cast<float>(value);
            putRaw(&single, sizeof single);
        }
    };
    auto putIndex = [&](std::uint32_t value) {
        if (options.encoding == Encoding::Ascii) {
            out += std::to_string(value);
            out += ' ';
        } else {
            putRaw(&value, sizeof value);
        }
    };
    const std::size_t perVertex = 3 + (hasNormals ? 3 : 0) + (hasTex ? 2 : 0);
    out.reserve(out.size() + mesh.vertexCount() * perVertex * 8 + mesh.faces.indices().size() * 4 +
                mesh.faces.size() * 4);
    for (Eigen::Index v = 0; v < mesh.positions.rows(); ++v) {
        for (int k = 0; k < 3; ++k) putReal(mesh.positions(v, k));
        if (hasNormals)
            for (int k = 0; k < 3; ++k) putReal(mesh.normals(v, k));
        if (hasTex)
            for (int k = 0; k < 2; ++k) putReal(mesh.texcoords(v, k));
        const auto vi = static_cast<std::size_t>(v);
        if (hasColours) {
            for (const std::uint8_t channel : options.colours[vi]) {
                if (options.encoding == Encoding::Ascii)
                    out += std::to_string(channel) + ' ';
                else
                    putRaw(&channel, 1);
            }
        }
        if (hasScalars) {
            const float scalar = options.scalars[vi];
            if (options.encoding == Encoding::Ascii) {
                char buffer[32];
                const auto [ptr, ec] = std::to_chars(buffer, buffer + 32, scalar);
                out.append(buffer, ptr);
                out += ' ';
            } else {
                putRaw(&scalar, sizeof scalar);
            }
        }
        if (options.encoding == Encoding::Ascii) out.back() = '\n';
    }
    for (std::size_t f = 0; f < mesh.faces.size(); ++f) {
        const auto polygon = mesh.faces[f];
        if (options.encoding == Encoding::Ascii) {
            out += std::to_string(polygon.size());
            out += ' ';
        } else if (byteCount) {
            const auto count = static_cast<std::uint8_t>(polygon.size());
            putRaw(&count, 1);
        } else {
            const auto count = static_cast<std::uint32_t>(polygon.size());
            putRaw(&count, 4);
        }
        for (const std::uint32_t index : polygon) putIndex(index);
        if (options.encoding == Encoding::Ascii) out.back() = '\n';
    }
    writeFileAtomically(
        file, [&out](std::ostream& stream) { stream.write(out.data(), static_cast<std::streamsize>(out.size())); });
}

} // namespace facsmap
