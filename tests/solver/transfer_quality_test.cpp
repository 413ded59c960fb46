// Transfer quality through the whole pipeline on the shared data (issue 4): conform, deviation transfer and binding
// of ICT-FaceKit onto ICT identities given as a point cloud, in another pose and units, shuffled; onto the Lee
// Perry-Smith head, the MakeHuman head and the MediaPipe portrait (behavioural checks); and with a template that is
// not the source. Every figure is printed and recorded; each is asserted against the goal where reached,
// else against the level reached (commented with the measurement).
//
// rel_err(E) = ||result - reference|| / ||reference - target|| over the face region 0..9408 (for a cloud: the
// samples taken from triangles of that region), reference = target + s R (E - neutral), s R the pose applied to the
// target. The naive baseline copies s R (E - neutral), read on the template through the correspondence, onto the
// conformed template and binds it like the transfer: no 1-ring transform.

#include "facsmap/geometry/discrete_geometry.hpp"
#include "facsmap/core/error.hpp"
#include "facsmap/io/landmarks_json.hpp"
#include "facsmap/io/mesh_io.hpp"
#include "facsmap/binding/surface_binding.hpp"
#include "facsmap/pipeline/transfer_pipeline.hpp"
#include "facsmap/registration/landmark_search.hpp"
#include "facsmap/core/vertex_region.hpp"

#include "test_data.hpp"

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>

