#include "facsmap/solver/synthetic_face.hpp"

#include "facsmap/solver/error.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <limits>
#include <random>

namespace facsmap {
namespace {

// All geometry below is in cm on a face ~20 cm tall; options.unitsPerCm is applied at the very end.
//
// Construction: a (C+1) x (R+1) vertex grid over parameters (u, v), u in [-1, 1] across, v in cm from chin to forehead.
// Three "slits" (the eyes and the mouth) are one-cell-tall runs of cells left out of the grid: holes. A smooth vertical
// warp then pinches each slit's rows together at its ends (corners) and opens them into an almond (eyes) or a thin lens
// (mouth); it decays over a few cm and only ever stretches or gently compresses the grid, so no quad folds. x is
// u * halfWidth(v) (the face outline), z is a height field: an ellipsoidal front plus Gaussian features.

double smoothstep(double t) {
    t = std::clamp(t, 0.0, 1.0);
    return t * t * (3.0 - 2.0 * t);
}

// 1 at 0, 0 from 1 on, C1.
double fall(double t) {
    return 1.0 - smoothstep(t);
}

double gauss(double dx, double dy, double sx, double sy) {
    return std::exp(-(dx * dx) / (sx * sx) - (dy * dy) / (sy * sy));
}

// A Gaussian in y with different widths above and below its centre (brows pull the skin above more than below).
double gaussTwoSided(double dx, double dy, double sx, double syUp, double syDown) {
    const double sy = dy >= 0 ? syUp : syDown;
    return gauss(dx, dy, sx, sy);
}

// Smooth partition of the face into the subject's left (+X) and right: left + right = 1.
double sideWeight(double x, double side) {
    return 0.5 * (1.0 + std::tanh(side * x / 0.4));
}

struct Slit {
    int row = 0;               // the hole is the cells (i, row) for i in [i0, i1)
    int i0 = 0, i1 = 0;        // hole columns; vertices i0..i1 of rows `row` (lower edge) and `row + 1` (upper edge)
    double xc = 0, xh = 0;     // centre and half width in x
    double up = 0, down = 0;   // how far the upper / lower edge bows open at the middle
    double pinch = 0;          // how far each edge moves toward the other at the corners
    double ly = 1.0, lx = 1.0; // decay of the warp above/below and beyond the corners, cm

    double xi(double x) const { return (x - xc) / xh; }
    static double bump(double xi) { return std::abs(xi) < 1.0 ? 1.0 - xi * xi : 0.0; }
    double taper(double xi) const { return std::abs(xi) <= 1.0 ? 1.0 : fall((std::abs(xi) - 1.0) * xh / lx); }
    double upperShift(double x) const { return -pinch * taper(xi(x)) + up * bump(xi(x)); }
    double lowerShift(double x) const { return pinch * taper(xi(x)) - down * bump(xi(x)); }
};

struct Layout {
    int rows = 0, cols = 0; // cells
    double height = 0, cell = 0;
    double halfWidthMax = 0, jawWidth = 1;
    double eyeY = 0, browY = 0, noseTipY = 0, mouthY = 0, chinY = 0;
    double eyeCx = 0, eyeHalf = 0, mouthHalf = 0;
    double depth = 1, noseSize = 1;
    std::array<Slit, 2> eyes; // [0] subject's right (x < 0), [1] left
    Slit mouth;

    double v(int j) const { return -0.5 * height + height * j / rows; }
    double u(int i) const { return -1.0 + 2.0 * i / cols; }

    double halfWidth(double y) const {
        const double y0 = 0.05 * height;
        if (y >= y0) {
            const double t = (y - y0) / (0.8 * height);
            return halfWidthMax * std::sqrt(std::max(0.04, 1.0 - t * t));
        }
        const double t = (y - y0) / (0.575 * height);
        const double jaw = 1.0 + (jawWidth - 1.0) * smoothstep((y0 - y) / (y0 + 0.5 * height));
        return halfWidthMax * jaw * std::sqrt(std::max(0.04, 1.0 - t * t));
    }

