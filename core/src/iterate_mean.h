#pragma once
// The mean of a solve's last estimates, kept as a running sum. Private to core (GAP, ADMM).

#include <cup/core/cube.h>

namespace cup::core::detail {

class IterateMean {
public:
    // Averages iterations `iterations − count` … `iterations − 1` (0-based); count ≤ 1 keeps
    // the last estimate as it is and holds no buffer. A cube too large for memory is an Error.
    static Expected<IterateMean> create(int count, int iterations, const CubeShape& shape);

    // The estimate after 0-based iteration `iteration`: summed when it is in the window.
    void add(int iteration, const Cube& x);
    // x ← the mean, once every iteration of the window was added: a solve stopped before its
    // end (cancelled, diverged) keeps its last estimate, since a mean over part of the window
    // would be a different estimator for every stopping point.
    void finish(Cube& x) const;

private:
    IterateMean(int count, int iterations, Cube sum);

    int count_;
    int first_;
    int added_ = 0;
    Cube sum_;
};

}  // namespace cup::core::detail
