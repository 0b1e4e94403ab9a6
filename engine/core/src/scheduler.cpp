#include "triage/scheduler.h"

namespace triage {

Error TimeSliceScheduler::add(TimeSliceTask* task, uint32_t phases) {
  if (task == nullptr) return Error::InvalidArgument;
  if (count_ == kMaxTasks) return Error::SchedulerFull;
  phases_[count_] = phases;
  task_ns_[count_] = 0;
  tasks_[count_++] = task;
  return Error::Ok;
}

void TimeSliceScheduler::begin_frame() {
  spent_ns_ = 0;
  steps_ = 0;
  for (uint32_t i = 0; i < count_; ++i) task_ns_[i] = 0;
}

void TimeSliceScheduler::run(uint32_t phase) {
  const uint64_t start = clock_.now_ns();
  steps_ += step_tasks(phase, SliceContext(clock_, start + left_ns()));
  spent_ns_ += clock_.now_ns() - start;
}

void TimeSliceScheduler::run_until(uint32_t phase, uint64_t deadline_ns) {
  step_tasks(phase, SliceContext(clock_, deadline_ns));  // (neither the slice's time nor its steps)
}

uint32_t TimeSliceScheduler::step_tasks(uint32_t phase, const SliceContext& ctx) {
  const uint32_t n = count_;
  if (next_ >= n || ordered_) next_ = 0;
  // Each task of the phase steps at most once per run; the first always does so that a run
  // makes progress, the others only while the slice lasts.
  uint32_t steps = 0;
  uint32_t i = next_;
  running_phase_ = phase;
  for (uint32_t visited = 0; visited < n; ++visited, i = (i + 1) % n) {
    if (!(phases_[i] & phase)) continue;
    if (steps > 0 && !ctx.has_time()) break;
    ++steps;
    const uint64_t t0 = clock_.now_ns();
    if (tasks_[i]->step(ctx) == TaskStatus::Done) tasks_[i] = nullptr;
    task_ns_[i] += clock_.now_ns() - t0;
  }
  running_phase_ = 0;
  next_ = n ? i : 0;
  // Compact away finished tasks, keeping the rotation order.
  uint32_t w = 0;
  uint32_t new_next = 0;
  for (uint32_t r = 0; r < n; ++r) {
    if (r == next_) new_next = w;
    if (tasks_[r]) {
      tasks_[w] = tasks_[r];
      phases_[w] = phases_[r];
      task_ns_[w] = task_ns_[r];
      ++w;
    }
  }
  for (uint32_t r = w; r < n; ++r) tasks_[r] = nullptr;
  count_ = w;
  next_ = w ? new_next % w : 0;
  return steps;
}

void TimeSliceScheduler::end_frame() {
  stats_.last_frame_ns = spent_ns_;
  if (spent_ns_ > stats_.max_frame_ns) stats_.max_frame_ns = spent_ns_;
  if (spent_ns_ > slice_ns_) ++stats_.overrun_frames;
  stats_.steps_last_frame = steps_;
  ++stats_.frames;
}

void TimeSliceScheduler::run_frame() {
  begin_frame();
  run();
  end_frame();
}

uint64_t TimeSliceScheduler::task_ns(const TimeSliceTask* task) const {
  for (uint32_t i = 0; i < count_; ++i)
    if (tasks_[i] == task) return task_ns_[i];
  return 0;
}

}  // namespace triage