    double warpDy(double x, double v) const {
        double dy = 0;
        for (const Slit* s : {&eyes[0], &eyes[1], &mouth}) {
            const double bottom = this->v(s->row);
            const double top = this->v(s->row + 1);
            if (v >= top) {
                dy += s->upperShift(x) * fall((v - top) / s->ly);
            } else if (v <= bottom) {
                dy += s->lowerShift(x) * fall((bottom - v) / s->ly);
            }
        }
        return dy;
    }

    // The face surface as a height field over the final (x, y).
    double surfaceZ(double x, double y) const {
        const double ax = 1.15 * halfWidthMax * std::max(1.0, jawWidth);
        const double by = 0.62 * height;
        double z = 9.0 * depth * std::sqrt(std::max(1e-3, 1.0 - (x / ax) * (x / ax))) *
                   std::sqrt(std::max(1e-3, 1.0 - (y / by) * (y / by)));
        for (double side : {-1.0, 1.0}) {
            const double cx = side * eyeCx;
            z -= 0.9 * gauss(x - cx, y - eyeY, 1.6, 1.1);                             // eye socket
            z += 0.25 * gauss(x - cx, y - eyeY, 1.4, 0.6);                            // the eyeball under the lids
            z += 0.6 * gauss(x - side * (eyeCx + 0.2), y - browY, 2.2, 0.7);          // brow ridge
            z += 0.7 * gauss(x - side * 3.6 * halfWidthMax / 7.0, y + 0.8, 1.8, 1.8); // cheekbone
            z += 0.6 * noseSize * gauss(x - side * 1.1 * noseSize, y - noseTipY - 0.3, 0.55, 0.5); // nose wing
        }
        z += 0.3 * gauss(x, y - browY + 0.3, 1.0, 0.8); // glabella
        // Nose: a ridge from the bridge growing toward the tip, then cut off under the tip.
        const double s = std::clamp((eyeY - y) / (eyeY - noseTipY), 0.0, 1.0);
        const double below = y < noseTipY ? std::exp(-std::pow((y - noseTipY) / (0.7 * noseSize), 2)) : 1.0;
        const double ridgeWidth = (0.55 + 0.35 * s) * noseSize;
        z += noseSize * (0.4 + 1.6 * smoothstep(s)) * below * std::exp(-(x * x) / (ridgeWidth * ridgeWidth)) *
             (y > eyeY + 0.5 ? std::exp(-std::pow((y - eyeY - 0.5) / 1.0, 2)) : 1.0);
        z += 0.5 * noseSize * gauss(x, y - noseTipY, 0.8, 0.6); // tip
        // Lips, the groove under them, the chin.
        const double lipAcross = std::exp(-std::pow(x / mouthHalf, 4));
        z += 0.55 * lipAcross * gauss(0, y - mouthY - 0.45, 1, 0.45);
        z += 0.6 * lipAcross * gauss(0, y - mouthY + 0.5, 1, 0.5);
        z -= 0.35 * gauss(x, y - mouthY + 1.4, 2.0, 0.4);
        z += 0.9 * gauss(x, y - chinY, 1.6 * jawWidth, 1.2);
        return z;
    }
};

void checkFactor(double value, const char* name) {
    if (!std::isfinite(value) || value < 0.5 || value > 1.5) {
        throw InvalidInput(std::string("synthetic face: identity factor ") + name + " = " + std::to_string(value) +
                           " is outside [0.5, 1.5]");
    }
}

Layout makeLayout(const SyntheticFaceOptions& options) {
    const SyntheticIdentity& id = options.identity;
    checkFactor(id.faceWidth, "faceWidth");
    checkFactor(id.faceHeight, "faceHeight");
    checkFactor(id.noseSize, "noseSize");
    checkFactor(id.jawWidth, "jawWidth");
    checkFactor(id.eyeSpacing, "eyeSpacing");
    checkFactor(id.eyeSize, "eyeSize");
    checkFactor(id.mouthWidth, "mouthWidth");
    checkFactor(id.depth, "depth");
    if (options.resolution < 24 || options.resolution > 2000) {
        throw InvalidInput("synthetic face: resolution " + std::to_string(options.resolution) +
                           " is outside [24, 2000] cells");
    }
    if (!std::isfinite(options.unitsPerCm) || options.unitsPerCm <= 0) {
        throw InvalidInput("synthetic face: unitsPerCm must be a positive finite number");
    }

    Layout L;
    L.height = 20.0 * id.faceHeight;
    L.halfWidthMax = 7.0 * id.faceWidth;
    L.jawWidth = id.jawWidth;
    L.depth = id.depth;
    L.noseSize = id.noseSize;
    L.rows = options.resolution;
    L.cols = 2 * std::max(8, static_cast<int>(std::lround(options.resolution * L.halfWidthMax / L.height)));
    L.cell = L.height / L.rows;
    L.eyeY = 0.10 * L.height;
    L.browY = L.eyeY + 1.7;
    L.noseTipY = L.eyeY - 3.2 * id.noseSize;
    L.mouthY = -0.22 * L.height;
    L.chinY = -0.42 * L.height;
    L.eyeCx = 3.2 * id.eyeSpacing * id.faceWidth;
    L.eyeHalf = 1.5 * id.eyeSize;
    L.mouthHalf = 2.5 * id.mouthWidth;

    const auto rowOf = [&](double y) { return static_cast<int>(std::floor((y + 0.5 * L.height) / L.cell)); };
    const auto columnOf = [&](double x, int row) {
        const double hw = 0.5 * (L.halfWidth(L.v(row)) + L.halfWidth(L.v(row + 1)));
        return static_cast<int>(std::lround((x / hw + 1.0) * 0.5 * L.cols));
    };
    const auto xOfColumn = [&](int i, int row) {
        return L.u(i) * 0.5 * (L.halfWidth(L.v(row)) + L.halfWidth(L.v(row + 1)));
    };
    const double cornerGap = 0.2 * L.cell; // the lids and lips nearly meet at the corners

    // Left eye (+X), then its mirror image: the grid is symmetric about column cols/2.
    Slit left;
    left.row = rowOf(L.eyeY);
    left.i0 = columnOf(L.eyeCx - L.eyeHalf, left.row);
    left.i1 = columnOf(L.eyeCx + L.eyeHalf, left.row);
    left.up = 0.55 * id.eyeSize;
    left.down = 0.30 * id.eyeSize;
    left.pinch = 0.5 * (L.cell - cornerGap);
    left.ly = 2.0;
    left.lx = 0.8;
    Slit right = left;
    right.i0 = L.cols - left.i1;
    right.i1 = L.cols - left.i0;
    for (Slit* s : {&left, &right}) {
        s->xc = 0.5 * (xOfColumn(s->i0, s->row) + xOfColumn(s->i1, s->row));
        s->xh = 0.5 * (xOfColumn(s->i1, s->row) - xOfColumn(s->i0, s->row));
    }
    L.eyes = {right, left};

    Slit& m = L.mouth;
    m.row = rowOf(L.mouthY);
    const int halfColumns = std::max(2, columnOf(L.mouthHalf, m.row) - L.cols / 2);
    m.i0 = L.cols / 2 - halfColumns;
    m.i1 = L.cols / 2 + halfColumns;
    m.xc = 0.0;
    m.xh = xOfColumn(m.i1, m.row);
    const double middleGap = 0.12; // the lips part very slightly at rest
    m.pinch = 0.5 * (L.cell - cornerGap);
    m.up = 0.5 * std::max(0.0, middleGap - cornerGap);
    m.down = m.up;
    m.ly = 1.0;
    m.lx = 1.0;

    // The holes must stay separate from each other and from the outline (one boundary loop each).
    if (left.i1 - left.i0 < 2 || right.i1 >= left.i0 - 1 || right.i0 < 2 || left.i1 > L.cols - 2 || m.row < 2 ||
        left.row > L.rows - 3 || left.row <= m.row + 2 || m.i0 < 2) {
        throw InvalidInput("synthetic face: resolution " + std::to_string(options.resolution) +
                           " is too coarse for these proportions");
    }
    return L;
}

enum class Region { Upper, Lower };

// Everything a shape needs to know about one vertex of the neutral grid.
struct Vertex {
    int i, j;
    Eigen::Vector3d p; // neutral position, cm
};

struct Displacement {
    Eigen::Vector3d d = Eigen::Vector3d::Zero();
    bool slide = false; // z follows the face surface (lids gliding over the eyeball) instead of d.z()
};

class ShapeMaker {
  public:
    ShapeMaker(const Layout& layout, const Positions& neutral) : L_(layout), neutral_(neutral) {}

