#pragma once
// A small value-or-error type for code that must not throw (device, transport, real-time paths).
// Error carries a stable machine code (used in protocol ERROR objects and exit codes) and a
// human message that names the place (file offset, port, config key).
#include <string>
#include <utility>
#include <variant>

namespace gaitd {

enum class Errc {
  kOk = 0,
  kInvalidArgument,  // caller passed something unusable (empty input, NaN, N too small)
  kOutOfRange,       // a value outside its documented range
  kNotAtRest,        // calibration window is not at rest
  kTimeout,          // a device or peer did not answer in time
  kIo,               // an operating-system I/O failure
  kProtocol,         // a peer spoke something we do not understand
  kCorrupt,          // a file or frame failed its checks
  kUnsupported,      // valid but not supported (firmware, format version)
  kNotFound,
  kBusy,
  kClosed,           // the other end went away
};

const char* errc_name(Errc code);

struct Error {
  Errc code = Errc::kOk;
  std::string message;
};

template <class T>
class Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}  // NOLINT(google-explicit-constructor)
  Expected(Error error) : v_(std::move(error)) {}  // NOLINT(google-explicit-constructor)

  bool has_value() const { return v_.index() == 0; }
  explicit operator bool() const { return has_value(); }
  T& value() { return std::get<0>(v_); }
  const T& value() const { return std::get<0>(v_); }
  T& operator*() { return value(); }
  const T& operator*() const { return value(); }
  T* operator->() { return &value(); }
  const T* operator->() const { return &value(); }
  const Error& error() const { return std::get<1>(v_); }

 private:
  std::variant<T, Error> v_;
};

template <>
class Expected<void> {
 public:
  Expected() = default;
  Expected(Error error) : error_(std::move(error)) {}  // NOLINT(google-explicit-constructor)
  bool has_value() const { return error_.code == Errc::kOk; }
  explicit operator bool() const { return has_value(); }
  const Error& error() const { return error_; }

 private:
  Error error_;
};

inline Error make_error(Errc code, std::string message) { return Error{code, std::move(message)}; }

}  // namespace gaitd
