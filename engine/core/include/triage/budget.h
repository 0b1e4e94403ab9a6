// A budget is data with a name, a limit, what is used and the peak (STYLE.md §3).
// Every take is checked; a take that does not fit returns the budget's own named error
// and changes nothing.
#pragma once

#include <cstdint>

#include "triage/assert.h"
#include "triage/error.h"

namespace triage {

class Budget {
 public:
  Budget() = default;
  Budget(const char* name, uint64_t limit, Error full_error)
      : name_(name), limit_(limit), full_error_(full_error) {}

  [[nodiscard]] Error take(uint64_t amount) {
    if (amount > limit_ - used_) return full_error_;  // used_ <= limit_ always holds
    used_ += amount;
    if (used_ > peak_) peak_ = used_;
    return Error::Ok;
  }

  bool fits(uint64_t amount) const { return amount <= limit_ - used_; }

  // Giving back more than was taken is a bug in the caller's bookkeeping: an invariant.
  void give(uint64_t amount) {
    TRIAGE_ASSERT(amount <= used_, "budget given back more than was taken");
    used_ -= amount <= used_ ? amount : used_;
  }

  // Per-frame budgets (uploads) restart each frame; the peak is kept.
  void reset_use() { used_ = 0; }
  void reset_peak() { peak_ = used_; }

  const char* name() const { return name_; }
  uint64_t limit() const { return limit_; }
  uint64_t used() const { return used_; }
  uint64_t peak() const { return peak_; }
  uint64_t remaining() const { return limit_ - used_; }
  Error full_error() const { return full_error_; }

 private:
  const char* name_ = "unnamed";
  uint64_t limit_ = 0;
  uint64_t used_ = 0;
  uint64_t peak_ = 0;
  Error full_error_ = Error::BudgetExceeded;
};

}  // namespace triage
