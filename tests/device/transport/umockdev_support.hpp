#pragma once
// A fresh umockdev test bed per test, and the data files of tests/data/umockdev.
#include <gtest/gtest.h>
#include <string>
#include <umockdev.h>

namespace gaitd::testing {

class UmockdevTest : public ::testing::Test {
 protected:
  void SetUp() override {
    testbed_ = umockdev_testbed_new();
    ASSERT_TRUE(umockdev_in_mock_environment()) << "the umockdev preload is not active";
  }
  void TearDown() override {
    if (testbed_ != nullptr) g_object_unref(testbed_);
  }

  static std::string data_file(const std::string& name) {
    return std::string(GAITD_SOURCE_DIR_FOR_TESTS) + "/tests/data/umockdev/" + name;
  }
  void add_devices(const std::string& name) {
    GError* error = nullptr;
    const bool ok = umockdev_testbed_add_from_file(testbed_, data_file(name).c_str(), &error);
    ASSERT_TRUE(ok) << name << ": " << (error != nullptr ? error->message : "?");
  }
  void add_devices_from_string(const std::string& description) {
    GError* error = nullptr;
    const bool ok = umockdev_testbed_add_from_string(testbed_, description.c_str(), &error);
    ASSERT_TRUE(ok) << (error != nullptr ? error->message : "?");
  }
  std::string root_dir() const {
    gchar* root = umockdev_testbed_get_root_dir(testbed_);
    std::string text = root;
    g_free(root);
    return text;
  }

  UMockdevTestbed* testbed_ = nullptr;
};

}  // namespace gaitd::testing
