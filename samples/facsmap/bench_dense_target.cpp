#include "bench_dense_target.hpp"

#include "facsmap/animation/curve.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/fixtures/sampled_rig.hpp"
#include "facsmap/fixtures/synthetic_face.hpp"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

namespace facsmap::cli {

BenchTemplate loadBenchTemplate(const BenchEnv& env) {
    BenchTemplate set;
    const std::filesystem::path ict = env.dataDir ? *env.dataDir / "ict-facekit" : std::filesystem::path();
    if (env.dataDir && std::filesystem::exists(ict / "generic_neutral_mesh.obj")) {
        const Mesh neutral = readMesh(ict / "generic_neutral_mesh.obj");
        constexpr std::uint32_t kSkin = 11248; // vertices 0..11247: face, head and neck (data README)
        set.name = "ict-skin";
        set.mesh.positions = neutral.positions.topRows(kSkin);
        for (std::size_t f = 0; f < neutral.faces.size(); ++f) {
            const auto face = neutral.faces[f];
            if (std::all_of(face.begin(), face.end(), [](std::uint32_t v) { return v < kSkin; })) {
                set.mesh.faces.add(face);
            }
        }
        std::vector<std::filesystem::path> files;
        for (const auto& entry : std::filesystem::directory_iterator(ict / "expressions")) {
            if (isMeshFile(entry.path())) files.push_back(entry.path());
        }
        std::sort(files.begin(), files.end());
        for (const auto& file : files) {
            set.shapeNames.push_back(file.stem().string());
            set.deltas.push_back(readMesh(file).positions.topRows(kSkin) - set.mesh.positions);
        }
    } else {
        const SyntheticFace face = makeSyntheticFace();
        set.name = "synthetic";
        set.mesh = face.neutral;
        set.shapeNames = face.shapeNames;
        for (const Positions& s : face.shapes) set.deltas.push_back(s - face.neutral.positions);
    }
    return set;
}

std::vector<ActionUnit> onePerShapeAus(const BenchTemplate& templ) {
    std::vector<ActionUnit> aus;
    for (std::uint32_t j = 0; j < templ.shapeNames.size(); ++j) {
        aus.push_back(ActionUnit{templ.shapeNames[j], {AuShapeWeight{j, 1.0f}}});
    }
    return aus;
}

std::vector<PackedCurve> allActiveBenchCurves(std::size_t aus) {
    std::vector<PackedCurve> curves;
    for (std::size_t a = 0; a < aus; ++a) {
        CurveParams p;
        p.onsetLatency = 0.05 * static_cast<double>(a % 4);
        p.peakLatency = 0.6;
        p.offsetLatency = 2.0;
        p.peakAmplitude = 0.5 + 0.1 * static_cast<double>(a % 5);
        curves.push_back(PackedCurve{AuCurve(p).segments(0.0), static_cast<std::uint32_t>(a)});
    }
    return curves;
}

Rig denseBenchRig(const BenchTemplate& templ, std::size_t points) {
    SampledRigOptions sampling;
    sampling.densePoints = points;
    sampling.seed = 11;
    return makeSampledRig(templ.mesh, templ.shapeNames, templ.deltas, onePerShapeAus(templ), sampling);
}

Rig meshBenchRig(const BenchTemplate& templ, std::size_t vertices) {
    // About triangles * d^2 / 2 vertices, so d rounds up; one more division while still short (shared edges).
    const auto triangles = static_cast<double>(templ.mesh.triangles().size());
    int d = std::max(1, static_cast<int>(std::ceil(std::sqrt(2.0 * static_cast<double>(vertices) / triangles))));
    Rig rig = makeSubdividedRig(templ.mesh, templ.shapeNames, templ.deltas, onePerShapeAus(templ), d);
    while (rig.target.vertexCount() < vertices) {
        rig = makeSubdividedRig(templ.mesh, templ.shapeNames, templ.deltas, onePerShapeAus(templ), ++d);
    }
    return rig;
}

} // namespace facsmap::cli
