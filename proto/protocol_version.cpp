#include "proto/protocol_version.hpp"

#include "gaitd_version.hpp"

namespace gaitd::proto {

const char* release() { return gaitd::kRelease; }

}  // namespace gaitd::proto
