// Issue 4 §6.5: a device that goes away mid-stream. The emulated Xsens MTi drops its link at a set
// device time (emulate: disconnect_at / reconnect_after, the pty closed under the real driver): the
// daemon reports DEVICE lost, closes the segment in progress with the device_lost quality flag (not
// valid), reconnects with back-off when the device returns, and streams DISTANCE again — while the
// other device is not disturbed.
#include <gmock/gmock.h>

#include "tests/system/support/system_support.hpp"

namespace gaitd::system_test {
namespace {

using ::testing::Contains;

TEST(Devices, LostDeviceFlagsTheOpenSegmentAndReconnects) {
  const auto dir = daemon::test::unique_temp_dir("devices");
  // The paper scenario's first stroke is under way at 4 s of device time (it runs from 2.45 s to 6.56 s).
  std::ofstream(dir / "gaitd.toml") << "[[device]]\ndriver = \"xsens-mti\"\nname = \"mti-lossy\"\nrate_hz = 120\n"
                                       "port = \"emulate:paper,model=mti-legacy,seed=1,disconnect_at=4.0,"
                                       "reconnect_after=1.5\"\n"
                                       "[[device]]\ndriver = \"shimmer3\"\nname = \"shimmer-steady\"\nrate_hz = 512\n"
                                       "port = \"emulate:paper,model=shimmer3-ls,seed=2\"\n";
  Gaitd gaitd(dir, {"--config", (dir / "gaitd.toml").string(), "--record", (dir / "captures").string()});
  ASSERT_TRUE(gaitd.ready()) << gaitd.log();
  LineClient c = gaitd.connect();
  ASSERT_TRUE(c.request(R"({"cmd":"watch","classes":["DEVICE","SEGMENT","DISTANCE"]})", "WATCH"));

  std::vector<std::string> states;  // mti-lossy's DEVICE states in order
  std::vector<Json> objects;        // and the objects
  std::optional<Json> flagged;      // the DISTANCE of the segment the loss cut
  std::size_t distances_after_return = 0, steady_distances = 0;
  bool returned = false;
  DistanceAudit audit;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline && !(returned && distances_after_return >= 1 && flagged)) {
    auto line = c.read_line(std::chrono::seconds(30));
    if (!line) break;
    audit.feed(*line);
    const Json j = Json::parse(*line);
    if (j["class"] == "DEVICE" && j["device"] == "mti-lossy") {
      states.push_back(j["state"]);
      objects.push_back(j);
      if (states.back() == "streaming" && std::count(states.begin(), states.end(), "lost") > 0) returned = true;
    }
    if (j["class"] != "DISTANCE") continue;
    const std::string stream = j["stream"];
    if (stream.rfind("shimmer-steady/", 0) == 0) ++steady_distances;
    if (stream.rfind("mti-lossy/", 0) != 0) continue;
    const auto& flags = j["quality"]["flags"];
    if (std::find(flags.begin(), flags.end(), "device_lost") != flags.end()) flagged = j;
    if (returned) ++distances_after_return;
  }
  // Both devices calibrated their orientation on the scenario's opening rest, and DEVICES says so.
  const auto devices = c.request(R"({"cmd":"devices"})", "DEVICES");
  ASSERT_TRUE(devices) << gaitd.log();
  for (const Json& d : (*devices)["devices"])
    for (const Json& s : d["streams"]) EXPECT_TRUE(s.value("calibrated", false)) << d.dump();
  EXPECT_EQ(gaitd.stop(), 0) << gaitd.log();
  ASSERT_THAT(states, Contains("lost")) << gaitd.log();
  // lost → reconnecting → (configuring) → streaming, in that order.
  const auto lost = std::find(states.begin(), states.end(), "lost");
  const auto again = std::find(lost, states.end(), "streaming");
  EXPECT_NE(std::find(lost, again, "reconnecting"), again) << "no reconnecting between lost and streaming";
  // PROTOCOL.md DEVICE: `lost` says why, then every `reconnecting` says when the next attempt is;
  // `message` belongs to those two states only; streams describe their sensor.
  EXPECT_EQ(std::find(states.begin(), lost, "reconnecting"), lost) << "reconnecting before the first lost";
  std::size_t described = 0;  // streaming DEVICE objects that list the streams
  for (const Json& d : objects) {
    const std::string state = d["state"];
    const bool failed = state == "lost" || state == "reconnecting";
    EXPECT_EQ(d.contains("message"), failed) << d.dump();
    EXPECT_EQ(d.contains("retry_in"), state == "reconnecting") << d.dump();
    if (state == "reconnecting") {
      EXPECT_GT(d["retry_in"].get<double>(), 0.0) << d.dump();
    }
    // The first `streaming` may come before the first sample announces the stream; a DEVICE follows.
    if (state != "streaming" || !d.contains("streams")) continue;
    ++described;
    for (const Json& s : d["streams"]) {
      EXPECT_EQ(s.value("sensor", ""), "ADXL206") << d.dump();  // the legacy MTi's accelerometer
      EXPECT_EQ(s.value("rate", 0.0), 120.0) << d.dump();
      EXPECT_GT(s.value("range", 0.0), 0.0) << d.dump();
      EXPECT_TRUE(s.contains("calibrated")) << d.dump();
    }
  }
  EXPECT_GE(described, 1u) << "no DEVICE watcher was told the streams";
  ASSERT_TRUE(returned) << "the device did not stream again";
  ASSERT_TRUE(flagged) << "no DISTANCE flagged device_lost";
  EXPECT_FALSE((*flagged)["quality"]["valid"].get<bool>()) << flagged->dump();
  EXPECT_GE(distances_after_return, 1u) << "no DISTANCE after the reconnect";
  EXPECT_GE(steady_distances, 1u) << "the other device stopped too";
  EXPECT_TRUE(audit.problems(false).empty()) << audit.problems(false).front();

  // The capture tells the same story offline: the configured names, and the cut segment flagged.
  std::vector<std::filesystem::path> files;
  for (const auto& e : std::filesystem::directory_iterator(dir / "captures")) files.push_back(e.path());
  ASSERT_EQ(files.size(), 1u);
  const auto analyzed = run_command(dir, {gaitctl_binary(), "analyze", files[0].string(), "--format", "jsonl"});
  ASSERT_EQ(analyzed.code, 0) << analyzed.err;
  bool offline_flagged = false;
  for (const auto& line : split_lines(analyzed.out)) {
    const Json row = Json::parse(line);
    const std::string stream = row["stream"];
    EXPECT_TRUE(stream.rfind("mti-lossy/", 0) == 0 || stream.rfind("shimmer-steady/", 0) == 0) << stream;
    if (stream == (*flagged)["stream"] && row["segment"] == (*flagged)["segment"]) {
      const auto& flags = row["flags"];
      offline_flagged = offline_flagged || std::find(flags.begin(), flags.end(), "device_lost") != flags.end();
    }
  }
  EXPECT_TRUE(offline_flagged) << "the offline analysis does not flag the segment the loss cut";
  if (!::testing::Test::HasFailure()) std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace gaitd::system_test
