#pragma once
/// @file
/// Anderson acceleration (type II) of a fixed-point iteration x <- G(x): the NICP's inner loop, G = closest points
/// then the solve. Plain ICP steps shrink by a constant factor (about 0.85 per iteration on ICT, so each stage ran
/// into its iteration cap); the extrapolation from the last few steps converges in far fewer. The caller checks
/// each extrapolated x against the energy and falls back to the plain step (Yao et al., "Quasi-Newton solver for
/// robust non-rigid registration", CVPR 2020, do the same).
///
/// With the residuals f_k = G(x_k) - x_k and the last m differences dF, dG of f and G, the next iterate is
///   x = G(x_k) - dG theta,   theta = argmin |f_k - dF theta|   (normal equations, a relative ridge of 1e-10).

#include <Eigen/Core>

#include <vector>

namespace facsmap {

class AndersonAcceleration {
  public:
    /// `depth`: steps of history (0: plain steps, x = G(x)).
    explicit AndersonAcceleration(int depth);
    /// Forgets the history (the map G changed).
    void reset();
    /// Given the iterate x and its image g = G(x), replaces x with the next iterate: g itself, or an
    /// extrapolation. Returns whether it extrapolated.
    bool step(Eigen::MatrixXd& x, const Eigen::MatrixXd& g);

  private:
    int depth_;
    std::vector<Eigen::VectorXd> dF_;
    std::vector<Eigen::VectorXd> dG_;
    Eigen::VectorXd previousF_;
    Eigen::VectorXd previousG_;
    bool hasPrevious_ = false;
};

} // namespace facsmap
