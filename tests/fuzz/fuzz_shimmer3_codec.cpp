// libFuzzer target: the Shimmer3 session on arbitrary inquiry layouts and arbitrary bytes in both
// directions, cut at arbitrary points. Besides "no crash, no UB, bounded memory" (ASan) it checks
// invariants that must hold for any input:
//   - every sample names a stream the session announced, and per stream t never goes backwards;
//   - the counters add up (rejected bytes ≤ bytes, samples counted = samples seen);
//   - a raw stream (no host bytes) decodes identically whether fed whole or in the given pieces.
//
// Input: [flags] [n] [n channel ids] then chunks [tag] [len & 0x7F bytes]; tag bit 7 = host → device.
//   flags bit 0: 2-byte timestamps; bit 1: LSM303AHTR; bit 2: inquiry given as option (else the
//   stream must carry it); bit 3: the option inquiry omits its FF ack.
#include <cstdint>
#include <cstdlib>
#include <span>
#include <stdexcept>
#include <vector>

#include "drivers/shimmer3/hints.hpp"
#include "drivers/shimmer3/session.hpp"

namespace {

using gaitd::drivers::SessionOptions;
using gaitd::drivers::SessionSink;
using gaitd::drivers::shimmer3::Shimmer3Session;

struct CheckingSink final : SessionSink {
  std::vector<double> last_t;
  std::size_t streams = 0;
  std::uint64_t samples = 0;
  double sum = 0.0;  // a digest of the sample values, for the split comparison
  void on_stream(std::size_t index, const gaitd::core::StreamInfo&) override {
    if (index >= last_t.size()) last_t.resize(index + 1, -1.0);
    streams = last_t.size();
  }
  void on_sample(const gaitd::core::RawSample& s) override {
    if (s.stream >= streams) std::abort();  // a sample on a stream never announced
    if (s.t < last_t[s.stream]) std::abort();  // time went backwards
    last_t[s.stream] = s.t;
    ++samples;
    sum += s.acc.sum() + s.mag.sum() + s.gyro.sum() + s.t + s.lost_before;
  }
};

void check_counters(const Shimmer3Session& session, const CheckingSink& sink) {
  const auto& st = session.stats();
  if (st.rejected_bytes > st.bytes) std::abort();
  if (st.samples != sink.samples) std::abort();
  if (st.data_frames > st.frames) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 2) return 0;
  const std::uint8_t flags = data[0];
  const std::size_t n = data[1] % 64;
  if (size < 2 + n) return 0;
  SessionOptions options;
  options.hints["timestamp-bytes"] = std::to_string((flags & 1) ? 2 : 3);
  options.hints["imu"] = (flags & 2) ? "lsm303ahtr" : "lsm303dlhc";
  options.source = "fuzz";
  if (flags & 4) {
    std::vector<std::uint8_t> inquiry = {0xFF, 0x02, 0x40, 0x00, 0x90, 0x9B, 0x39, 0x08,
                                         static_cast<std::uint8_t>(n), 0x01};
    inquiry.insert(inquiry.end(), data + 2, data + 2 + n);
    if (flags & 8) inquiry.erase(inquiry.begin());
    options.hints["inquiry"] = gaitd::drivers::shimmer3::hex_text(inquiry);
  }
  const std::span<const std::uint8_t> chunks(data + 2 + n, size - 2 - n);

  CheckingSink sink;
  std::vector<std::uint8_t> device_bytes;
  bool host_spoke = false;
  try {
    Shimmer3Session session(sink, options);
    std::size_t pos = 0;
    while (pos < chunks.size()) {
      const std::uint8_t tag = chunks[pos++];
      const std::size_t len = std::min<std::size_t>(tag & 0x7F, chunks.size() - pos);
      const auto piece = chunks.subspan(pos, len);
      pos += len;
      if (tag & 0x80) {
        session.on_bytes_out(piece);
        host_spoke = true;
      } else {
        // No host clock (0), as in the whole-stream decode below: a real clock may overrule a
        // timestamp (TimestampUnwrapper::push), and the two decodes must see the same.
        session.on_bytes_in(piece, 0);
        device_bytes.insert(device_bytes.end(), piece.begin(), piece.end());
      }
      check_counters(session, sink);
    }
    if (!host_spoke) {
      // The same raw stream in one piece must decode to the same samples.
      CheckingSink whole_sink;
      Shimmer3Session whole(whole_sink, options);
      whole.on_bytes_in(device_bytes, 0);
      check_counters(whole, whole_sink);
      if (whole_sink.samples != sink.samples) std::abort();
      if (whole.stats().frames != session.stats().frames) std::abort();
      if (whole.stats().rejected_bytes != session.stats().rejected_bytes) std::abort();
      if (whole_sink.samples > 0 && !(whole_sink.sum == sink.sum)) std::abort();
    }
  } catch (const std::invalid_argument&) {
    // An option inquiry this driver cannot decode is refused at start-up (not a crash).
    return 0;
  }
  return 0;
}
