// Automatic landmarks (issue 18) on the shared faces: the ICT identities (whose vertex i is the true match of the
// template's vertex i), Lee Perry-Smith, MakeHuman and the MediaPipe face (hand labels in data/landmarks), in random
// poses and units, as meshes and as point clouds. Errors are reported on a face scaled to 12 cm eye-to-chin, as the
// issue measures them.

#include "facsmap/registration/landmark_search.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/core/vertex_region.hpp"
#include "facsmap/fixtures/surface_samples.hpp"

#include "procedural_meshes.hpp"
#include "test_data.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <map>
#include <random>

namespace facsmap {
namespace {

std::filesystem::path repoLandmarks(const std::string& name) {
    return std::filesystem::path(FACSMAP_LANDMARKS_SOURCE_DIR) / "data" / "landmarks" / name;
}

struct Template {
    Mesh mesh;
    Landmarks landmarks;
    std::vector<Positions> modes; // ICT identity modes (identity_k - neutral)
};

const Template& ictTemplate(const std::filesystem::path& data) {
    static const Template loaded = [&] {
        Template t;
        const auto dir = data / "ict-facekit";
        t.mesh = readMesh(dir / "generic_neutral_mesh.obj");
        t.landmarks = readLandmarks(repoLandmarks("ict_neutral.json"));
        for (int k = 0; k < 10; ++k) {
            char name[32];
            std::snprintf(name, sizeof name, "identity%03d.obj", k);
            t.modes.push_back(readMesh(dir / "identities" / name).positions - t.mesh.positions);
        }
        return t;
    }();
    return loaded;
}

LandmarkSearchOptions faceOptions(const Template& t) {
    LandmarkSearchOptions o;
    o.region = parseVertexRanges("0-9408", t.mesh.vertexCount()); // the ICT face (no back of the head)
    return o;
}

// A random rotation (uniform: a normalised Gaussian quaternion), seeded.
Eigen::Matrix3d randomRotation(std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> g(0.0, 1.0);
    Eigen::Quaterniond q(g(rng), g(rng), g(rng), g(rng));
    return q.normalized().toRotationMatrix();
}

Mesh moved(const Mesh& m, const Eigen::Matrix3d& rotation, double scale, const Eigen::Vector3d& shift) {
    Mesh out = m;
    out.normals = Positions();
    out.positions = ((scale * (m.positions * rotation.transpose())).rowwise() + shift.transpose()).eval();
    return out;
}

// Errors of the found landmarks against the truth (same names), scaled to a 12 cm eye-to-chin face.
struct Errors {
    double median = 0.0;
    double worst = 0.0;
    std::string worstName;
};

Errors errorsOf(const LandmarkSearchResult& r, const std::map<std::string, Eigen::Vector3d>& truth) {
    const Eigen::Vector3d eyes = 0.5 * (truth.at("left_eye_outer") + truth.at("right_eye_outer"));
    const double eyeToChin = (eyes - truth.at("chin")).norm();
    std::vector<double> e;
    Errors out;
    for (const FoundLandmark& f : r.landmarks) {
        const auto t = truth.find(f.name);
        if (t == truth.end()) continue;
        const double err = (f.position - t->second).norm() * 12.0 / eyeToChin;
        e.push_back(err);
        if (err > out.worst) {
            out.worst = err;
            out.worstName = f.name;
        }
    }
    std::sort(e.begin(), e.end());
    out.median = e.empty() ? 0.0 : e[e.size() / 2];
    return out;
}

std::map<std::string, Eigen::Vector3d> truthOf(const Landmarks& labels, const Mesh& mesh) {
    std::map<std::string, Eigen::Vector3d> out;
    for (const auto& [name, l] : labels.byName) out[name] = labels.positionOf(name, mesh);
    return out;
}

void report(const char* name, const LandmarkSearchResult& r, const Errors& e) {
    std::printf(
        "[landmarks %s] median %.3f cm, worst %.3f cm (%s); coverage %.2f features %.2f mismatch %.3f runner-up %.3f, "
        "%zu poses, search %.2f s, refine %.2f s, scale %.4f\n",
        name, e.median, e.worst, e.worstName.c_str(), r.coverage, r.featureCoverage, r.mismatch, r.runnerUpMismatch,
        r.hypotheses, r.secondsSearch, r.secondsRefine, r.pose.scale);
}

// An ICT identity neutral (seeded weights of the ten identity modes), cut to its skin: the template's vertex i is the
// true place of the target's vertex i.
Mesh ictIdentity(const Template& t, std::uint32_t seed) {
    Mesh identity = t.mesh;
    std::mt19937 rng(seed);
    std::normal_distribution<double> w(0.0, 1.0);
    for (const Positions& mode : t.modes) identity.positions += w(rng) * mode;
    return cutToVertices(identity, parseVertexRanges("0-11247", identity.vertexCount())).mesh;
}

// The goal is 0.3 cm for every landmark. Measured here (seeds 1-3 as meshes in cm, mm and m, seed 4 as a 200k
// cloud, random rotations): medians 0.00-0.18 cm, worst 0.11-0.54 cm (seed 1's eye corner, seed 2's chin). Asserted:
// the median within the goal, every landmark within 0.6 cm.
TEST(LandmarkSearch, IctIdentitiesInRandomPosesAndUnits) {
    FACSMAP_REQUIRE_DATA(data);
    const Template& t = ictTemplate(data);
    for (std::uint32_t seed = 1; seed <= 4; ++seed) {
        const double scale = seed == 2 ? 10.0 : (seed == 3 ? 0.01 : 1.0); // cm, mm, m
        const Mesh target =
            moved(ictIdentity(t, seed), randomRotation(100 + seed), scale, Eigen::Vector3d(3.0, -2.0, 1.0) * scale);
        std::map<std::string, Eigen::Vector3d> truth;
        for (const auto& [name, l] : t.landmarks.byName) truth[name] = target.positions.row(*l.vertex).transpose();
        const bool cloud = seed == 4;
        const LandmarkSearchResult r =
            findLandmarks(t.mesh, t.landmarks, cloud ? sampleSurface(target, 200000, seed) : target, faceOptions(t));
        const Errors e = errorsOf(r, truth);
        report(("ict seed " + std::to_string(seed) + (cloud ? " cloud" : "")).c_str(), r, e);
        EXPECT_LE(e.median, 0.3) << seed;
        EXPECT_LE(e.worst, 0.6) << seed << " " << e.worstName;
        for (const FoundLandmark& f : r.landmarks) {
            EXPECT_GT(f.confidence, 0.0) << f.name;
            EXPECT_LE(f.confidence, 1.0) << f.name;
            if (!cloud) {
                EXPECT_GE(f.vertex, 0) << f.name; // a mesh's landmarks are its vertices
            }
        }
    }
}

// The hand-labelled faces in their own pose and in random ones (seed 7 turns the face away from +Z; seed 11 puts it
// nearly upside down), Lee Perry-Smith also as a 200k-point cloud. Measured (cm on a 12 cm face): Lee Perry-Smith
// median 0.12-0.28, worst 0.52-0.75 (the chin: its label sits on the chin's front, the ICT template's chin vertex is
// the lowest chin point, found 0.43 cm lower and 0.56 cm further back); MakeHuman median 0-0.12, worst 0.37 (chin); the MediaPipe portrait
// median 0.38, worst 1.88-1.91 (the mouth corners of its open-mouth smile, which the closed ICT mouth's corners do not
// reach). The 0.3 cm for every landmark holds for none of the three; the bounds below are the measured ones
// with a little room, so that a change for the worse shows.
TEST(LandmarkSearch, SharedFacesInAnyPose) {
    FACSMAP_REQUIRE_DATA(data);
    const Template& t = ictTemplate(data);
    struct Face {
        const char* name;
        std::filesystem::path mesh;
        const char* labels;
        double median;
        double worst;
    };
    const Face faces[] = {
        {"lee-perry-smith", data / "lee-perry-smith-head" / "head.OBJ", "lee_perry_smith_head.json", 0.3, 0.8},
        {"makehuman", data / "makehuman-cc0" / "base.obj", "makehuman_base.json", 0.3, 0.45},
        {"mediapipe", data / "mediapipe-face-geometry" / "derived" / "portrait_face_geometry.obj",
         "mediapipe_portrait.json", 0.45, 3.0},
    };
    for (const Face& f : faces) {
        Mesh mesh = readMesh(f.mesh);
        if (std::string(f.name) == "makehuman") { // its skin, a prefix (the helper geometry is not skin)
            mesh = cutToVertices(mesh, parseVertexRanges("0-13379", mesh.vertexCount())).mesh;
        }
        const Landmarks labels = readLandmarks(repoLandmarks(f.labels));
        for (std::uint32_t seed : {0u, 7u, 11u}) {
            const Eigen::Matrix3d rotation = seed == 0 ? Eigen::Matrix3d::Identity() : randomRotation(seed);
            const Mesh target = moved(mesh, rotation, 1.0, Eigen::Vector3d::Zero());
            const bool cloud = seed == 11 && std::string(f.name) == "lee-perry-smith";
            const LandmarkSearchResult r = findLandmarks(
                t.mesh, t.landmarks, cloud ? sampleSurface(target, 200000, seed) : target, faceOptions(t));
            const Errors e = errorsOf(r, truthOf(labels, target));
            report((std::string(f.name) + " pose " + std::to_string(seed) + (cloud ? " cloud" : "")).c_str(), r, e);
            EXPECT_LE(e.median, f.median) << f.name << " " << seed;
            EXPECT_LE(e.worst, f.worst) << f.name << " " << seed << " " << e.worstName;
        }
    }
}

// The sweep's three failures before the nose-tip candidates were spaced by their radius (a fixed 6,000 of a whole
// body's points left none near MakeHuman's nose tip: its face found turned 34-41 degrees, 4.4-6.1 cm off; Lee
// Perry-Smith's cloud in m scored a half-size face on its shoulders as well as the face: "several faces"), in the
// sweep's poses: MakeHuman's skin as 200k-point clouds in mm (seed 5) and m (seed 19), Lee Perry-Smith's in m (seed
// 11). Measured: medians 0.21 / 0.20 / 0.24, worst 0.50 / 0.32 / 0.62 cm.
TEST(LandmarkSearch, BodyAndShoulderCloudsOfTheSweep) {
    FACSMAP_REQUIRE_DATA(data);
    const Template& t = ictTemplate(data);
    Mesh body = readMesh(data / "makehuman-cc0" / "base.obj");
    body = cutToVertices(body, parseVertexRanges("0-13379", body.vertexCount())).mesh;
    const Mesh head = readMesh(data / "lee-perry-smith-head" / "head.OBJ");
    struct Run {
        const Mesh& mesh;
        const char* labels;
        std::uint32_t seed;
        double scale; // to mm or m, as the sweep
    };
    const Run runs[] = {{body, "makehuman_base.json", 5, 100.0},
                        {body, "makehuman_base.json", 19, 0.1},
                        {head, "lee_perry_smith_head.json", 11, 1.0}};
    for (const Run& run : runs) {
        const Mesh target = moved(run.mesh, randomRotation(1000 + run.seed), run.scale, Eigen::Vector3d(1.0, 2.0, 3.0));
        const LandmarkSearchResult r =
            findLandmarks(t.mesh, t.landmarks, sampleSurface(target, 200000, run.seed), faceOptions(t));
        const Errors e = errorsOf(r, truthOf(readLandmarks(repoLandmarks(run.labels)), target));
        report((std::string(run.labels) + " sweep seed " + std::to_string(run.seed)).c_str(), r, e);
        EXPECT_LE(e.median, 0.3) << run.labels << " " << run.seed;
        EXPECT_LE(e.worst, 0.8) << run.labels << " " << run.seed << " " << e.worstName;
    }
}

// What is not one face is refused with the reason, not fitted.
TEST(LandmarkSearch, RefusesWhatIsNotOneFace) {
    FACSMAP_REQUIRE_DATA(data);
    const Template& t = ictTemplate(data);
    LandmarkSearchOptions o = faceOptions(t);
    o.refine = false;
    Mesh plane = test::planarGrid(101, 0.0, 1);
    plane.positions *= 30.0;
    Mesh bumpy = test::bumpyGrid(101, 0.3);
    bumpy.positions *= 30.0;
    const Mesh skin = ictIdentity(t, 5);
    Mesh two = skin;
    const auto n = static_cast<std::uint32_t>(skin.vertexCount());
    two.positions.conservativeResize(2 * skin.positions.rows(), 3);
    two.positions.bottomRows(skin.positions.rows()) = skin.positions.rowwise() + Eigen::RowVector3d(40.0, 0, 0);
    for (const Triangle& tri : skin.triangles()) two.faces.add({tri[0] + n, tri[1] + n, tri[2] + n});
    const Mesh back = cutToVertices(t.mesh, parseVertexRanges("9409-11247", t.mesh.vertexCount())).mesh;
    const std::pair<const char*, Mesh> notFaces[] = {
        {"sphere", test::icosphere(5, 10.0)}, {"plane", plane}, {"bumpy plane", bumpy}, {"back of a head", back}};
    for (const auto& [name, m] : notFaces) {
        try {
            (void)findLandmarks(t.mesh, t.landmarks, m, o);
            ADD_FAILURE() << name << " was taken for a face";
        } catch (const InvalidInput& e) {
            std::printf("[landmarks %s] %s\n", name, e.what());
            EXPECT_NE(std::string(e.what()).find("no face-like region"), std::string::npos) << e.what();
        }
    }
    try {
        (void)findLandmarks(t.mesh, t.landmarks, two, o);
        ADD_FAILURE() << "two heads were taken for one face";
    } catch (const InvalidInput& e) {
        std::printf("[landmarks two heads] %s\n", e.what());
        EXPECT_NE(std::string(e.what()).find("several faces"), std::string::npos) << e.what();
    }
    Mesh few;
    few.positions = skin.positions.topRows(50);
    EXPECT_THROW((void)findLandmarks(t.mesh, t.landmarks, few, o), InvalidInput);
    Mesh nan = skin;
    nan.positions(7, 1) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW((void)findLandmarks(t.mesh, t.landmarks, nan, o), InvalidInput);
    Landmarks noNose = t.landmarks;
    noNose.byName.erase("nose_tip");
    EXPECT_THROW((void)findLandmarks(t.mesh, noNose, skin, o), InvalidInput);
}

// The same landmarks, bit for bit, on one thread and on two.
TEST(LandmarkSearch, SameResultForAnyThreadCount) {
    FACSMAP_REQUIRE_DATA(data);
    const Template& t = ictTemplate(data);
    const Mesh target = moved(ictIdentity(t, 6), randomRotation(5), 1.0, Eigen::Vector3d::Zero());
    LandmarkSearchOptions o = faceOptions(t);
    o.refine = false;
    o.threads = 1;
    const LandmarkSearchResult one = findLandmarks(t.mesh, t.landmarks, target, o);
    o.threads = 2;
    const LandmarkSearchResult two = findLandmarks(t.mesh, t.landmarks, target, o);
    ASSERT_EQ(one.landmarks.size(), two.landmarks.size());
    EXPECT_EQ(one.pose.rotation, two.pose.rotation);
    EXPECT_EQ(one.pose.translation, two.pose.translation);
    for (std::size_t k = 0; k < one.landmarks.size(); ++k) {
        EXPECT_EQ(one.landmarks[k].position, two.landmarks[k].position) << one.landmarks[k].name;
        EXPECT_EQ(one.landmarks[k].vertex, two.landmarks[k].vertex) << one.landmarks[k].name;
    }
}

} // namespace
} // namespace facsmap

