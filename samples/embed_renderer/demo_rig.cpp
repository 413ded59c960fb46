#include "demo_rig.hpp"

#include <facsmap/binding/surface_binding.hpp>

#include <algorithm>
#include <cmath>
#include <string>

namespace embed {
namespace {

// The cap: the square (u, v) in [-1, 1]^2 mapped onto a disc (so the outline is an ellipse of 14 x 18 cm), bulging
// towards +Z, with a nose.
Eigen::RowVector3d surfacePoint(double u, double v) {
    const double du = u * std::sqrt(1.0 - 0.5 * v * v), dv = v * std::sqrt(1.0 - 0.5 * u * u);
    const double x = 7.0 * du, y = 9.0 * dv;
    const double nose = 1.6 * std::exp(-(x * x + (y - 0.3) * (y - 0.3)) / 1.8);
    return {x, y, 4.0 * std::sqrt(std::max(0.0, 1.0 - 0.8 * du * du - 0.7 * dv * dv)) + nose};
}

// A (cells + 1)^2 grid over the cap, two triangles per cell.
facsmap::Mesh grid(int cells) {
    facsmap::Mesh mesh;
    const int side = cells + 1;
    mesh.positions.resize(side * side, 3);
    for (int j = 0; j < side; ++j) {
        for (int i = 0; i < side; ++i) {
            mesh.positions.row(j * side + i) = surfacePoint(-1.0 + 2.0 * i / cells, -1.0 + 2.0 * j / cells);
        }
    }
    for (int j = 0; j < cells; ++j) {
        for (int i = 0; i < cells; ++i) {
            const auto a = static_cast<std::uint32_t>(j * side + i);
            const auto b = a + 1, c = a + static_cast<std::uint32_t>(side), d = c + 1;
            mesh.faces.add({a, b, d});
            mesh.faces.add({a, d, c});
        }
    }
    return mesh;
}

double bump(const Eigen::RowVector3d& p, double x, double y, double radius) {
    const double dx = p.x() - x, dy = p.y() - y;
    return std::exp(-(dx * dx + dy * dy) / (radius * radius));
}

} // namespace

facsmap::Rig makeDemoRig() {
    const facsmap::Mesh templ = grid(32);
    facsmap::Rig rig;
    rig.units = "cm";
    rig.templateNeutral = templ.positions;
    rig.target = grid(160);
    rig.binding = facsmap::bindToSurface(templ, rig.target);
    const auto n = templ.positions.rows();
    const auto shape = [&](const std::string& name, auto displacement) {
        facsmap::Positions d = facsmap::Positions::Zero(n, 3);
        for (Eigen::Index v = 0; v < n; ++v) {
            d.row(v) = displacement(Eigen::RowVector3d(templ.positions.row(v)));
        }
        rig.shapeNames.push_back(name);
        rig.shapeDisplacements.push_back(d);
    };
    shape("jawOpen", [](const Eigen::RowVector3d& p) {
        const double below = std::clamp((-2.5 - p.y()) / 4.0, 0.0, 1.0); // the chin drops, the brow stays
        return Eigen::RowVector3d(0.0, -2.2 * below, -0.6 * below);
    });
    for (const double side : {1.0, -1.0}) {
        const std::string suffix = side > 0 ? "_L" : "_R";
        shape("mouthSmile" + suffix, [side](const Eigen::RowVector3d& p) {
            const double w = bump(p, side * 2.6, -4.2, 1.8);
            return Eigen::RowVector3d(side * 0.6 * w, 0.9 * w, 0.2 * w);
        });
        shape("cheekSquint" + suffix, [side](const Eigen::RowVector3d& p) {
            const double w = bump(p, side * 3.2, 0.8, 1.6);
            return Eigen::RowVector3d(0.0, 0.5 * w, 0.35 * w);
        });
    }
    // Shapes 0 jawOpen, 1 mouthSmile_L, 2 cheekSquint_L, 3 mouthSmile_R, 4 cheekSquint_R.
    rig.actionUnits = {{"AU6", {{2, 1.0f}, {4, 1.0f}}}, {"AU12", {{1, 1.0f}, {3, 1.0f}}}, {"AU26", {{0, 1.0f}}}};
    return rig;
}

} // namespace embed
