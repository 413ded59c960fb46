#include "anderson_acceleration.hpp"

#include <Eigen/QR>

#include <algorithm>
#include <cstddef>

namespace facsmap {

AndersonAcceleration::AndersonAcceleration(int depth) : depth_(std::max(0, depth)) {}

void AndersonAcceleration::reset() {
    dF_.clear();
    dG_.clear();
    hasPrevious_ = false;
}

bool AndersonAcceleration::step(Eigen::MatrixXd& x, const Eigen::MatrixXd& g) {
    if (depth_ == 0) {
        x = g;
        return false;
    }
    const Eigen::Map<const Eigen::VectorXd> gv(g.data(), g.size());
    const Eigen::VectorXd f = gv - Eigen::Map<const Eigen::VectorXd>(x.data(), x.size());
    if (hasPrevious_) {
        if (static_cast<int>(dF_.size()) == depth_) {
            dF_.erase(dF_.begin());
            dG_.erase(dG_.begin());
        }
        dF_.push_back(f - previousF_);
        dG_.push_back(gv - previousG_);
    }
    previousF_ = f;
    previousG_ = gv;
    hasPrevious_ = true;
    x = g;
    const auto m = static_cast<Eigen::Index>(dF_.size());
    if (m == 0) {
        return false;
    }
    // theta = argmin |f - dF theta|: normal equations of a few columns, scaled so the ridge is relative.
    Eigen::MatrixXd gram(m, m);
    Eigen::VectorXd right(m);
    for (Eigen::Index a = 0; a < m; ++a) {
        right[a] = dF_[static_cast<std::size_t>(a)].dot(f);
        for (Eigen::Index b = 0; b <= a; ++b) {
            gram(a, b) = gram(b, a) = dF_[static_cast<std::size_t>(a)].dot(dF_[static_cast<std::size_t>(b)]);
        }
    }
    gram.diagonal() *= 1.0 + 1e-10;
    const Eigen::VectorXd theta = gram.completeOrthogonalDecomposition().solve(right);
    if (!theta.allFinite()) {
        return false;
    }
    Eigen::Map<Eigen::VectorXd> xv(x.data(), x.size());
    for (Eigen::Index a = 0; a < m; ++a) {
        xv -= theta[a] * dG_[static_cast<std::size_t>(a)];
    }
    return true;
}

} // namespace facsmap
