#include "nicp_fit.hpp"

#include "facsmap/core/error.hpp"

#include <cmath>
#include <sstream>
#include <utility>

namespace facsmap {

double NicpFit::correspond(double alpha, double beta, NonrigidIteration& log, const std::vector<bool>* only) {
    const Stopwatch watch;
    const ClosestPointPairs::Figures figures = pairs.update(current, only);
    log.acceptedPairs = figures.accepted;
    if (log.acceptedPairs == 0 && landmarkCount < 4) {
        throw InvalidInput("nonrigid registration: no template vertex found a compatible point on the face "
                           "(is the face near the landmarks?)");
    }
    log.rmsDistance = log.acceptedPairs > 0
                          ? std::sqrt(figures.squaredDistances / static_cast<double>(log.acceptedPairs)) * scale
                          : 0.0;
    const double energy = system.energy(alpha, beta, x, current, pairs.pairs());
    log.querySeconds += watch.seconds();
    return energy;
}

bool NicpFit::record(NonrigidStage& stage, const NonrigidIteration& log, int it, double move) {
    stage.iterations.push_back(log);
    std::ostringstream detail;
    detail << "iteration " << it + 1 << ", pairs " << log.acceptedPairs << ", rms " << log.rmsDistance;
    reportUpdate(progress, static_cast<double>(it + 1) / maxInnerIterations, detail.str());
    stage.converged = move < convergence;
    return stage.converged;
}

void NicpFit::close(NonrigidStage&& stage, const Stopwatch& watch) {
    stage.seconds = watch.seconds();
    result.stages.push_back(std::move(stage));
    reportDone(progress);
}

} // namespace facsmap