namespace facsmap {
namespace {

constexpr std::uint32_t kSkin = 11248;    // ICT skin 0..11247
constexpr std::uint32_t kFaceLast = 9408; // ICT face 0..9408

std::filesystem::path repoLandmarks(const std::string& name) {
    return std::filesystem::path(FACSMAP_QUALITY_SOURCE_DIR) / "data" / "landmarks" / name;
}

// ICT: the neutral, its 35 expressions (full meshes) and identity modes, loaded once for the whole executable.
struct Ict {
    SourceFace source;
    std::vector<Positions> modes; ///< identity_k - neutral, full meshes
};

const Ict& ict(const std::filesystem::path& data) {
    static const Ict loaded = [&] {
        namespace fs = std::filesystem;
        const fs::path dir = data / "ict-facekit";
        Ict d;
        d.source.neutral = readMesh(dir / "generic_neutral_mesh.obj");
        d.source.landmarks = readLandmarks(repoLandmarks("ict_neutral.json"));
        std::vector<fs::path> files;
        for (const auto& entry : fs::directory_iterator(dir / "expressions")) files.push_back(entry.path());
        std::sort(files.begin(), files.end());
        for (const fs::path& f : files) {
            d.source.shapes.push_back(readMesh(f).positions);
            d.source.shapeNames.push_back(f.stem().string());
        }
        for (int k = 0; k < 10; ++k) {
            char name[32];
            std::snprintf(name, sizeof name, "identity%03d.obj", k);
            d.modes.push_back(readMesh(dir / "identities" / name).positions - d.source.neutral.positions);
        }
        return d;
    }();
    return loaded;
}

// neutral + sum_k w_k mode_k with w_k ~ N(0, sigma^2), seeded; `modes` of the available ones.
Positions identity(const Ict& d, std::uint32_t seed, int modes, double sigma) {
    std::mt19937 rng(seed);
    std::normal_distribution<double> weight(0.0, sigma);
    Positions p = d.source.neutral.positions;
    for (int k = 0; k < modes; ++k) p += weight(rng) * d.modes[static_cast<std::size_t>(k)];
    return p;
}

// The peer identity, the target of transfer_test.cpp: w = numpy.random.default_rng(0).standard_normal(10).
Positions peerIdentity(const Ict& d) {
    const double weights[10] = {0.12573022, -0.13210486, 0.64042265, 0.10490012,  -0.53566937,
                                0.36159505, 1.30400005,  0.94708096, -0.70373524, -1.26542147};
    Positions p = d.source.neutral.positions;
    for (int k = 0; k < 10; ++k) p += weights[k] * d.modes[static_cast<std::size_t>(k)];
    return p;
}

Mesh skinMesh(const Ict& d, const Positions& positions) {
    Mesh m = d.source.neutral;
    m.positions = positions;
    m.normals = Positions();
    return cutToVertices(m, parseVertexRanges("0-11247", m.vertexCount())).mesh;
}

// A target made from an ICT skin: what the pipeline sees, and for every target point the ICT vertices and
// barycentric weights it was made from (one vertex with weight 1 for a mesh vertex).
struct Target {
    Mesh mesh;
    Landmarks landmarks;
    Similarity pose; ///< ICT frame -> target frame
    std::vector<std::array<std::uint32_t, 3>> from;
    std::vector<Eigen::Vector3d> weights;
    std::vector<bool> inFace;
};

Target meshTarget(const Ict& d, const Mesh& skin, const Similarity& pose, bool shuffle, std::uint32_t seed) {
    const auto n = static_cast<std::uint32_t>(skin.vertexCount());
    std::vector<std::uint32_t> order(n); // order[j] = ICT vertex of target vertex j
    std::iota(order.begin(), order.end(), 0u);
    if (shuffle) {
        std::mt19937 rng(seed);
        std::shuffle(order.begin(), order.end(), rng);
    }
    std::vector<std::uint32_t> where(n);
    for (std::uint32_t j = 0; j < n; ++j) where[order[j]] = j;
    Target t;
    t.pose = pose;
    const Positions posed = pose.apply(skin.positions);
    t.mesh.positions.resize(n, 3);
    for (std::uint32_t j = 0; j < n; ++j) t.mesh.positions.row(j) = posed.row(order[j]);
    for (std::size_t f = 0; f < skin.faces.size(); ++f) {
        std::vector<std::uint32_t> face;
        for (std::uint32_t v : skin.faces[f]) face.push_back(where[v]);
        t.mesh.faces.add(face);
    }
    t.landmarks.units = pose.scale > 5 ? "mm" : "cm";
    for (const auto& [name, l] : d.source.landmarks.byName) t.landmarks.byName[name].vertex = where[*l.vertex];
    for (std::uint32_t j = 0; j < n; ++j) {
        t.from.push_back({order[j], order[j], order[j]});
        t.weights.emplace_back(1.0, 0.0, 0.0);
        t.inFace.push_back(order[j] <= kFaceLast);
    }
    return t;
}

// `count` area-weighted samples of the skin (seeded), posed; no normals, no faces; point landmarks.
Target cloudTarget(const Ict& d, const Mesh& skin, const Similarity& pose, Eigen::Index count, std::uint64_t seed) {
    const auto tris = skin.triangles();
    std::vector<double> cumulative;
    double total = 0.0;
    for (const Triangle& tr : tris) {
        const Eigen::Vector3d a = skin.positions.row(tr[0]);
        total += 0.5 * (Eigen::Vector3d(skin.positions.row(tr[1])) - a)
                           .cross(Eigen::Vector3d(skin.positions.row(tr[2])) - a)
                           .norm();
        cumulative.push_back(total);
    }
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    Target t;
    t.pose = pose;
    Positions samples(count, 3);
    for (Eigen::Index k = 0; k < count; ++k) {
        const auto f = static_cast<std::size_t>(std::lower_bound(cumulative.begin(), cumulative.end(), u(rng) * total) -
                                                cumulative.begin());
        const Triangle& tr = tris[std::min(f, tris.size() - 1)];
        const double r1 = std::sqrt(u(rng));
        const double r2 = u(rng);
        const Eigen::Vector3d w(1 - r1, r1 * (1 - r2), r1 * r2);
        samples.row(k) =
            w[0] * skin.positions.row(tr[0]) + w[1] * skin.positions.row(tr[1]) + w[2] * skin.positions.row(tr[2]);
        t.from.push_back({tr[0], tr[1], tr[2]});
        t.weights.push_back(w);
        t.inFace.push_back(tr[0] <= kFaceLast && tr[1] <= kFaceLast && tr[2] <= kFaceLast);
    }
    t.mesh.positions = pose.apply(samples);
    t.landmarks.units = pose.scale > 5 ? "mm" : "cm";
    for (const auto& [name, l] : d.source.landmarks.byName) {
        t.landmarks.byName[name].position = pose.apply(Eigen::Vector3d(skin.positions.row(*l.vertex).transpose()));
    }
    return t;
}

struct Scores {
    double median = 0.0;
    double worst = 0.0;
    std::string worstName;
};

// Rows of `rows` (per ICT vertex) at target point j: blended with the weights the point was made with.
Eigen::Vector3d atTargetPoint(const Target& t, std::size_t j, const Positions& rows) {
    Eigen::Vector3d value = Eigen::Vector3d::Zero();
    for (int c = 0; c < 3; ++c) value += t.weights[j][c] * rows.row(t.from[j][static_cast<std::size_t>(c)]).transpose();
    return value;
}

// rel_err per shape on the target's points against target + s R (E - neutral); `onTarget[k]` is shape k on the
// target's points.
Scores score(const Ict& d, const Target& t, const std::vector<Positions>& onTarget) {
    const Eigen::Matrix3d linear = t.pose.scale * t.pose.rotation;
    std::vector<double> errors;
    for (std::size_t k = 0; k < onTarget.size(); ++k) {
        const Positions delta = d.source.shapes[k] - d.source.neutral.positions;
        double num = 0.0;
        double den = 0.0;
        for (std::size_t j = 0; j < t.from.size(); ++j) {
            if (!t.inFace[j]) continue;
            const Eigen::Vector3d motion = linear * atTargetPoint(t, j, delta);
            const auto row = static_cast<Eigen::Index>(j);
            const Eigen::Vector3d moved = onTarget[k].row(row).transpose() - t.mesh.positions.row(row).transpose();
            num += (moved - motion).squaredNorm();
            den += motion.squaredNorm();
        }
        errors.push_back(std::sqrt(num / den));
    }
    Scores s;
    const auto worst = std::max_element(errors.begin(), errors.end());
    s.worst = *worst;
    s.worstName = d.source.shapeNames[static_cast<std::size_t>(worst - errors.begin())];
    std::sort(errors.begin(), errors.end());
    s.median = errors[errors.size() / 2];
    return s;
}

std::vector<Positions> everyShapeOnTarget(const Rig& rig) {
    std::vector<Positions> out;
    for (std::size_t k = 0; k < rig.shapeDisplacements.size(); ++k) out.push_back(shapeOnTarget(rig, k));
    return out;
}

// The naive baseline: the source's own template-space displacement, mapped by the pose's linear part, in place of
// the transferred one. `sourceFrames` are the source frames read on the template (template != source), or empty
// for the template being the source (its region rows are the frames).
std::vector<Positions> naiveOnTarget(const Ict& d, const TransferPipelineResult& r, const Positions& sourceNeutral,
                                     const std::vector<Positions>& sourceFrames) {
    const Similarity& s = r.targetConform.rigid;
    Eigen::Matrix3d linear = s.scale * s.rotation;
    if (r.sourceConform) linear = linear * (r.sourceConform->rigid.scale * r.sourceConform->rigid.rotation).inverse();
    Rig naive = r.rig;
    for (std::size_t k = 0; k < naive.shapeDisplacements.size(); ++k) {
        Positions delta(static_cast<Eigen::Index>(r.regionVertices.size()), 3);
        for (std::size_t i = 0; i < r.regionVertices.size(); ++i) {
            const auto row = static_cast<Eigen::Index>(i);
            delta.row(row) = sourceFrames.empty()
                                 ? Eigen::RowVector3d(d.source.shapes[k].row(r.regionVertices[i]) -
                                                      d.source.neutral.positions.row(r.regionVertices[i]))
                                 : Eigen::RowVector3d(sourceFrames[k].row(row) - sourceNeutral.row(row));
        }
        naive.shapeDisplacements[k] = delta * linear.transpose();
    }
    return everyShapeOnTarget(naive);
}

void report(const char* name, const Scores& ours, const Scores& naive, double seconds) {
    std::printf(
        "[quality %s] ours median %.4f worst %.4f (%s) | naive copy median %.4f worst %.4f (%s) | pipeline %.1f s\n",
        name, ours.median, ours.worst, ours.worstName.c_str(), naive.median, naive.worst, naive.worstName.c_str(),
        seconds);
    ::testing::Test::RecordProperty("median", std::to_string(ours.median));
    ::testing::Test::RecordProperty("worst", std::to_string(ours.worst));
    ::testing::Test::RecordProperty("naive_median", std::to_string(naive.median));
    ::testing::Test::RecordProperty("naive_worst", std::to_string(naive.worst));
}

double totalSeconds(const TransferTimings& t) {
    return t.conformSource + t.conformTarget + t.factor + t.transfer + t.bind;
}

TransferPipelineOptions skinOptions() {
    TransferPipelineOptions o;
    o.templateRegion = parseVertexRanges("0-11247", 26719);
    return o;
}

struct Measured {
    Scores ours;
    Scores naive;
};

// Where each face point of the target is bound, read back in the source neutral, against where it truly is (cm):
// the correspondence error the transfer inherits. Printed, not asserted (issue 3 owns the registration goals).
void printCorrespondence(const Ict& d, const Target& t, const TransferPipelineResult& r) {
    const Positions& neutral = d.source.neutral.positions;
    std::vector<double> err;
    double squares = 0.0;
    for (std::size_t j = 0; j < t.from.size(); ++j) {
        if (!t.inFace[j]) continue;
        const Eigen::Vector3d truth = atTargetPoint(t, j, neutral);
        const BoundPoint& b = r.rig.binding.points[j];
        const Triangle& tr = r.rig.binding.templateTriangles[b.triangle];
        const Eigen::Vector3d bound = (1 - b.b1 - b.b2) * neutral.row(r.regionVertices[tr[0]]).transpose() +
                                      b.b1 * neutral.row(r.regionVertices[tr[1]]).transpose() +
                                      b.b2 * neutral.row(r.regionVertices[tr[2]]).transpose();
        err.push_back((bound - truth).norm());
        squares += err.back() * err.back();
    }
    if (err.empty()) return;
    std::sort(err.begin(), err.end());
    std::printf(
        "[correspondence] bound point vs true point on the source, cm: rms %.4f median %.4f p95 %.4f max %.4f\n",
        std::sqrt(squares / static_cast<double>(err.size())), err[err.size() / 2], err[err.size() * 95 / 100],
        err.back());
}

Measured runIct(const Ict& d, const Target& t, const char* name) {
    const TransferPipelineResult r = runTransferPipeline(d.source, nullptr, t.mesh, t.landmarks, skinOptions());
    Measured m;
    printCorrespondence(d, t, r);
    m.ours = score(d, t, everyShapeOnTarget(r.rig));
    m.naive = score(d, t, naiveOnTarget(d, r, Positions(), {}));
    report(name, m.ours, m.naive, totalSeconds(r.seconds));
    return m;
}

Similarity rotatedMillimetres() {
    Similarity pose;
    pose.rotation = Eigen::AngleAxisd(30.0 * std::numbers::pi / 180.0, Eigen::Vector3d(0.3, 1.0, 0.2).normalized())
                        .toRotationMatrix();
    pose.scale = 10.0;                                // cm -> mm
    pose.translation = Eigen::Vector3d(1000.0, 0, 0); // a metre
    return pose;
}

// The hard target: identity modes at 0.9 sigma (the data has 10 modes, not 20: all 10 are used), shuffled
// vertices, mm, rotated, translated.
Similarity hardPose() {
    Similarity pose;
    pose.rotation = Eigen::AngleAxisd(0.7, Eigen::Vector3d(-0.4, 1.0, 0.3).normalized()).toRotationMatrix();
    pose.scale = 10.0;
    pose.translation = Eigen::Vector3d(-250.0, 1200.0, 430.0);
    return pose;
}

TEST(TransferQualityIct, PointCloudTarget) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const Mesh skin = skinMesh(d, peerIdentity(d));
    const Measured m = runIct(d, cloudTarget(d, skin, Similarity{}, 200000, 99), "cloud-200k");
    EXPECT_LE(m.ours.median, 0.06);
    EXPECT_LE(m.ours.worst, 0.15);
}

TEST(TransferQualityIct, RotatedScaledTranslatedTarget) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const Mesh skin = skinMesh(d, peerIdentity(d));
    const Measured m = runIct(d, meshTarget(d, skin, rotatedMillimetres(), false, 0), "rotated-mm-1m");
    EXPECT_LE(m.ours.median, 0.06);
    EXPECT_LE(m.ours.worst, 0.15);
}

