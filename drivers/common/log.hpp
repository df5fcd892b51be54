#pragma once
// The logger a family's driver writes to: the component the daemon registered under the family's
// registry name (DriverFactory::logger, [log] components), or spdlog's default one where nobody
// registered it (tests, gaitctl).
#include <memory>
#include <spdlog/spdlog.h>
#include <string>
#include <string_view>

namespace gaitd::drivers {

inline std::shared_ptr<spdlog::logger> component_logger(std::string_view component) {
  if (auto existing = spdlog::get(std::string(component))) return existing;
  return spdlog::default_logger();
}

}  // namespace gaitd::drivers
