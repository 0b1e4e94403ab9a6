#include "triage/scheduler.h"

namespace triage {

Error TimeSliceScheduler::add(TimeSliceTask* task) {
  if (task == nullptr) return Error::InvalidArgument;
  if (count_ == kMaxTasks) return Error::SchedulerFull;
  tasks_[count_++] = task;
  return Error::Ok;
}

void TimeSliceScheduler::run_frame() {
  const uint64_t start = clock_.now_ns();
  const uint64_t deadline = start + slice_ns_;
  const SliceContext ctx(clock_, deadline);
  uint32_t steps = 0;
  const uint32_t n = count_;
  if (next_ >= n || ordered_) next_ = 0;
  // Each task steps at most once per frame; the first always does so that a frame
  // makes progress, the others only while the slice lasts.
  uint32_t visited = 0;
  uint32_t i = next_;
  while (visited < n) {
    if (steps > 0 && !ctx.has_time()) break;
    TimeSliceTask* t = tasks_[i];
    ++steps;
    ++visited;
    if (t->step(ctx) == TaskStatus::Done) tasks_[i] = nullptr;
    i = (i + 1) % n;
  }
  next_ = n ? i : 0;
  // Compact away finished tasks, keeping the rotation order.
  uint32_t w = 0;
  uint32_t new_next = 0;
  for (uint32_t r = 0; r < n; ++r) {
    if (r == next_) new_next = w;
    if (tasks_[r]) tasks_[w++] = tasks_[r];
  }
  for (uint32_t r = w; r < n; ++r) tasks_[r] = nullptr;
  count_ = w;
  next_ = w ? new_next % w : 0;

  const uint64_t spent = clock_.now_ns() - start;
  stats_.last_frame_ns = spent;
  if (spent > stats_.max_frame_ns) stats_.max_frame_ns = spent;
  if (spent > slice_ns_) ++stats_.overrun_frames;
  stats_.steps_last_frame = steps;
  ++stats_.frames;
}

}  // namespace triage
