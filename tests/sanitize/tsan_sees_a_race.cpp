// Self-check of `make test-tsan`: a deliberate data race between TBB tasks (an unsynchronised `+=` on a global).
// Run with the ThreadSanitizer oneTBB (build-tbb-tsan) it must give exactly this one report, naming
// `racy_sum`: the instrumented scheduler removes the false reports at task hand-offs without hiding the real
// races between tasks. Prints how many threads ran the loop (the check needs two).

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <cstdio>
#include <mutex>
#include <set>
#include <thread>

int racy_sum = 0;

int main() {
    std::mutex mutex;
    std::set<std::thread::id> threads;
    tbb::parallel_for(tbb::blocked_range<int>(0, 200, 1), [&](const tbb::blocked_range<int>& r) {
        {
            std::lock_guard<std::mutex> lock(mutex);
            threads.insert(std::this_thread::get_id());
        }
        for (int i = r.begin(); i < r.end(); ++i) {
            volatile double busy = 0.0;  // long enough for a second thread to join
            for (int k = 0; k < 20000; ++k) busy = busy + k;
            racy_sum += i;
        }
    });
    std::printf("threads %zu\n", threads.size());
    return 0;
}