    Displacement eval(const std::string& name, const Vertex& v) const {
        const double side = name.ends_with("_L") ? 1.0 : name.ends_with("_R") ? -1.0 : 0.0;
        const Slit& eye = L_.eyes[side > 0 ? 1 : 0];
        const double x = v.p.x();
        const double y = v.p.y();
        Displacement out;
        Eigen::Vector3d& d = out.d;
        if (name.starts_with("eyeBlink")) {
            // The upper lid comes down 85 % of the opening, the lower lid up 15 %: they meet.
            const double open = (eye.up + eye.down) * Slit::bump(eye.xi(x));
            d.y() = region(v, eye) == Region::Upper ? -0.85 * open * fall(distance(v, eye) / 1.0)
                                                    : 0.15 * open * fall(distance(v, eye) / 0.6);
            out.slide = true;
        } else if (name.starts_with("eyeWide")) {
            const double b = Slit::bump(eye.xi(x)) * (eye.up + eye.down) / 0.85;
            d.y() = region(v, eye) == Region::Upper ? 0.35 * b * fall(distance(v, eye) / 1.5)
                                                    : -0.08 * b * fall(distance(v, eye) / 0.8);
            out.slide = true;
        } else if (name.starts_with("eyeSquint")) {
            const double b = Slit::bump(eye.xi(x)) * (eye.up + eye.down) / 0.85;
            d.y() = region(v, eye) == Region::Upper ? -0.10 * b * fall(distance(v, eye) / 0.8)
                                                    : 0.25 * b * fall(distance(v, eye) / 0.8);
            out.slide = true;
        } else if (name.starts_with("cheekSquint")) {
            const double g = gauss(x - side * (L_.eyeCx + 0.2), y - (L_.eyeY - 2.2), 1.8, 1.3);
            d.y() = 0.45 * g;
            d.z() = 0.25 * g;
            if (region(v, eye) == Region::Lower) { // the raised cheek pushes the lower lid up
                d.y() += 0.12 * Slit::bump(eye.xi(x)) * fall(distance(v, eye) / 0.8);
            }
        } else if (name.starts_with("browInnerUp")) {
            const double g = gaussTwoSided(x - side * (L_.eyeCx - 0.6 * L_.eyeHalf), y - L_.browY, 1.3, 1.8, 1.0);
            d.y() = 0.7 * g;
            d.z() = 0.05 * g;
        } else if (name.starts_with("browOuterUp")) {
            const double g = gaussTwoSided(x - side * (L_.eyeCx + 0.7 * L_.eyeHalf), y - L_.browY, 1.4, 1.8, 1.0);
            d.y() = 0.6 * g;
            d.z() = 0.05 * g;
        } else if (name.starts_with("browDown")) {
            const double g = gaussTwoSided(x - side * (L_.eyeCx - 0.3 * L_.eyeHalf), y - L_.browY, 1.8, 1.4, 0.9);
            d = Eigen::Vector3d(-side * 0.3 * g, -0.4 * g, 0.1 * g); // down and toward the middle
        } else if (name.starts_with("noseSneer")) {
            const double g = gauss(x - side * 1.0 * L_.noseSize, y - (L_.noseTipY + 0.9), 0.9, 1.2);
            d.y() = 0.5 * g;
            d.z() = 0.15 * g;
        } else if (name.starts_with("mouthSmile")) {
            // Corners up and out; the Gaussian is centred on the slit so both lips move alike (the mouth stays open).
            const double g = gauss(x - side * L_.mouth.xh, y - L_.mouthY, 1.5, 1.3);
            const double cheek = gauss(x - side * (L_.mouth.xh + 0.6), y - (L_.mouthY + 1.8), 1.4, 1.1);
            d = Eigen::Vector3d(side * 0.4 * g, 0.5 * g, -0.15 * g + 0.35 * cheek);
        } else if (name.starts_with("mouthFrown")) {
            const double g = gauss(x - side * L_.mouth.xh, y - L_.mouthY, 1.4, 1.2);
            d = Eigen::Vector3d(-side * 0.1 * g, -0.4 * g, -0.05 * g);
        } else if (name.starts_with("mouthStretch")) {
            const double g = gauss(x - side * L_.mouth.xh, y - L_.mouthY, 1.8, 1.4);
            d = Eigen::Vector3d(side * 0.55 * g, -0.12 * g, -0.2 * g);
        } else if (name.starts_with("mouthPress")) {
            // The lips thin toward the slit (which itself stays put) and press in.
            const double across = std::exp(-std::pow(x / L_.mouth.xh, 6)) * sideWeight(x, side);
            const double r = distance(v, L_.mouth) / 0.7;
            const double thin = 0.2 * r * std::exp(1.0 - r) * across;
            d.y() = region(v, L_.mouth) == Region::Upper ? -thin : thin;
            d.z() = -0.2 * across * gauss(0, y - L_.mouthY, 1, 0.8);
        } else if (name == "mouthPucker") {
            const double g = gauss(x, y - L_.mouthY, 1.1 * L_.mouth.xh, 1.3);
            d = Eigen::Vector3d(-0.3 * x / L_.mouth.xh * g, 0.0, 0.5 * g);
        } else if (name.starts_with("mouthLowerDown")) {
            if (region(v, L_.mouth) == Region::Lower) {
                const double across = std::exp(-std::pow(x / (0.8 * L_.mouth.xh), 2)) * sideWeight(x, side);
                const double w = across * fall(distance(v, L_.mouth) / 1.6);
                d = Eigen::Vector3d(0, -0.4 * w, 0.05 * w);
            }
        } else if (name.starts_with("mouthUpperUp")) {
            if (region(v, L_.mouth) == Region::Upper) {
                const double across = std::exp(-std::pow(x / (0.8 * L_.mouth.xh), 2)) * sideWeight(x, side);
                const double w = across * fall(distance(v, L_.mouth) / 1.3);
                d = Eigen::Vector3d(0, 0.25 * w, 0.05 * w);
            }
        } else if (name == "jawOpen") {
            d = jawOpen(v);
        }
        return out;
    }

