// main() of the umockdev-backed transport tests. umockdev works by LD_PRELOAD, which must be in
// place when the process starts, so a test binary started plainly (by ctest or by hand) re-executes
// itself with the preload set, as umockdev-wrapper does, but with the test's modem-line shim ahead
// of libumockdev-preload (modem_line_shim.c says why). Without umockdev the tests skip (exit 77).
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <gtest/gtest.h>
#include <sstream>
#include <string>
#include <unistd.h>

namespace {

bool on_path(const char* program) {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path != nullptr ? path : "/usr/bin:/bin");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (!dir.empty() && ::access((std::filesystem::path(dir) / program).c_str(), X_OK) == 0) return true;
  }
  return false;
}

}  // namespace

int main(int argc, char** argv) {
  const char* preload = std::getenv("LD_PRELOAD");
  if (preload == nullptr || std::strstr(preload, "libumockdev-preload") == nullptr) {
    if (!on_path("umockdev-run")) {
      std::printf("SKIP: umockdev is not installed (Debian package umockdev, umockdev-run not on PATH)\n");
      return 77;
    }
    std::string value = std::string(GAITD_MODEM_LINE_SHIM) + ":libumockdev-preload.so.0";
    if (preload != nullptr && *preload != '\0') value += std::string(":") + preload;
    ::setenv("LD_PRELOAD", value.c_str(), 1);
    // ASan insists on being first in the library list; with preloads it cannot be (STYLE.md).
    std::string asan = std::getenv("ASAN_OPTIONS") != nullptr ? std::getenv("ASAN_OPTIONS") : "";
    if (asan.find("verify_asan_link_order") == std::string::npos) {
      if (!asan.empty()) asan += ':';
      asan += "verify_asan_link_order=0";
      ::setenv("ASAN_OPTIONS", asan.c_str(), 1);
    }
    ::execv("/proc/self/exe", argv);
    std::perror("re-executing under the umockdev preload");
    return 1;
  }
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
