// parse_port: the one syntax of a `port` value (docs/devices/ports.md "What goes in port"), every
// accepted form and every refusal with its exact message; parse_emulated_port: what follows emulate:.
#include <gtest/gtest.h>
#include <string>
#include <utility>
#include <vector>

#include "drivers/transport/port.hpp"

namespace gaitd::drivers {
namespace {

using Kind = PortSpec::Kind;

struct Accepted {
  const char* text;
  Kind kind;
  const char* what;  // path, usb text or scenario
  const char* options = "";
};

TEST(PortSyntax, AcceptsEachForm) {
  const Accepted cases[] = {
      {"auto", Kind::kAuto, ""},
      {"/dev/ttyUSB0", Kind::kPath, "/dev/ttyUSB0"},
      {"/dev/serial/by-id/usb-Xsens_MTi-G-700-if00-port0", Kind::kPath,
       "/dev/serial/by-id/usb-Xsens_MTi-G-700-if00-port0"},
      {"/", Kind::kPath, "/"},
      {"usb:2639:0017", Kind::kUsb, "usb:2639:0017"},
      {"usb:0403:D388:XSUAB12C", Kind::kUsb, "usb:0403:d388:XSUAB12C"},  // ids in either case, serial as written
      {"usb:2639:0017:03700123", Kind::kUsb, "usb:2639:0017:03700123"},
      {"emulate:paper", Kind::kEmulate, "paper"},
      {"emulate:walk:shank:bouts=2,model=mti-100", Kind::kEmulate, "walk:shank:bouts=2", "model=mti-100"},
      {"emulate:paper:exp3,model=shimmer3-ls,seed=4", Kind::kEmulate, "paper:exp3", "model=shimmer3-ls,seed=4"},
  };
  for (const Accepted& c : cases) {
    SCOPED_TRACE(c.text);
    const Expected<PortSpec> spec = parse_port(c.text);
    ASSERT_TRUE(spec) << spec.error().message;
    EXPECT_EQ(spec->kind, c.kind);
    switch (c.kind) {
      case Kind::kAuto:
        break;
      case Kind::kPath:
        EXPECT_EQ(spec->path, c.what);
        break;
      case Kind::kUsb:
        EXPECT_EQ(spec->usb.text(), c.what);
        break;
      case Kind::kEmulate:
        EXPECT_EQ(spec->scenario, c.what);
        EXPECT_EQ(spec->options, c.options);
        break;
    }
  }
  const Expected<PortSpec> usb = parse_port("usb:0403:d38b:SH123");
  ASSERT_TRUE(usb);
  EXPECT_EQ(usb->usb.vid, 0x0403);
  EXPECT_EQ(usb->usb.pid, 0xD38B);
  EXPECT_EQ(usb->usb.serial, "SH123");
}

TEST(PortSyntax, RefusesEverythingElseSayingWhy) {
  const std::string usb = "must be usb:VID:PID[:SERIAL] with 4-digit hexadecimal VID and PID: ";
  const std::pair<std::string, std::string> cases[] = {
      {"", "must not be empty"},
      {"COM3", "must be a device path (/dev/…), auto, usb:VID:PID[:SERIAL] or emulate:SCENARIO (got \"COM3\")"},
      {"Auto", "must be a device path (/dev/…), auto, usb:VID:PID[:SERIAL] or emulate:SCENARIO (got \"Auto\")"},
      {"dev/ttyUSB0",
       "must be a device path (/dev/…), auto, usb:VID:PID[:SERIAL] or emulate:SCENARIO (got \"dev/ttyUSB0\")"},
      {"/dev/tty\nUSB0", "a device path must not contain control characters (got \"/dev/tty?USB0\")"},
      {"usb:", usb + "no product id (got \"usb:\")"},
      {"usb:0403", usb + "no product id (got \"usb:0403\")"},
      {"usb:403:d38b", usb + "an id is not 4 hex digits (got \"usb:403:d38b\")"},
      {"usb:2639:17", usb + "an id is not 4 hex digits (got \"usb:2639:17\")"},
      {"usb:12345:0017", usb + "an id is not 4 hex digits (got \"usb:12345:0017\")"},
      {"usb:26x9:0017", usb + "an id is not 4 hex digits (got \"usb:26x9:0017\")"},
      {"usb:+639:0017", usb + "an id is not 4 hex digits (got \"usb:+639:0017\")"},
      {"usb::0017", usb + "an id is not 4 hex digits (got \"usb::0017\")"},
      {"usb:2639:", usb + "an id is not 4 hex digits (got \"usb:2639:\")"},
      {"usb:0403:d38b:", usb + "empty serial (got \"usb:0403:d38b:\")"},
      {"usb:2639:0017:a:b", usb + "the serial has a ':' or a control byte (got \"usb:2639:0017:a:b\")"},
      {"usb:2639:0017:ab\x01", usb + "the serial has a ':' or a control byte (got \"usb:2639:0017:ab?\")"},
      {"emulate:", "emulate: needs a scenario, e.g. emulate:paper (got \"emulate:\")"},
      {"emulate:,seed=1", "emulate: needs a scenario, e.g. emulate:paper (got \"emulate:,seed=1\")"},
      {"emulate:paper,\tseed=1",
       "an emulate: port must not contain control characters (got \"emulate:paper,?seed=1\")"},
      {"serial:2639:0017",
       "must be a device path (/dev/…), auto, usb:VID:PID[:SERIAL] or emulate:SCENARIO (got \"serial:2639:0017\")"},
  };
  for (const auto& [text, message] : cases) {
    SCOPED_TRACE(text);
    const Expected<PortSpec> spec = parse_port(text);
    ASSERT_FALSE(spec) << "accepted";
    EXPECT_EQ(spec.error().code, Errc::kInvalidArgument);
    EXPECT_EQ(spec.error().message, message);
  }
}

// The emulator's options after `emulate:SCENARIO,` (docs/devices/ports.md): each key reaches its
// EmulatorConfig field, the fault and clock seeds follow the device's.
TEST(EmulatedPort, ReadsEveryOptionIntoTheEmulatorConfig) {
  auto c = parse_emulated_port(
      "emulate:walk:shank,model=mti-100,seed=7,rate=200,serial=0370ABCD,sensor=mti,repeat=false,drop=0.1,"
      "flip=0.001,truncate=0.2,stall_at=5,stall_for=1.5,disconnect_at=30,reconnect_after=2,drift=50,wander=3,"
      "latency=4,link_stall=100,link_stall_every=10");
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->scenario, "walk:shank");
  EXPECT_EQ(c->model, "mti-100");
  EXPECT_EQ(c->seed, 7u);
  EXPECT_EQ(c->rate_hz, 200.0);
  EXPECT_EQ(c->serial, "0370ABCD");
  EXPECT_EQ(c->sensor, "mti");
  EXPECT_FALSE(c->repeat);
  EXPECT_EQ(c->faults.drop_probability, 0.1);
  EXPECT_EQ(c->faults.bit_flip_rate, 0.001);
  EXPECT_EQ(c->faults.truncate_probability, 0.2);
  EXPECT_EQ(c->faults.stall_at_s, 5.0);
  EXPECT_EQ(c->faults.stall_for_s, 1.5);
  EXPECT_EQ(c->faults.disconnect_at_s, 30.0);
  EXPECT_EQ(c->faults.reconnect_after_s, 2.0);
  EXPECT_EQ(c->clock.drift_ppm, 50.0);
  EXPECT_EQ(c->clock.wander_ppm, 3.0);
  EXPECT_EQ(c->clock.latency_ms, 4.0);
  EXPECT_EQ(c->clock.stall_ms, 100.0);
  EXPECT_EQ(c->clock.stall_every_s, 10.0);
  EXPECT_EQ(c->faults.seed, 7u);
  EXPECT_EQ(c->clock.seed, 7u);
  auto plain = parse_emulated_port("emulate:paper");
  ASSERT_TRUE(plain);
  EXPECT_EQ(plain->scenario, "paper");
  EXPECT_TRUE(plain->model.empty());
}

TEST(EmulatedPort, RefusesWhatIsNotAnEmulatorOptionSayingWhich) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"/dev/ttyUSB0", "not an emulate: port"},
      {"emulate:", "emulate: needs a scenario"},
      {"emulate:paper,seed", "option 'seed' is not key=value"},
      {"emulate:paper,colour=red", "unknown emulator option 'colour'"},
      {"emulate:paper,seed=-1", "bad value for 'seed'"},
      {"emulate:paper,drop=1.5", "bad value for 'drop': 1.5 (a probability, 0 to 1)"},
      {"emulate:paper,stall_at=nan", "bad value for 'stall_at'"},
      {"emulate:paper,rate=0", "bad value for 'rate': 0 (Hz, above 0 and at most 10000)"},
      {"emulate:paper,repeat=yes", "bad value for 'repeat'"},
      {"emulate:paper,drift=2000", "bad value for 'drift'"},
  };
  for (const auto& [text, part] : cases) {
    SCOPED_TRACE(text);
    auto c = parse_emulated_port(text);
    ASSERT_FALSE(c) << "accepted";
    EXPECT_EQ(c.error().code, Errc::kInvalidArgument);
    EXPECT_NE(c.error().message.find(part), std::string::npos) << c.error().message;
  }
}

}  // namespace
}  // namespace gaitd::drivers
