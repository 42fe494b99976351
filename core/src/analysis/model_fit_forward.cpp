#include "analysis/model_fit_forward.h"

#include <algorithm>
#include <cmath>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "analysis/model_fit_temporal.h"

namespace cup::core::fit {

namespace {

bool isTemporal(int p) { return p >= kTemporalFirst && p < kTemporalFirst + kTemporalCount; }
bool isSpatial(int p) { return p >= kSpatialFirst && p < kSpatialFirst + kSpatialCount; }

// Below this an amplitude's derivative cannot be read off the model as (2·own + cross)/A.
constexpr double kTinyAmplitude = 1e-9;

}  // namespace

ForwardModel::ForwardModel(const ModelContext& context, const Image& mask, const Box& box,
                           int blurRadius, int threads)
    : context_(context),
      box_(box),
      blurRadius_(blurRadius),
      threads_(threads),
      workspace_{SpatialMaps(context, mask, box), {}, {}, {}, {}, {}} {
    // The kernels' span depends only on B, s and the blur radius, not on the parameters.
    const KernelSet probe = sweepKernels({}, context.frames, context.sweep, false);
    const int kernelFirst = probe.firstOffset - blurRadius;
    kernelTaps_ = static_cast<std::size_t>(probe.taps + 2 * blurRadius);
    accumulatorRows_ = box.rows + kernelTaps_ - 1;
    accumulatorRow0_ = static_cast<long>(box.row0) + kernelFirst;

    const long sensorRows = static_cast<long>(context.measurementHeight);
    const long firstRow = std::max(0L, accumulatorRow0_);
    const long endRow =
        std::min(sensorRows, accumulatorRow0_ + static_cast<long>(accumulatorRows_));
    const long firstCol = std::max(0L, static_cast<long>(box.col0) - blurRadius);
    const long endCol = std::min(static_cast<long>(context.sceneWidth),
                                 static_cast<long>(box.col0 + box.cols) + blurRadius);
    region_.row0 = static_cast<std::size_t>(firstRow);
    region_.col0 = static_cast<std::size_t>(firstCol);
    region_.rows = static_cast<std::size_t>(std::max(0L, endRow - firstRow));
    region_.cols = static_cast<std::size_t>(std::max(0L, endCol - firstCol));
    if (box.size() == 0) region_.rows = region_.cols = 0;
}

namespace {

// Columns [j0, j0 + W) of one output row of a fused row convolution, the sum in registers.
template <std::size_t W, typename T>
void convolveTile(const std::array<const T*, kTermCount>& in,
                  const std::array<const T*, kTermCount>& kernels, std::size_t used, long row,
                  long tLow, long tHigh, std::size_t cols, std::size_t j0, T* __restrict out) {
    T sum[W] = {};
    for (std::size_t u = 0; u < used; ++u) {
        for (long t = tLow; t <= tHigh; ++t) {
            const T kv = kernels[u][t];
            const T* __restrict src = in[u] + static_cast<std::size_t>(row - t) * cols + j0;
            for (std::size_t j = 0; j < W; ++j) sum[j] += kv * src[j];
        }
    }
    for (std::size_t j = 0; j < W; ++j) out[j0 + j] = sum[j];
}

}  // namespace

template <typename T>
void ForwardModel::rowConvolve(const std::array<const std::vector<T>*, kTermCount>& maps,
                               const std::array<const std::vector<double>*, kTermCount>& kernels,
                               std::vector<T>& accumulator) const {
    constexpr std::size_t kWide = 256 / sizeof(T);   // four 64-byte vectors
    constexpr std::size_t kNarrow = 64 / sizeof(T);  // one
    const std::size_t cols = box_.cols;
    const long boxRows = static_cast<long>(box_.rows);
    const long taps = static_cast<long>(kernelTaps_);
    accumulator.resize(accumulatorRows_ * cols);
    std::array<std::vector<T>, kTermCount> k;
    std::array<const T*, kTermCount> in{};
    std::array<const T*, kTermCount> kp{};
    std::size_t used = 0;
    for (std::size_t term = 0; term < kTermCount; ++term) {
        if (maps[term] == nullptr || kernels[term] == nullptr) continue;
        k[used].assign(kernels[term]->begin(), kernels[term]->end());
        kp[used] = k[used].data();
        in[used] = maps[term]->data();
        ++used;
    }
    const long firstRow = static_cast<long>(region_.row0) - accumulatorRow0_;
    const long endRow = firstRow + static_cast<long>(region_.rows);
    for (long ar = firstRow; ar < endRow; ++ar) {
        // Output row ar takes input row ar − t through tap t.
        const long tLow = std::max(0L, ar - (boxRows - 1));
        const long tHigh = std::min(taps - 1, ar);
        T* out = accumulator.data() + static_cast<std::size_t>(ar) * cols;
        std::size_t j0 = 0;
        for (; j0 + kWide <= cols; j0 += kWide) {
            convolveTile<kWide>(in, kp, used, ar, tLow, tHigh, cols, j0, out);
        }
        for (; j0 + kNarrow <= cols; j0 += kNarrow) {
            convolveTile<kNarrow>(in, kp, used, ar, tLow, tHigh, cols, j0, out);
        }
        if (j0 == cols) continue;
        if (cols >= kNarrow) {  // the last columns again, overlapping: same values, vectorised
            convolveTile<kNarrow>(in, kp, used, ar, tLow, tHigh, cols, cols - kNarrow, out);
        } else {
            for (std::size_t j = j0; j < cols; ++j) {
                T sum = 0;
                for (std::size_t u = 0; u < used; ++u) {
                    for (long t = tLow; t <= tHigh; ++t) {
                        sum += kp[u][t] * in[u][static_cast<std::size_t>(ar - t) * cols + j];
                    }
                }
                out[j] = sum;
            }
        }
    }
}

template <typename T>
void ForwardModel::columnBlur(const std::vector<T>& accumulator, const std::vector<double>& blur,
                              double* out, bool add) const {
    const long radius = blurRadius_;
    const long boxCols = static_cast<long>(box_.cols);
    const long regionCols = static_cast<long>(region_.cols);
    std::vector<T> row(region_.cols);
    std::vector<T> taps(blur.begin(), blur.end());
    for (std::size_t rr = 0; rr < region_.rows; ++rr) {
        const long ar = static_cast<long>(region_.row0 + rr) - accumulatorRow0_;
        const T* __restrict in = accumulator.data() + static_cast<std::size_t>(ar) * box_.cols;
        std::fill(row.begin(), row.end(), T(0));
        T* __restrict o = row.data();
        for (long d = -radius; d <= radius; ++d) {
            const T g = taps[static_cast<std::size_t>(d + radius)];
            // Box column jj lands on region column jj + shift.
            const long shift = static_cast<long>(box_.col0) + d - static_cast<long>(region_.col0);
            const long from = std::max(0L, -shift);
            const long to = std::min(boxCols, regionCols - shift);
            for (long jj = from; jj < to; ++jj) o[jj + shift] += g * in[jj];
        }
        double* target = out + rr * region_.cols;
        if (add) {
            for (std::size_t c = 0; c < region_.cols; ++c) target[c] += static_cast<double>(row[c]);
        } else {
            for (std::size_t c = 0; c < region_.cols; ++c) target[c] = static_cast<double>(row[c]);
        }
    }
}

void ForwardModel::compute(const ParamVector& params, double* model,
                           const std::array<double*, kParamCount>& derivatives) const {
    const std::size_t n = region_.size();
    std::fill(model, model + n, params[kBackground]);
    if (n == 0) {
        for (double* d : derivatives) {
            if (d != nullptr) std::fill(d, d + n, 0.0);
        }
        return;
    }

    bool temporal = false;
    bool spatial = false;
    std::vector<int> tasks;
    const bool amplitudesFromModel = std::abs(params[kAmplitude1]) > kTinyAmplitude &&
                                     std::abs(params[kAmplitude2]) > kTinyAmplitude;
    for (int p = 0; p < kParamCount; ++p) {
        double* d = derivatives[static_cast<std::size_t>(p)];
        if (d == nullptr) continue;
        if (p == kBackground) {
            std::fill(d, d + n, 1.0);
            continue;
        }
        const bool amplitude = p == kAmplitude1 || p == kAmplitude2;
        if (amplitude && amplitudesFromModel) continue;  // from the model's parts below
        temporal = temporal || isTemporal(p);
        spatial = spatial || isSpatial(p);
        tasks.push_back(p);
    }

    Workspace& ws = workspace_;
    ws.maps.update(params, spatial);
    const SpatialMaps& maps = ws.maps;
    const TemporalState state{params[kBeat], params[kPhase], params[kCentreT], params[kWidth],
                              context_.halfDelayPerBeat, context_.sech2Envelope};
    const KernelSet raw = sweepKernels(state, context_.frames, context_.sweep, temporal);
    const BlurKernel blur = blurKernel(params[kBlur], blurRadius_);
    const KernelSet kernels = blurKernels(raw, blur, false, temporal);

    // The model by parts (arm 1, arm 2, cross), which also give the amplitudes' derivatives:
    // the arms' terms are ∝ A², the cross term ∝ A1·A2.
    const auto& kv = kernels.value;
    rowConvolve<double>({&maps.map(kTermArm1), nullptr, nullptr, nullptr},
                        {&kv[kTermArm1], nullptr, nullptr, nullptr}, ws.parts[0]);
    rowConvolve<double>({nullptr, &maps.map(kTermArm2), nullptr, nullptr},
                        {nullptr, &kv[kTermArm2], nullptr, nullptr}, ws.parts[1]);
    rowConvolve<double>({nullptr, nullptr, &maps.map(kTermCos), &maps.map(kTermSin)},
                        {nullptr, nullptr, &kv[kTermCos], &kv[kTermSin]}, ws.parts[2]);
    const bool wantAmplitudes = amplitudesFromModel && (derivatives[kAmplitude1] != nullptr ||
                                                        derivatives[kAmplitude2] != nullptr);
    for (std::size_t part = 0; part < 3; ++part) {
        if (wantAmplitudes) {
            ws.blurredParts[part].resize(n);
            columnBlur(ws.parts[part], blur.value, ws.blurredParts[part].data(), false);
            for (std::size_t k = 0; k < n; ++k) model[k] += ws.blurredParts[part][k];
        } else {
            columnBlur(ws.parts[part], blur.value, model, true);
        }
    }
    if (wantAmplitudes) {
        const double a1 = params[kAmplitude1];
        const double a2 = params[kAmplitude2];
        const auto& [y1, y2, cross] = ws.blurredParts;
        if (double* d = derivatives[kAmplitude1]; d != nullptr) {
            for (std::size_t k = 0; k < n; ++k) d[k] = (2 * y1[k] + cross[k]) / a1;
        }
        if (double* d = derivatives[kAmplitude2]; d != nullptr) {
            for (std::size_t k = 0; k < n; ++k) d[k] = (2 * y2[k] + cross[k]) / a2;
        }
    }
    if (tasks.empty()) return;

    const bool needFloatMaps = temporal || derivatives[kBlur] != nullptr;
    if (needFloatMaps) {
        for (int term = 0; term < kTermCount; ++term) {
            auto& target = ws.floatMaps[static_cast<std::size_t>(term)];
            const std::vector<double>& source = maps.map(term);
            target.resize(source.size());
            std::copy(source.begin(), source.end(), target.begin());
        }
    }
    KernelSet blurDerivative;
    if (derivatives[kBlur] != nullptr) {
        blurDerivative = blurKernels(raw, blur, true, false);
        // The column part of σ's effect acts on the whole sweep.
        const auto from =
            static_cast<std::size_t>(static_cast<long>(region_.row0) - accumulatorRow0_) *
            box_.cols;
        const std::size_t to = from + region_.rows * box_.cols;
        for (std::size_t k = from; k < to; ++k) ws.parts[0][k] += ws.parts[1][k] + ws.parts[2][k];
    }
    // Scratch per thread, not per task: two threads need two sets, not sixteen (each set is a
    // few MB that would otherwise be allocated and first touched on every fit).
    const auto threads = static_cast<std::size_t>(threads_);
    if (ws.accumulators.size() < threads) {
        ws.accumulators.resize(threads);
        ws.derivativeMaps.resize(threads);
    }

    const int taskCount = static_cast<int>(tasks.size());
#pragma omp parallel for schedule(dynamic, 1) num_threads(threads_)
    for (int t = 0; t < taskCount; ++t) {
        const int p = tasks[static_cast<std::size_t>(t)];
#ifdef _OPENMP
        const auto slot = static_cast<std::size_t>(omp_get_thread_num());
#else
        const std::size_t slot = 0;
#endif
        double* out = derivatives[static_cast<std::size_t>(p)];
        std::vector<float>& accumulator = ws.accumulators[slot];
        std::array<const std::vector<float>*, kTermCount> sources{};
        std::array<const std::vector<double>*, kTermCount> taps{};
        if (isTemporal(p)) {
            const auto& dk = kernels.derivative[static_cast<std::size_t>(p - kTemporalFirst)];
            for (std::size_t term = 0; term < kTermCount; ++term) {
                const bool arm = term == kTermArm1 || term == kTermArm2;
                // The phase does not touch the arms' own terms, nor does q without τ0.
                if (arm && (p == kPhase || (p == kBeat && context_.halfDelayPerBeat == 0))) {
                    continue;
                }
                sources[term] = &ws.floatMaps[term];
                taps[term] = &dk[term];
            }
        } else if (isSpatial(p)) {
            auto& dm = ws.derivativeMaps[slot];
            std::array<bool, 4> touched{};
            maps.derivative(p, dm, touched);
            for (std::size_t term = 0; term < kTermCount; ++term) {
                if (!touched[term]) continue;
                sources[term] = &dm[term];
                taps[term] = &kv[term];
            }
        } else {  // kBlur: σ acts along rows (in the kernels) and along columns
            for (std::size_t term = 0; term < kTermCount; ++term) {
                sources[term] = &ws.floatMaps[term];
                taps[term] = &blurDerivative.value[term];
            }
        }
        rowConvolve<float>(sources, taps, accumulator);
        columnBlur(accumulator, blur.value, out, false);
        if (p == kBlur) columnBlur(ws.parts[0], blur.derivative, out, true);
    }
}

}  // namespace cup::core::fit
