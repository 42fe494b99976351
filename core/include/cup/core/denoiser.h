#pragma once
// A denoiser for plug-and-play solvers: v ← D_σ(x), in place. Implementations hold scratch
// buffers, so one instance is thread-bound (one solver at a time); create one per solver.

#include <string>

#include <cup/core/cube.h>

namespace cup::core {

class Denoiser {
public:
    virtual ~Denoiser() = default;
    virtual std::string name() const = 0;
    // `strength`: the noise level σ (for a CNN) or the regularisation weight (for TV), in the
    // units of the cube's values.
    virtual Status denoise(Cube& x, float strength) = 0;
    // A solve begins: a denoiser whose calls form a sequence (ViewCyclingDenoiser) restarts
    // it, so that a reconstruction does not depend on the ones before it.
    virtual void startSolve() {}
};

}  // namespace cup::core