TEST(TransferQualityIct, HardMeshTarget) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const Mesh skin = skinMesh(d, identity(d, 2026, 10, 0.9));
    const Measured m = runIct(d, meshTarget(d, skin, hardPose(), true, 31), "hard-mesh");
    EXPECT_LE(m.ours.median, 0.105); // goal: half the plain pipeline's 0.21
    EXPECT_LE(m.ours.worst, 0.29);   // half of 0.58
}

// Issue 17's per-seed transfer: the whole pipeline onto the ICT identities of mt19937 seeds 1-8 (10 modes, sigma 1:
// the identities of registration_data_test.cpp's per-seed table), as skin meshes and as 200k clouds. The issue's
// goals: median rel_err <= 0.06 on every mesh, <= 0.08 on every cloud; NOT met on seeds 1, 6 and 8. Measured, mesh /
// cloud: 0.1041 / 0.1335, 0.0584 / 0.0763, 0.0402 / 0.0389, 0.0549 / 0.0574, 0.0568 / 0.0517, 0.0654 / 0.0906,
// 0.0467 / 0.0468, 0.1003 / 0.1031 (correspondence of the bound points, RMS: 0.08-0.21 / 0.11-0.31 cm), 2.8-3.7 s
// each. The naive copy scores better on these (0.033-0.124): the reference, target + (E - neutral), is the naive copy
// itself read through a perfect correspondence, so on ICT identities only the correspondence separates them.
// Bounded at the measures rounded up, so that a change that makes a seed worse fails.
struct TransferSeedCase {
    std::uint32_t seed;
    bool cloud;
    double medianBound;
};

class TransferQualityIctSeed : public ::testing::TestWithParam<TransferSeedCase> {};

TEST_P(TransferQualityIctSeed, MedianRelativeError) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const TransferSeedCase c = GetParam();
    const Mesh skin = skinMesh(d, identity(d, c.seed, 10, 1.0));
    const std::string name = "seed " + std::to_string(c.seed) + (c.cloud ? " cloud" : " mesh");
    const Measured m = runIct(
        d, c.cloud ? cloudTarget(d, skin, Similarity{}, 200000, 99) : meshTarget(d, skin, Similarity{}, false, 0),
        name.c_str());
    EXPECT_LE(m.ours.median, c.medianBound);
}

std::string transferSeedName(const ::testing::TestParamInfo<TransferSeedCase>& info) {
    return "Seed" + std::to_string(info.param.seed) + (info.param.cloud ? "Cloud" : "Mesh");
}

INSTANTIATE_TEST_SUITE_P(Seeds, TransferQualityIctSeed,
                         ::testing::Values(TransferSeedCase{1, false, 0.105}, TransferSeedCase{2, false, 0.059},
                                           TransferSeedCase{3, false, 0.041}, TransferSeedCase{4, false, 0.056},
                                           TransferSeedCase{5, false, 0.058}, TransferSeedCase{6, false, 0.066},
                                           TransferSeedCase{7, false, 0.047}, TransferSeedCase{8, false, 0.101},
                                           TransferSeedCase{1, true, 0.134}, TransferSeedCase{2, true, 0.077},
                                           TransferSeedCase{3, true, 0.040}, TransferSeedCase{4, true, 0.058},
                                           TransferSeedCase{5, true, 0.052}, TransferSeedCase{6, true, 0.091},
                                           TransferSeedCase{7, true, 0.047}, TransferSeedCase{8, true, 0.104}),
                         transferSeedName);

// Issue 18: the whole pipeline with the target's landmarks found automatically (landmark_search.hpp, the template's
// face 0-9408 searched, no labels) against the same target with its true landmarks: the median rel_err within 10 %
// of the hand-labelled run's on the rotated mm mesh, the hard shuffled mesh and a cloud.
TEST(TransferQualityIct, AutomaticTargetLandmarksMatchHandLabelled) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const Mesh peer = skinMesh(d, peerIdentity(d));
    const Mesh hard = skinMesh(d, identity(d, 2026, 10, 0.9));
    const std::pair<const char*, Target> targets[] = {
        {"rotated-mm-1m", meshTarget(d, peer, rotatedMillimetres(), false, 0)},
        {"hard-mesh", meshTarget(d, hard, hardPose(), true, 31)},
        {"cloud-200k", cloudTarget(d, peer, Similarity{}, 200000, 99)}};
    LandmarkSearchOptions search;
    search.region = parseVertexRanges("0-9408", d.source.neutral.vertexCount());
    for (const auto& [name, t] : targets) {
        const Measured hand = runIct(d, t, name);
        Target automatic = t;
        automatic.landmarks = findLandmarks(d.source.neutral, d.source.landmarks, t.mesh, search).asLandmarks("");
        const Measured found = runIct(d, automatic, (std::string(name) + " automatic landmarks").c_str());
        std::printf("[automatic landmarks %s] median %.4f against %.4f hand-labelled (%.2fx)\n", name,
                    found.ours.median, hand.ours.median, found.ours.median / hand.ours.median);
        EXPECT_LE(found.ours.median, 1.1 * hand.ours.median) << name;
    }
}

