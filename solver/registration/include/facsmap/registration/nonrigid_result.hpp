#pragma once
/// @file
/// What nonrigidRegister (nonrigid_registration.hpp) reports: the deformed template, and per stage and inner
/// iteration the pairs, the energy E and the time spent. A header of its own so that the NICP's private steps log
/// into these types without depending on the registration's entry point.

#include "facsmap/core/mesh.hpp"

#include <cstddef>
#include <string>
#include <vector>

namespace facsmap {

/// One inner iteration.
struct NonrigidIteration {
    std::size_t acceptedPairs = 0;
    double rmsDistance = 0.0;           ///< of accepted pairs, in the units of the face
    double meanMove = 0.0;              ///< mean vertex move of this iteration's plain step, in the units of the face
    double energy = 0.0;                ///< E at the start of the iteration (normalised frame)
    bool extrapolationRejected = false; ///< the last Anderson extrapolation raised E and was replaced by a plain step
    double querySeconds = 0.0;
    double factorSeconds = 0.0;
    double solveSeconds = 0.0;
};

struct NonrigidStage {
    double alpha = 0.0;
    double beta = 0.0;
    bool converged = false;
    bool foldRepair = false; ///< a fold-repair round (NonrigidOptions::foldRepairRounds)
    int factorisations = 0;
    double seconds = 0.0;
    std::vector<NonrigidIteration> iterations;
};

struct NonrigidResult {
    Positions positions; ///< the deformed template, in the face's frame and units
    double analyseSeconds = 0.0;
    double factorNonzeros = 0.0; ///< nonzeros of the Cholesky factor
    double factorFlops = 0.0;    ///< floating-point operations of one factorisation (0 where the solver does not say)
    std::vector<NonrigidStage> stages;
    std::string solver; ///< "cholmod-supernodal" or "eigen-simplicial-ldlt"
};

} // namespace facsmap
