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
};

// Called from the working thread; must be cheap. Returning normally continues the work.
using ProgressCallback = std::function<void(const Progress&)>;

}  // namespace brdfkit