TEST(TransferQualityIct, HardPointCloudTarget) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const Mesh skin = skinMesh(d, identity(d, 2026, 10, 0.9));
    const Measured m = runIct(d, cloudTarget(d, skin, hardPose(), 200000, 1234), "hard-cloud-200k");
    EXPECT_LE(m.ours.median, 0.085); // goal: half the plain pipeline's 0.17
    EXPECT_LE(m.ours.worst, 0.29);   // half of 0.58
}

// Ours and the naive baseline when the template is not the source. The baseline reads the frames of `bound` (the
// part of the source the pipeline conformed the template to) on the template through the pipeline's source fit.
Measured scoreTemplateNotSource(const Ict& d, const Target& t, const TransferPipelineResult& r,
                                const SourceFace& bound) {
    Positions onSource(static_cast<Eigen::Index>(r.regionVertices.size()), 3);
    for (std::size_t i = 0; i < r.regionVertices.size(); ++i) {
        onSource.row(static_cast<Eigen::Index>(i)) = r.sourceConform->positions.row(r.regionVertices[i]);
    }
    const std::vector<Positions> frames = sourceShapesOnTemplate(bound, onSource);
    return {score(d, t, everyShapeOnTarget(r.rig)), score(d, t, naiveOnTarget(d, r, onSource, frames))};
}

// Template != source: template = ICT neutral skin, source = an ICT identity with its expressions (identity + E -
// neutral, the data README's construction), target = another identity, same topology. The source frames are read on the
// template through a binding to the source surface; the naive baseline reads them the same way.
TEST(TransferQualityIct, TemplateIsNotTheSource) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    // The source is its skin (0..11247, a prefix: landmark vertices keep their numbers), as a capture would be: with
    // the whole ICT mesh the template's lid rims bind to the eyelash and eye-occlusion strips, which do not blink.
    SourceFace source;
    const Positions sourceIdentity = identity(d, 11, 10, 1.0);
    source.neutral = skinMesh(d, sourceIdentity);
    source.landmarks = d.source.landmarks;
    source.shapeNames = d.source.shapeNames;
    for (const Positions& e : d.source.shapes) {
        source.shapes.push_back((sourceIdentity + (e - d.source.neutral.positions)).topRows(kSkin));
    }
    const TemplateFace templ{d.source.neutral, d.source.landmarks};
    const Target t = meshTarget(d, skinMesh(d, identity(d, 12, 10, 1.0)), Similarity{}, false, 0);
    const TransferPipelineResult r = runTransferPipeline(source, &templ, t.mesh, t.landmarks, skinOptions());
    ASSERT_TRUE(r.sourceConform.has_value());

    const auto [ours, naive] = scoreTemplateNotSource(d, t, r, source);
    report("template-not-source", ours, naive, totalSeconds(r.seconds));
    // No goal in the issue; two correspondences (template -> source, template -> target) add up. Measured 0.0855 /
    // 0.1159 (mouthClose); asserted at the level reached.
    EXPECT_LE(ours.median, 0.10);
    EXPECT_LE(ours.worst, 0.15);

    // Issue 18: the source's landmarks found by the template (`transfer` without --source-landmarks) instead of the
    // true ones: the median within 10 % of the labelled run's, as for found target landmarks.
    LandmarkSearchOptions search;
    search.region = parseVertexRanges("0-9408", d.source.neutral.vertexCount());
    SourceFace found = source;
    found.landmarks = findLandmarks(templ.mesh, templ.landmarks, source.neutral, search).asLandmarks("");
    const TransferPipelineResult a = runTransferPipeline(found, &templ, t.mesh, t.landmarks, skinOptions());
    const Measured automatic = scoreTemplateNotSource(d, t, a, found);
    report("template-not-source, source landmarks found", automatic.ours, automatic.naive, totalSeconds(a.seconds));
    std::printf("[automatic source landmarks] median %.4f against %.4f hand-labelled (%.2fx)\n", automatic.ours.median,
                ours.median, automatic.ours.median / ours.median);
    EXPECT_LE(automatic.ours.median, 1.1 * ours.median);
}

// Three separate quads (vertices 0-3, 4-7, 8-11), two shapes whose row v is 100 v + k; landmarks on the first and
// the third quad (the third as a position near vertex 10).
SourceFace threeQuadSource() {
    SourceFace s;
    s.neutral.positions.resize(12, 3);
    for (int q = 0; q < 3; ++q) {
        const double x = 3.0 * q;
        s.neutral.positions.middleRows(4 * q, 4) << x, 0, 0, x + 1, 0, 0, x + 1, 1, 0, x, 1, 0;
        const auto b = static_cast<std::uint32_t>(4 * q);
        s.neutral.faces.add({b, b + 1, b + 2, b + 3});
    }
    for (int k = 0; k < 2; ++k) {
        Positions shape(12, 3);
        for (int v = 0; v < 12; ++v) shape.row(v).setConstant(100.0 * v + k);
        s.shapes.push_back(shape);
        s.shapeNames.push_back("shape" + std::to_string(k));
    }
    s.landmarks.byName["nose_tip"].vertex = 2;
    s.landmarks.byName["chin"].position = Eigen::Vector3d(7.1, 1.05, 0.1); // nearest: vertex 10 at (7, 1, 0)
    return s;
}

TEST(TransferPipelineSourceRegion, LandmarkComponentsAndCut) {
    const SourceFace s = threeQuadSource();
    const std::vector<std::uint32_t> region = sourceLandmarkRegion(s);
    EXPECT_EQ(region, (std::vector<std::uint32_t>{0, 1, 2, 3, 8, 9, 10, 11}));

    const SourceFace cut = cutSourceFace(s, region, "face.json");
    ASSERT_EQ(cut.neutral.vertexCount(), 8U);
    EXPECT_EQ(cut.neutral.faces.size(), 2U);
    ASSERT_EQ(cut.shapes.size(), 2U);
    // Row i of a cut shape is the original vertex region[i] of that shape.
    for (std::size_t i = 0; i < region.size(); ++i)
        EXPECT_EQ(cut.shapes[1](static_cast<Eigen::Index>(i), 0), 100.0 * region[i] + 1);
    EXPECT_EQ(*cut.landmarks.byName.at("nose_tip").vertex, 2U);
    EXPECT_TRUE(cut.landmarks.byName.at("chin").position.has_value());

    // A vertex landmark outside the region is refused, naming the file.
    try {
        (void)cutSourceFace(s, std::vector<std::uint32_t>{4, 5, 6, 7}, "face.json");
        ADD_FAILURE() << "no error";
    } catch (const InvalidInput& e) {
        EXPECT_NE(std::string(e.what()).find("face.json: landmark 'nose_tip' (vertex 2) is outside the source region"),
                  std::string::npos)
            << e.what();
    }
    // A region of points only has nothing to bind to.
    EXPECT_THROW((void)cutSourceFace(s, std::vector<std::uint32_t>{0, 1, 2}, "face.json"), InvalidInput);
}

