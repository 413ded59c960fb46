#pragma once
// The machinery behind `facsmap bench`: timings come from Google Benchmark (real or manual time, the
// latter for GPU timestamps), figures are printed as JSON lines (bench, case, metric, value, unit, device: the rows
// of the README's performance table) or as a table.

#include <benchmark/benchmark.h>

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace facsmap::cli {

/// One reported number: {"bench":..,"case":..,"metric":..,"value":..,"unit":..,"device":..}.
struct Figure {
    std::string bench;
    std::string caseName;
    std::string metric;
    double value = 0.0;
    std::string unit;
    std::string device;
};

/// Collects figures; prints each at once as a JSON line, or all as a table at the end.
class FigureReport {
  public:
    explicit FigureReport(bool json) : json_(json) {}
    void add(Figure figure);
    void printTable() const;
    const std::vector<Figure>& figures() const { return figures_; }

  private:
    bool json_;
    std::vector<Figure> figures_;
};

/// Statistics of the seconds one iteration took, over Google Benchmark repetitions.
struct Timing {
    double median = 0.0;
    double min = 0.0;
    double mean = 0.0;
    long long iterations = 0;
};

struct MeasureOptions {
    int repetitions = 5;
    double minTimeSeconds = 0.2;
    bool manualTime = false;       ///< the body calls state.SetIterationTime() (GPU timestamps)
    long long fixedIterations = 0; ///< >0: exactly this many iterations per repetition (slow bodies)
};

/// Runs `body` as one Google Benchmark and returns its per-iteration timing.
Timing measure(const std::string& name, const std::function<void(benchmark::State&)>& body,
               const MeasureOptions& options = {});

/// What every bench gets: where to report, where the real data is, whether to keep it short.
struct BenchEnv {
    FigureReport& report;
    std::optional<std::filesystem::path> dataDir;
    bool quick = false;
};

/// The median of `values` (0 for none).
double median(std::vector<double> values);

/// Whether case `name` runs: always, unless the environment variable `variable` lists case names (comma-separated),
/// e.g. FACSMAP_PLAYBACK_CASES=dense-1M,dense-4M for A/B runs of one size.
bool caseSelected(const char* variable, const std::string& name);

/// Measured memcpy bandwidth of this machine in bytes per second (large buffers, median of repetitions);
/// the physical bound that bandwidth figures are reported against.
double memcpyBandwidth(std::size_t bytes = std::size_t{256} << 20);

} // namespace facsmap::cli
