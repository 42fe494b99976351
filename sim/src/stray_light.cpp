#include "stray_light.h"

#include <algorithm>
#include <cmath>

namespace cup::sim {

void addStrayLightRamp(core::Image& photoelectrons, double rise, double direction) {
    const std::size_t rows = photoelectrons.height(), columns = photoelectrons.width();
    if (rise == 0 || rows == 0 || columns == 0) return;
    const double ux = std::cos(direction), uy = std::sin(direction);
    // Position along the direction, y up: u = x ux − row uy.
    const auto along = [&](double row, double column) { return column * ux - row * uy; };
    const double lastRow = static_cast<double>(rows - 1), lastColumn = static_cast<double>(columns - 1);
    const double corners[] = {along(0, 0), along(0, lastColumn), along(lastRow, 0),
                              along(lastRow, lastColumn)};
    const double low = *std::min_element(std::begin(corners), std::end(corners));
    const double high = *std::max_element(std::begin(corners), std::end(corners));
    const double span = high - low;
    if (span <= 0) return;
    for (std::size_t i = 0; i < rows; ++i) {
        float* row = photoelectrons.row(i);
        for (std::size_t j = 0; j < columns; ++j) {
            const double u = along(static_cast<double>(i), static_cast<double>(j));
            row[j] += static_cast<float>(rise * (u - low) / span);
        }
    }
}

}  // namespace cup::sim