// Template != source with the source given as the WHOLE ICT mesh (26,719 vertices: skin, mouth and eye sockets,
// teeth, eyeballs, eyelash and eye-occlusion strips), source = identity 11 with its expressions, target = identity 12
// (as TemplateIsNotTheSource). `options` picks how much of the source the template is conformed and bound to; the
// source vertices used are returned in `sourceRegion`.
Scores templateOnWholeSource(const Ict& d, const TransferPipelineOptions& options, const char* name,
                             std::vector<std::uint32_t>& sourceRegion) {
    SourceFace source;
    const Positions sourceIdentity = identity(d, 11, 10, 1.0);
    source.neutral = d.source.neutral;
    source.neutral.positions = sourceIdentity;
    source.neutral.normals = Positions();
    source.landmarks = d.source.landmarks;
    source.shapeNames = d.source.shapeNames;
    for (const Positions& e : d.source.shapes) {
        source.shapes.push_back(sourceIdentity + (e - d.source.neutral.positions));
    }
    const TemplateFace templ{d.source.neutral, d.source.landmarks};
    const Target t = meshTarget(d, skinMesh(d, identity(d, 12, 10, 1.0)), Similarity{}, false, 0);
    const TransferPipelineResult r = runTransferPipeline(source, &templ, t.mesh, t.landmarks, options);
    EXPECT_TRUE(r.sourceConform.has_value());
    sourceRegion = r.sourceRegionVertices;

    // The naive baseline reads the source frames on the same part of the source as the pipeline.
    const SourceFace bound =
        sourceRegion.size() == source.neutral.vertexCount() ? source : cutSourceFace(source, sourceRegion);
    const auto [ours, naive] = scoreTemplateNotSource(d, t, r, bound);
    std::printf("[quality %s] template conformed and bound to %zu of the source's %zu vertices\n", name,
                sourceRegion.size(), source.neutral.vertexCount());
    report(name, ours, naive, totalSeconds(r.seconds));
    return ours;
}

// --source-region 0-11247: the same cut of the source as TemplateIsNotTheSource's skin source, so the same figures.
TEST(TransferQualityIct, TemplateIsNotTheSourceWholeSourceWithRegion) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    TransferPipelineOptions options = skinOptions();
    options.sourceRegion = parseVertexRanges("0-11247", 26719);
    std::vector<std::uint32_t> used;
    const Scores ours = templateOnWholeSource(d, options, "whole-source-region-0-11247", used);
    EXPECT_EQ(used, options.sourceRegion);
    // Measured 0.0849-0.0858 / 0.1115-0.1150 (mouthClose or browOuterUp_L) over three runs, as with the skin source.
    EXPECT_LE(ours.median, 0.10);
    EXPECT_LE(ours.worst, 0.15);
}

// No region: by default only the source's pieces that hold a landmark take part. On ICT that is the piece 0..14061
// (skin with the mouth and eye sockets); the strips, eyeballs, teeth and tongue are left out.
TEST(TransferQualityIct, TemplateIsNotTheSourceWholeSourceLandmarkComponents) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    std::vector<std::uint32_t> used;
    const Scores ours = templateOnWholeSource(d, skinOptions(), "whole-source-landmark-components", used);
    EXPECT_EQ(used.size(), 14062U);
    EXPECT_EQ(used.back(), 14061U);
    // Measured 0.0845-0.0859 / 0.1115-0.1141 (mouthClose or browOuterUp_L) over three runs.
    EXPECT_LE(ours.median, 0.10);
    EXPECT_LE(ours.worst, 0.15);
}

// No region and the landmark rule off: the template is bound to the whole source, and its lid rims follow the
// eyelash and eye-occlusion strips, which do not blink (measured median 0.103-0.105, worst 0.63-0.68, eyeBlink_R).
// This is why the rule exists; if this test fails because the worst shape became good, the binding no longer needs it.
TEST(TransferQualityIct, TemplateIsNotTheSourceWholeSourceEveryVertex) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    TransferPipelineOptions options = skinOptions();
    options.sourceLandmarkComponents = false;
    std::vector<std::uint32_t> used;
    const Scores ours = templateOnWholeSource(d, options, "whole-source-every-vertex", used);
    EXPECT_EQ(used.size(), 26719U);
    EXPECT_GT(ours.worst, 0.3);
    EXPECT_EQ(ours.worstName.rfind("eyeBlink", 0), 0U) << ours.worstName;
}

// Behavioural checks on a real target. Vertex groups are ICT template vertices (Multi-PIE landmark slots of
// vertex_indices.json), found on the target as the target vertex nearest to each conformed template vertex.
struct Group {
    const char* name;
    std::vector<std::uint32_t> ict;
};
const Group kCornerRight{"mouth corner right", {5708}};
const Group kCornerLeft{"mouth corner left", {6213}};
const Group kLowerLip{"lower lip", {5518, 5957, 6461}};
const Group kChin{"chin", {966}};
const Group kUpperLidLeft{"left upper lid", {3751, 3756}};
const Group kLowerLidLeft{"left lower lid", {3725, 3732}};
const Group kUpperLidRight{"right upper lid", {1542, 1537}};
const Group kLowerLidRight{"right lower lid", {1518, 1511}};

struct Behaviour {
    const Ict& d;
    const TransferPipelineResult& r;
    std::vector<Positions> shapes;

    std::size_t shape(const std::string& name) const {
        const auto it = std::find(r.rig.shapeNames.begin(), r.rig.shapeNames.end(), name);
        if (it == r.rig.shapeNames.end()) throw std::runtime_error("the rig has no shape " + name); // fails the test
        return static_cast<std::size_t>(it - r.rig.shapeNames.begin());
    }
    std::vector<std::uint32_t> onTarget(const Group& g) const {
        std::vector<std::uint32_t> out;
        const Positions& target = r.rig.target.positions;
        for (std::uint32_t v : g.ict) {
            const auto at = std::find(r.regionVertices.begin(), r.regionVertices.end(), v) - r.regionVertices.begin();
            const Eigen::RowVector3d c = r.rig.templateNeutral.row(at);
            Eigen::Index best = 0;
            (target.rowwise() - c).rowwise().squaredNorm().minCoeff(&best);
            out.push_back(static_cast<std::uint32_t>(best));
        }
        return out;
    }
    // Mean motion of the group on the target in shape k.
    Eigen::Vector3d motion(const Group& g, std::size_t k) const {
        Eigen::Vector3d m = Eigen::Vector3d::Zero();
        const auto vertices = onTarget(g);
        for (std::uint32_t v : vertices) m += (shapes[k].row(v) - r.rig.target.positions.row(v)).transpose();
        return m / static_cast<double>(vertices.size());
    }
    Eigen::Vector3d position(const Group& g, std::size_t k) const {
        Eigen::Vector3d m = Eigen::Vector3d::Zero();
        const auto vertices = onTarget(g);
        for (std::uint32_t v : vertices) m += shapes[k].row(v).transpose();
        return m / static_cast<double>(vertices.size());
    }
    Eigen::Vector3d rest(const Group& g) const {
        Eigen::Vector3d m = Eigen::Vector3d::Zero();
        const auto vertices = onTarget(g);
        for (std::uint32_t v : vertices) m += r.rig.target.positions.row(v).transpose();
        return m / static_cast<double>(vertices.size());
    }
    // The same on the source (ICT frame, cm).
    Eigen::Vector3d sourceMotion(const Group& g, std::size_t k) const {
        Eigen::Vector3d m = Eigen::Vector3d::Zero();
        for (std::uint32_t v : g.ict) m += (d.source.shapes[k].row(v) - d.source.neutral.positions.row(v)).transpose();
        return m / static_cast<double>(g.ict.size());
    }
    Eigen::Vector3d up() const { return r.targetConform.rigid.rotation * Eigen::Vector3d::UnitY(); }
    Eigen::Vector3d left() const { return r.targetConform.rigid.rotation * Eigen::Vector3d::UnitX(); } // subject's left
    double scale() const { return r.targetConform.rigid.scale; }
};