  private:
    // Above or below the slit's row (a vertex is on exactly one side: the hole is one cell tall).
    static Region region(const Vertex& v, const Slit& s) { return v.j > s.row ? Region::Upper : Region::Lower; }

    // Vertical distance (>= 0) from the slit's edge on the vertex's own side, in the same grid column.
    double distance(const Vertex& v, const Slit& s) const {
        const int edgeRow = region(v, s) == Region::Upper ? s.row + 1 : s.row;
        const double edgeY = neutral_(static_cast<Eigen::Index>(edgeRow) * (L_.cols + 1) + v.i, 1);
        return std::abs(v.p.y() - edgeY);
    }

    // The lower face turns about a jaw axis along X behind the face: the lower lip and chin drop and move back. Below
    // the slit the weight is 1, except that the lower lip lags toward the corners (which stay closed, so the mouth
    // opens as a lens, not a box); beyond the corners it blends into a smooth vertical profile so the cheeks stretch.
    Eigen::Vector3d jawOpen(const Vertex& v) const {
        const Slit& m = L_.mouth;
        const double xi = m.xi(v.p.x());
        const double a = m.taper(xi);
        const double profile = fall((v.p.y() - (L_.mouthY - 1.8)) / 2.4);
        double w = (1 - a) * profile;
        if (region(v, m) == Region::Lower) {
            const double lag = std::min(1.0, xi * xi) * fall(distance(v, m) / 1.5);
            w += a * (1 - lag);
        }
        const double angle = w * 13.0 * 3.14159265358979323846 / 180.0;
        const Eigen::Vector2d pivot(L_.eyeY - 1.0, -3.0 * L_.depth); // (y, z)
        const Eigen::Vector2d r = Eigen::Vector2d(v.p.y(), v.p.z()) - pivot;
        const double c = std::cos(angle);
        const double s = std::sin(angle);
        const Eigen::Vector2d turned(c * r.x() - s * r.y(), s * r.x() + c * r.y());
        return Eigen::Vector3d(0.0, turned.x() - r.x(), turned.y() - r.y());
    }

