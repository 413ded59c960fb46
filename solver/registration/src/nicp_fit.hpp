#pragma once
/// @file
/// One NICP fit in progress: the state that the stiffness stages (nonrigid_registration.cpp) and the fold repair
/// (fold_repair.hpp) advance, and the steps they share: pairing with its energy, and the log of iterations and
/// stages.

#include "nicp_correspondence.hpp"
#include "nicp_system.hpp"

#include "facsmap/core/progress.hpp"
#include "facsmap/core/stopwatch.hpp"
#include "facsmap/registration/nonrigid_result.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <vector>

namespace facsmap {

struct NicpFit {
    NicpSystem& system;
    ClosestPointPairs& pairs;
    int maxInnerIterations; ///< NonrigidOptions' cap of iterations per stage, for progress
    double convergence;     ///< NonrigidOptions::convergence
    Progress* progress;
    NonrigidResult& result; ///< where the stages go
    double scale;           ///< of the normalised frame, for the log's figures in the face's units
    std::size_t landmarkCount;
    Eigen::MatrixXd x;                  ///< the stacked affines (NicpSystem's layout)
    Positions current;                  ///< system.deformed(x)
    std::vector<double> factoredWeight; ///< the pair weights of the matrix last factored

    /// Pairs `current` (only the vertices of `only` when given) and returns E of x for those pairs; fills the
    /// pair figures of `log` and adds to its query time.
    /// @throws InvalidInput when no pair is accepted and there are fewer than 4 landmarks to hold the fit.
    double correspond(double alpha, double beta, NonrigidIteration& log, const std::vector<bool>* only = nullptr);
    /// Logs iteration `it` of `stage` and reports progress; returns whether the stage converged (`move`, the mean
    /// vertex move of the iteration in the normalised frame, below convergence).
    bool record(NonrigidStage& stage, const NonrigidIteration& log, int it, double move);
    /// Ends `stage`, timed by `watch`: into the result, progress done.
    void close(NonrigidStage&& stage, const Stopwatch& watch);
};

} // namespace facsmap
