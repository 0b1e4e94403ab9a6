// Time source injected into the engine core, which makes no OS calls itself. The platform
// layer supplies the monotonic clock (platform/clock.h); tests supply a fake one.
#pragma once

#include <cstdint>

namespace triage {

struct Clock {
  using NowFn = uint64_t (*)(void* user);
  NowFn fn = nullptr;
  void* user = nullptr;
  uint64_t now_ns() const { return fn ? fn(user) : 0; }
};

}  // namespace triage
