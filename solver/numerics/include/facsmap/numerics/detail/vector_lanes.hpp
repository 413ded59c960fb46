#pragma once
// Private: the solver's hand-vectorised loops. GCC's generic vectors of 32 bytes, loaded and stored unaligned with
// memcpy; functions marked FACSMAP_AVX2_CLONES are built twice, an AVX2 clone picked at load time where the CPU has
// it (one instruction per vector) and the baseline (two SSE instructions per vector). Both do plain IEEE adds,
// subtractions and multiplies: the AVX2 clone has no FMA to contract them into, so the result does not depend on
// the machine.

#include <cstring>

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define FACSMAP_AVX2_CLONES __attribute__((target_clones("avx2", "default")))
#else
#define FACSMAP_AVX2_CLONES
#endif

namespace facsmap::detail {

typedef double Doubles4 __attribute__((vector_size(32), aligned(8)));
typedef float Floats8 __attribute__((vector_size(32), aligned(4)));

// The vector at `from` (any alignment).
template <typename Lanes, typename Scalar> inline void loadLanes(Lanes& lanes, const Scalar* from) {
    std::memcpy(&lanes, from, sizeof(Lanes));
}

// The vector stored at `to` (any alignment).
template <typename Lanes, typename Scalar> inline void storeLanes(Scalar* to, const Lanes& lanes) {
    std::memcpy(to, &lanes, sizeof(Lanes));
}

} // namespace facsmap::detail
