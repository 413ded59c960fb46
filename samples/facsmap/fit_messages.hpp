#pragma once
// What the conform and transfer commands say about a template fit beyond its progress: the landmarks left out.

#include "facsmap/registration/registration_report.hpp"

#include <string>

namespace facsmap::cli {

/// A template landmark the face's landmark file does not name is left out of the fit (at least 5 must remain):
/// one note line on stderr naming the file and the landmarks. Nothing when every template landmark matched.
void noteUnmatchedLandmarks(const RegistrationReport& report, const std::string& landmarkFile);

} // namespace facsmap::cli
