#pragma once
/// @file
/// Progress reporting for long operations. Libraries report through this interface and stay silent by
/// default; the CLI draws it on a terminal. Passing nullptr means "no progress wanted".

#include <string_view>

namespace facsmap {

class Progress {
  public:
    virtual ~Progress() = default;
    /// A new named stage begins ("rigid", "nonrigid alpha=20", "writing shapes").
    virtual void stage(std::string_view name) = 0;
    /// Fraction of the current stage done, in [0, 1], with an optional short detail ("iteration 3, rms 0.02").
    virtual void update(double fraction, std::string_view detail = {}) = 0;
    /// The current stage is finished.
    virtual void done() = 0;
};

/// Calls forward to `progress` when it is not null.
inline void reportStage(Progress* progress, std::string_view name) {
    if (progress != nullptr) {
        progress->stage(name);
    }
}
inline void reportUpdate(Progress* progress, double fraction, std::string_view detail = {}) {
    if (progress != nullptr) {
        progress->update(fraction, detail);
    }
}
inline void reportDone(Progress* progress) {
    if (progress != nullptr) {
        progress->done();
    }
}

} // namespace facsmap
