#include "bench_harness.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <numeric>

namespace facsmap::cli {
namespace {

// Keeps the per-repetition runs; prints nothing (the figures are the output).
class CollectingReporter final : public benchmark::BenchmarkReporter {
  public:
    bool ReportContext(const Context&) override { return true; }
    void ReportRuns(const std::vector<Run>& runs) override {
        for (const Run& run : runs) {
            if (run.run_type == Run::RT_Iteration && !run.error_occurred && run.iterations > 0) {
                secondsPerIteration.push_back(run.real_accumulated_time / static_cast<double>(run.iterations));
                iterations += run.iterations;
            } else if (run.error_occurred) {
                error = run.error_message;
            }
        }
    }
    std::vector<double> secondsPerIteration;
    long long iterations = 0;
    std::string error;
};

} // namespace

double median(std::vector<double> values) {
    if (values.empty()) return 0.0;
    std::nth_element(values.begin(), values.begin() + static_cast<std::ptrdiff_t>(values.size() / 2), values.end());
    return values[values.size() / 2];
}

bool caseSelected(const char* variable, const std::string& name) {
    const char* only = std::getenv(variable);
    if (only == nullptr || *only == '\0') return true;
    // Built by appending: GCC 12 reports a false -Wrestrict inside `"," + std::string&&` (its PR 105329).
    std::string list = ",";
    list += only;
    list += ',';
    return list.find(',' + name + ',') != std::string::npos;
}

void FigureReport::add(Figure figure) {
    if (json_) {
        const nlohmann::json line = {{"bench", figure.bench}, {"case", figure.caseName}, {"metric", figure.metric},
                                     {"value", figure.value}, {"unit", figure.unit},     {"device", figure.device}};
        std::cout << line.dump() << std::endl; // flushed: a long bench shows its figures as they come
    }
    figures_.push_back(std::move(figure));
}

void FigureReport::printTable() const {
    if (json_) {
        return;
    }
    std::printf("%-10s %-24s %-26s %14s %-8s %s\n", "bench", "case", "metric", "value", "unit", "device");
    for (const Figure& f : figures_) {
        std::printf("%-10s %-24s %-26s %14.4g %-8s %s\n", f.bench.c_str(), f.caseName.c_str(), f.metric.c_str(),
                    f.value, f.unit.c_str(), f.device.c_str());
    }
}

Timing measure(const std::string& name, const std::function<void(benchmark::State&)>& body,
               const MeasureOptions& options) {
    benchmark::ClearRegisteredBenchmarks();
    auto* registered = benchmark::RegisterBenchmark(name.c_str(), [&body](benchmark::State& state) { body(state); });
    registered->Repetitions(options.repetitions)->Unit(benchmark::kMillisecond);
    if (options.manualTime) {
        registered->UseManualTime();
    }
    // Google Benchmark refuses both a fixed iteration count and a minimum time on one benchmark.
    if (options.fixedIterations > 0) {
        registered->Iterations(options.fixedIterations);
    } else {
        registered->MinTime(options.minTimeSeconds);
    }
    CollectingReporter reporter;
    benchmark::RunSpecifiedBenchmarks(&reporter);
    benchmark::ClearRegisteredBenchmarks();
    if (!reporter.error.empty()) {
        throw std::runtime_error("benchmark " + name + " failed: " + reporter.error);
    }
    if (reporter.secondsPerIteration.empty()) {
        throw std::runtime_error("benchmark " + name + " produced no timing");
    }
    std::vector<double> t = reporter.secondsPerIteration;
    std::sort(t.begin(), t.end());
    Timing timing;
    timing.median = t.size() % 2 == 1 ? t[t.size() / 2] : 0.5 * (t[t.size() / 2 - 1] + t[t.size() / 2]);
    timing.min = t.front();
    timing.mean = std::accumulate(t.begin(), t.end(), 0.0) / static_cast<double>(t.size());
    timing.iterations = reporter.iterations;
    return timing;
}

double memcpyBandwidth(std::size_t bytes) {
    std::vector<unsigned char> source(bytes, 1);
    std::vector<unsigned char> destination(bytes, 0);
    const Timing timing = measure("memcpy", [&](benchmark::State& state) {
        for (auto _ : state) {
            std::memcpy(destination.data(), source.data(), bytes);
            benchmark::DoNotOptimize(destination.data());
            benchmark::ClobberMemory();
        }
    });
    // Bytes moved = read + write, the same accounting the kernels' figures use.
    return 2.0 * static_cast<double>(bytes) / timing.median;
}

} // namespace facsmap::cli