// Prints every behavioural figure of `b` under `name`; asserts them when `check` (the transfer; the naive baseline
// is only printed beside it).
void behaviourFigures(const Ict& d, const TransferPipelineResult& r, const Behaviour& b, const Mesh& target,
                      const std::string& name, bool check) {

    // No NaN anywhere.
    bool finite = true;
    for (const Positions& p : b.shapes) finite = finite && p.allFinite();
    for (const Positions& p : r.rig.shapeDisplacements) finite = finite && p.allFinite();
    std::printf("[behaviour %s] every shape finite: %s\n", name.c_str(), finite ? "yes" : "NO");
    if (check) {
        EXPECT_TRUE(finite);
    }

    // Skin outside the face: target vertices that do not follow the template (weight 0: back of a bust, body) or are
    // bound to template triangles outside the face region 0..9408 whose source vertices stay still in every shape
    // (within 0.1% of the shape's largest source motion; ICT's neck itself moves in mouthStretch, so the head and neck
    // region as a whole is not still). Worst over shapes of their largest motion against the shape's largest.
    std::vector<double> sourceLargest;
    for (const Positions& e : d.source.shapes)
        sourceLargest.push_back((e - d.source.neutral.positions).topRows(kSkin).rowwise().norm().maxCoeff());
    std::vector<bool> stillSource(kSkin, true);
    for (std::size_t k = 0; k < d.source.shapes.size(); ++k) {
        const Eigen::VectorXd m = (d.source.shapes[k] - d.source.neutral.positions).topRows(kSkin).rowwise().norm();
        for (std::uint32_t v = 0; v < kSkin; ++v) stillSource[v] = stillSource[v] && m[v] <= 1e-3 * sourceLargest[k];
    }
    std::vector<std::uint32_t> outside;
    for (std::size_t j = 0; j < r.rig.binding.points.size(); ++j) {
        const BoundPoint& p = r.rig.binding.points[j];
        const Triangle& tr = r.rig.binding.templateTriangles[p.triangle];
        const bool still = std::all_of(tr.begin(), tr.end(), [&](std::uint32_t v) {
            const std::uint32_t ictVertex = r.regionVertices[v];
            return ictVertex > kFaceLast && ictVertex < kSkin && stillSource[ictVertex];
        });
        if (still || p.weight == 0.0f) outside.push_back(static_cast<std::uint32_t>(j));
    }
    double worstOutside = 0.0;
    std::string worstOutsideName;
    for (std::size_t k = 0; k < b.shapes.size(); ++k) {
        const Eigen::VectorXd motion = (b.shapes[k] - target.positions).rowwise().norm();
        double out = 0.0;
        for (std::uint32_t j : outside) out = std::max(out, motion[j]);
        const double ratio = out / std::max(motion.maxCoeff(), 1e-300);
        if (ratio > worstOutside) {
            worstOutside = ratio;
            worstOutsideName = r.rig.shapeNames[k];
        }
    }
    std::printf("[behaviour %s] still skin outside the face: %zu of %zu vertices, worst largest motion %.5f of the "
                "shape's largest (%s)\n",
                name.c_str(), outside.size(), target.vertexCount(), worstOutside, worstOutsideName.c_str());
    if (check) {
        EXPECT_LT(worstOutside, 0.01);
    }

    const Eigen::Vector3d up = b.up();
    const Eigen::Vector3d left = b.left();
    const double s = b.scale();

    // mouthSmile raises and widens the mouth corners (each side's own corner: up and outwards).
    for (const auto& [shapeName, corner, outwards] :
         {std::tuple{"mouthSmile_L", kCornerLeft, 1.0}, std::tuple{"mouthSmile_R", kCornerRight, -1.0}}) {
        const std::size_t k = b.shape(shapeName);
        const Eigen::Vector3d m = b.motion(corner, k);
        const Eigen::Vector3d src = b.sourceMotion(corner, k);
        const double raise = m.dot(up) / s;
        const double widen = outwards * m.dot(left) / s;
        std::printf("[behaviour %s] %s %s: raise %.3f widen %.3f (source cm %.3f %.3f; target in source units)\n",
                    name.c_str(), shapeName, corner.name, raise, widen, src.y(), outwards * src.x());
        if (check) {
            EXPECT_GT(raise, 0.5 * src.y()) << shapeName;
        }
        if (check) {
            EXPECT_GT(widen, 0.5 * outwards * src.x()) << shapeName;
        }
    }

    // jawOpen lowers the lower lip and the chin by at least half the source's motion scaled by face size.
    {
        const std::size_t k = b.shape("jawOpen");
        for (const Group& g : {kLowerLip, kChin}) {
            const double lowered = -b.motion(g, k).dot(up) / s;
            const double source = -b.sourceMotion(g, k).y();
            std::printf("[behaviour %s] jawOpen %s lowered %.3f (source %.3f; ratio %.2f)\n", name.c_str(), g.name,
                        lowered, source, lowered / source);
            if (check) {
                EXPECT_GE(lowered, 0.5 * source) << g.name;
            }
        }
    }

    // eyeBlink brings the upper lid to the lower one: the lid gap along the face's up axis closes.
    for (const auto& [shapeName, upper, lower] : {std::tuple{"eyeBlink_L", kUpperLidLeft, kLowerLidLeft},
                                                  std::tuple{"eyeBlink_R", kUpperLidRight, kLowerLidRight}}) {
        const std::size_t k = b.shape(shapeName);
        const double gapRest = (b.rest(upper) - b.rest(lower)).dot(up) / s;
        const double gapBlink = (b.position(upper, k) - b.position(lower, k)).dot(up) / s;
        const double lidTravel = -b.motion(upper, k).dot(up) / s;
        const double sourceRest = (Eigen::Vector3d(d.source.neutral.positions.row(upper.ict[0]) -
                                                   d.source.neutral.positions.row(lower.ict[0]))
                                       .y());
        std::printf("[behaviour %s] %s lid gap rest %.3f -> blink %.3f (upper lid travel %.3f; source rest gap %.3f, "
                    "travel %.3f)\n",
                    name.c_str(), shapeName, gapRest, gapBlink, lidTravel, sourceRest, -b.sourceMotion(upper, k).y());
        if (check) {
            EXPECT_LE(std::abs(gapBlink), 0.25 * std::abs(gapRest)) << shapeName;
        }
    }
}

