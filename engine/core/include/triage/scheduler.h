// Time-slice scheduler: the per-frame work of the resource allocator (ID-map treatment,
// metrics, allocation, uploads, environment-map refresh; paper §5.2.4, METHOD.md §2
// "Amortise") is cut into bounded steps that resume next frame. Each frame the scheduler gives
// its tasks at most `slice_ns` between them — over one run, or several at points of the frame
// (phases: before the draws, after them) that share the one slice — and measures what they
// and each task really took.
#pragma once

#include <cstdint>

#include "triage/clock.h"
#include "triage/error.h"

namespace triage {

// What a task sees during its step.
class SliceContext {
 public:
  SliceContext(const Clock& clock, uint64_t deadline_ns) : clock_(clock), deadline_ns_(deadline_ns) {}
  bool has_time() const { return clock_.now_ns() < deadline_ns_; }
  uint64_t now_ns() const { return clock_.now_ns(); }
  uint64_t deadline_ns() const { return deadline_ns_; }

 private:
  const Clock& clock_;
  uint64_t deadline_ns_;
};

enum class TaskStatus : uint8_t { Continue, Done };

// A task does bounded units of work while `ctx.has_time()` and returns Continue to be
// resumed next frame, Done when finished. A task must do at least one unit per step so
// that progress is guaranteed even when a single unit is longer than the slice.
class TimeSliceTask {
 public:
  virtual ~TimeSliceTask() = default;
  virtual TaskStatus step(const SliceContext& ctx) = 0;
};

struct SchedulerStats {
  uint64_t last_frame_ns = 0;   // time the tasks took in the last frame
  uint64_t max_frame_ns = 0;    // worst frame so far
  uint64_t overrun_frames = 0;  // frames whose tasks went past the slice (a unit too long)
  uint64_t frames = 0;
  uint32_t steps_last_frame = 0;
};

// Phases of a frame a task runs in (a mask): every task is registered with its own.
constexpr uint32_t kPhaseAll = ~0u;

class TimeSliceScheduler {
 public:
  static constexpr uint32_t kMaxTasks = 16;

  // `ordered`: every frame starts from the first task (a pipeline whose later tasks use what
  // the earlier produce); otherwise round robin, each frame from where the last stopped.
  void init(Clock clock, uint64_t slice_ns, bool ordered = false) {
    clock_ = clock;
    slice_ns_ = slice_ns;
    ordered_ = ordered;
  }

  // Registers a task (owned by the caller) to run from the next frame on, in the phases of
  // `phases` (a mask of the caller's phase bits).
  [[nodiscard]] Error add(TimeSliceTask* task, uint32_t phases = kPhaseAll);
  // One frame in several runs: begin_frame(), run(phase) at each point of the frame, then
  // end_frame(). Each run steps the tasks of that phase, round robin from where the last run
  // stopped (ordered: from the first), each at most once, until the slice — what the frame's
  // runs so far have not spent of it — is used; the run's first task always steps (progress).
  // Finished tasks are dropped.
  void begin_frame();
  void run(uint32_t phase = kPhaseAll);
  // A run outside the frame's slice, with its own deadline (the loop's wait between frames,
  // time the caller gave): its time is not spent from the slice (the caller measures it).
  void run_until(uint32_t phase, uint64_t deadline_ns);
  void end_frame();
  // begin_frame(); run(); end_frame().
  void run_frame();
  // What this frame's runs have left of the slice.
  uint64_t left_ns() const { return spent_ns_ < slice_ns_ ? slice_ns_ - spent_ns_ : 0; }
  // The time `task` took in this frame's runs so far (between end_frame() and the next
  // begin_frame(): in the whole frame); 0 for a task not registered, finished, or not stepped.
  uint64_t task_ns(const TimeSliceTask* task) const;

  // The phase of the run stepping the tasks now (for a task that acts by where in the frame it
  // runs); 0 outside a run.
  uint32_t running_phase() const { return running_phase_; }

  uint32_t active_tasks() const { return count_; }
  const SchedulerStats& stats() const { return stats_; }
  uint64_t slice_ns() const { return slice_ns_; }

 private:
  Clock clock_{};
  uint64_t slice_ns_ = 0;
  bool ordered_ = false;
  TimeSliceTask* tasks_[kMaxTasks] = {};
  uint32_t phases_[kMaxTasks] = {};
  uint64_t task_ns_[kMaxTasks] = {};  // this frame's, by task slot
  uint32_t steps_ = 0;
  uint64_t spent_ns_ = 0;  // this frame's runs so far
  // Steps the tasks of `phase` until `ctx`'s deadline (the first always); the steps taken.
  uint32_t step_tasks(uint32_t phase, const SliceContext& ctx);
  uint32_t count_ = 0;
  uint32_t next_ = 0;
  uint32_t running_phase_ = 0;
  SchedulerStats stats_{};
};

}  // namespace triage
