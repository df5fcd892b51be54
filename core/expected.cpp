#include "core/expected.hpp"

namespace gaitd {

const char* errc_name(Errc code) {
  switch (code) {
    case Errc::kOk: return "ok";
    case Errc::kInvalidArgument: return "invalid_argument";
    case Errc::kOutOfRange: return "out_of_range";
    case Errc::kNotAtRest: return "not_at_rest";
    case Errc::kTimeout: return "timeout";
    case Errc::kIo: return "io";
    case Errc::kProtocol: return "protocol";
    case Errc::kCorrupt: return "corrupt";
    case Errc::kUnsupported: return "unsupported";
    case Errc::kNotFound: return "not_found";
    case Errc::kBusy: return "busy";
    case Errc::kClosed: return "closed";
  }
  return "unknown";
}

}  // namespace gaitd
