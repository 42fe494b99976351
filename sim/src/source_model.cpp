#include "source_model.h"

#include <cmath>
#include <cstdlib>
#include <numbers>

#include "parallel_policy.h"

namespace cup::sim {

namespace {

struct Complex {
    double re;
    double im;
};

// The optics stretched the round beam by (1 + ε) along the axis; this maps a pixel back to
// where it sat in the round beam (an area-preserving linear map).
class EllipticalFrame {
public:
    explicit EllipticalFrame(const BeamShape& shape)
        : cosAxis_(std::cos(shape.axis)),
          sinAxis_(std::sin(shape.axis)),
          stretch_(1.0 + shape.ellipticity) {}

    // (x, y) with y up → the round beam's (x, y).
    Complex toRound(double x, double y) const {
        const double along = (x * cosAxis_ + y * sinAxis_) / stretch_;
        const double across = (-x * sinAxis_ + y * cosAxis_) * stretch_;
        return {along * cosAxis_ - across * sinAxis_, along * sinAxis_ + across * cosAxis_};
    }

private:
    double cosAxis_;
    double sinAxis_;
    double stretch_;
};

// Eq. 2 with its phase, E_l(r) e^{i l θ} = norm · ((x ± i y) √2 / w)^|l| · e^{−r²/w²} (+ for
// l ≥ 0): no trigonometry or powers of r per pixel.
class VortexField {
public:
    explicit VortexField(const ArmGeometry& arm)
        : order_(std::abs(arm.charge)),
          conjugate_(arm.charge < 0),
          scale_(std::numbers::sqrt2 / arm.radiusPx),
          inverseRadius2_(1.0 / (arm.radiusPx * arm.radiusPx)),
          amplitude_(arm.amplitude *
                     std::sqrt(2.0 / (std::numbers::pi * std::tgamma(order_ + 1.0))) /
                     arm.radiusPx),
          curvature_(arm.curvature) {}

    // Complex products written out: std::complex's operator* checks for infinities (a call
    // per product), and this is the innermost loop of a shot.
    Complex at(Complex p) const {
        const Complex flat = flatAt(p);
        if (curvature_ == 0) return flat;
        const double bend = curvature_ * (p.re * p.re + p.im * p.im) * inverseRadius2_;
        const double c = std::cos(bend), s = std::sin(bend);
        return {flat.re * c - flat.im * s, flat.re * s + flat.im * c};
    }

private:
    Complex flatAt(Complex p) const {
        const double zr = p.re * scale_, zi = (conjugate_ ? -p.im : p.im) * scale_;
        double re = 1, im = 0;
        for (int k = 0; k < order_; ++k) {
            const double next = re * zr - im * zi;
            im = re * zi + im * zr;
            re = next;
        }
        const double envelope =
            amplitude_ * std::exp(-(p.re * p.re + p.im * p.im) * inverseRadius2_);
        return {envelope * re, envelope * im};
    }

    int order_;
    bool conjugate_;
    double scale_;
    double inverseRadius2_;
    double amplitude_;  // the arm's amplitude × eq. 2's normalisation sqrt(2 / (π |l|!)) / w
    double curvature_;
};

}  // namespace

LightSpringBasis lightSpringBasis(const ArmGeometry& arm1, const ArmGeometry& arm2,
                                  const core::Image& mask) {
    const std::size_t h = mask.height(), w = mask.width();
    LightSpringBasis basis{core::Image(h, w), core::Image(h, w), core::Image(h, w),
                           core::Image(h, w)};
    const EllipticalFrame frame1(arm1.shape), frame2(arm2.shape);
    const VortexField field1(arm1), field2(arm2);
    const auto rows = static_cast<std::ptrdiff_t>(h);
    const bool threaded = h * w >= kMinWorkForThreads;
#pragma omp parallel for schedule(static) if (threaded)
    for (std::ptrdiff_t row = 0; row < rows; ++row) {
        const auto i = static_cast<std::size_t>(row);
        const double fi = static_cast<double>(i);
        for (std::size_t j = 0; j < w; ++j) {
            const double fj = static_cast<double>(j);
            // Rows grow downward; the physics frame has y up.
            const Complex f1 =
                field1.at(frame1.toRound(fj - arm1.centreColumn, -(fi - arm1.centreRow)));
            const Complex f2 =
                field2.at(frame2.toRound(fj - arm2.centreColumn, -(fi - arm2.centreRow)));
            // |f1 + f2|² = |f1|² + |f2|² + 2 Re(f1 f2*), with arg(f1 f2*) = ψ.
            const double beatRe = 2 * (f1.re * f2.re + f1.im * f2.im);
            const double beatIm = 2 * (f1.im * f2.re - f1.re * f2.im);
            const double m = mask.at(i, j);
            basis.arm1.at(i, j) = static_cast<float>(m * (f1.re * f1.re + f1.im * f1.im));
            basis.arm2.at(i, j) = static_cast<float>(m * (f2.re * f2.re + f2.im * f2.im));
            basis.beatCos.at(i, j) = static_cast<float>(m * beatRe);
            basis.beatSin.at(i, j) = static_cast<float>(m * beatIm);
        }
    }
    return basis;
}

namespace {

// The field envelope at t: exp(−2 ln2 t²/τ²) or sech(t/T0), each of intensity FWHM τ
// (sech²(x) = 1/2 at x = acosh √2 = ln(1 + √2)).
double fieldEnvelope(EnvelopeShape shape, double tau, double t) {
    if (shape == EnvelopeShape::kSech2) {
        const double t0 = tau / (2.0 * std::log(1.0 + std::numbers::sqrt2));
        return 1.0 / std::cosh(t / t0);
    }
    return std::exp(-2.0 * std::numbers::ln2 * t * t / (tau * tau));
}

}  // namespace

std::array<double, 4> PulseTiming::weights(double t) const {
    const double a1 = fieldEnvelope(envelope, tau, t - pulseCentre + delay / 2);
    const double a2 = fieldEnvelope(envelope, tau, t - pulseCentre - delay / 2);
    const double c = beat * (t - pulseCentre) + phase;
    return {a1 * a1, a2 * a2, a1 * a2 * std::cos(c), a1 * a2 * std::sin(c)};
}

}  // namespace cup::sim
