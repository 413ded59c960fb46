#pragma once
// The benches `facsmap bench NAME` knows. Each lives in its own bench_<name>.cpp.

#include "bench_harness.hpp"

namespace facsmap::cli {

void benchIo(BenchEnv& env);
void benchTransfer(BenchEnv& env);
void benchConform(BenchEnv& env);
void benchLandmarks(BenchEnv& env);
void benchBlend(BenchEnv& env);
void benchPlayback(BenchEnv& env);
void benchCrowd(BenchEnv& env);
void benchRender(BenchEnv& env);
void benchStimuli(BenchEnv& env);

} // namespace facsmap::cli
