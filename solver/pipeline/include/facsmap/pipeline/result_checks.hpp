#pragma once
/// @file
/// The signs that a result is numerically suspect though every step succeeded: a fit that collapsed or flipped
/// triangles, a template left far from the face or covering little of it, landmarks the fit missed, a transfer
/// system near singular or solved inaccurately. The conform and transfer commands print each on stderr and list
/// them in report.json ("warnings"); the result is still written (a partial mask may be what the user has), but
/// never silently. Failures that leave nothing usable (a singular system, non-finite positions) are errors, not
/// warnings: the solver and the readers refuse them (docs/refusals.md).

#include "facsmap/pipeline/transfer_pipeline.hpp"
#include "facsmap/registration/registration_report.hpp"

#include <string>
#include <vector>

namespace facsmap {

struct ResultWarning {
    std::string code;    ///< stable, for scripts: "fit_flipped", "fit_degenerate", "fit_far", "fit_uncovered",
                         ///< "landmark_missed", "solve_ill_conditioned", "solve_inaccurate"
    std::string message; ///< one line for a person
};

/// The bounds the checks use (fractions of RegistrationReport::faceSize where they are distances).
struct ResultCheckBounds {
    double flippedFraction = 0.005;    ///< of the region's triangles
    double degenerateFraction = 0.005; ///< of the region's triangles
    double farRms = 0.05;              ///< covered RMS distance over the face size
    double coveredFraction = 0.5;      ///< of the region's vertices with face data under them
    double landmarkMiss = 0.1;         ///< a landmark's residual after the fit over the face size
    double pivotRatio = 1e12;
    double residual = 1e-6;
};

/// Warnings about one fit; `face` names it in the messages ("the target", "the source").
std::vector<ResultWarning> checkFit(const RegistrationReport& report, const std::string& face,
                                    const ResultCheckBounds& bounds = {});

/// Warnings about a whole transfer: both fits and the solve.
std::vector<ResultWarning> checkTransfer(const TransferPipelineResult& result, const ResultCheckBounds& bounds = {});

} // namespace facsmap
