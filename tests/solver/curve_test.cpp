#include "facsmap/animation/curve.hpp"
#include "facsmap/core/error.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>

namespace facsmap {
namespace {

CurveParams typical() { return CurveParams{0.2, 1.0, 0.8, 0.7, 1.0, 1.8, 0.0}; }

// Control-point times of a curve (where pieces meet).
std::vector<double> knots(const CurveParams& p) {
    const double riseKnot = p.onsetLatency + (p.peakLatency - p.onsetLatency) / (1 + p.acceleration);
    const double fallStart = p.peakLatency + p.sustainment;
    const double fallKnot = fallStart + (p.offsetLatency - fallStart) / (1 + p.deceleration);
    return {p.onsetLatency, riseKnot, p.peakLatency, fallStart, fallKnot, p.offsetLatency};
}

// Random valid parameters; `minDuration` and `logShape` bound how extreme the rise and fall get
// (finite differences need moderate curvature, the range checks want the extremes).
CurveParams randomParams(std::mt19937_64& rng, double minDuration = 0.01, double logShape = 3.0) {
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    CurveParams p;
    p.onsetLatency = 2.0 * unit(rng);
    p.peakLatency = p.onsetLatency + minDuration + 2.0 * unit(rng);
    p.sustainment = unit(rng) < 0.3 ? 0.0 : unit(rng);
    p.offsetLatency = p.peakLatency + p.sustainment + minDuration + 2.0 * unit(rng);
    p.peakAmplitude = unit(rng);
    p.acceleration = std::exp(logShape * (2.0 * unit(rng) - 1.0)); // 0.05 .. 20 by default
    p.deceleration = std::exp(logShape * (2.0 * unit(rng) - 1.0));
    return p;
}

TEST(AuCurve, ZeroBeforeOnsetAndAfterOffset) {
    const AuCurve curve(typical(), "AU12");
    for (double t : {-1.0, 0.0, 0.1, 0.2}) {
        EXPECT_EQ(curve.value(t), 0.0) << t;
    }
    for (double t : {1.8, 1.9, 5.0}) {
        EXPECT_EQ(curve.value(t), 0.0) << t;
    }
    EXPECT_GT(curve.value(0.21), 0.0);
    EXPECT_GT(curve.value(1.79), 0.0);
    EXPECT_DOUBLE_EQ(curve.duration(), 1.8);
}

TEST(AuCurve, ReachesAmplitudeAtPeakLatency) {
    for (double acceleration : {0.2, 1.0, 4.0}) {
        CurveParams p = typical();
        p.acceleration = acceleration;
        const AuCurve curve(p, "AU12");
        EXPECT_NEAR(curve.value(p.peakLatency), p.peakAmplitude, 1e-12);
        EXPECT_NEAR(curve.slope(p.peakLatency), 0.0, 1e-12);
        // The peak is the maximum.
        for (double t = 0; t < 2.0; t += 0.001) {
            EXPECT_LE(curve.value(t), p.peakAmplitude + 1e-12);
        }
    }
}

TEST(AuCurve, AccelerationOneIsThePlainHermiteEase) {
    const CurveParams p = typical();
    const AuCurve curve(p, "AU12");
    for (double s = 0; s <= 1.0; s += 0.05) {
        const double t = p.onsetLatency + s * (p.peakLatency - p.onsetLatency);
        EXPECT_NEAR(curve.value(t), p.peakAmplitude * (3 * s * s - 2 * s * s * s), 1e-12) << s;
    }
}

TEST(AuCurve, AccelerationMovesTheFastPartOfTheRise) {
    CurveParams slow = typical();
    slow.acceleration = 0.5;
    CurveParams fast = typical();
    fast.acceleration = 3.0;
    const double early = slow.onsetLatency + 0.25 * (slow.peakLatency - slow.onsetLatency);
    EXPECT_GT(AuCurve(fast).value(early), AuCurve(slow).value(early) + 0.1);
    CurveParams quickRelease = typical();
    quickRelease.deceleration = 3.0;
    const double afterRelease =
        quickRelease.peakLatency + 0.25 * (quickRelease.offsetLatency - quickRelease.peakLatency);
    EXPECT_LT(AuCurve(quickRelease).value(afterRelease), AuCurve(typical()).value(afterRelease) - 0.05);
}

TEST(AuCurve, MonotoneRiseAndFall) {
    std::mt19937_64 rng(7);
    for (int trial = 0; trial < 200; ++trial) {
        const CurveParams p = randomParams(rng);
        const AuCurve curve(p, "AU1");
        const int samples = 2000;
        double previous = curve.value(p.onsetLatency);
        for (int i = 1; i <= samples; ++i) {
            const double t = p.onsetLatency + (p.peakLatency - p.onsetLatency) * i / samples;
            const double v = curve.value(t);
            ASSERT_GE(v, previous - 1e-12) << "rise, trial " << trial << " t " << t;
            previous = v;
        }
        const double fallStart = p.peakLatency + p.sustainment;
        previous = curve.value(fallStart);
        for (int i = 1; i <= samples; ++i) {
            const double t = fallStart + (p.offsetLatency - fallStart) * i / samples;
            const double v = curve.value(t);
            ASSERT_LE(v, previous + 1e-12) << "fall, trial " << trial << " t " << t;
            previous = v;
        }
    }
}

TEST(AuCurve, ValueAndSlopeContinuousAtControlPoints) {
    std::mt19937_64 rng(11);
    for (int trial = 0; trial < 100; ++trial) {
        CurveParams p = randomParams(rng, 0.1, 2.0);
        p.peakAmplitude = 0.2 + 0.8 * p.peakAmplitude; // a visible curve
        const AuCurve curve(p, "AU4");
        for (double knot : knots(p)) {
            const double eps = 1e-7;
            // Value: the two sides agree.
            EXPECT_NEAR(curve.value(knot - eps), curve.value(knot + eps), 1e-5) << trial;
            // Slope: one-sided finite differences agree with each other and with the analytic slope.
            // A kink would differ by O(slope); the truncation error here is ~1e-3 at these curvatures.
            const double h = 1e-7;
            const double left = (curve.value(knot) - curve.value(knot - h)) / h;
            const double right = (curve.value(knot + h) - curve.value(knot)) / h;
            const double scale = 1.0 + std::abs(curve.slope(knot));
            EXPECT_NEAR(left, right, 1e-2 * scale) << "trial " << trial << " knot " << knot;
            EXPECT_NEAR(curve.slope(knot - h), curve.slope(knot + h), 1e-2 * scale) << trial;
        }
        // Analytic slope matches central differences inside the pieces.
        for (double t = p.onsetLatency + 0.003; t < p.offsetLatency; t += 0.0371) {
            const double h = 1e-7;
            const double fd = (curve.value(t + h) - curve.value(t - h)) / (2 * h);
            EXPECT_NEAR(curve.slope(t), fd, 1e-3 * (1.0 + std::abs(fd))) << trial << " t " << t;
        }
    }
}

TEST(AuCurve, NeverLeavesZeroToAmplitude) {
    std::mt19937_64 rng(42);
    for (int trial = 0; trial < 500; ++trial) {
        const CurveParams p = randomParams(rng);
        const AuCurve curve(p, "AU26");
        for (int i = 0; i <= 1000; ++i) {
            const double t = -0.5 + (p.offsetLatency + 1.0) * i / 1000.0;
            const double v = curve.value(t);
            ASSERT_GE(v, 0.0) << trial;
            ASSERT_LE(v, p.peakAmplitude * (1 + 1e-12)) << trial;
        }
    }
}

TEST(AuCurve, SustainmentHoldsThePeak) {
    CurveParams p = typical();
    p.sustainment = 0.5;
    p.offsetLatency = 2.3;
    const AuCurve curve(p, "AU12");
    for (double t = p.peakLatency; t <= p.peakLatency + p.sustainment; t += 0.01) {
        EXPECT_NEAR(curve.value(t), p.peakAmplitude, 1e-12) << t;
        EXPECT_NEAR(curve.slope(t), 0.0, 1e-12) << t;
    }
    EXPECT_LT(curve.value(p.peakLatency + p.sustainment + 0.1), p.peakAmplitude);
}

TEST(AuCurve, PackedSegmentsMatchTheCurve) {
    std::mt19937_64 rng(3);
    for (int trial = 0; trial < 100; ++trial) {
        // Float times carry ~1e-6 s of rounding; moderate slopes keep that below the tolerance.
        const CurveParams p = randomParams(rng, 0.1, 2.0);
        const double start = trial % 3 == 0 ? 0.0 : 1.5 * trial / 100.0;
        const AuCurve curve(p, "AU9");
        const CurveSegments packed = curve.segments(start);
        for (int i = 0; i <= 600; ++i) {
            const double t = -0.2 + (start + p.offsetLatency + 0.4) * i / 600.0;
            const double expected = curve.value(t - start);
            EXPECT_NEAR(evaluateSegments(packed, static_cast<float>(t)), expected, 1e-3) << trial << " t " << t;
        }
        EXPECT_EQ(evaluateSegments(packed, static_cast<float>(start + p.offsetLatency + 0.01)), 0.0f);
        EXPECT_EQ(evaluateSegments(packed, static_cast<float>(start + p.onsetLatency) - 0.01f), 0.0f);
    }
}

void expectRejected(const CurveParams& p, const std::string& parameter) {
    try {
        AuCurve curve(p, "AU15");
        FAIL() << "accepted bad " << parameter;
    } catch (const InvalidInput& e) {
        const std::string message = e.what();
        EXPECT_NE(message.find("AU15"), std::string::npos) << message;
        EXPECT_NE(message.find(parameter), std::string::npos) << message;
    }
}

TEST(AuCurve, RejectsInvalidParameters) {
    CurveParams p = typical();
    p.onsetLatency = -0.1;
    expectRejected(p, "onset latency");
    p = typical();
    p.peakLatency = 0.1; // before the onset
    expectRejected(p, "peak latency");
    p = typical();
    p.offsetLatency = 0.5; // before the peak
    expectRejected(p, "offset latency");
    p = typical();
    p.sustainment = 1.5; // peak + sustain after the offset
    expectRejected(p, "offset latency");
    p = typical();
    p.sustainment = -1;
    expectRejected(p, "sustainment");
    p = typical();
    p.peakAmplitude = 1.2;
    expectRejected(p, "peak amplitude");
    p = typical();
    p.peakAmplitude = -0.1;
    expectRejected(p, "peak amplitude");
    p = typical();
    p.acceleration = 0.0;
    expectRejected(p, "acceleration");
    p = typical();
    p.deceleration = -1.0;
    expectRejected(p, "deceleration");
    p = typical();
    p.peakLatency = std::numeric_limits<double>::quiet_NaN();
    expectRejected(p, "peak latency");
    p = typical();
    p.acceleration = std::numeric_limits<double>::infinity();
    expectRejected(p, "acceleration");
}

} // namespace
} // namespace facsmap
