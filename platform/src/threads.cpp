#include "triage/platform/threads.h"

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <thread>
#include <vector>

namespace triage::platform {

bool make_background_thread() {
  sched_param p{};
  p.sched_priority = 0;
  const bool batch = pthread_setschedparam(pthread_self(), SCHED_BATCH, &p) == 0;
  const bool nice = setpriority(PRIO_PROCESS, id_t(syscall(SYS_gettid)), 10) == 0;
  return batch && nice;
}

namespace {
std::atomic<unsigned> g_worker_override{0};
}  // namespace

void set_worker_count(unsigned n) { g_worker_override.store(n, std::memory_order_relaxed); }

unsigned worker_count() {
  if (const unsigned n = g_worker_override.load(std::memory_order_relaxed)) return n;
  if (const char* v = std::getenv("TRIAGE_THREADS")) {
    const long n = std::strtol(v, nullptr, 10);
    if (n >= 1 && n <= 256) return unsigned(n);
  }
  return std::max(1u, std::thread::hardware_concurrency());
}

namespace {
void run(void*, size_t n, void (*fn)(void*, size_t, size_t), void* ctx) {
  const unsigned workers = worker_count();
  if (workers <= 1 || n < 2) {
    fn(ctx, 0, n);
    return;
  }
  // Small chunks taken in turn from a shared counter keep the threads balanced when the cost
  // varies along the range (a block of expensive items lands on whichever thread is free).
  const size_t chunks = std::min(n, size_t(workers) * 64);
  const size_t chunk = (n + chunks - 1) / chunks;
  std::atomic<size_t> next{0};
  std::vector<std::thread> threads;
  threads.reserve(workers - 1);
  auto work = [&](unsigned) {
    for (size_t c; (c = next.fetch_add(1, std::memory_order_relaxed)) * chunk < n;)
      fn(ctx, c * chunk, std::min(n, (c + 1) * chunk));
  };
  for (unsigned w = 1; w < workers; ++w) threads.emplace_back(work, w);
  work(0);
  for (std::thread& t : threads) t.join();
}
}  // namespace

ParallelFor parallel_for() { return ParallelFor{&run, nullptr}; }

}  // namespace triage::platform
