#include "facsmap/registration/registration_report.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>

namespace facsmap {

DistanceStats distanceStats(std::span<const double> values) {
    std::vector<double> v;
    v.reserve(values.size());
    for (double d : values) {
        if (std::isfinite(d)) {
            v.push_back(d);
        }
    }
    DistanceStats s;
    s.count = v.size();
    if (v.empty()) {
        return s;
    }
    double sum = 0.0;
    double sum2 = 0.0;
    for (double d : v) {
        sum += d;
        sum2 += d * d;
        s.max = std::max(s.max, d);
    }
    s.mean = sum / static_cast<double>(v.size());
    s.rms = std::sqrt(sum2 / static_cast<double>(v.size()));
    const auto k = static_cast<std::size_t>(std::ceil(0.95 * static_cast<double>(v.size()))) - 1;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    s.p95 = v[k];
    return s;
}

namespace {

nlohmann::json toJson(const DistanceStats& s) {
    return {{"count", s.count}, {"mean", s.mean}, {"rms", s.rms}, {"p95", s.p95}, {"max", s.max}};
}

nlohmann::json toJson(const Similarity& t) {
    nlohmann::json r = nlohmann::json::array();
    for (int i = 0; i < 3; ++i) {
        r.push_back({t.rotation(i, 0), t.rotation(i, 1), t.rotation(i, 2)});
    }
    return {{"scale", t.scale},
            {"rotation", r},
            {"translation", {t.translation.x(), t.translation.y(), t.translation.z()}}};
}

} // namespace

std::string reportToJson(const RegistrationReport& report) {
    nlohmann::json j;
    j["target"] = {{"kind", report.targetKind},
                   {"units", report.targetUnits},
                   {"points", report.targetPoints},
                   {"normals_estimated", report.targetNormalsEstimated}};
    j["template_vertices"] = report.templateVertices;
    j["units"] = report.targetUnits.empty() ? "target units" : report.targetUnits;
    j["rigid"] = {{"landmark_transform", toJson(report.landmarkTransform)},
                  {"transform", toJson(report.rigidTransform)},
                  {"icp_iterations", report.icpIterations},
                  {"icp_pairs", report.icpPairs},
                  {"icp_rms", report.icpRms}};
    nlohmann::json stages = nlohmann::json::array();
    for (const NonrigidStage& s : report.nonrigid.stages) {
        nlohmann::json its = nlohmann::json::array();
        for (const NonrigidIteration& it : s.iterations) {
            its.push_back({{"pairs", it.acceptedPairs},
                           {"rms", it.rmsDistance},
                           {"mean_move", it.meanMove},
                           {"query_s", it.querySeconds},
                           {"factor_s", it.factorSeconds},
                           {"solve_s", it.solveSeconds}});
        }
        stages.push_back({{"alpha", s.alpha},
                          {"beta", s.beta},
                          {"iterations", s.iterations.size()},
                          {"converged", s.converged},
                          {"fold_repair", s.foldRepair},
                          {"factorisations", s.factorisations},
                          {"seconds", s.seconds},
                          {"per_iteration", its}});
    }
    j["nonrigid"] = {
        {"solver", report.nonrigid.solver}, {"analyse_s", report.nonrigid.analyseSeconds}, {"stages", stages}};
    j["timings_s"] = {
        {"prepare", report.secondsPrepare},
        {"rigid", report.secondsRigid},
        {"nonrigid", report.secondsNonrigid},
        {"report", report.secondsReport},
        {"total", report.secondsPrepare + report.secondsRigid + report.secondsNonrigid + report.secondsReport}};
    j["face_size"] = report.faceSize;
    j["distance"] = toJson(report.distance);
    j["covered_distance"] = toJson(report.covered);
    j["target_to_template_distance"] = toJson(report.targetToTemplate);
    nlohmann::json regions = nlohmann::json::array();
    for (const RegionDistance& r : report.regions) {
        regions.push_back({{"name", r.name},
                           {"ranges", r.ranges},
                           {"distance", toJson(r.distance)},
                           {"covered_distance", toJson(r.covered)},
                           {"target_to_template_distance", toJson(r.targetToTemplate)}});
    }
    j["regions"] = regions;
    nlohmann::json lm = nlohmann::json::object();
    for (const LandmarkResidual& l : report.landmarks) {
        lm[l.name] = {{"after_rigid", l.afterRigid}, {"after_nonrigid", l.afterNonrigid}};
    }
    j["landmark_residuals"] = lm;
    j["unmatched_template_landmarks"] = report.unmatchedLandmarks;
    j["triangles"] = {{"count", report.triangles.triangles},
                      {"degenerate", report.triangles.degenerate},
                      {"flipped", report.triangles.flipped}};
    return j.dump(2);
}

} // namespace facsmap
