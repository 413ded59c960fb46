#pragma once
// What the conform and transfer commands say about a template fit beyond its progress: the landmarks left out, and
// the warnings of facsmap/pipeline/result_checks.hpp (stderr and report.json).

#include "facsmap/pipeline/result_checks.hpp"
#include "facsmap/registration/registration_report.hpp"

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace facsmap::cli {

/// A template landmark the face's landmark file does not name is left out of the fit (at least 5 must remain):
/// one note line on stderr naming the file and the landmarks. Nothing when every template landmark matched.
void noteUnmatchedLandmarks(const RegistrationReport& report, const std::string& landmarkFile);

/// One "facsmap: warning: ..." line on stderr per warning, naming `output` (the --out being written).
void printWarnings(const std::vector<ResultWarning>& warnings, const std::string& output);
/// The warnings as report.json lists them: [{"code": ..., "message": ...}, ...].
nlohmann::json warningsJson(const std::vector<ResultWarning>& warnings);

} // namespace facsmap::cli
