// The checks that flag a numerically suspect result (facsmap/pipeline/result_checks.hpp): each fires on what it
// names and stays quiet on a healthy result; the solver's pivot ratio sees a nearly singular system.

#include "facsmap/numerics/prefactored_solver.hpp"
#include "facsmap/pipeline/result_checks.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <string>
#include <vector>

namespace facsmap {
namespace {

std::vector<std::string> codes(const std::vector<ResultWarning>& warnings) {
    std::vector<std::string> out;
    for (const ResultWarning& w : warnings) {
        out.push_back(w.code);
    }
    return out;
}

// A fit as a healthy conform reports it: 10 cm face, 1000 vertices all covered at 0.5 mm RMS, no bad triangles.
RegistrationReport healthyFit() {
    RegistrationReport report;
    report.faceSize = 10.0;
    report.templateVertices = 1000;
    report.covered.count = 1000;
    report.covered.rms = 0.05;
    report.triangles.triangles = 2000;
    report.landmarks = {{"nose_tip", 0.3, 0.02}, {"chin", 0.4, 0.05}};
    return report;
}

// The path graph's Laplacian (singular: the constant vector) plus eps * I.
Eigen::SparseMatrix<double> nearlySingular(int n, double eps) {
    std::vector<Eigen::Triplet<double>> entries;
    for (int i = 0; i + 1 < n; ++i) {
        entries.emplace_back(i, i, 1.0);
        entries.emplace_back(i + 1, i + 1, 1.0);
        entries.emplace_back(i, i + 1, -1.0);
        entries.emplace_back(i + 1, i, -1.0);
    }
    for (int i = 0; i < n; ++i) {
        entries.emplace_back(i, i, eps);
    }
    Eigen::SparseMatrix<double> a(n, n);
    a.setFromTriplets(entries.begin(), entries.end());
    return a;
}

TEST(ResultChecks, AHealthyFitHasNoWarnings) { EXPECT_TRUE(checkFit(healthyFit(), "the target").empty()); }

TEST(ResultChecks, EachSignOfAFailedFitIsNamed) {
    RegistrationReport folded = healthyFit();
    folded.triangles.flipped = 40; // 2%
    folded.triangles.degenerate = 20;
    EXPECT_EQ(codes(checkFit(folded, "the target")), (std::vector<std::string>{"fit_flipped", "fit_degenerate"}));

    RegistrationReport far = healthyFit();
    far.covered.rms = 0.8; // 8% of the face
    const std::vector<ResultWarning> farWarnings = checkFit(far, "the target");
    ASSERT_EQ(codes(farWarnings), std::vector<std::string>{"fit_far"});
    EXPECT_NE(farWarnings[0].message.find("8.0% of the face's size"), std::string::npos) << farWarnings[0].message;

    RegistrationReport mask = healthyFit();
    mask.covered.count = 300;
    const std::vector<ResultWarning> maskWarnings = checkFit(mask, "the source");
    ASSERT_EQ(codes(maskWarnings), std::vector<std::string>{"fit_uncovered"});
    EXPECT_NE(maskWarnings[0].message.find("30% of the template region lies over the source"), std::string::npos)
        << maskWarnings[0].message;

    RegistrationReport missed = healthyFit();
    missed.landmarks[1].afterNonrigid = 2.0;
    const std::vector<ResultWarning> missedWarnings = checkFit(missed, "the target");
    ASSERT_EQ(codes(missedWarnings), std::vector<std::string>{"landmark_missed"});
    EXPECT_NE(missedWarnings[0].message.find("'chin'"), std::string::npos) << missedWarnings[0].message;
}

TEST(ResultChecks, ANearlySingularTransferSystemIsFlagged) {
    const PrefactoredSolver healthy(nearlySingular(50, 1e-2), SolverBackend::EigenLdlt);
    EXPECT_LT(healthy.pivotRatio(), 1e4);
    // The last pivot is about n * eps: accepted by the factorisation (it refuses below 1e-14 of the largest), but a
    // solve loses ~13 of its 16 digits.
    const PrefactoredSolver weak(nearlySingular(50, 2e-15), SolverBackend::EigenLdlt);
    EXPECT_GT(weak.pivotRatio(), 1e12);

    TransferPipelineResult result;
    result.targetConform.report = healthyFit();
    result.solvePivotRatio = healthy.pivotRatio();
    result.solveResidual = 1e-14;
    EXPECT_TRUE(checkTransfer(result).empty());
    result.solvePivotRatio = weak.pivotRatio();
    EXPECT_EQ(codes(checkTransfer(result)), std::vector<std::string>{"solve_ill_conditioned"});
    result.solveResidual = 1e-3;
    EXPECT_EQ(codes(checkTransfer(result)), (std::vector<std::string>{"solve_ill_conditioned", "solve_inaccurate"}));
    // The source's fit is checked too, and named as the source's.
    result.sourceConform.emplace();
    result.sourceConform->report = healthyFit();
    result.sourceConform->report.triangles.flipped = 100;
    const std::vector<ResultWarning> all = checkTransfer(result);
    ASSERT_EQ(all.size(), 3u);
    EXPECT_NE(all[0].message.find("the fit to the source"), std::string::npos) << all[0].message;
}

} // namespace
} // namespace facsmap
