// Dihedral views of a cube and the denoiser that cycles through them.
#include <cup/core/view_cycling_denoiser.h>

namespace cup::core {

namespace {

struct ViewIndex {
    std::size_t row;
    std::size_t column;
};

// Where pixel (i, j) of an h × w frame lands in `view`, whose shape is `viewH` × `viewW`.
ViewIndex viewIndex(std::size_t i, std::size_t j, int view, std::size_t viewH, std::size_t viewW) {
    std::size_t r = (view & 4) ? j : i;
    std::size_t c = (view & 4) ? i : j;
    if (view & 2) r = viewH - 1 - r;
    if (view & 1) c = viewW - 1 - c;
    return {r, c};
}

CubeShape viewShape(const CubeShape& shape, int view) {
    return (view & 4) ? CubeShape{shape.frames, shape.width, shape.height} : shape;
}

// Copies between `x` and its view, in the direction `toViewed` says.
void mapView(const Cube& from, Cube& to, int view, bool toViewed) {
    const Cube& original = toViewed ? from : to;
    const Cube& viewed = toViewed ? to : from;
    const std::size_t h = original.height(), w = original.width();
    const std::size_t vh = viewed.height(), vw = viewed.width();
    for (std::size_t b = 0; b < original.frames(); ++b) {
        for (std::size_t i = 0; i < h; ++i) {
            for (std::size_t j = 0; j < w; ++j) {
                const ViewIndex v = viewIndex(i, j, view, vh, vw);
                if (toViewed) {
                    to.at(b, v.row, v.column) = from.at(b, i, j);
                } else {
                    to.at(b, i, j) = from.at(b, v.row, v.column);
                }
            }
        }
    }
}

}  // namespace

void toView(const Cube& x, int view, Cube& out) {
    const CubeShape shape = viewShape(x.shape(), view);
    if (out.shape() != shape) out = Cube(shape.frames, shape.height, shape.width);
    mapView(x, out, view, true);
}

void fromView(const Cube& viewed, int view, Cube& x) { mapView(viewed, x, view, false); }

ViewCyclingDenoiser::ViewCyclingDenoiser(std::unique_ptr<Denoiser> inner)
    : inner_(std::move(inner)) {}

void ViewCyclingDenoiser::startSolve() {
    next_ = 0;
    inner_->startSolve();
}

Status ViewCyclingDenoiser::denoise(Cube& x, float strength) {
    const int view = next_;
    next_ = (next_ + 1) % kDihedralViews;
    if (view == 0) return inner_->denoise(x, strength);
    toView(x, view, scratch_);
    CUP_TRY(inner_->denoise(scratch_, strength));
    fromView(scratch_, view, x);
    return ok();
}

}  // namespace cup::core
