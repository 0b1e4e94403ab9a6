// A test suite on one headless GLES 3 context, made once per suite (each test process runs one
// case under ctest): derive a suite's fixture from it. A case fails at once, naming why, where
// the machine has no context.
#pragma once

#include <gtest/gtest.h>

#include <string>

#include "triage/error.h"
#include "triage/platform/egl_context.h"

namespace triage::test {

class GlSuite : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    gl_ = new platform::HeadlessGl();
    detail_.clear();
    error_ = gl_->create(&detail_);
  }
  static void TearDownTestSuite() {
    delete gl_;
    gl_ = nullptr;
  }
  void SetUp() override {
    ASSERT_EQ(error_, Error::Ok) << "no headless GLES 3 context: " << error_name(error_) << " " << detail_
                                 << " (Mesa's libegl-mesa0 and libgl1-mesa-dri provide llvmpipe)";
  }
  static inline platform::HeadlessGl* gl_ = nullptr;
  static inline Error error_ = Error::Ok;
  static inline std::string detail_;
};

}  // namespace triage::test
