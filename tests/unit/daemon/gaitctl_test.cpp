// gaitctl: the table renderings as pure functions, and the real binary against a real server (a
// scripted backend behind it): every client subcommand, NDJSON pass-through, exit codes.
#include <gmock/gmock.h>

#include "daemon/gaitctl/format.hpp"
#include "process.hpp"
#include "test_support.hpp"

namespace gaitd::daemon {
namespace {

using gaitctl::Json;
using test::eventually;
using test::Process;
using test::read_file;
using test::ScriptedBackend;
using test::ServerThread;
using ::testing::HasSubstr;
using ::testing::Not;

const std::vector<std::string> kStreams = {"mti-03700123/acc", "shimmer3-A1B2/accel_ln", "shimmer3-A1B2/accel_wr"};

TEST(GaitctlFormat, DistanceRow) {
  const Json d = Json::parse(
      R"({"class":"DISTANCE","stream":"mti-03700123/acc","segment":17,"duration":1.7,"estimates":{"cms":{"distance":0.0512,"noise":0.0031},"msi":{"distance":0.0503,"noise":0.0012},"ddi":{"distance":-0.0499,"noise":0.0016}},"primary":"msi","distance":0.0503,"quality":{"valid":true,"flags":[]}})");
  const std::string row = gaitctl::distance_row(d);
  EXPECT_THAT(row, HasSubstr("mti-03700123/acc"));
  EXPECT_THAT(row, HasSubstr("17"));
  EXPECT_THAT(row, HasSubstr("1.70"));
  EXPECT_THAT(row, HasSubstr("5.12"));
  EXPECT_THAT(row, HasSubstr("5.03*"));  // the primary method
  EXPECT_THAT(row, HasSubstr("-4.99"));
  EXPECT_THAT(row, HasSubstr("0.12"));  // the primary's noise, cm
  EXPECT_THAT(row, testing::EndsWith("  ok"));
  // Columns line up with the header.
  const std::string header = gaitctl::distance_header();
  EXPECT_EQ(header.find("SEG") + 3, row.find("17") + 2);
  EXPECT_THAT(header, HasSubstr("NOISE cm"));

  const Json bad = Json::parse(
      R"({"class":"DISTANCE","stream":"s","segment":2,"estimates":{},"primary":"msi","quality":{"valid":false,"flags":["gap","saturated"]}})");
  const std::string bad_row = gaitctl::distance_row(bad);
  EXPECT_THAT(bad_row, testing::EndsWith("INVALID gap,saturated"));
  EXPECT_THAT(bad_row, Not(HasSubstr("nan")));
  // A malformed object does not throw.
  EXPECT_NO_THROW(gaitctl::distance_row(Json::parse(R"({"class":"DISTANCE","estimates":[1],"quality":3})")));
}

TEST(GaitctlFormat, EventLines) {
  EXPECT_EQ(gaitctl::event_line(Json::parse(R"({"class":"OVERFLOW","samples":5,"other":1})")),
            "# overflow: 5 SAMPLE and 1 other objects dropped (this client reads too slowly)");
  EXPECT_THAT(gaitctl::event_line(Json::parse(
                  R"({"class":"DEVICE","device":"mti-1","state":"lost","message":"device went silent for 2 s"})")),
              HasSubstr("# device mti-1: lost — device went silent for 2 s"));
  EXPECT_THAT(gaitctl::event_line(Json::parse(
                  R"({"class":"CALIBRATION","stream":"a/acc","kind":"orientation","ok":true,"gravity":9.81})")),
              HasSubstr("# calibration a/acc orientation: ok"));
  EXPECT_THAT(gaitctl::event_line(Json::parse(R"({"class":"MARK","label":"go","streams":["a","b"]})")),
              HasSubstr("# mark 'go' on a, b"));
  EXPECT_EQ(gaitctl::event_line(Json::parse(R"({"class":"WATCH"})")), "");
  EXPECT_THAT(gaitctl::event_line(Json::parse(
                  R"({"class":"DEVICE","device":"mti-1","state":"reconnecting","message":"gone","retry_in":2})")),
              HasSubstr("reconnecting — gone (next attempt in 2.0 s)"));
  EXPECT_THAT(gaitctl::devices_table(Json::parse(R"({"class":"DEVICES","devices":[]})")), HasSubstr("no devices"));
  const std::string table = gaitctl::devices_table(Json::parse(
      R"({"class":"DEVICES","devices":[{"class":"DEVICE","device":"s","state":"streaming","streams":[{"stream":"s/accel_ln","sensor":"KXRB5-2042","rate":512,"calibrated":true}]},)"
      R"({"class":"DEVICE","device":"m","state":"reconnecting","message":"no such device","retry_in":0.5}]})"));
  EXPECT_THAT(table, HasSubstr("s/accel_ln @512 Hz KXRB5-2042 (calibrated)"));
  EXPECT_THAT(table, HasSubstr("no such device\n    next attempt in 0.5 s"));
  EXPECT_THAT(
      gaitctl::stats_table(Json::parse(
          R"({"class":"STATS","uptime":2.5,"devices":[{"device":"d1","frames":10,"bad_frames":1,"bad_length":2}],"clients":[{"client":3,"self":true}]})")),
      HasSubstr("3 (you)"));
}

class GaitctlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::unique_temp_dir("gaitctl");
    socket_ = (dir_ / "gaitd.sock").string();
    server_ = std::make_unique<ServerThread>(config_, socket_, &backend_);
    ASSERT_TRUE(server_->open());
    ASSERT_TRUE(backend_.start(server_->server()));
  }
  void TearDown() override {
    backend_.stop();
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  // Runs gaitctl to completion; returns the exit code, output in out/err.
  int gaitctl(std::vector<std::string> args, std::string& out, std::string& err) {
    args.insert(args.begin(), GAITCTL_BINARY);
    Process p(args, {}, (dir_ / "out.txt").string(), (dir_ / "err.txt").string());
    const int code = p.wait();
    out = read_file(dir_ / "out.txt");
    err = read_file(dir_ / "err.txt");
    return code;
  }
  int gaitctl(std::vector<std::string> args, std::string& out) {
    std::string err;
    return gaitctl(std::move(args), out, err);
  }

  std::filesystem::path dir_;
  std::string socket_;
  ServerConfig config_;
  ScriptedBackend backend_{kStreams};
  std::unique_ptr<ServerThread> server_;
};

TEST_F(GaitctlTest, DevicesStatsRecordMark) {
  std::string out;
  std::string err;
  ASSERT_EQ(gaitctl({"devices", "--socket", socket_, "--format", "json"}, out, err), 0) << err;
  const Json devices = Json::parse(out);
  EXPECT_EQ(devices["class"], "DEVICES");
  EXPECT_EQ(devices["devices"][0]["device"], "mti-03700123");
  ASSERT_EQ(gaitctl({"devices", "--socket", socket_, "--format", "table"}, out), 0);
  EXPECT_THAT(out, HasSubstr("mti-03700123"));
  EXPECT_THAT(out, HasSubstr("streaming"));

  ASSERT_EQ(gaitctl({"stats", "--socket", socket_, "--format", "table"}, out), 0);
  EXPECT_THAT(out, HasSubstr("uptime"));
  EXPECT_THAT(out, HasSubstr("(you)"));
  ASSERT_EQ(gaitctl({"stats", "--socket", socket_}, out), 0);  // not a terminal: NDJSON
  EXPECT_EQ(Json::parse(out)["pipeline"]["segments"], 7);

  ASSERT_EQ(gaitctl({"record", "start", "trial", "--socket", socket_, "--format", "table"}, out), 0);
  EXPECT_THAT(out, HasSubstr("record recording 'trial'"));
  ASSERT_EQ(gaitctl({"record", "stop", "--socket", socket_}, out), 0);
  EXPECT_EQ(Json::parse(out)["class"], "RECORD");

  ASSERT_EQ(gaitctl({"mark", "heel strike", "--stream", "shimmer3-*", "--socket", socket_, "--format", "table"}, out),
            0);
  EXPECT_THAT(out, HasSubstr("mark 'heel strike' on shimmer3-A1B2/accel_ln, shimmer3-A1B2/accel_wr"));
  // The server's refusal becomes the exit code and names the command.
  EXPECT_EQ(gaitctl({"mark", "x", "--stream", "nothing-*", "--socket", socket_}, out, err), 1);
  EXPECT_THAT(err, HasSubstr("gaitctl: mark: no_stream"));
  EXPECT_EQ(backend_.handled(), (std::vector<std::string>{"devices", "devices", "record", "record", "mark", "mark"}));
}

TEST_F(GaitctlTest, CalibrateWaitsForResults) {
  // The scripted backend answers CALIBRATE; the pipeline's CALIBRATION results are published here.
  std::string out;
  std::string err;
  std::thread results([&] {
    ASSERT_TRUE(eventually([&] { return backend_.handled().size() == 1; }));
    for (const auto& stream : kStreams) {
      core::CalibrationResult r;
      r.ok = stream != "shimmer3-A1B2/accel_wr";
      r.gravity = 9.81;
      backend_.sink()->publish(Event{
          proto::ServerClass::kCalibration, stream, proto::encode_calibration(r, stream, std::nullopt), nullptr, {}});
    }
  });
  const int code = gaitctl({"calibrate", "--socket", socket_, "--format", "table", "--timeout", "20"}, out, err);
  results.join();
  EXPECT_EQ(code, 1) << "one stream failed to calibrate";
  EXPECT_THAT(out, HasSubstr("calibration mti-03700123/acc orientation: ok"));
  EXPECT_THAT(out, HasSubstr("calibration shimmer3-A1B2/accel_wr orientation: failed"));
  EXPECT_THAT(err, HasSubstr("keep the sensors still"));

  ASSERT_EQ(gaitctl({"calibrate", "--ofi", "--no-wait", "--socket", socket_}, out), 0);
  EXPECT_EQ(Json::parse(out)["class"], "CALIBRATE");
}

TEST_F(GaitctlTest, WatchPassesObjectsThroughAndStopsOnSigint) {
  Process watch({GAITCTL_BINARY, "watch", "--socket", socket_, "--class", "distance,device", "--stream", "mti-*"}, {},
                (dir_ / "watch.txt").string(), (dir_ / "watch.err").string());
  ASSERT_TRUE(eventually([&] { return server_->server().watched(proto::ServerClass::kDistance); }));
  std::vector<std::string> sent;
  for (std::uint32_t i = 1; i <= 3; ++i) {
    Event e = ScriptedBackend::distance("mti-03700123/acc", i);
    sent.push_back(e.line);
    ASSERT_TRUE(backend_.sink()->publish(std::move(e)));
    ASSERT_TRUE(backend_.sink()->publish(ScriptedBackend::distance("shimmer3-A1B2/accel_ln", i)));  // filtered out
  }
  ASSERT_TRUE(eventually([&] {
    const std::string text = read_file(dir_ / "watch.txt");
    return std::count(text.begin(), text.end(), '\n') >= 4;
  })) << read_file(dir_ / "watch.err");
  watch.signal(SIGINT);
  EXPECT_EQ(watch.wait(), 0);
  const std::string text = read_file(dir_ / "watch.txt");
  std::istringstream lines(text);
  std::string line;
  std::getline(lines, line);
  EXPECT_EQ(Json::parse(line)["class"], "WATCH");
  for (const auto& expected : sent) {
    ASSERT_TRUE(std::getline(lines, line));
    EXPECT_EQ(line + "\n", expected) << "NDJSON output must be the server's bytes";
  }
  EXPECT_FALSE(std::getline(lines, line)) << "unexpected: " << line;
}

TEST_F(GaitctlTest, WatchTableAndDaemonStop) {
  Process watch({GAITCTL_BINARY, "watch", "--socket", socket_, "--format", "table"}, {}, (dir_ / "watch.txt").string(),
                (dir_ / "watch.err").string());
  ASSERT_TRUE(eventually([&] { return server_->server().watched(proto::ServerClass::kDistance); }));
  ASSERT_TRUE(backend_.sink()->publish(ScriptedBackend::distance("mti-03700123/acc", 9)));
  ASSERT_TRUE(eventually([&] { return read_file(dir_ / "watch.txt").find("10.90*") != std::string::npos; }))
      << read_file(dir_ / "watch.txt");
  const std::string table = read_file(dir_ / "watch.txt");
  EXPECT_THAT(table, HasSubstr("STREAM"));
  EXPECT_THAT(table, HasSubstr("mti-03700123/acc"));
  // When gaitd stops, watch ends cleanly.
  backend_.stop();
  server_->stop();
  EXPECT_EQ(watch.wait(), 0) << read_file(dir_ / "watch.err");
  EXPECT_THAT(read_file(dir_ / "watch.err"), HasSubstr("gaitd stopped"));
}

TEST_F(GaitctlTest, ExitCodes) {
  std::string out;
  std::string err;
  EXPECT_EQ(gaitctl({"watch", "--socket", socket_, "--class", "NOPE"}, out, err), 2);
  EXPECT_THAT(err, HasSubstr("gaitctl: watch: bad_arg"));
  EXPECT_EQ(gaitctl({"devices", "--socket", (dir_ / "absent.sock").string()}, out, err), 1);
  EXPECT_THAT(err, HasSubstr("cannot connect to gaitd at"));
  EXPECT_EQ(gaitctl({}, out, err), 2);
  EXPECT_EQ(gaitctl({"frobnicate"}, out, err), 2);
  EXPECT_EQ(gaitctl({"watch", "--format", "xml", "--socket", socket_}, out, err), 2);
  EXPECT_THAT(err, HasSubstr("--format"));
  EXPECT_EQ(gaitctl({"record"}, out, err), 2);
  EXPECT_EQ(gaitctl({"--help"}, out, err), 0);
  for (const char* cmd : {"watch", "devices", "mark", "calibrate", "record", "stats"}) EXPECT_THAT(out, HasSubstr(cmd));
  EXPECT_EQ(gaitctl({"watch", "--help"}, out, err), 0);
  EXPECT_THAT(out, HasSubstr("--class"));
}

}  // namespace
}  // namespace gaitd::daemon
