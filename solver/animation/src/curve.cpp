#include "facsmap/animation/curve.hpp"

#include "facsmap/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace facsmap {
namespace {

[[noreturn]] void badParameter(std::string_view au, std::string_view parameter, double value,
                               std::string_view problem) {
    std::ostringstream message;
    message << "curve of " << au << ": " << parameter << " = " << value << " " << problem;
    throw InvalidInput(message.str());
}

// Hermite basis on s in [0, 1]; h = t1 - t0 turns per-second slopes into per-piece ones.
double hermiteValue(double s, double h, double p0, double p1, double m0, double m1) {
    const double s2 = s * s;
    const double s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * m0 + (-2 * s3 + 3 * s2) * p1 + (s3 - s2) * h * m1;
}

double hermiteSlope(double s, double h, double p0, double p1, double m0, double m1) {
    const double s2 = s * s;
    return ((6 * s2 - 6 * s) * p0 + (3 * s2 - 4 * s + 1) * h * m0 + (-6 * s2 + 6 * s) * p1 +
            (3 * s2 - 2 * s) * h * m1) /
           h;
}

// The knot tangent of a rise or fall split at `knot` into two pieces whose outer tangents are 0.
// 1.5 x the harmonic mean of the adjacent secants, then the Fritsch-Carlson bound: with the other end's tangent 0 the
// piece is monotone iff |m| <= 3 |secant|, and the knot tangent is shared so it must satisfy both pieces' bounds.
double knotTangent(double secantBefore, double secantAfter) {
    if (secantBefore == 0.0 || secantAfter == 0.0) {
        return 0.0;
    }
    const double harmonic = 2.0 / (1.0 / secantBefore + 1.0 / secantAfter);
    double m = 1.5 * harmonic;
    const double limit = 3.0 * std::min(std::abs(secantBefore), std::abs(secantAfter));
    m = std::clamp(m, -limit, limit);
    return m;
}

} // namespace

void validateCurveParams(const CurveParams& p, std::string_view au) {
    const std::pair<const char*, double> all[] = {
        {"onset latency", p.onsetLatency}, {"acceleration", p.acceleration}, {"peak amplitude", p.peakAmplitude},
        {"peak latency", p.peakLatency},   {"deceleration", p.deceleration}, {"offset latency", p.offsetLatency},
        {"sustainment", p.sustainment}};
    for (const auto& [name, value] : all) {
        if (!std::isfinite(value)) {
            badParameter(au, name, value, "is not a finite number");
        }
    }
    if (p.onsetLatency < 0) {
        badParameter(au, "onset latency", p.onsetLatency, "is negative (times are seconds from the curve's start)");
    }
    if (p.peakLatency < 0) {
        badParameter(au, "peak latency", p.peakLatency, "is negative (times are seconds from the curve's start)");
    }
    if (p.offsetLatency < 0) {
        badParameter(au, "offset latency", p.offsetLatency, "is negative (times are seconds from the curve's start)");
    }
    if (p.sustainment < 0) {
        badParameter(au, "sustainment", p.sustainment, "is negative");
    }
    if (!(p.peakAmplitude >= 0.0 && p.peakAmplitude <= 1.0)) {
        badParameter(au, "peak amplitude", p.peakAmplitude, "is outside [0, 1]");
    }
    if (!(p.acceleration > 0)) {
        badParameter(au, "acceleration", p.acceleration, "must be > 0");
    }
    if (!(p.deceleration > 0)) {
        badParameter(au, "deceleration", p.deceleration, "must be > 0");
    }
    if (!(p.onsetLatency < p.peakLatency)) {
        std::ostringstream why;
        why << "is not after the onset latency " << p.onsetLatency << " (need onset < peak < offset)";
        badParameter(au, "peak latency", p.peakLatency, why.str());
    }
    if (!(p.peakLatency + p.sustainment < p.offsetLatency)) {
        std::ostringstream why;
        why << "is not after peak latency + sustainment = " << p.peakLatency + p.sustainment
            << " (need onset < peak < peak + sustainment < offset)";
        badParameter(au, "offset latency", p.offsetLatency, why.str());
    }
}

AuCurve::AuCurve(const CurveParams& params, std::string_view au) : params_(params) {
    validateCurveParams(params, au);
    const double a = params.peakAmplitude;
    const double half = 0.5 * a;

    const double riseStart = params.onsetLatency;
    const double riseEnd = params.peakLatency;
    const double riseKnot = riseStart + (riseEnd - riseStart) / (1.0 + params.acceleration);
    const double mRise = knotTangent(half / (riseKnot - riseStart), half / (riseEnd - riseKnot));

    const double fallStart = params.peakLatency + params.sustainment;
    const double fallEnd = params.offsetLatency;
    const double fallKnot = fallStart + (fallEnd - fallStart) / (1.0 + params.deceleration);
    const double mFall = knotTangent(-half / (fallKnot - fallStart), -half / (fallEnd - fallKnot));

    pieces_ = {Piece{riseStart, riseKnot, 0.0, half, 0.0, mRise}, Piece{riseKnot, riseEnd, half, a, mRise, 0.0},
               Piece{fallStart, fallKnot, a, half, 0.0, mFall}, Piece{fallKnot, fallEnd, half, 0.0, mFall, 0.0}};
}

double AuCurve::value(double t) const {
    if (!(t > pieces_.front().t0) || t >= pieces_.back().t1) {
        return 0.0;
    }
    for (auto it = pieces_.rbegin(); it != pieces_.rend(); ++it) {
        if (t >= it->t0) {
            if (t >= it->t1) {
                return it->p1; // the sustained peak between the rise and the fall
            }
            const double h = it->t1 - it->t0;
            return hermiteValue((t - it->t0) / h, h, it->p0, it->p1, it->m0, it->m1);
        }
    }
    return 0.0;
}

double AuCurve::slope(double t) const {
    for (auto it = pieces_.rbegin(); it != pieces_.rend(); ++it) {
        if (t >= it->t0) {
            if (t >= it->t1) {
                return 0.0;
            }
            const double h = it->t1 - it->t0;
            return hermiteSlope((t - it->t0) / h, h, it->p0, it->p1, it->m0, it->m1);
        }
    }
    return 0.0;
}

CurveSegments AuCurve::segments(double start) const {
    CurveSegments packed;
    for (std::size_t i = 0; i < pieces_.size(); ++i) {
        const Piece& p = pieces_[i];
        packed.pieces[i] =
            CurveSegment{static_cast<float>(start + p.t0), static_cast<float>(start + p.t1), static_cast<float>(p.p0),
                         static_cast<float>(p.p1),         static_cast<float>(p.m0),         static_cast<float>(p.m1)};
    }
    return packed;
}

float evaluateSegments(const CurveSegments& segments, float t) {
    // Mirrors the GLSL: a fixed loop without early exit, the last piece with t0 <= t wins, s clamped to [0, 1].
    float v = 0.0f;
    for (const CurveSegment& c : segments.pieces) {
        if (t >= c.t0) {
            const float h = c.t1 - c.t0;
            const float s = std::clamp((t - c.t0) / h, 0.0f, 1.0f);
            const float s2 = s * s;
            const float s3 = s2 * s;
            v = (2.0f * s3 - 3.0f * s2 + 1.0f) * c.p0 + (s3 - 2.0f * s2 + s) * h * c.m0 +
                (-2.0f * s3 + 3.0f * s2) * c.p1 + (s3 - s2) * h * c.m1;
        }
    }
    return v;
}

} // namespace facsmap