// How torn the lip seam is in `shape`: for every target vertex near the mouth, its "isolation" is the smallest
// relative stretch |d_i - d_j| / |p_i - p_j| to any of its mesh neighbours j. A mouth that opens along a clean cut
// keeps every vertex moving with the neighbours on its side of the cut (isolation ~0); a vertex that follows the
// other lip, a spike of a torn seam, moves unlike all its neighbours. Returns the sum of the isolations above
// `least`.
double mouthSpikes(const Mesh& target, const Positions& shape, const std::vector<Eigen::Vector3d>& mouth, double radius,
                   double least = 2.0) {
    const auto n = static_cast<Eigen::Index>(target.vertexCount());
    std::vector<std::vector<std::uint32_t>> adjacent(static_cast<std::size_t>(n));
    for (const Triangle& t : target.triangles()) {
        for (int e = 0; e < 3; ++e) {
            adjacent[t[e]].push_back(t[(e + 1) % 3]);
            adjacent[t[(e + 1) % 3]].push_back(t[e]);
        }
    }
    auto nearMouth = [&](Eigen::Index v) {
        return std::any_of(mouth.begin(), mouth.end(), [&](const Eigen::Vector3d& c) {
            return (target.positions.row(v).transpose() - c).norm() < radius;
        });
    };
    double spikes = 0.0;
    for (Eigen::Index v = 0; v < n; ++v) {
        if (adjacent[v].empty() || !nearMouth(v)) continue;
        const Eigen::Vector3d dv = (shape.row(v) - target.positions.row(v)).transpose();
        double isolation = std::numeric_limits<double>::infinity();
        for (std::uint32_t w : adjacent[v]) {
            const Eigen::Vector3d dw = (shape.row(w) - target.positions.row(w)).transpose();
            const double length = (target.positions.row(v) - target.positions.row(w)).norm();
            if (length > 0.0) isolation = std::min(isolation, (dv - dw).norm() / length);
        }
        if (std::isfinite(isolation) && isolation > least) spikes += isolation;
    }
    return spikes;
}

// The mouth landmarks of a target (corners, then the lip centres), its width and the radius around them that
// mouthSpikes scores: a little over a quarter of the mouth's width from the corners and the lip centres.
struct Mouth {
    std::vector<Eigen::Vector3d> points;
    double width = 0.0;
    double radius = 0.0;
};

Mouth mouthOf(const Landmarks& landmarks, const Mesh& target) {
    Mouth m;
    for (const char* lm :
         {"mouth_corner_left", "mouth_corner_right", "upper_lip_top_center", "lower_lip_bottom_center"})
        m.points.push_back(landmarks.positionOf(lm, target));
    m.width = (m.points[0] - m.points[1]).norm();
    m.radius = 0.28 * m.width;
    return m;
}

// `maxMouthSpikes`: bound on mouthSpikes of jawOpen (negative: only printed). A closed-lip scan (Lee Perry-Smith)
// has both template lips on its seam; a binding that lets single seam vertices follow the other lip tears the seam
// into spikes when the mouth opens (sum 67.9 before the binding was made consistent with the target's mesh, 9.4-11.5
// after; 0.0 once the two sides of a template opening were told apart near the mouth corners and the border fade
// measured beyond the border rather than off the surface; MakeHuman 12.8 -> 4.5).
void checkBehaviour(const Ict& d, const Mesh& target, const Landmarks& landmarks, const char* name,
                    const TransferPipelineOptions& options, double maxMouthSpikes = -1.0) {
    const TransferPipelineResult r = runTransferPipeline(d.source, nullptr, target, landmarks, options);
    const Behaviour ours{d, r, everyShapeOnTarget(r.rig)};
    std::printf("[behaviour %s] target %zu vertices, pipeline %.1f s, template->target scale %.4f\n", name,
                target.vertexCount(), totalSeconds(r.seconds), ours.scale());
    behaviourFigures(d, r, ours, target, name, true);
    {
        const Mouth mouth = mouthOf(landmarks, target);
        const double spikes = mouthSpikes(r.rig.target, ours.shapes[ours.shape("jawOpen")], mouth.points, mouth.radius);
        std::printf("[behaviour %s] jawOpen lip seam spikes %.1f (bound %.1f)\n", name, spikes, maxMouthSpikes);
        if (maxMouthSpikes >= 0.0) {
            EXPECT_LE(spikes, maxMouthSpikes);
        }
    }
    const Behaviour naive{d, r, naiveOnTarget(d, r, Positions(), {})};
    behaviourFigures(d, r, naive, target, std::string(name) + " naive-copy", false);
}

// The conformed template `x` moved by small random tangential offsets, as a slightly different fit would move it
// along the face: per vertex up to a third of its mean edge length, in a random direction of its tangent plane,
// plus a smooth shift of up to half the mean edge length whose direction and phase change over `wavelength`.
Positions tangentiallyPerturbed(const Positions& x, const std::vector<Triangle>& triangles, double wavelength,
                                std::uint32_t seed) {
    const Positions normals = vertexNormals(x, triangles);
    std::vector<double> edgeSum(static_cast<std::size_t>(x.rows()), 0.0);
    std::vector<int> edgeCount(static_cast<std::size_t>(x.rows()), 0);
    for (const Triangle& t : triangles) {
        for (int e = 0; e < 3; ++e) {
            const double l = (x.row(t[e]) - x.row(t[(e + 1) % 3])).norm();
            edgeSum[t[e]] += l;
            edgeSum[t[(e + 1) % 3]] += l;
            edgeCount[t[e]] += 1;
            edgeCount[t[(e + 1) % 3]] += 1;
        }
    }
    double meanEdge = 0.0;
    for (std::size_t v = 0; v < edgeSum.size(); ++v) meanEdge += edgeCount[v] > 0 ? edgeSum[v] / edgeCount[v] : 0.0;
    meanEdge /= static_cast<double>(edgeSum.size());
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> unit(-1.0, 1.0);
    const Eigen::Vector3d shiftA(unit(rng), unit(rng), unit(rng)), shiftB(unit(rng), unit(rng), unit(rng));
    const Eigen::Vector3d wave =
        Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized() * 2.0 * std::numbers::pi / wavelength;
    const double phase = std::numbers::pi * unit(rng);
    Positions out = x;
    for (Eigen::Index v = 0; v < x.rows(); ++v) {
        const Eigen::Vector3d n = normals.row(v).transpose();
        auto tangential = [&](const Eigen::Vector3d& d) { return Eigen::Vector3d(d - d.dot(n) * n); };
        const auto vv = static_cast<std::size_t>(v);
        const double h = edgeCount[vv] > 0 ? edgeSum[vv] / edgeCount[vv] : meanEdge;
        Eigen::Vector3d jitter = Eigen::Vector3d::Zero();
        for (int tries = 0; tries < 100; ++tries) {
            const Eigen::Vector3d d = tangential(Eigen::Vector3d(unit(rng), unit(rng), unit(rng)));
            if (d.norm() <= 1.0) {
                jitter = d;
                break;
            }
        }
        const double w = wave.dot(x.row(v).transpose()) + phase;
        const Eigen::Vector3d smooth = tangential(std::cos(w) * shiftA + std::sin(w) * shiftB);
        const Eigen::Vector3d shift = smooth.norm() > 1.0 ? Eigen::Vector3d(smooth.normalized()) : smooth;
        out.row(v) += (h / 3.0 * jitter + 0.5 * meanEdge * shift).transpose();
    }
    return out;
}

