#pragma once
// The displacement estimators of METHODS.md, by name.
#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

namespace gaitd::core {

enum class Method : std::uint8_t { kCms, kLri, kLra, kMsi, kOfi, kDdi };
inline constexpr std::size_t kMethodCount = 6;
inline constexpr std::array<Method, kMethodCount> kAllMethods = {Method::kCms, Method::kLri, Method::kLra,
                                                                 Method::kMsi, Method::kOfi, Method::kDdi};

constexpr std::string_view method_name(Method m) {
  constexpr std::array<std::string_view, kMethodCount> kNames = {"cms", "lri", "lra", "msi", "ofi", "ddi"};
  return kNames[static_cast<std::size_t>(m)];
}

constexpr std::optional<Method> parse_method(std::string_view s) {
  for (Method m : kAllMethods)
    if (method_name(m) == s) return m;
  return std::nullopt;
}

// A set of methods as a bit mask (bit i = Method i).
class MethodSet {
 public:
  constexpr MethodSet() = default;
  static constexpr MethodSet all() { return MethodSet((1u << kMethodCount) - 1); }
  constexpr bool contains(Method m) const { return (bits_ >> static_cast<unsigned>(m)) & 1u; }
  constexpr void insert(Method m) { bits_ |= 1u << static_cast<unsigned>(m); }
  constexpr bool empty() const { return bits_ == 0; }
  constexpr std::uint8_t bits() const { return bits_; }
  constexpr bool operator==(const MethodSet&) const = default;

 private:
  constexpr explicit MethodSet(std::uint8_t bits) : bits_(bits) {}
  std::uint8_t bits_ = 0;
};

}  // namespace gaitd::core
