// progress.h — long work reports progress through a callback; the CLI draws the bar.
#pragma once
#include <cstdint>
#include <functional>
#include <string_view>

namespace brdfkit {

struct Progress {
    std::string_view stage;  // what is being done, e.g. "resampling MERL"
    int64_t done = 0;
    int64_t total = 0;       // 0 when unknown
    // Seconds on the work's own clock (a simulator's virtual time); < 0: the bar uses wall time.
    double elapsed_s = -1;
    // `done` when this run started (a resumed run's ETA counts only its own pace).
    int64_t resumed_from = 0;
};

// Called from the working thread; must be cheap. Returning normally continues the work.
using ProgressCallback = std::function<void(const Progress&)>;

}  // namespace brdfkit
