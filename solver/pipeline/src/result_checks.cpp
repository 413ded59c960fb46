#include "facsmap/pipeline/result_checks.hpp"

#include <cmath>
#include <cstdio>

namespace facsmap {
namespace {

// "0.0123" (3 significant digits).
std::string number(double value) {
    char text[32];
    std::snprintf(text, sizeof text, "%.3g", value);
    return text;
}

// "8.0%" of a fraction, with `decimals` (0 or 1) decimals.
std::string percent(double fraction, int decimals = 1) {
    char text[32];
    std::snprintf(text, sizeof text, "%.*f%%", decimals, 100.0 * fraction);
    return text;
}

void checkTriangles(const RegistrationReport& report, const std::string& face, const ResultCheckBounds& bounds,
                    std::vector<ResultWarning>& out) {
    const auto total = static_cast<double>(report.triangles.triangles);
    if (total == 0) {
        return;
    }
    if (static_cast<double>(report.triangles.flipped) > bounds.flippedFraction * total) {
        out.push_back({"fit_flipped", "the fit to " + face + " turned " + std::to_string(report.triangles.flipped) +
                                          " of " + std::to_string(report.triangles.triangles) +
                                          " template triangles over: the template folded; check the landmarks"});
    }
    if (static_cast<double>(report.triangles.degenerate) > bounds.degenerateFraction * total) {
        out.push_back({"fit_degenerate", "the fit to " + face + " collapsed " +
                                             std::to_string(report.triangles.degenerate) + " of " +
                                             std::to_string(report.triangles.triangles) + " template triangles"});
    }
}

} // namespace

std::vector<ResultWarning> checkFit(const RegistrationReport& report, const std::string& face,
                                    const ResultCheckBounds& bounds) {
    std::vector<ResultWarning> out;
    checkTriangles(report, face, bounds, out);
    const double size = report.faceSize;
    if (!(size > 0.0)) {
        return out;
    }
    if (report.covered.count > 0 && report.covered.rms > bounds.farRms * size) {
        out.push_back({"fit_far", "the template lies far from " + face + " after the fit: RMS distance " +
                                      number(report.covered.rms) + " (" + percent(report.covered.rms / size) +
                                      " of the face's size); check the landmarks and the units"});
    }
    if (report.templateVertices > 0) {
        const double covered = static_cast<double>(report.covered.count) / static_cast<double>(report.templateVertices);
        if (covered < bounds.coveredFraction) {
            out.push_back({"fit_uncovered",
                           percent(covered, 0) + " of the template region lies over " + face +
                               "'s surface; the rest follows the stiffness term only (a partial scan or mask?)"});
        }
    }
    for (const LandmarkResidual& l : report.landmarks) {
        if (l.afterNonrigid > bounds.landmarkMiss * size) {
            out.push_back({"landmark_missed", "landmark '" + l.name + "' of " + face + " is " +
                                                  number(l.afterNonrigid) + " away after the fit (" +
                                                  percent(l.afterNonrigid / size) +
                                                  " of the face's size): is it on the right vertex?"});
        }
    }
    return out;
}

std::vector<ResultWarning> checkTransfer(const TransferPipelineResult& result, const ResultCheckBounds& bounds) {
    std::vector<ResultWarning> out = checkFit(result.targetConform.report, "the target", bounds);
    if (result.sourceConform) {
        const std::vector<ResultWarning> source = checkFit(result.sourceConform->report, "the source", bounds);
        out.insert(out.end(), source.begin(), source.end());
    }
    if (std::isfinite(result.solvePivotRatio) && result.solvePivotRatio > bounds.pivotRatio) {
        out.push_back({"solve_ill_conditioned",
                       "the transfer's system is nearly singular (pivot ratio " + number(result.solvePivotRatio) +
                           "): its shapes may carry noise; a target with near-zero-area triangles or few anchors "
                           "does this"});
    }
    if (result.solveResidual > bounds.residual) {
        out.push_back({"solve_inaccurate", "the transfer's solve left a relative residual of " +
                                               number(result.solveResidual) + ": its shapes are inaccurate"});
    }
    return out;
}

} // namespace facsmap
