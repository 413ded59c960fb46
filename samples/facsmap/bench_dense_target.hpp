#pragma once
// Dense benchmark targets shared by the GPU benches (bench_playback.cpp, bench_render.cpp): the ICT-FaceKit skin region
// (vertices 0..11247) with its 35 expression shapes when the shared data is there, else the synthetic face and its
// shapes; one AU per shape, all driven by curves that peak at t = 0.6 s.

#include "bench_harness.hpp"

#include "facsmap/core/mesh.hpp"
#include "facsmap/animation/recipe.hpp"
#include "facsmap/rig/rig.hpp"

#include <string>
#include <vector>

namespace facsmap::cli {

struct BenchTemplate {
    std::string name; ///< "ict-skin" or "synthetic"
    Mesh mesh;
    std::vector<std::string> shapeNames;
    std::vector<Positions> deltas;
};

/// The template (see the file comment). @throws IoError when the ICT files are there but unreadable.
BenchTemplate loadBenchTemplate(const BenchEnv& env);

/// One AU per shape of the template.
std::vector<ActionUnit> onePerShapeAus(const BenchTemplate& templ);

/// A curve for each of `aus` AUs, all active at t = 0.6 s.
std::vector<PackedCurve> allActiveBenchCurves(std::size_t aus);

/// A point-cloud rig of `points` samples bound to the template (facsmap/fixtures/sampled_rig.hpp, seed 11).
Rig denseBenchRig(const BenchTemplate& templ, std::size_t points);

/// A mesh rig: the template's triangles subdivided (makeSubdividedRig) with the fewest divisions that give at least
/// `vertices` vertices.
Rig meshBenchRig(const BenchTemplate& templ, std::size_t vertices);

} // namespace facsmap::cli
