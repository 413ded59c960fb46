#pragma once
/// @file
/// The time course of one Action Unit from the six temporal parameters of Yu, Garrod and Schyns (2012) and
/// Jack et al. (2012) (onset latency, acceleration, peak amplitude, peak latency, deceleration, offset latency),
/// plus the later seventh, sustainment.
///
/// THE READING OF THE PARAMETERS BELOW IS OURS (facsmap's); the papers do not publish the exact construction
/// (docs/METHOD.md section 4).
///
/// Control points, times in seconds relative to the curve's start:
///   (0, 0), (onset, 0), (peak, A), (peak + sustainment, A), (offset, 0), (T, 0).
/// The curve is 0 up to the onset, rises to A at the peak latency, holds A for the sustainment, falls back to 0 at the
/// offset latency and stays 0 afterwards. Value and slope are continuous everywhere, so the tangent at the onset and at
/// the offset must be 0 (the curve is flat on the other side) and, by the method, it is 0 at the peak too. A single
/// cubic Hermite piece between two zero tangents has no shape left to control (it is the smoothstep), so we give the
/// rise and the fall one interior knot each:
///   - the rise passes through A/2 at onset + (peak - onset) / (1 + acceleration): acceleration 1 puts the knot in the
///     middle and reproduces the plain Hermite ease exactly; a larger acceleration reaches half amplitude sooner (a
///     fast attack that eases into the peak), a smaller one later (a slow start that snaps into the peak);
///   - the fall passes through A/2 at fallStart + (offset - fallStart) / (1 + deceleration), fallStart = peak +
///   sustainment:
///     a larger deceleration drops quickly after the release, a smaller one lets go slowly.
/// The knot tangent is 1.5 x the harmonic mean of the two adjacent secants (this equals 1.5 A / duration wherever the
/// knot is, and with the knot in the middle it is the plain Hermite's slope there). So acceleration moves where the
/// rising tangent is steepest (and scales the secants either side of it), deceleration does the same for the falling
/// one. The tangents are then limited by Fritsch-Carlson (alpha^2 + beta^2 <= 9 per piece; with the other end's tangent
/// 0 that is m <= 3 x secant on both sides of the knot) so the curve is monotone on the rise and on the fall and never
/// leaves [0, A]. With this construction the limiter never has to act; it stays as the guard against rounding.

#include <array>
#include <string>
#include <string_view>

namespace facsmap {

/// The six (seven) temporal parameters of one AU. Times in seconds relative to the curve's start.
struct CurveParams {
    double onsetLatency = 0.0;  ///< the AU starts moving
    double acceleration = 1.0;  ///< > 0; shape of the rise (see the file comment): 1 = symmetric ease
    double peakAmplitude = 1.0; ///< A in [0, 1]
    double peakLatency = 0.5;   ///< the AU reaches A
    double deceleration = 1.0;  ///< > 0; shape of the fall: 1 = symmetric ease
    double offsetLatency = 1.0; ///< the AU is back at 0
    double sustainment = 0.0;   ///< >= 0; seconds A is held after the peak latency
    bool operator==(const CurveParams&) const = default;
};

/// Checks the parameters of `au`: all finite; latencies and sustainment >= 0; onset < peak and
/// peak + sustainment < offset (strictly, so value and slope stay continuous); amplitude in [0, 1];
/// acceleration and deceleration > 0.
/// @throws InvalidInput naming the AU and the parameter.
void validateCurveParams(const CurveParams& params, std::string_view au);

/// One cubic Hermite piece in the packed form: on [t0, t1] the value goes from p0 to p1 with slopes m0, m1 (per
/// second).
struct CurveSegment {
    float t0, t1, p0, p1, m0, m1;
};

/// A whole AU curve as four Hermite pieces (rise to the knot, knot to the peak, peak end to the fall knot, fall knot to
/// the offset), 24 floats, laid out for a GPU storage buffer (std430: plain float array). Evaluation rule, the same on
/// the CPU and in a shader: the value is the last piece whose t0 <= t, evaluated at clamp((t - t0) / (t1 - t0), 0, 1);
/// before the first piece it is 0. Clamping makes the sustained peak (between pieces 1 and 2) and the zero tail
/// (after piece 3) fall out without extra branches.
struct CurveSegments {
    static constexpr int kPieces = 4;
    std::array<CurveSegment, kPieces> pieces{};
};

static_assert(sizeof(CurveSegments) == 24 * sizeof(float), "CurveSegments must stay 24 tightly packed floats");

/// Evaluates the packed form exactly as the playback shader does (float arithmetic, same operation order).
float evaluateSegments(const CurveSegments& segments, float t);

/// The time course of one AU. Cheap to copy; validated once at construction.
class AuCurve {
  public:
    /// @throws InvalidInput (see validateCurveParams) naming `au`.
    explicit AuCurve(const CurveParams& params, std::string_view au = "AU");

    /// Value at time t (seconds from the curve's start): 0 before the onset and after the offset, A at the peak.
    double value(double t) const;
    /// Slope (per second) at time t; continuous.
    double slope(double t) const;
    /// The offset latency: the curve is 0 from here on.
    double duration() const noexcept { return params_.offsetLatency; }
    const CurveParams& params() const noexcept { return params_; }

    /// The packed GPU form with every time shifted by `start` (the curve's start on the recipe's clock).
    CurveSegments segments(double start = 0.0) const;

  private:
    struct Piece {
        double t0, t1, p0, p1, m0, m1;
    };
    CurveParams params_;
    std::array<Piece, CurveSegments::kPieces> pieces_{};
};

} // namespace facsmap
