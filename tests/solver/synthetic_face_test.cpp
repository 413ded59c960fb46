#include "facsmap/core/error.hpp"
#include "facsmap/rig/facs_table.hpp"
#include "facsmap/animation/recipe.hpp"
#include "facsmap/fixtures/synthetic_face.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

namespace facsmap {
namespace {

const SyntheticFace& defaultFace() {
    static const SyntheticFace face = makeSyntheticFace();
    return face;
}

Eigen::Vector3d at(const Positions& positions, const SyntheticFace& face, const std::string& landmark) {
    return positions.row(*face.landmarks.byName.at(landmark).vertex).transpose();
}

const Positions& shape(const SyntheticFace& face, const std::string& name) {
    const auto it = std::find(face.shapeNames.begin(), face.shapeNames.end(), name);
    EXPECT_NE(it, face.shapeNames.end()) << name;
    return face.shapes.at(static_cast<std::size_t>(it - face.shapeNames.begin()));
}

// Boundary loops: edges used by one face, chained through vertices that must each have exactly two of them.
std::vector<std::vector<std::uint32_t>> boundaryLoops(const Faces& faces) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
    for (std::size_t f = 0; f < faces.size(); ++f) {
        const auto face = faces[f];
        for (std::size_t k = 0; k < face.size(); ++k) {
            const std::uint32_t a = face[k];
            const std::uint32_t b = face[(k + 1) % face.size()];
            ++uses[{std::min(a, b), std::max(a, b)}];
        }
    }
    std::map<std::uint32_t, std::vector<std::uint32_t>> next;
    for (const auto& [edge, count] : uses) {
        EXPECT_LE(count, 2) << "non-manifold edge " << edge.first << "-" << edge.second;
        if (count == 1) {
            next[edge.first].push_back(edge.second);
            next[edge.second].push_back(edge.first);
        }
    }
    std::vector<std::vector<std::uint32_t>> loops;
    std::set<std::uint32_t> seen;
    for (const auto& [start, neighbours] : next) {
        EXPECT_EQ(neighbours.size(), 2u) << "boundary vertex " << start << " is not on a simple loop";
        if (seen.count(start) != 0) {
            continue;
        }
        std::vector<std::uint32_t> loop;
        std::uint32_t previous = start;
        std::uint32_t current = start;
        do {
            loop.push_back(current);
            seen.insert(current);
            const auto& n = next.at(current);
            const std::uint32_t following = n[0] != previous ? n[0] : n[1];
            previous = current;
            current = following;
        } while (current != start && loop.size() <= next.size());
        loops.push_back(std::move(loop));
    }
    return loops;
}

// Signed area of every face projected on the XY plane (the face looks down +Z): all positive means nothing folded.
double smallestProjectedArea(const Faces& faces, const Positions& positions) {
    double smallest = std::numeric_limits<double>::infinity();
    for (std::size_t f = 0; f < faces.size(); ++f) {
        const auto face = faces[f];
        double area = 0;
        for (std::size_t k = 0; k < face.size(); ++k) {
            const auto a = positions.row(face[k]);
            const auto b = positions.row(face[(k + 1) % face.size()]);
            area += a.x() * b.y() - b.x() * a.y();
        }
        smallest = std::min(smallest, 0.5 * area);
    }
    return smallest;
}

TEST(SyntheticFace, IsAValidQuadMeshWithThreeHoles) {
    for (int resolution : {24, 80, 200}) {
        SyntheticFaceOptions options;
        options.resolution = resolution;
        const SyntheticFace face = makeSyntheticFace(options);
        EXPECT_NO_THROW(face.neutral.validate("synthetic face"));
        const auto histogram = face.neutral.faces.arityHistogram();
        ASSERT_EQ(histogram.size(), 1u);
        EXPECT_EQ(histogram.begin()->first, 4u);
        EXPECT_EQ(face.neutral.faces.vertexBound(), face.neutral.vertexCount()); // every vertex used
        const auto loops = boundaryLoops(face.neutral.faces);
        ASSERT_EQ(loops.size(), 4u) << "resolution " << resolution;
        // The outline is the loop with the largest extent; the other three are the eyes and the mouth.
        std::vector<double> extents;
        for (const auto& loop : loops) {
            Positions points(static_cast<Eigen::Index>(loop.size()), 3);
            for (std::size_t k = 0; k < loop.size(); ++k) {
                points.row(static_cast<Eigen::Index>(k)) = face.neutral.positions.row(loop[k]);
            }
            extents.push_back(boundsOf(points).extent().x());
        }
        std::sort(extents.begin(), extents.end());
        EXPECT_GT(extents[3], 12.0);
        EXPECT_LT(extents[2], 7.0);
        EXPECT_GT(smallestProjectedArea(face.neutral.faces, face.neutral.positions), 0.0) << resolution;
        const Bounds bounds = boundsOf(face.neutral.positions);
        EXPECT_NEAR(bounds.extent().y(), 20.0, 0.5);
        EXPECT_GT(bounds.extent().x(), 12.0);
        EXPECT_LT(bounds.extent().x(), 16.0);
    }
}

TEST(SyntheticFace, ShapesShareTopologyAndNeverFold) {
    const SyntheticFace& face = defaultFace();
    ASSERT_EQ(face.shapes.size(), face.shapeNames.size());
    EXPECT_EQ(face.shapeNames, syntheticShapeNames());
    EXPECT_NE(face.name.find("synthetic"), std::string::npos);
    for (std::size_t k = 0; k < face.shapes.size(); ++k) {
        const Positions& s = face.shapes[k];
        ASSERT_EQ(s.rows(), face.neutral.positions.rows());
        ASSERT_TRUE(s.allFinite()) << face.shapeNames[k];
        const double largest = (s - face.neutral.positions).rowwise().norm().maxCoeff();
        EXPECT_GT(largest, 0.1) << face.shapeNames[k] << " does not move";
        EXPECT_LT(largest, 4.0) << face.shapeNames[k] << " moves implausibly far";
        EXPECT_GT(smallestProjectedArea(face.neutral.faces, s), 0.0) << face.shapeNames[k] << " folds a face";
    }
}

TEST(SyntheticFace, LandmarksAreWhereAFaceHasThem) {
    const SyntheticFace& face = defaultFace();
    const Positions& p = face.neutral.positions;
    EXPECT_EQ(face.landmarks.units, "cm");
    for (const char* name :
         {"right_eye_outer", "right_eye_inner", "left_eye_inner", "left_eye_outer", "nose_tip", "mouth_corner_right",
          "mouth_corner_left", "upper_lip_top_center", "lower_lip_bottom_center", "chin"}) {
        ASSERT_TRUE(face.landmarks.contains(name)) << name;
        ASSERT_TRUE(face.landmarks.byName.at(name).vertex.has_value()) << name;
        EXPECT_LT(*face.landmarks.byName.at(name).vertex, face.neutral.vertexCount()) << name;
    }
    const auto L = [&](const char* name) { return at(p, face, name); };
    // Nose tip: the most forward vertex, on the midline, between the eyes and the mouth.
    EXPECT_DOUBLE_EQ(L("nose_tip").z(), p.col(2).maxCoeff());
    EXPECT_NEAR(L("nose_tip").x(), 0.0, 1e-9);
    EXPECT_LT(L("nose_tip").y(), L("right_eye_inner").y());
    EXPECT_GT(L("nose_tip").y(), L("upper_lip_top_center").y());
    // Subject's right at -X, outer corners further out than inner ones, mirror symmetric.
    EXPECT_LT(L("right_eye_outer").x(), L("right_eye_inner").x());
    EXPECT_LT(L("right_eye_inner").x(), 0.0);
    EXPECT_GT(L("left_eye_inner").x(), 0.0);
    EXPECT_GT(L("left_eye_outer").x(), L("left_eye_inner").x());
    EXPECT_NEAR(L("right_eye_outer").x(), -L("left_eye_outer").x(), 1e-9);
    EXPECT_NEAR(L("mouth_corner_right").x(), -L("mouth_corner_left").x(), 1e-9);
    EXPECT_NEAR((L("left_eye_outer") - L("left_eye_inner")).norm(), 3.0, 0.6);
    EXPECT_LT(L("mouth_corner_right").x(), -1.5);
    // Top to bottom: eyes, nose, upper lip, mouth corners, lower lip, chin.
    EXPECT_GT(L("upper_lip_top_center").y(), L("mouth_corner_left").y());
    EXPECT_LT(L("lower_lip_bottom_center").y(), L("mouth_corner_left").y());
    EXPECT_LT(L("chin").y(), L("lower_lip_bottom_center").y() - 2.0);
    for (const auto& [name, mark] : face.landmarks.byName) {
        if (name != "chin") {
            EXPECT_GT(p(*mark.vertex, 1), L("chin").y()) << name;
        }
    }
}

TEST(SyntheticFace, BlinkClosesOneEye) {
    const SyntheticFace& face = defaultFace();
    const Positions& blink = shape(face, "eyeBlink_L");
    const Positions& neutral = face.neutral.positions;
    const auto gap = [&](const Positions& p, const char* side) {
        return (at(p, face, std::string(side) + "_upper_lid_center") -
                at(p, face, std::string(side) + "_lower_lid_center"))
            .norm();
    };
    EXPECT_GT(gap(neutral, "left"), 0.6);
    EXPECT_LT(gap(blink, "left"), 0.1);
    EXPECT_NEAR(gap(blink, "right"), gap(neutral, "right"), 1e-9); // the other eye stays open
    EXPECT_LT(gap(shape(face, "eyeBlink_R"), "right"), 0.1);
    // Localised: nothing below the nose moves.
    const double noseY = at(neutral, face, "nose_tip").y();
    for (Eigen::Index v = 0; v < neutral.rows(); ++v) {
        if (neutral(v, 1) < noseY) {
            ASSERT_EQ(blink.row(v), neutral.row(v)) << v;
        }
    }
    // Wide eyes open further, a squint narrows.
    EXPECT_GT(gap(shape(face, "eyeWide_L"), "left"), gap(neutral, "left") + 0.2);
    EXPECT_LT(gap(shape(face, "eyeSquint_L"), "left"), gap(neutral, "left") - 0.2);
}

TEST(SyntheticFace, JawOpenLowersTheChinAndPartsTheLips) {
    const SyntheticFace& face = defaultFace();
    const Positions& jaw = shape(face, "jawOpen");
    const Positions& neutral = face.neutral.positions;
    EXPECT_LT(at(jaw, face, "chin").y(), at(neutral, face, "chin").y() - 1.5);
    EXPECT_LT(at(jaw, face, "lower_lip_bottom_center").y(), at(neutral, face, "lower_lip_bottom_center").y() - 1.0);
    EXPECT_NEAR((at(jaw, face, "upper_lip_top_center") - at(neutral, face, "upper_lip_top_center")).norm(), 0.0, 1e-9);
    const double opening =
        (at(jaw, face, "mouth_upper_inner_center") - at(jaw, face, "mouth_lower_inner_center")).norm();
    EXPECT_GT(opening, 1.5);
}

TEST(SyntheticFace, SmileRaisesAndWidensTheCorners) {
    const SyntheticFace& face = defaultFace();
    const Positions& neutral = face.neutral.positions;
    const Positions& smile = shape(face, "mouthSmile_L");
    const Eigen::Vector3d move = at(smile, face, "mouth_corner_left") - at(neutral, face, "mouth_corner_left");
    EXPECT_GT(move.y(), 0.3);
    EXPECT_GT(move.x(), 0.2); // out, toward +X for the subject's left
    EXPECT_LT((at(smile, face, "mouth_corner_right") - at(neutral, face, "mouth_corner_right")).norm(), 0.1);
    const Eigen::Vector3d moveR =
        at(shape(face, "mouthSmile_R"), face, "mouth_corner_right") - at(neutral, face, "mouth_corner_right");
    EXPECT_GT(moveR.y(), 0.3);
    EXPECT_LT(moveR.x(), -0.2);
    EXPECT_LT((at(shape(face, "mouthFrown_L"), face, "mouth_corner_left") - at(neutral, face, "mouth_corner_left")).y(),
              -0.2);
    // Brows go up and down.
    const auto browMove = [&](const char* name) {
        const Positions& s = shape(face, name);
        return (s - neutral).col(1).maxCoeff() + (s - neutral).col(1).minCoeff();
    };
    EXPECT_GT(browMove("browInnerUp_L"), 0.4);
    EXPECT_LT(browMove("browDown_L"), -0.3);
}

TEST(SyntheticFace, DeterministicAndSeedsDiffer) {
    SyntheticFaceOptions a;
    a.identity = syntheticIdentityFromSeed(1);
    SyntheticFaceOptions b;
    b.identity = syntheticIdentityFromSeed(2);
    EXPECT_NE(a.identity, b.identity);
    EXPECT_EQ(syntheticIdentityFromSeed(1), a.identity);
    const SyntheticFace faceA = makeSyntheticFace(a);
    const SyntheticFace faceA2 = makeSyntheticFace(a);
    const SyntheticFace faceB = makeSyntheticFace(b);
    EXPECT_EQ(faceA.neutral.positions, faceA2.neutral.positions);
    EXPECT_EQ(faceA.neutral.faces, faceA2.neutral.faces);
    for (std::size_t k = 0; k < faceA.shapes.size(); ++k) {
        EXPECT_EQ(faceA.shapes[k], faceA2.shapes[k]);
    }
    EXPECT_NE(faceA.name, faceB.name);
    const auto width = [](const SyntheticFace& f) {
        return (at(f.neutral.positions, f, "left_eye_outer") - at(f.neutral.positions, f, "right_eye_outer")).norm();
    };
    const auto noseHeight = [](const SyntheticFace& f) {
        return at(f.neutral.positions, f, "nose_tip").z() - at(f.neutral.positions, f, "left_eye_inner").z();
    };
    EXPECT_GT(std::abs(width(faceA) - width(faceB)) + std::abs(noseHeight(faceA) - noseHeight(faceB)), 0.1);
    for (const SyntheticFace* f : {&faceA, &faceB}) {
        EXPECT_EQ(boundaryLoops(f->neutral.faces).size(), 4u);
        for (const Positions& s : f->shapes) {
            EXPECT_GT(smallestProjectedArea(f->neutral.faces, s), 0.0);
        }
    }
}

TEST(SyntheticFace, EverySeededIdentityIsClean) {
    for (std::uint64_t seed = 10; seed < 22; ++seed) {
        SyntheticFaceOptions options;
        options.identity = syntheticIdentityFromSeed(seed);
        options.resolution = seed % 2 == 0 ? 32 : 60;
        const SyntheticFace face = makeSyntheticFace(options);
        EXPECT_EQ(boundaryLoops(face.neutral.faces).size(), 4u) << seed;
        EXPECT_GT(smallestProjectedArea(face.neutral.faces, face.neutral.positions), 0.0) << seed;
        for (std::size_t k = 0; k < face.shapes.size(); ++k) {
            EXPECT_GT(smallestProjectedArea(face.neutral.faces, face.shapes[k]), 0.0)
                << "seed " << seed << " " << face.shapeNames[k];
        }
        EXPECT_DOUBLE_EQ(at(face.neutral.positions, face, "nose_tip").z(), face.neutral.positions.col(2).maxCoeff());
    }
}

TEST(SyntheticFace, OptionsTrianglesUnitsAndErrors) {
    SyntheticFaceOptions options;
    options.resolution = 40;
    const SyntheticFace quads = makeSyntheticFace(options);
    options.triangles = true;
    options.unitsPerCm = 10.0;
    options.units = "mm";
    const SyntheticFace triangles = makeSyntheticFace(options);
    EXPECT_EQ(triangles.neutral.faces.size(), 2 * quads.neutral.faces.size());
    EXPECT_EQ(triangles.neutral.faces.arityHistogram().begin()->first, 3u);
    EXPECT_EQ(boundaryLoops(triangles.neutral.faces).size(), 4u);
    EXPECT_TRUE(triangles.neutral.positions.isApprox(10.0 * quads.neutral.positions));
    EXPECT_TRUE(triangles.shapes[3].isApprox(10.0 * quads.shapes[3]));
    EXPECT_EQ(triangles.landmarks.units, "mm");

    SyntheticFaceOptions bad;
    bad.resolution = 10;
    EXPECT_THROW(makeSyntheticFace(bad), InvalidInput);
    bad = {};
    bad.identity.noseSize = 3.0;
    EXPECT_THROW(makeSyntheticFace(bad), InvalidInput);
    bad = {};
    bad.unitsPerCm = 0.0;
    EXPECT_THROW(makeSyntheticFace(bad), InvalidInput);
}

TEST(FacsTable, CoversTheBuiltInRecipesOnTheSyntheticFace) {
    const auto names = syntheticShapeNames();
    const std::vector<ActionUnit> table = ictFacsTable(names);
    std::vector<std::string> aus;
    for (const ActionUnit& unit : table) {
        aus.push_back(unit.name);
        for (const AuShapeWeight& w : unit.shapes) {
            EXPECT_LT(w.shape, names.size());
        }
    }
    for (const std::string& recipe : builtinRecipeNames()) {
        EXPECT_NO_THROW(checkAgainst(builtinRecipe(recipe), aus)) << recipe;
    }
    const auto find = [&](const std::string& au) -> const ActionUnit& {
        return *std::find_if(table.begin(), table.end(), [&](const ActionUnit& u) { return u.name == au; });
    };
    ASSERT_EQ(find("AU26").shapes.size(), 1u);
    EXPECT_EQ(names[find("AU26").shapes[0].shape], "jawOpen");
    EXPECT_FLOAT_EQ(find("AU26").shapes[0].weight, 0.5f);
    ASSERT_EQ(find("AU23").shapes.size(), 2u);
    EXPECT_EQ(names[find("AU23").shapes[0].shape], "mouthPress_L");
    EXPECT_EQ(find("AU25").shapes.size(), 4u);
    EXPECT_EQ(find("AU12").shapes.size(), 2u);
}

// Plays every built-in recipe on the synthetic face the way the player does (AU weights -> shape weights -> blended
// deltas) and checks each frame: no face folds and the lids and lips never pass through each other.
TEST(SyntheticFace, PlaysEveryBuiltInRecipeCleanly) {
    const SyntheticFace& face = defaultFace();
    const std::vector<ActionUnit> table = ictFacsTable(face.shapeNames);
    std::vector<std::string> aus;
    for (const ActionUnit& unit : table) {
        aus.push_back(unit.name);
    }
    const Positions& neutral = face.neutral.positions;
    for (const std::string& name : builtinRecipeNames()) {
        const Recipe recipe = builtinRecipe(name);
        double largest = 0;
        for (double t = 0; t <= recipe.duration(); t += 0.1) {
            const std::vector<float> weights = auWeightsAt(recipe, aus, t);
            Positions frame = neutral;
            for (std::size_t a = 0; a < table.size(); ++a) {
                for (const AuShapeWeight& w : table[a].shapes) {
                    frame += (weights[a] * w.weight) * (face.shapes[w.shape] - neutral);
                }
            }
            largest = std::max(largest, (frame - neutral).rowwise().norm().maxCoeff());
            ASSERT_GT(smallestProjectedArea(face.neutral.faces, frame), 0.0) << name << " t " << t;
            for (const char* side : {"left", "right"}) {
                EXPECT_GT(at(frame, face, std::string(side) + "_upper_lid_center").y(),
                          at(frame, face, std::string(side) + "_lower_lid_center").y())
                    << name << " t " << t;
            }
            EXPECT_GT(at(frame, face, "mouth_upper_inner_center").y(), at(frame, face, "mouth_lower_inner_center").y())
                << name << " t " << t;
        }
        EXPECT_GT(largest, 0.3) << name << " barely moves the face";
    }
}

TEST(FacsTable, LeavesOutMissingShapesAndEmptyAus) {
    const std::vector<std::string> names{"mouthSmile_R", "jawOpen", "somethingElse"};
    const std::vector<ActionUnit> table = ictFacsTable(names);
    ASSERT_EQ(table.size(), 3u);
    EXPECT_EQ(table[0].name, "AU12");
    ASSERT_EQ(table[0].shapes.size(), 1u);
    EXPECT_EQ(table[0].shapes[0].shape, 0u);
    EXPECT_EQ(table[1].name, "AU26");
    EXPECT_EQ(table[2].name, "AU27");
    EXPECT_EQ(table[2].shapes[0].shape, 1u);
    EXPECT_FLOAT_EQ(table[2].shapes[0].weight, 1.0f);
    EXPECT_TRUE(ictFacsTable(std::vector<std::string>{}).empty());
}

} // namespace
} // namespace facsmap
