#include "fit_messages.hpp"

#include <iostream>

namespace facsmap::cli {

void noteUnmatchedLandmarks(const RegistrationReport& report, const std::string& landmarkFile) {
    if (report.unmatchedLandmarks.empty()) {
        return;
    }
    std::string list;
    for (const std::string& name : report.unmatchedLandmarks) {
        list += (list.empty() ? "'" : ", '") + name + "'";
    }
    std::cerr << "facsmap: note: " << landmarkFile << " has no " << list << " (template landmark"
              << (report.unmatchedLandmarks.size() > 1 ? "s" : "") << "); fitted with the " << report.landmarks.size()
              << " in common\n";
}

} // namespace facsmap::cli
