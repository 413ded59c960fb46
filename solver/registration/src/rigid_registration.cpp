#include "facsmap/registration/rigid_registration.hpp"

#include "facsmap/core/error.hpp"
#include "facsmap/core/detail/parallel_for.hpp"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <Eigen/SVD>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

namespace facsmap {

Positions Similarity::apply(const Positions& points) const {
    Positions out(points.rows(), 3);
    const Eigen::Matrix3d sr = scale * rotation;
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
        out.row(i) = (sr * points.row(i).transpose() + translation).transpose();
    }
    return out;
}

Positions Similarity::applyToDirections(const Positions& directions) const {
    Positions out(directions.rows(), 3);
    for (Eigen::Index i = 0; i < directions.rows(); ++i) {
        out.row(i) = (rotation * directions.row(i).transpose()).transpose();
    }
    return out;
}

Similarity Similarity::inverse() const {
    Similarity inv;
    inv.scale = 1.0 / scale;
    inv.rotation = rotation.transpose();
    inv.translation = -(inv.scale * (inv.rotation * translation));
    return inv;
}

Similarity Similarity::then(const Similarity& next) const {
    Similarity out;
    out.scale = next.scale * scale;
    out.rotation = next.rotation * rotation;
    out.translation = next.scale * (next.rotation * translation) + next.translation;
    return out;
}

Similarity umeyama(const Positions& from, const Positions& to, std::span<const double> weights, bool withScale) {
    if (from.rows() != to.rows()) {
        throw InvalidInput("umeyama: " + std::to_string(from.rows()) + " source points but " +
                           std::to_string(to.rows()) + " target points");
    }
    if (!weights.empty() && weights.size() != static_cast<std::size_t>(from.rows())) {
        throw InvalidInput("umeyama: weights do not match the points");
    }
    double total = 0.0;
    std::size_t positive = 0;
    for (Eigen::Index i = 0; i < from.rows(); ++i) {
        const double w = weights.empty() ? 1.0 : weights[static_cast<std::size_t>(i)];
        if (!std::isfinite(w) || w < 0.0) {
            throw InvalidInput("umeyama: weight " + std::to_string(i) + " is negative or not finite");
        }
        total += w;
        positive += w > 0.0 ? 1 : 0;
    }
    if (positive < 3) {
        throw InvalidInput("umeyama: needs at least 3 point pairs, got " + std::to_string(positive));
    }
    Eigen::Vector3d muFrom = Eigen::Vector3d::Zero();
    Eigen::Vector3d muTo = Eigen::Vector3d::Zero();
    for (Eigen::Index i = 0; i < from.rows(); ++i) {
        const double w = weights.empty() ? 1.0 : weights[static_cast<std::size_t>(i)];
        muFrom += w * from.row(i).transpose();
        muTo += w * to.row(i).transpose();
    }
    muFrom /= total;
    muTo /= total;
    Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
    double varFrom = 0.0;
    for (Eigen::Index i = 0; i < from.rows(); ++i) {
        const double w = weights.empty() ? 1.0 : weights[static_cast<std::size_t>(i)];
        const Eigen::Vector3d a = from.row(i).transpose() - muFrom;
        const Eigen::Vector3d b = to.row(i).transpose() - muTo;
        cov += w * b * a.transpose();
        varFrom += w * a.squaredNorm();
    }
    cov /= total;
    varFrom /= total;
    const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cov, Eigen::ComputeFullU | Eigen::ComputeFullV);
    const Eigen::Vector3d sv = svd.singularValues();
    if (!(varFrom > 0.0) || !(sv[1] > 1e-12 * sv[0]) || !(sv[0] > 0.0)) {
        throw InvalidInput("umeyama: the points are coincident or collinear; the rotation is undetermined");
    }
    Eigen::Vector3d s(1.0, 1.0, 1.0);
    if ((svd.matrixU().determinant() * svd.matrixV().determinant()) < 0.0) {
        s[2] = -1.0; // the nearest rotation, not a reflection
    }
    Similarity t;
    t.rotation = svd.matrixU() * s.asDiagonal() * svd.matrixV().transpose();
    t.scale = withScale ? sv.dot(s) / varFrom : 1.0;
    t.translation = muTo - t.scale * (t.rotation * muFrom);
    return t;
}

