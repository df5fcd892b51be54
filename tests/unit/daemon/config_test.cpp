// The configuration loader: every key, defaults, unknown keys, wrong types, out-of-range values and
// cross-key checks, each error naming the file, the line and the key.
#include "daemon/config/config.hpp"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <string>
#include <sys/stat.h>

#include "daemon/gaitd/device_manager.hpp"
#include "drivers/registry.hpp"
#include "drivers/shimmer3/driver.hpp"
#include "drivers/xsens_mti/driver.hpp"

namespace gaitd::daemon {
namespace {

using ::testing::HasSubstr;

DaemonConfig parse(const std::string& text) {
  return parse_config(text, "test.toml");
}

// The message of the ConfigError the text raises ("" when it parses).
std::string error_of(const std::string& text) {
  try {
    parse(text);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(Config, EmptyFileGivesDocumentedDefaults) {
  const DaemonConfig c = parse("");
  EXPECT_EQ(c.source, "test.toml");
  EXPECT_EQ(c.server.socket, "");
  EXPECT_EQ(c.server.socket_mode, 0660u);
  EXPECT_EQ(c.server.socket_group, "");
  EXPECT_FALSE(c.server.tcp);
  EXPECT_EQ(c.server.tcp_address, "127.0.0.1");
  EXPECT_EQ(c.server.tcp_port, 7040);
  EXPECT_EQ(c.server.max_clients, 64u);
  EXPECT_EQ(c.server.client_queue_bytes, 4u << 20);
  EXPECT_DOUBLE_EQ(c.server.stuck_timeout_s, 5.0);
  EXPECT_DOUBLE_EQ(c.server.request_timeout_s, 10.0);
  EXPECT_DOUBLE_EQ(c.server.shutdown_flush_s, 1.0);
  EXPECT_EQ(c.capture.directory, "");
  EXPECT_FALSE(c.capture.always_on);
  EXPECT_EQ(c.capture.file_template, "{name}-{start}");
  EXPECT_EQ(c.capture.rotate_size_mib, 0u);
  EXPECT_DOUBLE_EQ(c.capture.rotate_interval_s, 0.0);
  EXPECT_DOUBLE_EQ(c.capture.flush_interval_s, 1.0);
  EXPECT_EQ(c.log.level, LogLevel::kInfo);
  EXPECT_EQ(c.log.sink, LogSink::kAuto);
  for (std::string_view component : kLogComponents) EXPECT_EQ(c.log.level_of(component), LogLevel::kInfo);
  const core::PipelineConfig defaults;
  EXPECT_EQ(c.pipeline.methods, core::MethodSet::all());
  EXPECT_EQ(c.pipeline.primary, core::Method::kMsi);
  EXPECT_EQ(c.pipeline.axis, core::Axis::kZ);
  EXPECT_EQ(c.pipeline.segmentation.mode, core::SegmentationMode::kMotion);
  EXPECT_DOUBLE_EQ(c.pipeline.segmentation.margin_s, 0.05);
  EXPECT_DOUBLE_EQ(c.pipeline.segmentation.max_segment_s, 8.0);
  EXPECT_DOUBLE_EQ(c.pipeline.calib_window_s, 1.0);
  EXPECT_FALSE(c.pipeline.ddi_window_s.has_value());
  EXPECT_FALSE(c.pipeline.ofi.fc.has_value());
  EXPECT_EQ(c.pipeline.ofi.grid, 64);
  EXPECT_DOUBLE_EQ(c.pipeline.saturation_fraction, defaults.saturation_fraction);
  EXPECT_TRUE(c.devices.empty());
}

TEST(Config, ServerKeys) {
  const DaemonConfig c = parse(R"(
[server]
socket = "/tmp/x/gaitd.sock"
socket_mode = 0o640
socket_group = "lab"
tcp = true
tcp_address = "::1"
tcp_port = 9000
max_clients = 8
client_queue_bytes = 131072
stuck_timeout_s = 2.5
request_timeout_s = 3
shutdown_flush_s = 0
)");
  EXPECT_EQ(c.server.socket, "/tmp/x/gaitd.sock");
  EXPECT_EQ(c.server.socket_mode, 0640u);
  EXPECT_EQ(c.server.socket_group, "lab");
  EXPECT_TRUE(c.server.tcp);
  EXPECT_EQ(c.server.tcp_address, "::1");
  EXPECT_EQ(c.server.tcp_port, 9000);
  EXPECT_EQ(c.server.max_clients, 8u);
  EXPECT_EQ(c.server.client_queue_bytes, 131072u);
  EXPECT_DOUBLE_EQ(c.server.stuck_timeout_s, 2.5);
  EXPECT_DOUBLE_EQ(c.server.request_timeout_s, 3.0);
  EXPECT_DOUBLE_EQ(c.server.shutdown_flush_s, 0.0);
}

TEST(Config, SocketModeAcceptsQuotedOctal) {
  EXPECT_EQ(parse("[server]\nsocket_mode = \"0600\"\n").server.socket_mode, 0600u);
  EXPECT_THAT(error_of("[server]\nsocket_mode = \"rw\"\n"), HasSubstr("server.socket_mode"));
  EXPECT_THAT(error_of("[server]\nsocket_mode = \"0898\"\n"), HasSubstr("server.socket_mode"));
  EXPECT_THAT(error_of("[server]\nsocket_mode = 0o1777\n"), HasSubstr("0o777"));
  EXPECT_THAT(error_of("[server]\nsocket_mode = 0o060\n"), HasSubstr("owner read and write"));
  EXPECT_THAT(error_of("[server]\nsocket_mode = 1.5\n"), HasSubstr("a float"));
}

TEST(Config, TcpIsLoopbackOnly) {
  EXPECT_THAT(error_of("[server]\ntcp_address = \"0.0.0.0\"\n"),
              HasSubstr("test.toml:2:15: server.tcp_address: must be a loopback address"));
  EXPECT_THAT(error_of("[server]\ntcp_port = 0\n"), HasSubstr("server.tcp_port: must be between 1 and 65535"));
  EXPECT_THAT(error_of("[server]\ntcp_port = 70000\n"), HasSubstr("(got 70000)"));
}

TEST(Config, ServerLimits) {
  EXPECT_THAT(error_of("[server]\nmax_clients = 0\n"), HasSubstr("server.max_clients"));
  EXPECT_THAT(error_of("[server]\nmax_clients = 5000\n"), HasSubstr("server.max_clients"));
  EXPECT_THAT(error_of("[server]\nclient_queue_bytes = 1000\n"), HasSubstr("server.client_queue_bytes"));
  EXPECT_THAT(error_of("[server]\nstuck_timeout_s = 0\n"), HasSubstr("server.stuck_timeout_s: must be in [0.1, 3600]"));
  EXPECT_THAT(error_of("[server]\nrequest_timeout_s = -1\n"), HasSubstr("server.request_timeout_s"));
  EXPECT_THAT(error_of("[server]\nshutdown_flush_s = 61\n"), HasSubstr("server.shutdown_flush_s"));
  EXPECT_THAT(error_of("[server]\ntcp = \"yes\"\n"), HasSubstr("server.tcp: must be true or false (got a string)"));
  EXPECT_THAT(error_of("[server]\nsocket = 5\n"), HasSubstr("server.socket: must be a string (got an integer)"));
  EXPECT_THAT(error_of("[server]\nmax_clients = 2.0\n"), HasSubstr("must be an integer (got a float)"));
}

TEST(Config, CaptureKeys) {
  const DaemonConfig c = parse(R"(
[capture]
directory = "/data/captures"
always_on = true
file_template = "{host}-{date}-{time}-{name}"
rotate_size_mib = 512
rotate_interval_s = 3600
flush_interval_s = 0.5
)");
  EXPECT_EQ(c.capture.directory, "/data/captures");
  EXPECT_TRUE(c.capture.always_on);
  EXPECT_EQ(c.capture.file_template, "{host}-{date}-{time}-{name}");
  EXPECT_EQ(c.capture.rotate_size_mib, 512u);
  EXPECT_DOUBLE_EQ(c.capture.rotate_interval_s, 3600.0);
  EXPECT_DOUBLE_EQ(c.capture.flush_interval_s, 0.5);
}

TEST(Config, CaptureRejectsBadValues) {
  EXPECT_THAT(error_of("[capture]\ndirectory = \"captures\"\n"),
              HasSubstr("capture.directory: must be an absolute path"));
  EXPECT_THAT(error_of("[capture]\nfile_template = \"{nmae}\"\n"),
              HasSubstr("capture.file_template: file template: unknown placeholder {nmae}"));
  // The old daemon-only placeholder and key are gone: one naming scheme (proto/capture/naming.hpp).
  EXPECT_THAT(error_of("[capture]\nfile_template = \"{seq}-{name}\"\n"), HasSubstr("unknown placeholder {seq}"));
  EXPECT_THAT(error_of("[capture]\nfile_name = \"{name}\"\n"), HasSubstr("unknown key 'capture.file_name'"));
  EXPECT_THAT(error_of("[capture]\nfile_template = \"a/{name}\"\n"), HasSubstr("without '/'"));
  EXPECT_THAT(error_of("[capture]\nfile_template = \"{name\"\n"), HasSubstr("unclosed '{'"));
  EXPECT_THAT(error_of("[capture]\nfile_template = \"\"\n"), HasSubstr("file template is empty"));
  EXPECT_THAT(error_of("[capture]\nrotate_size_mib = -1\n"), HasSubstr("capture.rotate_size_mib"));
  EXPECT_THAT(error_of("[capture]\nrotate_interval_s = 0.5\n"), HasSubstr("at least 1 s"));
  EXPECT_THAT(error_of("[capture]\nflush_interval_s = 0\n"), HasSubstr("capture.flush_interval_s"));
  EXPECT_THAT(error_of("[capture]\nalways_on = 1\n"), HasSubstr("capture.always_on"));
}

TEST(Config, LogKeys) {
  const DaemonConfig c = parse(R"(
[log]
level = "warn"
sink = "stderr"
[log.components]
xsens = "debug"
server = "trace"
)");
  EXPECT_EQ(c.log.level, LogLevel::kWarn);
  EXPECT_EQ(c.log.sink, LogSink::kStderr);
  EXPECT_EQ(c.log.level_of("xsens"), LogLevel::kDebug);
  EXPECT_EQ(c.log.level_of("server"), LogLevel::kTrace);
  EXPECT_EQ(c.log.level_of("pipeline"), LogLevel::kWarn);
  EXPECT_EQ(parse("[log]\nsink = \"journal\"\n").log.sink, LogSink::kJournal);
  for (std::string_view level : {"trace", "debug", "info", "warn", "error", "critical", "off"})
    EXPECT_EQ(log_level_name(parse("[log]\nlevel = \"" + std::string(level) + "\"\n").log.level), level);
}

TEST(Config, LogRejectsBadValues) {
  EXPECT_THAT(error_of("[log]\nlevel = \"verbose\"\n"), HasSubstr("log.level: must be one of trace, debug"));
  EXPECT_THAT(error_of("[log]\nsink = \"syslog\"\n"), HasSubstr("log.sink: must be one of auto, journal, stderr"));
  EXPECT_THAT(error_of("[log.components]\nxsense = \"debug\"\n"), HasSubstr("unknown key 'log.components.xsense'"));
  EXPECT_THAT(error_of("[log.components]\nxsens = 3\n"), HasSubstr("log.components.xsens: must be a string"));
}

TEST(Config, PipelineKeys) {
  const DaemonConfig c = parse(R"(
[pipeline]
methods = ["cms", "msi", "ddi"]
primary = "ddi"
axis = "x"
calib_window_s = 2
ddi_window_s = 0.2
saturation_fraction = 0.05

[pipeline.segmentation]
mode = "fixed"
margin_s = 0.1
max_segment_s = 20
window_s = 4
onset_sigma = 8
still_sigma = 3
end_velocity_fraction = 0.3
min_speed = 0.005
rest_sigma = 5

[pipeline.ofi]
fc = 0.25
fc_min = 0.02
fc_max = 4
grid = 32
tol = 0.02
close = 0.2
beta = 0.15
cap_factor = 0.2
)");
  const core::PipelineConfig& p = c.pipeline;
  EXPECT_TRUE(p.methods.contains(core::Method::kCms));
  EXPECT_TRUE(p.methods.contains(core::Method::kMsi));
  EXPECT_TRUE(p.methods.contains(core::Method::kDdi));
  EXPECT_FALSE(p.methods.contains(core::Method::kOfi));
  EXPECT_FALSE(p.methods.contains(core::Method::kLri));
  EXPECT_EQ(p.primary, core::Method::kDdi);
  EXPECT_EQ(p.axis, core::Axis::kX);
  EXPECT_DOUBLE_EQ(p.calib_window_s, 2.0);
  ASSERT_TRUE(p.ddi_window_s.has_value());
  EXPECT_DOUBLE_EQ(*p.ddi_window_s, 0.2);
  EXPECT_DOUBLE_EQ(p.saturation_fraction, 0.05);
  EXPECT_EQ(p.segmentation.mode, core::SegmentationMode::kFixed);
  EXPECT_DOUBLE_EQ(p.segmentation.margin_s, 0.1);
  EXPECT_DOUBLE_EQ(p.segmentation.max_segment_s, 20.0);
  EXPECT_DOUBLE_EQ(p.segmentation.window_s, 4.0);
  EXPECT_DOUBLE_EQ(p.segmentation.onset_sigma, 8.0);
  EXPECT_DOUBLE_EQ(p.segmentation.still_sigma, 3.0);
  EXPECT_DOUBLE_EQ(p.segmentation.end_velocity_fraction, 0.3);
  EXPECT_DOUBLE_EQ(p.segmentation.min_speed, 0.005);
  EXPECT_DOUBLE_EQ(p.segmentation.rest_sigma, 5.0);
  ASSERT_TRUE(p.ofi.fc.has_value());
  EXPECT_DOUBLE_EQ(*p.ofi.fc, 0.25);
  EXPECT_DOUBLE_EQ(p.ofi.fc_min, 0.02);
  EXPECT_DOUBLE_EQ(p.ofi.fc_max, 4.0);
  EXPECT_EQ(p.ofi.grid, 32);
  EXPECT_DOUBLE_EQ(p.ofi.tol, 0.02);
  EXPECT_DOUBLE_EQ(p.ofi.close, 0.2);
  EXPECT_DOUBLE_EQ(p.ofi.beta, 0.15);
  EXPECT_DOUBLE_EQ(p.ofi.cap_factor, 0.2);
}

TEST(Config, PipelineMethodsForms) {
  EXPECT_EQ(parse("[pipeline]\nmethods = \"all\"\n").pipeline.methods, core::MethodSet::all());
  EXPECT_EQ(parse("[pipeline]\nmethods = [\"all\"]\n").pipeline.methods, core::MethodSet::all());
  const auto lra = parse("[pipeline]\nmethods = [\"lra\"]\nprimary = \"lra\"\n").pipeline;
  EXPECT_TRUE(lra.methods.contains(core::Method::kLra));
  EXPECT_EQ(lra.primary, core::Method::kLra);
  for (core::Method m : {core::Method::kMsi, core::Method::kOfi, core::Method::kDdi}) {
    const std::string name(core::method_name(m));
    EXPECT_EQ(parse("[pipeline]\nmethods = [\"" + name + "\"]\nprimary = \"" + name + "\"\n").pipeline.primary, m);
  }
  for (const char* axis : {"y", "z"}) EXPECT_EQ(error_of("[pipeline]\naxis = \"" + std::string(axis) + "\"\n"), "");
  EXPECT_EQ(parse("[pipeline.segmentation]\nmode = \"marks\"\n").pipeline.segmentation.mode,
            core::SegmentationMode::kMarks);
}

TEST(Config, PipelineRejectsBadValues) {
  EXPECT_THAT(error_of("[pipeline]\nmethods = [\"cms\", \"kalman\"]\nprimary = \"cms\"\n"),
              HasSubstr("test.toml:2:19: pipeline.methods: unknown method \"kalman\""));
  EXPECT_THAT(error_of("[pipeline]\nmethods = []\n"), HasSubstr("pipeline.methods: must name at least one method"));
  EXPECT_THAT(error_of("[pipeline]\nmethods = [\"msi\", \"msi\"]\n"), HasSubstr("twice"));
  // "all" stands alone, in either order.
  EXPECT_THAT(error_of("[pipeline]\nmethods = [\"all\", \"msi\"]\n"), HasSubstr("\"all\" already includes \"msi\""));
  EXPECT_THAT(error_of("[pipeline]\nmethods = [\"msi\", \"all\"]\n"),
              HasSubstr("\"all\" already includes every method"));
  EXPECT_THAT(error_of("[pipeline]\nmethods = [1]\n"), HasSubstr("pipeline.methods"));
  EXPECT_THAT(error_of("[pipeline]\nmethods = 3\n"), HasSubstr("pipeline.methods"));
  EXPECT_THAT(error_of("[pipeline]\nmethods = [\"cms\"]\n"),
              HasSubstr("pipeline.primary: method \"msi\" is not in pipeline.methods"));
  EXPECT_THAT(error_of("[pipeline]\nprimary = \"best\"\n"), HasSubstr("pipeline.primary: unknown method"));
  EXPECT_THAT(error_of("[pipeline]\naxis = \"up\"\n"), HasSubstr("pipeline.axis: must be one of x, y, z"));
  EXPECT_THAT(error_of("[pipeline]\ncalib_window_s = 0\n"), HasSubstr("pipeline.calib_window_s"));
  EXPECT_THAT(error_of("[pipeline]\nddi_window_s = 0\n"), HasSubstr("pipeline.ddi_window_s: must be in (0, 60]"));
  EXPECT_THAT(error_of("[pipeline]\nddi_window_s = 5\n"), HasSubstr("twice the window"));
  EXPECT_THAT(error_of("[pipeline]\nsaturation_fraction = 0.5\n"), HasSubstr("pipeline.saturation_fraction"));
  EXPECT_THAT(error_of("[pipeline]\nsaturation_fraction = nan\n"), HasSubstr("finite"));
  EXPECT_THAT(error_of("[pipeline]\nsegmentation = 1\n"), HasSubstr("pipeline.segmentation: must be a table"));
}

TEST(Config, SegmentationRejectsBadValues) {
  EXPECT_THAT(error_of("[pipeline.segmentation]\nmode = \"stride\"\n"), HasSubstr("pipeline.segmentation.mode"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nmargin_s = -0.01\n"), HasSubstr("pipeline.segmentation.margin_s"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nmargin_s = 1\nmax_segment_s = 2\n"), HasSubstr("twice the margin"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nmax_segment_s = 0\n"),
              HasSubstr("pipeline.segmentation.max_segment_s"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nmax_segment_s = 1000\n"), HasSubstr("[0.1, 120]"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nwindow_s = 0\n"), HasSubstr("pipeline.segmentation.window_s"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nwindow_s = 9\n"), HasSubstr("must not exceed max_segment_s"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nonset_sigma = 0\n"), HasSubstr("onset_sigma"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nstill_sigma = 7\n"), HasSubstr("must not exceed onset_sigma"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nonset_sigma = 3\n"),
              HasSubstr("test.toml:2:15: pipeline.segmentation.onset_sigma: must be at least still_sigma"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nmax_segment_s = 0.5\n"),
              HasSubstr("test.toml:2:17: pipeline.segmentation.max_segment_s: must be at least window_s"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nmax_segment_s = 0.5\nwindow_s = 0.4\nmargin_s = 0.3\n"),
              HasSubstr("pipeline.segmentation.margin_s: twice the margin"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nwindow_s = 0.1\nmargin_s = 0.05\nmax_segment_s = 0.1\n"),
              HasSubstr("pipeline.segmentation.margin_s"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nend_velocity_fraction = 1\n"), HasSubstr("end_velocity_fraction"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nmin_speed = -1\n"), HasSubstr("min_speed"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nrest_sigma = 0\n"), HasSubstr("rest_sigma"));
  EXPECT_THAT(error_of("[pipeline.segmentation]\nmargin = 0.1\n"),
              HasSubstr("unknown key 'pipeline.segmentation.margin'"));
}

TEST(Config, OfiRejectsBadValues) {
  EXPECT_THAT(error_of("[pipeline.ofi]\nfc = 0\n"), HasSubstr("pipeline.ofi.fc"));
  // A rule between two keys names the one the file sets.
  EXPECT_THAT(error_of("[pipeline.ofi]\nfc_min = 6\n"),
              HasSubstr("test.toml:2:10: pipeline.ofi.fc_min: must be less than fc_max"));
  EXPECT_THAT(error_of("[pipeline.ofi]\nfc_max = 0.005\n"),
              HasSubstr("pipeline.ofi.fc_max: must be greater than fc_min"));
  EXPECT_THAT(error_of("[pipeline.ofi]\nfc_min = 6\nfc_max = 5\n"), HasSubstr("pipeline.ofi.fc_max"));
  EXPECT_THAT(error_of("[pipeline.ofi]\nfc_max = -1\n"), HasSubstr("pipeline.ofi.fc_max"));
  EXPECT_THAT(error_of("[pipeline.ofi]\ngrid = 1\n"), HasSubstr("pipeline.ofi.grid"));
  EXPECT_THAT(error_of("[pipeline.ofi]\ntol = 1\n"), HasSubstr("pipeline.ofi.tol"));
  EXPECT_THAT(error_of("[pipeline.ofi]\nclose = 0\n"), HasSubstr("pipeline.ofi.close"));
  EXPECT_THAT(error_of("[pipeline.ofi]\nbeta = 0\n"), HasSubstr("pipeline.ofi.beta"));
  EXPECT_THAT(error_of("[pipeline.ofi]\ncap_factor = -0.1\n"), HasSubstr("pipeline.ofi.cap_factor"));
  EXPECT_THAT(error_of("[pipeline.ofi]\nfc = \"auto\"\n"),
              HasSubstr("pipeline.ofi.fc: must be a number (got a string)"));
}

TEST(Config, DeviceKeys) {
  const DaemonConfig c = parse(R"(
[[device]]
driver = "xsens-mti"
port = "/dev/ttyUSB0"
name = "pelvis"
rate_hz = 400
sensors = ["acc", "gyr"]
baud = 921600
output = "mtdata2"

[[device]]
driver = "shimmer3"
port = "usb:0403:d38b:SH123"
name = "shank.left"
wr_range_g = 16
read_pacing_ms = 0

[[device]]
driver = "shimmer3"
port = "emulate:paper:exp3,model=shimmer3-ls,seed=4"
)");
  ASSERT_EQ(c.devices.size(), 3u);
  const drivers::DeviceConfig& x = c.devices[0];
  EXPECT_EQ(x.driver, "xsens-mti");
  EXPECT_EQ(x.port, "/dev/ttyUSB0");
  EXPECT_EQ(x.name, "pelvis");
  EXPECT_DOUBLE_EQ(x.rate_hz, 400.0);
  EXPECT_EQ(x.sensors, (std::vector<std::string>{"acc", "gyr"}));
  EXPECT_EQ(x.baud, 921600u);
  EXPECT_EQ(drivers::xsens::configured_output(x), "mtdata2");
  const drivers::DeviceConfig& s = c.devices[1];
  EXPECT_EQ(s.driver, "shimmer3");
  EXPECT_EQ(s.port, "usb:0403:d38b:SH123");
  EXPECT_DOUBLE_EQ(drivers::shimmer3::configured_wr_range_g(s), 16.0);
  EXPECT_DOUBLE_EQ(s.read_pacing_ms, 0.0);
  EXPECT_TRUE(s.family.size() == 1) << "only its own key";
  const drivers::DeviceConfig& e = c.devices[2];
  EXPECT_EQ(e.port, "emulate:paper:exp3,model=shimmer3-ls,seed=4");
  EXPECT_EQ(e.name, "");
  EXPECT_DOUBLE_EQ(e.rate_hz, 0.0);
  EXPECT_TRUE(e.sensors.empty());
  EXPECT_DOUBLE_EQ(drivers::shimmer3::configured_wr_range_g(e), 8.0);
  EXPECT_TRUE(e.family.empty());
  EXPECT_EQ(e.baud, 0u);
  EXPECT_DOUBLE_EQ(e.read_pacing_ms, 8.0);
  EXPECT_EQ(parse("[[device]]\ndriver = \"xsens-mti\"\n").devices[0].port, "auto");
}

// The keys only some families take come from the registry (DriverFactory::keys): each family
// stores and checks its own, a key of another family says whose it is, and an unknown key lists
// what this family's table takes: the common keys and its own, not the other family's.
TEST(Config, DeviceFamilyKeysComeFromTheRegistry) {
  const std::string shimmer = "[[device]]\ndriver = \"shimmer3\"\n";
  const std::string xsens = "[[device]]\ndriver = \"xsens-mti\"\n";
  EXPECT_EQ(error_of(shimmer + "range_g = 4\n"),
            "test.toml:3:1: unknown key 'device[0].range_g' (known in [device[0]]: driver, port, name, rate_hz, "
            "read_pacing_ms, sensors, baud, wr_range_g)");
  EXPECT_EQ(error_of(xsens + "outputs = \"legacy\"\n"),
            "test.toml:3:1: unknown key 'device[0].outputs' (known in [device[0]]: driver, port, name, rate_hz, "
            "read_pacing_ms, sensors, baud, output)");
  EXPECT_EQ(error_of(xsens + "wr_range_g = 4\n"),
            "test.toml:3:14: device[0].wr_range_g: applies to driver \"shimmer3\" only");
  EXPECT_EQ(error_of(shimmer + "output = \"legacy\"\n"),
            "test.toml:3:10: device[0].output: applies to driver \"xsens-mti\" only");
  // The family's own why, at the key's line.
  EXPECT_EQ(error_of(shimmer + "wr_range_g = 6\n"),
            "test.toml:3:14: device[0].wr_range_g: must be 2, 4, 8 or 16 (got 6)");
  EXPECT_EQ(error_of(shimmer + "wr_range_g = \"8\"\n"),
            "test.toml:3:14: device[0].wr_range_g: must be a number (got a string)");
  EXPECT_EQ(error_of(xsens + "output = [\"legacy\"]\n"),
            "test.toml:3:10: device[0].output: must be a single value (got an array)");
  EXPECT_EQ(error_of(xsens + "output = 2\n"), "test.toml:3:10: device[0].output: must be a string (got an integer)");
  // A family's check of the common keys, pinned to the key it names.
  EXPECT_EQ(error_of(xsens + "name = \"a\"\nsensors = [\"accel_wr\"]\n"),
            "test.toml:4:11: device[0].sensors: unknown Xsens MTi sensor 'accel_wr' (acc, gyr, mag)");
  // shimmer3-sd is a family of the registry, but not a live one.
  EXPECT_EQ(error_of("[[device]]\ndriver = \"shimmer3-sd\"\n"),
            "test.toml:2:10: device[0].driver: must be one of xsens-mti, shimmer3 (got \"shimmer3-sd\")");
}

TEST(Config, EveryFamilyLogsToAConfigurableComponent) {
  for (const drivers::DriverFactory* family : drivers::driver_factories())
    EXPECT_NE(std::find(kLogComponents.begin(), kLogComponents.end(), family->logger), kLogComponents.end())
        << family->name << " logs to '" << family->logger << "', which [log] does not know";
}

TEST(Config, DeviceRejectsBadValues) {
  const std::string head = "[[device]]\ndriver = \"shimmer3\"\n";
  EXPECT_THAT(error_of("[[device]]\nport = \"auto\"\n"), HasSubstr("device[0].driver: is required"));
  EXPECT_THAT(error_of("[[device]]\ndriver = \"mti\"\n"),
              HasSubstr("test.toml:2:10: device[0].driver: must be one of xsens-mti, shimmer3"));
  EXPECT_THAT(error_of(head + "port = \"COM3\"\n"), HasSubstr("device[0].port: must be a device path"));
  EXPECT_THAT(error_of(head + "port = \"\"\n"), HasSubstr("device[0].port: must not be empty"));
  EXPECT_THAT(error_of(head + "port = \"usb:403:d38b\"\n"), HasSubstr("usb:VID:PID[:SERIAL]"));
  EXPECT_THAT(error_of(head + "port = \"usb:0403\"\n"), HasSubstr("usb:VID:PID[:SERIAL]"));
  EXPECT_THAT(error_of(head + "port = \"usb:0403:d38b:\"\n"), HasSubstr("usb:VID:PID[:SERIAL]"));
  EXPECT_THAT(error_of(head + "port = \"emulate:\"\n"), HasSubstr("needs a scenario"));
  EXPECT_THAT(error_of(head + "name = \"a/b\"\n"), HasSubstr("device[0].name"));
  EXPECT_THAT(error_of(head + "name = \"\"\n"), HasSubstr("device[0].name"));
  EXPECT_THAT(error_of(head + "rate_hz = -1\n"), HasSubstr("device[0].rate_hz"));
  EXPECT_THAT(error_of(head + "rate_hz = 20000\n"), HasSubstr("device[0].rate_hz"));
  EXPECT_THAT(error_of(head + "read_pacing_ms = -1\n"), HasSubstr("device[0].read_pacing_ms"));
  EXPECT_THAT(error_of(head + "read_pacing_ms = 500\n"), HasSubstr("device[0].read_pacing_ms"));
  EXPECT_THAT(error_of(head + "sensors = \"accel_ln\"\n"), HasSubstr("device[0].sensors: must be an array of strings"));
  EXPECT_THAT(error_of(head + "sensors = [\"accel_ln\", 2]\n"), HasSubstr("an element is an integer"));
  EXPECT_THAT(error_of(head + "sensors = [\"accel_ln\", \"accel_ln\"]\n"), HasSubstr("twice"));
  EXPECT_THAT(error_of(head + "sensors = [\"acc el\"]\n"), HasSubstr("sensor names"));
  EXPECT_THAT(error_of(head + "wr_range_g = 6\n"), HasSubstr("device[0].wr_range_g: must be 2, 4, 8 or 16"));
  EXPECT_THAT(error_of(head + "wr_range_g = 32\n"), HasSubstr("device[0].wr_range_g"));
  EXPECT_THAT(error_of(head + "baud = 12345\n"), HasSubstr("device[0].baud: must be 0 (detect) or a standard rate"));
  EXPECT_THAT(error_of(head + "output = \"legacy\"\n"),
              HasSubstr("device[0].output: applies to driver \"xsens-mti\" only"));
  EXPECT_THAT(error_of("[[device]]\ndriver = \"xsens-mti\"\nwr_range_g = 4\n"),
              HasSubstr("applies to driver \"shimmer3\" only"));
  EXPECT_THAT(error_of("[[device]]\ndriver = \"xsens-mti\"\noutput = \"mtdata\"\n"),
              HasSubstr("must be one of auto, mtdata2, legacy"));
  EXPECT_THAT(error_of(head + "speed = 1\n"), HasSubstr("test.toml:3:1: unknown key 'device[0].speed'"));
  EXPECT_THAT(error_of("[device]\ndriver = \"shimmer3\"\n"), HasSubstr("device: must be written as [[device]] tables"));
}

// Issue 18 item 8: fault options are probabilities and device times; nan and inf parse as numbers.
TEST(Config, EmulatorFaultOptionsAreRangeChecked) {
  const std::string xsens = "[[device]]\ndriver = \"xsens-mti\"\n";
  for (const char* option : {"drop=2", "drop=-1", "drop=nan", "flip=nan", "flip=inf", "flip=1.01", "truncate=-0.1",
                             "stall_at=-1", "stall_at=inf", "stall_for=-1", "stall_for=nan", "disconnect_at=-1",
                             "reconnect_after=-1", "reconnect_after=1e9", "rate=inf", "rate=0", "rate=20000"}) {
    const std::string key = std::string(option).substr(0, std::string(option).find('='));
    EXPECT_THAT(
        error_of(xsens + "port = \"emulate:paper," + option + "\"\n"),
        HasSubstr("device[0].port: port 'emulate:paper," + std::string(option) + "': bad value for '" + key + "'"))
        << option;
  }
  EXPECT_THAT(error_of(xsens + "port = \"emulate:paper,drop=2\"\n"), HasSubstr("(a probability, 0 to 1)"));
  for (const char* option : {"drop=0", "drop=1", "flip=0.000001", "truncate=0.5", "stall_at=0", "stall_for=2.5",
                             "disconnect_at=3", "reconnect_after=0", "rate=100"})
    EXPECT_EQ(error_of(xsens + "port = \"emulate:paper," + option + "\"\n"), "") << option;
}

TEST(Config, DeviceIsCheckedAgainstItsFamily) {
  // What a device thread would only retry forever is refused at load, naming the key.
  const std::string shimmer = "[[device]]\ndriver = \"shimmer3\"\n";
  const std::string xsens = "[[device]]\ndriver = \"xsens-mti\"\n";
  EXPECT_THAT(error_of(shimmer + "port = \"emulate:bogus\"\n"),
              HasSubstr("test.toml:3:8: device[0].port: port 'emulate:bogus': unknown scenario 'bogus'"));
  EXPECT_THAT(error_of(shimmer + "port = \"emulate:paper,foo=1\"\n"), HasSubstr("unknown emulator option 'foo'"));
  EXPECT_THAT(error_of(shimmer + "port = \"emulate:paper,seed=x\"\n"), HasSubstr("bad value for 'seed'"));
  // sensor= picks the Xsens emulator's simulator profile; a Shimmer3's sensors are its hardware.
  EXPECT_EQ(parse(xsens + "port = \"emulate:walk:shank:bouts=1,model=mti-100,sensor=mti\"\n").devices.size(), 1u);
  EXPECT_THAT(error_of(xsens + "port = \"emulate:walk,sensor=nope\"\n"), HasSubstr("unknown sensor profile 'nope'"));
  EXPECT_THAT(error_of(shimmer + "port = \"emulate:walk,sensor=mti\"\n"), HasSubstr("for the Xsens emulator"));
  EXPECT_THAT(error_of(xsens + "port = \"emulate:paper,model=mti-9000\"\n"),
              HasSubstr("unknown Xsens emulator model 'mti-9000'"));
  EXPECT_THAT(error_of(shimmer + "port = \"emulate:paper,model=shimmer3-xyz\"\n"), HasSubstr("device[0].port"));
  EXPECT_THAT(error_of(shimmer + "sensors = [\"nosuch\"]\n"),
              HasSubstr("test.toml:3:11: device[0].sensors: unknown Shimmer3 sensor 'nosuch'"));
  EXPECT_THAT(error_of(shimmer + "sensors = [\"gyro\", \"mag\"]\n"),
              HasSubstr("device[0].sensors: a Shimmer3 stream needs accel_ln or accel_wr"));
  EXPECT_THAT(error_of(shimmer + "rate_hz = 0.4\n"), HasSubstr("device[0].rate_hz: 0.4"));
  EXPECT_THAT(error_of(xsens + "sensors = [\"accel_ln\"]\n"),
              HasSubstr("device[0].sensors: unknown Xsens MTi sensor 'accel_ln'"));
  EXPECT_THAT(error_of(xsens + "rate_hz = 7\noutput = \"mtdata2\"\n"),
              HasSubstr("test.toml:3:11: device[0].rate_hz: 7 Hz: MTData2 devices output at rates that divide 400 Hz"));
  EXPECT_THAT(error_of(xsens + "rate_hz = 600\noutput = \"legacy\"\n"),
              HasSubstr("device[0].rate_hz: 600 Hz: the legacy MTi samples at 1.76–512 Hz"));
  EXPECT_THAT(error_of(xsens + "rate_hz = 1000\n"), HasSubstr("device[0].rate_hz: 1000 Hz: no MTi runs at it"));
  // Rates one generation has: fine until the device says which it is.
  EXPECT_EQ(error_of(xsens + "rate_hz = 7\n"), "");
  EXPECT_EQ(error_of(xsens + "rate_hz = 7\noutput = \"legacy\"\n"), "");
  EXPECT_EQ(error_of(xsens + "rate_hz = 400\n"), "");
  // An emulated port says which generation answers: its rate is checked at load (exit 2).
  EXPECT_THAT(error_of(xsens + "rate_hz = 7\nport = \"emulate:paper\"\n"),
              HasSubstr("test.toml:3:11: device[0].rate_hz: 7 Hz: MTData2 devices output at rates that divide 400 Hz"));
  EXPECT_EQ(error_of(xsens + "rate_hz = 7\nport = \"emulate:paper,model=mti-legacy\"\n"), "");
  EXPECT_THAT(error_of(xsens + "rate_hz = 600\nport = \"emulate:paper,seed=2,model=mti-legacy,drop=0\"\n"),
              HasSubstr("device[0].rate_hz: 600 Hz: the legacy MTi samples at 1.76–512 Hz"));
  EXPECT_EQ(error_of(xsens + "rate_hz = 50\nport = \"emulate:walk,model=mti-100\"\n"), "");
  EXPECT_EQ(
      error_of(xsens + "sensors = [\"acc\", \"gyr\", \"mag\"]\nport = \"emulate:walk,model=mti-legacy,drop=0.01\"\n"),
      "");
  EXPECT_EQ(error_of(shimmer + "sensors = [\"accel_wr\"]\nrate_hz = 204.8\nport = \"emulate:paper:exp3\"\n"), "");
}

TEST(Config, SocketPathIsAbsolute) {
  EXPECT_THAT(error_of("[server]\nsocket = \"run/g.sock\"\n"),
              HasSubstr("test.toml:2:10: server.socket: must be an absolute path"));
  EXPECT_EQ(parse("[server]\nsocket = \"/run/g.sock\"\n").server.socket, "/run/g.sock");
}

TEST(Config, DevicesMustNotCollide) {
  EXPECT_THAT(
      error_of("[[device]]\ndriver = \"shimmer3\"\nname = \"a\"\n[[device]]\ndriver = \"xsens-mti\"\nname = \"a\"\n"),
      HasSubstr("test.toml:6:8: device[1].name: \"a\" is used by another device"));
  EXPECT_THAT(error_of("[[device]]\ndriver = \"shimmer3\"\nport = \"/dev/rfcomm0\"\n"
                       "[[device]]\ndriver = \"shimmer3\"\nport = \"/dev/rfcomm0\"\n"),
              HasSubstr("device[1].port: \"/dev/rfcomm0\" is used by another device"));
  // Two spellings of one port are one port.
  EXPECT_THAT(error_of("[[device]]\ndriver = \"shimmer3\"\nport = \"/dev/ttyUSB0\"\n"
                       "[[device]]\ndriver = \"shimmer3\"\nport = \"/dev//ttyUSB0\"\n"),
              HasSubstr("device[1].port: \"/dev//ttyUSB0\" is used by another device"));
  EXPECT_THAT(error_of("[[device]]\ndriver = \"xsens-mti\"\nport = \"usb:2639:D38B\"\n"
                       "[[device]]\ndriver = \"xsens-mti\"\nport = \"usb:2639:d38b\"\n"),
              HasSubstr("device[1].port"));
  EXPECT_EQ(error_of("[[device]]\ndriver = \"xsens-mti\"\nport = \"usb:2639:d38b:A1\"\n"
                     "[[device]]\ndriver = \"xsens-mti\"\nport = \"usb:2639:d38b:A2\"\n"),
            "");
  // Emulators and auto-detection may repeat.
  EXPECT_EQ(parse("[[device]]\ndriver = \"shimmer3\"\nport = \"emulate:walk\"\n"
                  "[[device]]\ndriver = \"shimmer3\"\nport = \"emulate:walk\"\n")
                .devices.size(),
            2u);
}

TEST(Config, UnknownKeysNameKeyAndLine) {
  EXPECT_THAT(error_of("[server]\nmax_client = 3\n"),
              HasSubstr("test.toml:2:1: unknown key 'server.max_client' (known in [server]: socket, socket_mode"));
  EXPECT_THAT(error_of("[servers]\n"), HasSubstr("unknown key 'servers'"));
  EXPECT_THAT(error_of("verbose = true\n"), HasSubstr("test.toml:1:1: unknown key 'verbose'"));
  EXPECT_THAT(error_of("[pipeline]\nofi_fc = 0.2\n"), HasSubstr("unknown key 'pipeline.ofi_fc'"));
  EXPECT_THAT(error_of("server = 1\n"), HasSubstr("server: must be a table"));
}

TEST(Config, SyntaxErrorNamesFileAndLine) {
  EXPECT_THAT(error_of("[server]\nmax_clients = = 3\n"), HasSubstr("test.toml:2:"));
  EXPECT_THAT(error_of("[server\n"), HasSubstr("test.toml:1:"));
}

class ConfigFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           ("gaitd-config-test-" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + "-" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::filesystem::path dir_;
};

TEST_F(ConfigFileTest, LoadsFileAndNamesItInErrors) {
  const auto good = dir_ / "good.toml";
  std::ofstream(good) << "[server]\nmax_clients = 3\n";
  const DaemonConfig c = load_config(good);
  EXPECT_EQ(c.server.max_clients, 3u);
  EXPECT_EQ(c.source, good.string());

  const auto bad = dir_ / "bad.toml";
  std::ofstream(bad) << "[server]\n\nmax_clients = 0\n";
  try {
    load_config(bad);
    FAIL() << "no error for max_clients = 0";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr(bad.string() + ":3:15: server.max_clients"));
  }
}

TEST_F(ConfigFileTest, MissingExplicitFileIsAFileError) {
  EXPECT_THROW(load_config(dir_ / "absent.toml"), ConfigFileError);
  // A directory cannot be read as a file either.
  EXPECT_THROW(load_config_file(dir_), ConfigFileError);
}

TEST_F(ConfigFileTest, OnlyRegularFilesOfSaneSizeAreRead) {
  // A FIFO would block the start-up forever; a huge file is not a configuration.
  const auto fifo = dir_ / "fifo.toml";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  try {
    load_config_file(fifo);
    FAIL() << "a FIFO was read";
  } catch (const ConfigFileError& e) {
    EXPECT_THAT(e.what(), HasSubstr("not a regular file"));
  }
  const auto big = dir_ / "big.toml";
  {
    std::ofstream out(big);
    const std::string comment = "# " + std::string(1000, 'x') + "\n";
    for (std::uintmax_t n = 0; n <= kMaxConfigBytes / comment.size(); ++n) out << comment;
  }
  try {
    load_config_file(big);
    FAIL() << "a file over the limit was read";
  } catch (const ConfigFileError& e) {
    EXPECT_THAT(e.what(), HasSubstr("larger than the 1 MiB"));
  }
}

TEST_F(ConfigFileTest, APortAndASymlinkToItAreOnePort) {
  // As /dev/serial/by-id/… links name /dev/ttyUSBn.
  const auto tty = dir_ / "ttyUSB7";
  std::ofstream(tty) << "";
  std::filesystem::create_symlink(tty, dir_ / "by-id-xsens");
  EXPECT_THAT(error_of("[[device]]\ndriver = \"xsens-mti\"\nport = \"" + tty.string() +
                       "\"\n[[device]]\ndriver = \"xsens-mti\"\nport = \"" + (dir_ / "by-id-xsens").string() + "\"\n"),
              HasSubstr("device[1].port"));
}

TEST_F(ConfigFileTest, ShippedExampleParses) {
  const char* src = std::getenv("GAITD_SOURCE_DIR");
  if (src == nullptr) GTEST_SKIP() << "GAITD_SOURCE_DIR not set (run through ctest)";
  const DaemonConfig c = load_config_file(std::filesystem::path(src) / "systemd" / "gaitd.toml");
  EXPECT_EQ(c.server.socket_mode, 0660u);
}

TEST(CaptureDirectory, Resolution) {
  CaptureConfig c;
  PathEnvironment env;
  EXPECT_EQ(capture_directory(c, env), "/var/lib/gaitd/captures");
  env.home = "/home/lab";
  EXPECT_EQ(capture_directory(c, env), "/home/lab/.local/state/gaitd/captures");
  env.xdg_state_home = "/home/lab/state";
  EXPECT_EQ(capture_directory(c, env), "/home/lab/state/gaitd/captures");
  env.state_directory = "/var/lib/gaitd";
  EXPECT_EQ(capture_directory(c, env), "/var/lib/gaitd/captures");
  c.directory = "/data/gait";
  EXPECT_EQ(capture_directory(c, env), "/data/gait");
}

// [mqtt] and [http] (docs/MQTT.md, docs/LIVE_VIEW.md).
TEST(ConfigMqtt, OffByDefaultWithDocumentedDefaults) {
  const MqttConfig m = parse("").mqtt;
  EXPECT_FALSE(m.enabled());
  EXPECT_EQ(m.client_id, "");
  EXPECT_EQ(m.topic_prefix, "");
  EXPECT_EQ(m.classes, proto::kDefaultWatchClasses);
  EXPECT_EQ(m.qos[static_cast<std::size_t>(proto::ServerClass::kDistance)], 1);
  EXPECT_EQ(m.qos[static_cast<std::size_t>(proto::ServerClass::kSample)], 0);
  EXPECT_EQ(m.keepalive_s, 30u);
  EXPECT_EQ(m.queue_bytes, 4u << 20);
  EXPECT_EQ(m.reconnect_min_s, 1u);
  EXPECT_EQ(m.reconnect_max_s, 30u);
  EXPECT_FALSE(m.commands);
}

TEST(ConfigMqtt, BrokerForms) {
  auto m = parse("[mqtt]\nbroker = \"mqtt://broker.lab:1884\"\n").mqtt;
  EXPECT_TRUE(m.enabled());
  EXPECT_EQ(m.host, "broker.lab");
  EXPECT_EQ(m.port, 1884);
  EXPECT_FALSE(m.tls);
  m = parse("[mqtt]\nbroker = \"mqtts://broker.lab\"\n").mqtt;
  EXPECT_TRUE(m.tls);
  EXPECT_EQ(m.port, 8883);
  m = parse("[mqtt]\nbroker = \"10.0.0.5\"\n").mqtt;
  EXPECT_EQ(m.host, "10.0.0.5");
  EXPECT_EQ(m.port, 1883);
  m = parse("[mqtt]\nbroker = \"[::1]:1999\"\n").mqtt;
  EXPECT_EQ(m.host, "::1");
  EXPECT_EQ(m.port, 1999);
  EXPECT_THAT(error_of("[mqtt]\nbroker = \"http://x\"\n"), HasSubstr("test.toml:2:10: mqtt.broker: must be mqtt://"));
  EXPECT_THAT(error_of("[mqtt]\nbroker = \"x:0\"\n"), HasSubstr("mqtt.broker: port must be 1–65535"));
  EXPECT_THAT(error_of("[mqtt]\nbroker = \"x:\"\n"), HasSubstr("mqtt.broker: port must be 1–65535"));
  EXPECT_THAT(error_of("[mqtt]\nbroker = \"mqtt://\"\n"), HasSubstr("mqtt.broker: names no host"));
}

TEST(ConfigMqtt, EveryKey) {
  const MqttConfig m = parse(R"([mqtt]
broker = "mqtts://b:8884"
client_id = "rig-1"
topic_prefix = "lab/rig1"
classes = ["DISTANCE", "device", "SAMPLE"]
keepalive_s = 10
username = "gaitd"
password_file = "/etc/gaitd/mqtt.password"
ca_file = "/etc/ssl/lab-ca.pem"
cert_file = "/etc/gaitd/client.pem"
key_file = "/etc/gaitd/client.key"
queue_bytes = 1048576
reconnect_min_s = 2
reconnect_max_s = 60
commands = true
[mqtt.qos]
distance = 2
sample = 1
)")
                           .mqtt;
  EXPECT_EQ(m.client_id, "rig-1");
  EXPECT_EQ(m.topic_prefix, "lab/rig1");
  EXPECT_EQ(m.classes,
            (proto::ClassSet{proto::ServerClass::kDistance, proto::ServerClass::kDevice, proto::ServerClass::kSample}));
  EXPECT_EQ(m.qos[static_cast<std::size_t>(proto::ServerClass::kDistance)], 2);
  EXPECT_EQ(m.qos[static_cast<std::size_t>(proto::ServerClass::kSample)], 1);
  EXPECT_EQ(m.qos[static_cast<std::size_t>(proto::ServerClass::kSegment)], 1);
  EXPECT_EQ(m.keepalive_s, 10u);
  EXPECT_EQ(m.username, "gaitd");
  EXPECT_EQ(m.password_file, "/etc/gaitd/mqtt.password");
  EXPECT_EQ(m.key_file, "/etc/gaitd/client.key");
  EXPECT_EQ(m.queue_bytes, 1048576u);
  EXPECT_EQ(m.reconnect_max_s, 60u);
  EXPECT_TRUE(m.commands);
}

TEST(ConfigMqtt, BadValuesNameTheKey) {
  EXPECT_THAT(error_of("[mqtt]\ntopic_prefix = \"a/+/b\"\n"), HasSubstr("mqtt.topic_prefix: must be"));
  EXPECT_THAT(error_of("[mqtt]\ntopic_prefix = \"a/\"\n"), HasSubstr("mqtt.topic_prefix"));
  EXPECT_THAT(error_of("[mqtt]\ntopic_prefix = \"$SYS/x\"\n"), HasSubstr("mqtt.topic_prefix"));
  EXPECT_THAT(error_of("[mqtt]\nclasses = [\"TPV\"]\n"), HasSubstr("mqtt.classes: unknown class \"TPV\""));
  EXPECT_THAT(error_of("[mqtt]\nclasses = [\"STATS\"]\n"), HasSubstr("mqtt.classes: unknown class"));
  EXPECT_THAT(error_of("[mqtt]\nclasses = []\n"), HasSubstr("mqtt.classes: must name at least one class"));
  EXPECT_THAT(error_of("[mqtt.qos]\ndistance = 3\n"), HasSubstr("mqtt.qos.distance: must be between 0 and 2"));
  EXPECT_THAT(error_of("[mqtt.qos]\nstats = 1\n"), HasSubstr("unknown key 'mqtt.qos.stats'"));
  EXPECT_THAT(error_of("[mqtt]\nkeepalive_s = 1\n"), HasSubstr("mqtt.keepalive_s: must be between 5 and 65535"));
  EXPECT_THAT(error_of("[mqtt]\npassword_file = \"/x\"\n"), HasSubstr("mqtt.password_file: needs mqtt.username"));
  EXPECT_THAT(error_of("[mqtt]\nusername = \"u\"\npassword_file = \"rel\"\n"),
              HasSubstr("mqtt.password_file: must be an absolute path"));
  EXPECT_THAT(error_of("[mqtt]\nbroker = \"mqtt://b\"\nca_file = \"/ca.pem\"\n"),
              HasSubstr("mqtt.ca_file: applies to an mqtts:// broker only"));
  EXPECT_THAT(error_of("[mqtt]\nbroker = \"mqtts://b\"\ncert_file = \"/c.pem\"\n"),
              HasSubstr("mqtt.cert_file: cert_file and key_file go together"));
  EXPECT_THAT(error_of("[mqtt]\nreconnect_min_s = 10\nreconnect_max_s = 5\n"),
              HasSubstr("mqtt.reconnect_max_s: reconnect_max_s must be at least reconnect_min_s"));
  EXPECT_THAT(error_of("[mqtt]\nqueue_bytes = 10\n"), HasSubstr("mqtt.queue_bytes: must be between 65536"));
  EXPECT_THAT(error_of("[mqtt]\nbrokr = \"x\"\n"), HasSubstr("unknown key 'mqtt.brokr'"));
}

TEST(ConfigHttp, OffByDefaultLoopbackOnlyUnlessAllowed) {
  const HttpConfig off = parse("").http;
  EXPECT_FALSE(off.enabled());
  EXPECT_EQ(off.max_clients, 16u);
  EXPECT_EQ(off.max_connections, 128u);
  HttpConfig h = parse("[http]\nlisten = \"127.0.0.1:8080\"\n").http;
  EXPECT_TRUE(h.enabled());
  EXPECT_EQ(h.address, "127.0.0.1");
  EXPECT_EQ(h.port, 8080);
  h = parse("[http]\nlisten = \"[::1]:9000\"\nmax_clients = 4\nmax_connections = 10\n").http;
  EXPECT_EQ(h.address, "::1");
  EXPECT_EQ(h.port, 9000);
  EXPECT_EQ(h.max_clients, 4u);
  EXPECT_EQ(h.max_connections, 10u);
  h = parse("[http]\nlisten = \"off\"\n").http;
  EXPECT_FALSE(h.enabled());
  EXPECT_TRUE(h.off);
  h = parse("[http]\nlisten = \"localhost:8081\"\n").http;
  EXPECT_EQ(h.address, "127.0.0.1");
  EXPECT_THAT(
      error_of("[http]\nlisten = \"0.0.0.0:8080\"\n"),
      HasSubstr("http.listen: \"0.0.0.0:8080\" is not a loopback address; the live view has no authentication"));
  h = parse("[http]\nlisten = \"0.0.0.0:8080\"\nallow_remote = true\n").http;
  EXPECT_EQ(h.address, "0.0.0.0");
  EXPECT_THAT(error_of("[http]\nlisten = \"lab-pc:8080\"\n"), HasSubstr("http.listen: the address must be an IP"));
  EXPECT_THAT(error_of("[http]\nlisten = \"127.0.0.1\"\n"), HasSubstr("http.listen: must be ADDRESS:PORT"));
  EXPECT_THAT(error_of("[http]\nlisten = \"127.0.0.1:99999\"\n"), HasSubstr("http.listen: the port must be"));
  EXPECT_THAT(error_of("[http]\nmax_clients = 0\n"), HasSubstr("http.max_clients: must be between 1 and 1024"));
}

}  // namespace
}  // namespace gaitd::daemon