    const Layout& L_;
    const Positions& neutral_;
};

std::string describe(const SyntheticIdentity& id) {
    char text[256];
    std::snprintf(
        text, sizeof text,
        "synthetic-face (procedural, not a person; width %.3f height %.3f nose %.3f jaw %.3f eye-spacing %.3f "
        "eye-size %.3f mouth %.3f depth %.3f)",
        id.faceWidth, id.faceHeight, id.noseSize, id.jawWidth, id.eyeSpacing, id.eyeSize, id.mouthWidth, id.depth);
    return text;
}

} // namespace

SyntheticIdentity syntheticIdentityFromSeed(std::uint64_t seed) {
    std::mt19937_64 rng(seed);
    // 53-bit uniform in [-1, 1): std distributions differ between standard libraries, this does not.
    const auto symmetric = [&] { return 2.0 * static_cast<double>(rng() >> 11) * 0x1.0p-53 - 1.0; };
    SyntheticIdentity id;
    id.faceWidth = 1.0 + 0.10 * symmetric();
    id.faceHeight = 1.0 + 0.08 * symmetric();
    id.noseSize = 1.0 + 0.20 * symmetric();
    id.jawWidth = 1.0 + 0.15 * symmetric();
    id.eyeSpacing = 1.0 + 0.10 * symmetric();
    id.eyeSize = 1.0 + 0.12 * symmetric();
    id.mouthWidth = 1.0 + 0.12 * symmetric();
    id.depth = 1.0 + 0.10 * symmetric();
    return id;
}

std::vector<std::string> syntheticShapeNames() {
    std::vector<std::string> names;
    for (const char* base :
         {"eyeBlink", "eyeWide", "eyeSquint", "cheekSquint", "browInnerUp", "browOuterUp", "browDown", "noseSneer",
          "mouthSmile", "mouthFrown", "mouthStretch", "mouthPress", "mouthLowerDown", "mouthUpperUp"}) {
        names.push_back(std::string(base) + "_L");
        names.push_back(std::string(base) + "_R");
    }
    names.emplace_back("mouthPucker");
    names.emplace_back("jawOpen");
    return names;
}

SyntheticFace makeSyntheticFace(const SyntheticFaceOptions& options) {
    const Layout L = makeLayout(options);
    const int nu = L.cols + 1;
    const int nv = L.rows + 1;
    const auto index = [&](int i, int j) { return static_cast<std::uint32_t>(j * nu + i); };

    SyntheticFace face;
    face.name = describe(options.identity);
    Positions& p = face.neutral.positions;
    p.resize(static_cast<Eigen::Index>(nu) * nv, 3);
    for (int j = 0; j < nv; ++j) {
        for (int i = 0; i < nu; ++i) {
            const double v = L.v(j);
            const double x = L.u(i) * L.halfWidth(v);
            const double y = v + L.warpDy(x, v);
            p.row(index(i, j)) << x, y, L.surfaceZ(x, y);
        }
    }

    const auto inHole = [&](int i, int j) {
        for (const Slit* s : {&L.eyes[0], &L.eyes[1], &L.mouth}) {
            if (j == s->row && i >= s->i0 && i < s->i1) {
                return true;
            }
        }
        return false;
    };
    Faces& faces = face.neutral.faces;
    faces.reserve(static_cast<std::size_t>(L.cols) * L.rows * (options.triangles ? 2 : 1),
                  static_cast<std::size_t>(L.cols) * L.rows * (options.triangles ? 6 : 4));
    for (int j = 0; j < L.rows; ++j) {
        for (int i = 0; i < L.cols; ++i) {
            if (inHole(i, j)) {
                continue;
            }
            // Counter-clockwise seen from +Z: normals point out of the face.
            const std::uint32_t a = index(i, j), b = index(i + 1, j), c = index(i + 1, j + 1), d = index(i, j + 1);
            if (options.triangles) {
                faces.add({a, b, c});
                faces.add({a, c, d});
            } else {
                faces.add({a, b, c, d});
            }
        }
    }

    face.shapeNames = syntheticShapeNames();
    const ShapeMaker maker(L, p);
    for (const std::string& name : face.shapeNames) {
        Positions shape = p;
        for (int j = 0; j < nv; ++j) {
            for (int i = 0; i < nu; ++i) {
                const std::uint32_t k = index(i, j);
                const Vertex vertex{i, j, p.row(k).transpose()};
                const Displacement move = maker.eval(name, vertex);
                Eigen::Vector3d q = vertex.p + move.d;
                if (move.slide) {
                    q.z() = L.surfaceZ(q.x(), q.y());
                }
                shape.row(k) = q.transpose();
            }
        }
        face.shapes.push_back(std::move(shape));
    }

    // Landmarks, all on vertices. Eye and mouth corners are the upper-edge vertices at the slits' ends.
    Landmarks& marks = face.landmarks;
    marks.units = options.units;
    const auto mark = [&](const char* name, std::uint32_t vertex) { marks.byName[name] = Landmark{vertex, {}}; };
    const Slit& rightEye = L.eyes[0];
    const Slit& leftEye = L.eyes[1];
    mark("right_eye_outer", index(rightEye.i0, rightEye.row + 1));
    mark("right_eye_inner", index(rightEye.i1, rightEye.row + 1));
    mark("left_eye_inner", index(leftEye.i0, leftEye.row + 1));
    mark("left_eye_outer", index(leftEye.i1, leftEye.row + 1));
    mark("right_upper_lid_center", index((rightEye.i0 + rightEye.i1) / 2, rightEye.row + 1));
    mark("right_lower_lid_center", index((rightEye.i0 + rightEye.i1) / 2, rightEye.row));
    mark("left_upper_lid_center", index((leftEye.i0 + leftEye.i1) / 2, leftEye.row + 1));
    mark("left_lower_lid_center", index((leftEye.i0 + leftEye.i1) / 2, leftEye.row));
    const int centre = L.cols / 2;
    mark("mouth_corner_right", index(L.mouth.i0, L.mouth.row + 1));
    mark("mouth_corner_left", index(L.mouth.i1, L.mouth.row + 1));
    mark("mouth_upper_inner_center", index(centre, L.mouth.row + 1));
    mark("mouth_lower_inner_center", index(centre, L.mouth.row));
    // The vermilion borders ~0.9 cm from the slit, the chin at its most forward point.
    const int lipRows = std::max(1, static_cast<int>(std::lround(0.9 / L.cell)));
    mark("upper_lip_top_center", index(centre, L.mouth.row + 1 + lipRows));
    mark("lower_lip_bottom_center", index(centre, std::max(0, L.mouth.row - lipRows)));
    int chinRow = 0;
    double chinDistance = std::numeric_limits<double>::infinity();
    for (int j = 0; j < nv; ++j) {
        const double distance = std::abs(p(index(centre, j), 1) - L.chinY);
        if (distance < chinDistance) {
            chinDistance = distance;
            chinRow = j;
        }
    }
    mark("chin", index(centre, chinRow));
    Eigen::Index noseTip = 0;
    p.col(2).maxCoeff(&noseTip);
    mark("nose_tip", static_cast<std::uint32_t>(noseTip));

    if (options.unitsPerCm != 1.0) {
        face.neutral.positions *= options.unitsPerCm;
        for (Positions& shape : face.shapes) {
            shape *= options.unitsPerCm;
        }
    }
    return face;
}

} // namespace facsmap