RigidIcpResult rigidIcp(const Positions& templatePoints, const Positions& templateNormals, const SurfaceQuery& target,
                        const Similarity& initial, const Positions& templateLandmarks, const Positions& targetLandmarks,
                        const RigidIcpOptions& options) {
    const Eigen::Index n = templatePoints.rows();
    if (n == 0) {
        throw InvalidInput("rigidIcp: the template has no points");
    }
    if (templateNormals.rows() != 0 && templateNormals.rows() != n) {
        throw InvalidInput("rigidIcp: template normals do not match its points");
    }
    if (templateLandmarks.rows() != targetLandmarks.rows()) {
        throw InvalidInput("rigidIcp: landmark pairs do not match");
    }
    const Eigen::Index nl = templateLandmarks.rows();
    const Eigen::Vector3d centroid = templatePoints.colwise().mean();
    const double radius = std::sqrt((templatePoints.rowwise() - centroid.transpose()).rowwise().squaredNorm().mean());
    const double cosMax = std::cos(options.maxNormalAngleDegrees * std::numbers::pi / 180.0);

    RigidIcpResult result;
    result.transform = initial;
    Positions from(n + nl, 3);
    Positions to(n + nl, 3);
    std::vector<double> weights(static_cast<std::size_t>(n + nl), 0.0);
    std::vector<double> distances(static_cast<std::size_t>(n));
    std::vector<char> candidate(static_cast<std::size_t>(n));
    Positions toNormal(n, 3);
    from.topRows(n) = templatePoints;
    from.bottomRows(nl) = templateLandmarks;
    to.bottomRows(nl) = targetLandmarks;
    // Each point's answering element of the last iteration bounds its next search (the result is the same).
    std::vector<std::uint32_t> element(static_cast<std::size_t>(n), std::numeric_limits<std::uint32_t>::max());
    for (int it = 0; it < options.maxIterations; ++it) {
        const Similarity& t = result.transform;
        const Positions moved = t.apply(templatePoints);
        detail::parallelFor(
            static_cast<std::size_t>(n),
            [&](std::size_t begin, std::size_t end) {
                for (std::size_t ui = begin; ui < end; ++ui) {
                    const auto i = static_cast<Eigen::Index>(ui);
                    const SurfaceSample s = target.closest(moved.row(i).transpose(), element[ui]);
                    element[ui] = s.element;
                    to.row(i) = s.point.transpose();
                    toNormal.row(i) = s.normal.transpose();
                    distances[ui] = s.sampleDistance;
                    bool ok = !s.onBoundary;
                    if (ok && templateNormals.rows() != 0) {
                        const Eigen::Vector3d tn = t.rotation * templateNormals.row(i).transpose();
                        ok = tn.dot(s.normal) >= cosMax;
                    }
                    candidate[ui] = ok ? 1 : 0;
                }
            },
            2048, options.threads);
        std::vector<double> accepted;
        for (Eigen::Index i = 0; i < n; ++i) {
            if (candidate[static_cast<std::size_t>(i)] != 0) {
                accepted.push_back(distances[static_cast<std::size_t>(i)]);
            }
        }
        if (accepted.empty()) {
            throw InvalidInput(
                "rigidIcp: no closest-point pair survives rejection (is the target near the landmarks?)");
        }
        std::nth_element(accepted.begin(), accepted.begin() + static_cast<std::ptrdiff_t>(accepted.size() / 2),
                         accepted.end());
        const double median = accepted[accepted.size() / 2];
        const double limit = options.rejectFactor * median + 1e-12 * t.scale * radius;
        std::size_t used = 0;
        double sum2 = 0.0;
        for (Eigen::Index i = 0; i < n; ++i) {
            const auto ui = static_cast<std::size_t>(i);
            const bool ok = candidate[ui] != 0 && distances[ui] <= limit;
            weights[ui] = ok ? 1.0 : 0.0;
            if (ok) {
                ++used;
                sum2 += (moved.row(i) - to.row(i)).squaredNorm();
            }
        }
        if (used < 3) {
            throw InvalidInput("rigidIcp: fewer than 3 closest-point pairs survive rejection");
        }
        const double wl = nl > 0 ? options.landmarkShare * static_cast<double>(used) / static_cast<double>(nl) : 0.0;
        // Linearised point-to-plane step for an incremental similarity about the centroid c of the moved points:
        // x' = x + sigma (x - c) + omega x (x - c) + tau. Landmarks enter point-to-point, and a small
        // point-to-point share keeps directions a plane leaves free (a flat patch) well posed.
        const Eigen::Vector3d c = moved.colwise().mean();
        Eigen::Matrix<double, 7, 7> h = Eigen::Matrix<double, 7, 7>::Zero();
        Eigen::Matrix<double, 7, 1> g = Eigen::Matrix<double, 7, 1>::Zero();
        auto addRow = [&](const Eigen::Matrix<double, 7, 1>& j, double r, double w) {
            h += w * j * j.transpose();
            g += w * j * r;
        };
        auto addPoint = [&](const Eigen::Vector3d& x, const Eigen::Vector3d& y, double w) {
            const Eigen::Vector3d d = x - c;
            for (int k = 0; k < 3; ++k) {
                Eigen::Matrix<double, 7, 1> j = Eigen::Matrix<double, 7, 1>::Zero();
                j[0] = options.estimateScale ? d[k] : 0.0;
                const Eigen::Vector3d e = Eigen::Vector3d::Unit(k);
                j.segment<3>(1) = d.cross(e); // d(omega x d)_k / d omega
                j[4 + k] = 1.0;
                addRow(j, x[k] - y[k], w);
            }
        };
        constexpr double pointShare = 0.01;
        for (Eigen::Index i = 0; i < n; ++i) {
            if (weights[static_cast<std::size_t>(i)] == 0.0) {
                continue;
            }
            const Eigen::Vector3d x = moved.row(i).transpose();
            const Eigen::Vector3d y = to.row(i).transpose();
            const Eigen::Vector3d nrm = toNormal.row(i).transpose(); // the face's normal at the pair
            Eigen::Matrix<double, 7, 1> j;
            j[0] = options.estimateScale ? nrm.dot(x - c) : 0.0;
            j.segment<3>(1) = (x - c).cross(nrm);
            j.segment<3>(4) = nrm;
            addRow(j, nrm.dot(x - y), 1.0);
            addPoint(x, y, pointShare);
        }
        const Positions movedLm = t.apply(templateLandmarks);
        for (Eigen::Index l = 0; l < nl; ++l) {
            addPoint(movedLm.row(l).transpose(), targetLandmarks.row(l).transpose(), wl);
        }
        h.diagonal().array() += 1e-12 * (h.trace() + 1.0);
        const Eigen::Matrix<double, 7, 1> step = -h.ldlt().solve(g);
        Similarity inc;
        const Eigen::Vector3d omega = step.segment<3>(1);
        inc.rotation = omega.norm() > 0.0 ? Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix()
                                          : Eigen::Matrix3d::Identity();
        inc.scale = options.estimateScale ? std::max(0.5, 1.0 + step[0]) : 1.0;
        inc.translation = c + step.segment<3>(4) - inc.scale * (inc.rotation * c);
        const Similarity next = t.then(inc);
        const double change = std::sqrt((next.apply(templatePoints) - moved).rowwise().squaredNorm().mean());
        result.transform = next;
        result.iterations = it + 1;
        result.pairsUsed = used;
        result.rmsDistance = std::sqrt(sum2 / static_cast<double>(used));
        if (change < options.tolerance * t.scale * radius) {
            break;
        }
    }
    return result;
}

} // namespace facsmap
