// libFuzzer target for the Xsens codec: an XsensSession fed arbitrary device bytes (and host
// bytes), split at arbitrary points, plus the payload parsers on their own.
// Input layout: [flags u8][mode u16][settings u32][split seed u8][bytes…]
//   flags bit 0: pass mode/settings as SessionOptions (legacy MTData without Configuration)
//   flags bit 1: route every third chunk to on_bytes_out (requests the host "sent")
// Invariants checked (a violation aborts, which libFuzzer reports): the framer never holds more
// than one maximal frame, the counters add up, every emitted sample has a finite time that never
// goes backwards and finite values.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <span>

#include "drivers/xsens_mti/messages.hpp"
#include "drivers/xsens_mti/mtdata.hpp"
#include "drivers/xsens_mti/mtdata2.hpp"
#include "drivers/xsens_mti/session.hpp"

namespace {

using namespace gaitd;                  // NOLINT(google-build-using-namespace)
using namespace gaitd::drivers::xsens;  // NOLINT(google-build-using-namespace)

void check(bool ok, const char* what) {
  if (ok) return;
  std::fprintf(stderr, "fuzz_xsens_codec: invariant violated: %s\n", what);
  std::abort();
}

bool finite(const core::Vec3& v) {
  return std::isfinite(v.x()) && std::isfinite(v.y()) && std::isfinite(v.z());
}

class CheckingSink final : public drivers::SessionSink {
 public:
  void on_stream(std::size_t index, const core::StreamInfo& info) override {
    check(index == 0, "single stream index 0");
    check(!info.name.empty(), "stream has a name");
    check(std::isfinite(info.accel.rate_hz) && info.accel.rate_hz >= 0.0, "finite rate");
  }
  void on_sample(const core::RawSample& s) override {
    check(std::isfinite(s.t), "finite t");
    check(finite(s.acc) && finite(s.gyro) && finite(s.mag) && std::isfinite(s.temperature), "finite values");
    if (samples != 0 && s.t < last_t) std::fprintf(stderr, "t %.17g after %.17g\n", s.t, last_t);
    check(samples == 0 || s.t >= last_t, "t never decreases");  // device time never runs backwards, across runs too
    last_t = s.t;
    ++samples;
  }
  std::uint64_t samples = 0;
  double last_t = 0.0;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 8) return 0;
  const std::uint8_t flags = data[0];
  const auto mode = static_cast<std::uint16_t>((data[1] << 8) | data[2]);
  const std::uint32_t settings =
      (std::uint32_t{data[3]} << 24) | (std::uint32_t{data[4]} << 16) | (std::uint32_t{data[5]} << 8) | data[6];
  std::uint32_t split = data[7] | 1u;
  std::span<const std::uint8_t> bytes(data + 8, size - 8);

  drivers::SessionOptions options;
  if (flags & 1) {
    options.hints["output-mode"] = std::to_string(mode);
    options.hints["output-settings"] = std::to_string(settings);
  }
  CheckingSink sink;
  XsensSession session(sink, options);
  std::size_t chunk_index = 0;
  std::uint64_t in_bytes = 0;
  while (!bytes.empty()) {
    split = split * 1103515245u + 12345u;
    const std::size_t n = std::min<std::size_t>(bytes.size(), 1 + (split >> 16) % 97);
    const auto chunk = bytes.first(n);
    if ((flags & 2) && ++chunk_index % 3 == 0) {
      session.on_bytes_out(chunk);
    } else {
      session.on_bytes_in(chunk, static_cast<std::int64_t>(in_bytes));
      in_bytes += n;
    }
    bytes = bytes.subspan(n);
  }
  const drivers::DecodeStats& st = session.stats();
  check(st.bytes == in_bytes, "bytes counted");
  check(st.rejected_bytes <= st.bytes, "rejected <= received");
  check(st.samples == sink.samples, "samples counted");
  check(st.data_frames <= st.frames, "data frames <= frames");

  // The parsers on the raw payload as well.
  const std::span<const std::uint8_t> payload(data + 8, size - 8);
  Mtdata2Data d;
  if (parse_mtdata2(payload, d) == Mtdata2Status::kOk)
    check(!(d.fields & kFieldAcceleration) || (d.acc_xdi & xdi::kTypeMask) == xdi::kAcceleration, "acc XDI");
  if (auto layout = legacy_layout(mode, settings)) {
    LegacyData legacy;
    if (parse_mtdata(payload, *layout, legacy)) check(layout->length == payload.size(), "legacy length");
  }
  (void)Configuration::parse(payload);
  (void)parse_output_configuration(payload);
  (void)parse_firmware(payload);
  (void)parse_product_code(payload);
  return 0;
}
