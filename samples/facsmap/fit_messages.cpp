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

void printWarnings(const std::vector<ResultWarning>& warnings, const std::string& output) {
    for (const ResultWarning& w : warnings) {
        std::cerr << "facsmap: warning: " << output << ": " << w.message << " [" << w.code << "]\n";
    }
}

nlohmann::json warningsJson(const std::vector<ResultWarning>& warnings) {
    nlohmann::json list = nlohmann::json::array();
    for (const ResultWarning& w : warnings) {
        list.push_back({{"code", w.code}, {"message", w.message}});
    }
    return list;
}

} // namespace facsmap::cli
