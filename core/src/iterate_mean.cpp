#include "iterate_mean.h"

#include <algorithm>

namespace cup::core::detail {

Expected<IterateMean> IterateMean::create(int count, int iterations, const CubeShape& shape) {
    count = std::clamp(count, 0, iterations);
    if (count <= 1) return IterateMean(count, iterations, Cube{});
    auto sum = Cube::create(shape);
    if (!sum) return fail(std::move(sum).error());
    return IterateMean(count, iterations, std::move(*sum));
}

IterateMean::IterateMean(int count, int iterations, Cube sum)
    : count_(count), first_(iterations - count), sum_(std::move(sum)) {}

void IterateMean::add(int iteration, const Cube& x) {
    if (count_ <= 1 || iteration < first_) return;
    float* s = sum_.data();
    const float* v = x.data();
    const std::size_t n = sum_.size();
#pragma omp parallel for simd schedule(static)
    for (std::size_t p = 0; p < n; ++p) s[p] += v[p];
    ++added_;
}

void IterateMean::finish(Cube& x) const {
    if (count_ <= 1 || added_ != count_) return;
    const float* s = sum_.data();
    float* v = x.data();
    const float inverse = 1.0f / static_cast<float>(count_);
    const std::size_t n = sum_.size();
#pragma omp parallel for simd schedule(static)
    for (std::size_t p = 0; p < n; ++p) v[p] = s[p] * inverse;
}

}  // namespace cup::core::detail
