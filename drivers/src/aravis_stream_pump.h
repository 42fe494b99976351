#pragma once
// The buffer pool's own thread: pops each filled buffer, copies the image out, pushes the
// buffer straight back to Aravis and hands the frame over the bounded queue. Nothing slow runs
// here (Aravis' rule: a slow consumer starves the pool and frames are lost as underruns).
// Thread-bound to whoever owns it (the camera's executor); it publishes its counters on the
// StreamStatsBoard, which any thread may read.

#include <atomic>
#include <cstdint>
#include <thread>

#include <arv.h>

#include "aravis_glib.h"
#include "aravis_stream_stats.h"
#include "camera_frame_queue.h"

namespace cup::drivers::aravis {

class StreamPump {
public:
    // Takes its own reference to `stream`; starts the thread at once.
    StreamPump(ArvStream* stream, CameraFrameQueue& queue, StreamStatsBoard& stats);
    // Stops and joins (within one pop timeout, 5 ms), then retires its counters.
    ~StreamPump();
    StreamPump(const StreamPump&) = delete;
    StreamPump& operator=(const StreamPump&) = delete;

private:
    void loop();
    void handOver(ArvBuffer* buffer);
    void refreshCounters();

    GObjectPtr<ArvStream> stream_;
    CameraFrameQueue& queue_;
    StreamStatsBoard& stats_;
    std::atomic<bool> stop_{false};
    std::uint64_t delivered_ = 0;  // pump thread only, then the destructor after the join
    std::thread thread_;
};

}  // namespace cup::drivers::aravis