namespace facsmap {
namespace {

// The sweep, a measurement run by hand (--gtest_also_run_disabled_tests; about 3 minutes on two cores;
// FACSMAP_SWEEP_FACES picks faces): each shared face in 20 random rotations, odd seeds as 200k-point clouds, the units
// alternating between mm and m. Prints a line per run and a table per face (the closing notes carry it); asserts
// nothing beyond what the tests above do. Measured 2026-12-25: 80 of 80 on the right face, none refused; worst
// landmark ICT 0.30, Lee Perry-Smith 0.75 (chin), MakeHuman 0.68 (chin), MediaPipe 1.91 cm (mouth corners).
TEST(LandmarkSearch, DISABLED_SweepTwentyRotations) {
    FACSMAP_REQUIRE_DATA(data);
    const Template& t = ictTemplate(data);
    struct Face {
        std::string name;
        Mesh mesh;
        std::map<std::string, Eigen::Vector3d> truth; // in the mesh's own frame
    };
    std::vector<Face> faces;
    {
        Face f{"ict-identity-5", ictIdentity(t, 5), {}};
        for (const auto& [name, l] : t.landmarks.byName) f.truth[name] = f.mesh.positions.row(*l.vertex).transpose();
        faces.push_back(std::move(f));
    }
    const std::tuple<const char*, std::filesystem::path, const char*, const char*> shared[] = {
        {"lee-perry-smith", data / "lee-perry-smith-head" / "head.OBJ", "lee_perry_smith_head.json", ""},
        {"makehuman", data / "makehuman-cc0" / "base.obj", "makehuman_base.json", "0-13379"},
        {"mediapipe", data / "mediapipe-face-geometry" / "derived" / "portrait_face_geometry.obj",
         "mediapipe_portrait.json", ""}};
    for (const auto& [name, path, labels, region] : shared) {
        Mesh mesh = readMesh(path);
        if (*region) mesh = cutToVertices(mesh, parseVertexRanges(region, mesh.vertexCount())).mesh;
        Face f{name, mesh, truthOf(readLandmarks(repoLandmarks(labels)), mesh)};
        faces.push_back(std::move(f));
    }
    // FACSMAP_SWEEP_FACES=name,name: only those faces; FACSMAP_SWEEP_SEEDS=2,15: only those seeds.
    const char* only = std::getenv("FACSMAP_SWEEP_FACES");
    const char* seeds = std::getenv("FACSMAP_SWEEP_SEEDS");
    for (const Face& f : faces) {
        if (only != nullptr && std::string(only).find(f.name) == std::string::npos) continue;
        std::vector<double> medians, worsts;
        int refused = 0;
        for (std::uint32_t seed = 1; seed <= 20; ++seed) {
            if (seeds != nullptr &&
                ("," + std::string(seeds) + ",").find("," + std::to_string(seed) + ",") == std::string::npos)
                continue;
            const Eigen::Matrix3d rotation = randomRotation(1000 + seed);
            const double scale = seed % 4 < 2 ? 10.0 : 0.01; // cm-sized faces to mm and to m (ICT is in cm)
            const double unit = f.name == "lee-perry-smith" ? 100.0 : (f.name == "makehuman" ? 10.0 : 1.0); // -> cm
            const Mesh target = moved(f.mesh, rotation, scale * unit, Eigen::Vector3d(1.0, 2.0, 3.0));
            std::map<std::string, Eigen::Vector3d> truth;
            for (const auto& [name, p] : f.truth)
                truth[name] = scale * unit * (rotation * p) + Eigen::Vector3d(1, 2, 3);
            const bool cloud = seed % 2 == 1;
            try {
                const LandmarkSearchResult r = findLandmarks(
                    t.mesh, t.landmarks, cloud ? sampleSurface(target, 200000, seed) : target, faceOptions(t));
                const Errors e = errorsOf(r, truth);
                medians.push_back(e.median);
                worsts.push_back(e.worst);
                std::printf("[sweep %s seed %u %s %s] median %.3f worst %.3f (%s) %.1f s\n", f.name.c_str(), seed,
                            cloud ? "cloud" : "mesh", scale > 1 ? "mm" : "m", e.median, e.worst, e.worstName.c_str(),
                            r.secondsSearch + r.secondsRefine);
            } catch (const Error& e) {
                ++refused;
                std::printf("[sweep %s seed %u %s] refused: %s\n", f.name.c_str(), seed, cloud ? "cloud" : "mesh",
                            e.what());
            }
        }
        std::sort(medians.begin(), medians.end());
        std::sort(worsts.begin(), worsts.end());
        if (medians.empty()) continue;
        std::printf(
            "[sweep %s] %zu runs, %d refused: median of medians %.3f, worst median %.3f, median worst %.3f, worst "
            "%.3f cm\n",
            f.name.c_str(), medians.size(), refused, medians[medians.size() / 2], medians.back(),
            worsts[worsts.size() / 2], worsts.back());
    }
}

} // namespace
} // namespace facsmap
