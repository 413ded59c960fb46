#pragma once
// VulkanTest: a GoogleTest fixture sharing one validated Context per test suite (creating a device costs
// ~100 ms on lavapipe). Any validation warning or error reported during a test fails that test.

#include "facsmap/gpu/context.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <string>

namespace facsmap::test {

/// Options of a validated headless Context, optionally with a device selector.
inline ContextOptions validatedOptions(const std::string& device = "") {
    ContextOptions options;
    options.validation = true;
    options.device = device;
    return options;
}

class VulkanTest : public ::testing::Test {
  protected:
    static void SetUpTestSuite() {
        try {
            context_ = std::make_unique<Context>(validatedOptions());
        } catch (const std::exception& e) {
            creationError_ = e.what();
        }
    }
    static void TearDownTestSuite() { context_.reset(); }

    void SetUp() override {
        ASSERT_NE(context_, nullptr) << "Vulkan context with validation could not be created: " << creationError_;
        messagesBefore_ = context_->validationMessageCount();
    }
    void TearDown() override {
        if (context_ != nullptr) {
            EXPECT_EQ(context_->validationMessageCount(), messagesBefore_)
                << "validation reported: " << context_->lastValidationMessage();
        }
    }

    static const Context& ctx() { return *context_; }

  private:
    inline static std::unique_ptr<Context> context_;
    inline static std::string creationError_;
    std::size_t messagesBefore_ = 0;
};

} // namespace facsmap::test