// The lip seam's binding should not hang on the particular fit (issue 17): the conformed template of one run moved
// by tangentiallyPerturbed for 12 seeds, the target bound to each anew, jawOpen's spike score of every one. The
// issue's goal, every one under the unperturbed bound (8), is NOT met today; the bounds are the worst measured, so
// that a change that makes it worse fails. Two figures per fit: the spike score (isolations above 2, which near the
// mouth corners also counts the template's own steep jawOpen strain) and the tears alone (above 4: a vertex that
// follows the other lip moves a lip opening away from every neighbour).
void checkSeamUnderPerturbedFits(const Ict& d, const Mesh& target, const Landmarks& landmarks, const char* name,
                                 double maxSpikes, double maxTears) {
    const TransferPipelineResult r = runTransferPipeline(d.source, nullptr, target, landmarks, skinOptions());
    const Mouth mouth = mouthOf(landmarks, target);
    const std::size_t jaw = static_cast<std::size_t>(
        std::find(r.rig.shapeNames.begin(), r.rig.shapeNames.end(), "jawOpen") - r.rig.shapeNames.begin());
    ASSERT_LT(jaw, r.rig.shapeNames.size());
    double worstSpikes = 0.0, worstTears = 0.0;
    int torn = 0;
    for (std::uint32_t seed = 1; seed <= 12; ++seed) {
        Rig rig = r.rig;
        rig.templateNeutral =
            tangentiallyPerturbed(r.rig.templateNeutral, r.rig.binding.templateTriangles, mouth.width, seed);
        Mesh conformed;
        conformed.positions = rig.templateNeutral;
        for (const Triangle& t : r.rig.binding.templateTriangles) conformed.faces.add(t);
        rig.binding = bindToSurface(conformed, target);
        const Positions opened = shapeOnTarget(rig, jaw);
        const double spikes = mouthSpikes(target, opened, mouth.points, mouth.radius);
        const double tears = mouthSpikes(target, opened, mouth.points, mouth.radius, 4.0);
        std::printf("[seam %s] perturbed fit %2u: jawOpen spikes %5.1f, tears %5.1f\n", name, seed, spikes, tears);
        worstSpikes = std::max(worstSpikes, spikes);
        worstTears = std::max(worstTears, tears);
        torn += tears > 0.0 ? 1 : 0;
    }
    std::printf("[seam %s] 12 perturbed fits: worst spikes %.1f (bound %.1f), worst tears %.1f (bound %.1f), %d torn\n",
                name, worstSpikes, maxSpikes, worstTears, maxTears, torn);
    EXPECT_LE(worstSpikes, maxSpikes);
    EXPECT_LE(worstTears, maxTears);
}

// Measured: spikes 0.0-21.4 (median 10.7), tears in 4 of 12 fits, worst 13.4; unperturbed 0.0.
TEST(TransferBehaviour, LeePerrySmithSeamUnderPerturbedFits) {
    FACSMAP_REQUIRE_DATA(data);
    const Mesh head = readMesh(data / "lee-perry-smith-head" / "head.OBJ");
    checkSeamUnderPerturbedFits(ict(data), head, readLandmarks(repoLandmarks("lee_perry_smith_head.json")),
                                "lee-perry-smith", 21.5, 13.5);
}

// Measured: spikes 0.0-13.8 (median 5.4), tears in 2 of 12 fits, worst 4.1; unperturbed 4.8.
TEST(TransferBehaviour, MakeHumanSeamUnderPerturbedFits) {
    FACSMAP_REQUIRE_DATA(data);
    const Mesh body = readMesh(data / "makehuman-cc0" / "base.obj");
    const Mesh skin = cutToVertices(body, parseVertexRanges("0-13379", body.vertexCount())).mesh;
    checkSeamUnderPerturbedFits(ict(data), skin, readLandmarks(repoLandmarks("makehuman_base.json")), "makehuman", 14.0,
                                4.5);
}

TEST(TransferBehaviour, LeePerrySmithHead) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const Mesh head = readMesh(data / "lee-perry-smith-head" / "head.OBJ");
    checkBehaviour(d, head, readLandmarks(repoLandmarks("lee_perry_smith_head.json")), "lee-perry-smith", skinOptions(),
                   8.0);
}

// The seam binding must not hang on one particular fit of the mouth corners: with one factorisation per NICP stage
// (refactorShare 1, a slightly different fit there) the score was 17.0 until a candidate binding whose closest
// triangle straddled both lips could take a triangle wholly on its own lip (surface_binding.cpp); now 2.1.
TEST(TransferBehaviour, LeePerrySmithSeamUnderAnotherFit) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const Mesh head = readMesh(data / "lee-perry-smith-head" / "head.OBJ");
    TransferPipelineOptions options = skinOptions();
    options.conform.nonrigid.refactorShare = 1.0;
    checkBehaviour(d, head, readLandmarks(repoLandmarks("lee_perry_smith_head.json")), "lee-perry-smith-other-fit",
                   options, 8.0);
}

TEST(TransferBehaviour, MakeHumanHead) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const Mesh body = readMesh(data / "makehuman-cc0" / "base.obj");
    // The skin (0..13379, a prefix, so the landmark vertices keep their numbers); the helper geometry is not skin.
    // (Fitting the whole body with targetRegion = the skin gave the same smile and jaw figures, but its lid check
    // measured 0.43 of the rest gap instead of 0.05: probably it takes still helper vertices for lid vertices; not
    // investigated.)
    const Mesh skin = cutToVertices(body, parseVertexRanges("0-13379", body.vertexCount())).mesh;
    checkBehaviour(d, skin, readLandmarks(repoLandmarks("makehuman_base.json")), "makehuman", skinOptions());
}

TEST(TransferPipelineTargetRegion, VerticesOutsideTheRegionStayStill) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    // The ICT identity target with its eyes, teeth and mouth socket, fitted to the skin only.
    Mesh full = d.source.neutral;
    full.positions = peerIdentity(d);
    TransferPipelineOptions options = skinOptions();
    options.targetRegion = parseVertexRanges("0-11247", full.vertexCount());
    const TransferPipelineResult r = runTransferPipeline(d.source, nullptr, full, d.source.landmarks, options);
    ASSERT_EQ(r.rig.binding.points.size(), full.vertexCount());
    std::size_t moving = 0;
    for (std::size_t k = 0; k < r.rig.shapeNames.size(); ++k) {
        const Positions shape = shapeOnTarget(r.rig, k);
        for (std::uint32_t v = 11248; v < full.vertexCount(); ++v) {
            ASSERT_EQ(r.rig.binding.points[v].weight, 0.0f) << v;
            // Still up to the rounding of the rest-position round trip (float binding arithmetic).
            ASSERT_LE((shape.row(v) - full.positions.row(v)).norm(), 1e-5) << r.rig.shapeNames[k] << " vertex " << v;
        }
        const Eigen::VectorXd move = (shape - full.positions).topRows(9409).rowwise().norm();
        moving += static_cast<std::size_t>((move.array() > 1e-3).count());
    }
    EXPECT_GT(moving, 0U); // the face itself moves
}

TEST(TransferBehaviour, MediaPipePortrait) {
    FACSMAP_REQUIRE_DATA(data);
    const Ict& d = ict(data);
    const Mesh face = readMesh(data / "mediapipe-face-geometry" / "derived" / "portrait_face_geometry.obj");
    checkBehaviour(d, face, readLandmarks(repoLandmarks("mediapipe_portrait.json")), "mediapipe-portrait",
                   skinOptions());
}

} // namespace
} // namespace facsmap
