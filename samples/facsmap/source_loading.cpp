#include "source_loading.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"

#include <algorithm>
#include <set>

namespace facsmap::cli {

std::vector<std::filesystem::path> shapeFiles(const std::vector<std::string>& dirOrFiles) {
    namespace fs = std::filesystem;
    std::vector<fs::path> files;
    for (const std::string& item : dirOrFiles) {
        const fs::path path(item);
        if (fs::is_directory(path)) {
            std::vector<fs::path> inDir;
            for (const auto& entry : fs::directory_iterator(path, fs::directory_options::follow_directory_symlink)) {
                if (fs::is_regular_file(entry.path()) && isMeshFile(entry.path())) {
                    inDir.push_back(entry.path());
                }
            }
            if (inDir.empty()) {
                throw IoError(path, "directory holds no mesh file (.obj or .ply)");
            }
            std::sort(inDir.begin(), inDir.end());
            files.insert(files.end(), inDir.begin(), inDir.end());
        } else if (fs::exists(path)) {
            files.push_back(path);
        } else {
            throw IoError(path, "no such file or directory");
        }
    }
    std::set<std::string> names;
    for (const fs::path& file : files) {
        if (!names.insert(file.stem().string()).second) {
            throw InvalidInput("two source shapes are named '" + file.stem().string() + "' (" + file.string() + ")");
        }
    }
    return files;
}

SourceFace readSourceFace(const std::filesystem::path& neutral, const std::vector<std::filesystem::path>& shapes,
                          const std::filesystem::path& landmarks, unsigned threads) {
    SourceFace source;
    source.neutral = readMesh(neutral);
    if (!landmarks.empty()) {
        source.landmarks = readLandmarks(landmarks);
        checkLandmarks(source.landmarks, source.neutral, landmarks);
    }
    // The frames are read on the cores (35 ICT expressions: about 0.35 s on one); checked in order.
    std::vector<Mesh> frames = readMeshes(shapes, threads);
    for (std::size_t k = 0; k < shapes.size(); ++k) {
        const std::filesystem::path& file = shapes[k];
        Mesh& shape = frames[k];
        if (shape.vertexCount() != source.neutral.vertexCount()) {
            throw IoError(file, "has " + std::to_string(shape.vertexCount()) + " vertices, the source neutral " +
                                    std::to_string(source.neutral.vertexCount()) +
                                    ": an AU frame must share the neutral's topology");
        }
        // Same count but other faces: another mesh, or a re-exported one whose vertex order changed; its rows
        // would be read as the wrong vertices. A frame without faces (positions only) is taken as it is.
        if (!shape.faces.empty() && !(shape.faces == source.neutral.faces)) {
            std::size_t f = 0;
            while (f < shape.faces.size() && f < source.neutral.faces.size() &&
                   std::equal(shape.faces[f].begin(), shape.faces[f].end(), source.neutral.faces[f].begin(),
                              source.neutral.faces[f].end())) {
                ++f;
            }
            throw IoError(file, "face " + std::to_string(f + 1) + " differs from the source neutral's (" +
                                    neutral.string() + "): an AU frame must share the neutral's topology");
        }
        source.shapeNames.push_back(file.stem().string());
        source.shapes.push_back(std::move(shape.positions));
    }
    return source;
}

} // namespace facsmap::cli
