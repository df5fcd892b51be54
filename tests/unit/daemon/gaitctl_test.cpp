// gaitctl: the table renderings as pure functions, and the real binary against a real server (a
// scripted backend behind it): every client subcommand, NDJSON pass-through, exit codes.
#include <gmock/gmock.h>

#include <cmath>
#include <map>
#include <sstream>

#include "core/sim/scenario.hpp"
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

const char* const kDistance =
    R"({"class":"DISTANCE","stream":"mti-03700123/acc","segment":17,"duration":1.7,"estimates":{"cms":{"distance":0.0512,"noise":0.0031},"lra":{"distance":0.0503,"noise":0.0012},"msi":{"distance":0.0503,"noise":0.0012},"ddi":{"distance":-0.0499,"noise":0.0016}},"primary":"msi","distance":0.0503,"quality":{"valid":true,"flags":[]}})";

std::vector<std::string> keys(const gaitctl::DistanceTable& t) {
  std::vector<std::string> k;
  for (const auto& c : t.columns()) k.push_back(c.key);
  return k;
}

TEST(GaitctlFormat, DistanceRow) {
  const Json d = Json::parse(kDistance);
  gaitctl::TableChoice wide;
  wide.wide = true;
  const gaitctl::DistanceTable table(wide);
  const std::string row = table.row(d);
  EXPECT_THAT(row, HasSubstr("mti-03700123/acc"));
  EXPECT_THAT(row, HasSubstr("17"));
  EXPECT_THAT(row, HasSubstr("1.70"));
  EXPECT_THAT(row, HasSubstr("5.12"));
  EXPECT_THAT(row, HasSubstr("5.03*"));  // the primary method
  EXPECT_THAT(row, HasSubstr("-4.99"));
  EXPECT_THAT(row, HasSubstr("0.12"));  // the primary's noise, cm
  EXPECT_THAT(row, testing::EndsWith("  ok"));
  // Columns line up with the header: every heading ends where its cells end.
  const std::string header = table.header();
  EXPECT_EQ(header.find("SEG") + 3, row.find("17") + 2);
  EXPECT_EQ(header.find("MSI cm") + 6, row.find("5.03*") + 5);
  EXPECT_EQ(header.find("DDI cm") + 6, row.find("-4.99") + 5);
  EXPECT_THAT(header, HasSubstr("NOISE"));
  EXPECT_EQ(header.find("FLAGS"), row.find("ok"));

  const Json bad = Json::parse(
      R"({"class":"DISTANCE","stream":"s","segment":2,"estimates":{},"primary":"msi","quality":{"valid":false,"flags":["gap","saturated"]}})");
  const std::string bad_row = table.row(bad);
  EXPECT_THAT(bad_row, testing::EndsWith("INVALID gap,saturated"));
  EXPECT_THAT(bad_row, Not(HasSubstr("nan")));
  // A malformed object does not throw.
  EXPECT_NO_THROW(table.row(Json::parse(R"({"class":"DISTANCE","estimates":[1],"quality":3})")));
}

TEST(GaitctlFormat, ColumnsFitTheTerminal) {
  // The stream names gaitd --simulate publishes are up to 22 characters (shimmer3-XXXX/accel_ln).
  for (int columns : {80, 100, 120}) {
    gaitctl::TableChoice choice;
    choice.terminal_columns = columns;
    choice.primary = "msi";
    const gaitctl::DistanceTable table(choice);
    const std::string row = table.row(Json::parse(kDistance));
    EXPECT_LE(table.header().size(), static_cast<std::size_t>(columns)) << table.header();
    EXPECT_LE(row.size(), static_cast<std::size_t>(columns)) << row;
    EXPECT_TRUE(table.shows("msi")) << columns;
    EXPECT_FALSE(table.shows("lra")) << "LRA equals MSI: not shown by default";
    EXPECT_THAT(table.legend(), HasSubstr("LRA"));
    std::istringstream legend(table.legend());
    for (std::string line; std::getline(legend, line);) {
      EXPECT_EQ(line.rfind("# ", 0), 0u) << line;
      EXPECT_LE(line.size(), static_cast<std::size_t>(columns) + 8) << line;  // + multi-byte σ, ·
    }
  }
  gaitctl::TableChoice narrow;
  narrow.terminal_columns = 80;
  const gaitctl::DistanceTable at80(narrow);
  EXPECT_EQ(keys(at80),
            (std::vector<std::string>{"stream", "segment", "duration", "msi", "ofi", "ddi", "noise", "flags"}));
  EXPECT_EQ(at80.hidden_columns(), (std::vector<std::string>{"lri", "cms"}));
  std::string legend;  // the wrapped lines joined again
  std::istringstream lines(at80.legend());
  for (std::string line; std::getline(lines, line);) legend += line.substr(1);
  EXPECT_THAT(legend, HasSubstr("Hidden at this width: LRI, CMS (--wide, --methods)."));
  EXPECT_THAT(legend, HasSubstr("LRA, the additive velocity reset, equals MSI exactly: not shown"));
  gaitctl::TableChoice roomy;
  roomy.terminal_columns = 120;
  const gaitctl::DistanceTable at120(roomy);
  EXPECT_EQ(keys(at120), (std::vector<std::string>{"stream", "segment", "duration", "cms", "lri", "msi", "ofi", "ddi",
                                                   "noise", "flags"}));
  EXPECT_TRUE(at120.hidden_columns().empty());
  // The primary method is never dropped, whichever it is.
  narrow.primary = "cms";
  EXPECT_TRUE(gaitctl::DistanceTable(narrow).shows("cms"));
  EXPECT_LE(gaitctl::DistanceTable(narrow).header().size(), 80u);
  // --methods is exactly what is asked, --wide everything (LRA too), whatever the width.
  gaitctl::TableChoice asked;
  asked.terminal_columns = 60;
  asked.methods = {"ddi", "lra"};
  EXPECT_EQ(keys(gaitctl::DistanceTable(asked)),
            (std::vector<std::string>{"stream", "segment", "duration", "lra", "ddi", "noise", "flags"}));
  gaitctl::TableChoice wide;
  wide.terminal_columns = 60;
  wide.wide = true;
  EXPECT_TRUE(gaitctl::DistanceTable(wide).shows("lra"));
  EXPECT_TRUE(gaitctl::DistanceTable(wide).shows("lri"));
  EXPECT_THAT(gaitctl::DistanceTable(wide).legend(), Not(HasSubstr("LRA, the additive")));
  // No terminal and no $COLUMNS: every default column.
  EXPECT_EQ(keys(gaitctl::DistanceTable(gaitctl::TableChoice{})), keys(at120));
  // A long stream name widens its column and the row still lines up.
  gaitctl::TableChoice long_names;
  long_names.stream_width = 30;
  const gaitctl::DistanceTable t(long_names);
  EXPECT_EQ(t.header().find("SEG") + 3, t.row(Json::parse(kDistance)).find("17") + 2);
}

// A gaitd --simulate=walk DISTANCE (gait mode, axis travel) with its stride.
const char* const kStrideDistance =
    R"({"class":"DISTANCE","stream":"shimmer3-4E9A/accel_wr","segment":9,"duration":1.03,"axis":"travel","estimates":{"cms":{"distance":1.6,"noise":0.002},"lri":{"distance":0.7,"noise":0.001},"lra":{"distance":1.5812,"noise":0.0004},"msi":{"distance":1.5812,"noise":0.0004},"ofi":{"distance":1.58,"noise":0.0005},"ddi":{"distance":1.5799,"noise":0.0005}},"primary":"msi","distance":1.5812,"quality":{"valid":true,"flags":["impact_clipped"]},"attitude":{"tracked":true,"turn_deg":-89.96,"correction_deg":0.08},"stride":{"length":1.5812,"time":1.03,"turn_deg":-89.96,"vertical":-0.0021,"clearance":0.152,"speed":1.535,"bout":1,"number":7}})";

TEST(GaitctlFormat, StrideColumnsFitTheTerminal) {
  const Json d = Json::parse(kStrideDistance);
  for (int columns : {80, 100, 120}) {
    gaitctl::TableChoice choice;
    choice.terminal_columns = columns;
    choice.primary = "msi";
    choice.strides = true;
    const gaitctl::DistanceTable table(choice);
    const std::string header = table.header(), row = table.row(d);
    SCOPED_TRACE(header + "\n" + row);
    EXPECT_LE(header.size(), static_cast<std::size_t>(columns));
    // Room for gait mode's usual flags, cut with '…' when longer.
    EXPECT_LE(table.width() + 16, columns);
    for (const char* key : {"stream", "segment", "msi", "stride_length", "stride_time", "stride_turn",
                            "stride_clearance", "flags"})
      EXPECT_TRUE(table.shows(key)) << key << " at " << columns;
    // Each stride cell ends under its heading.
    EXPECT_EQ(header.find("LEN m") + 5, row.find("1.581") + 5);
    EXPECT_EQ(header.find("TIME s") + 6, row.find("1.03", header.find("LEN m")) + 4);
    EXPECT_EQ(header.find("TURN") + 4, row.find("-90.0") + 5);
    EXPECT_EQ(header.find("CLR cm") + 6, row.find("15.2") + 4);
    EXPECT_THAT(row, HasSubstr("  impact_cl"));
    // A flag list longer than the terminal's room is cut with '…', never wrapped; INVALID stays.
    Json flagged = d;
    flagged["quality"] = Json::parse(R"({"valid":false,"flags":["not_at_rest","not_closed","impact_clipped"]})");
    const std::string cut = table.row(flagged);
    EXPECT_THAT(cut, testing::EndsWith("…"));
    EXPECT_EQ(cut.size(), static_cast<std::size_t>(columns) + 2) << "'…' is 3 bytes, 1 column";
    EXPECT_THAT(cut, HasSubstr("  INVALID not_"));
    std::string legend;
    std::istringstream lines(table.legend());
    for (std::string line; std::getline(lines, line);) {
      EXPECT_LE(line.size(), static_cast<std::size_t>(columns) + 8) << line;
      legend += line.substr(1);
    }
    EXPECT_THAT(legend, HasSubstr("LEN its length (m)"));
    EXPECT_THAT(legend, HasSubstr("CLR the foot's highest point above the start (cm)"));
  }
  // 80 columns: the other methods, DUR and NOISE make room for the stride, and the legend says so.
  gaitctl::TableChoice at80;
  at80.terminal_columns = 80;
  at80.primary = "msi";
  at80.strides = true;
  const gaitctl::DistanceTable t80(at80);
  EXPECT_EQ(keys(t80), (std::vector<std::string>{"stream", "segment", "msi", "stride_length", "stride_time",
                                                 "stride_turn", "stride_clearance", "flags"}));
  std::string legend;
  std::istringstream lines(t80.legend());
  for (std::string line; std::getline(lines, line);) legend += line.substr(1);
  EXPECT_THAT(legend, HasSubstr("Hidden at this width: LRI, CMS, OFI, DDI, DUR, NOISE (--wide, --methods)."));
  // 120: all but LRI and CMS.
  at80.terminal_columns = 120;
  EXPECT_EQ(gaitctl::DistanceTable(at80).hidden_columns(), (std::vector<std::string>{"lri", "cms"}));
  // Without a stride (motion mode) no stride column, and a DISTANCE without one reads "-".
  at80.strides = false;
  EXPECT_FALSE(gaitctl::DistanceTable(at80).shows("stride_length"));
  gaitctl::TableChoice wide;
  wide.wide = true;
  wide.strides = true;
  EXPECT_THAT(gaitctl::DistanceTable(wide).row(d), testing::EndsWith("  impact_clipped")) << "--wide: never cut";
  const std::string no_stride = gaitctl::DistanceTable(wide).row(Json::parse(kDistance));
  EXPECT_THAT(no_stride, HasSubstr("      -      -     -      -  ok"));
  // A straight stride turns 0.0, not -0.0.
  Json straight = d;
  straight["stride"]["turn_deg"] = -0.004;
  EXPECT_THAT(gaitctl::DistanceTable(wide).row(straight), HasSubstr("   0.0"));
  EXPECT_THAT(gaitctl::DistanceTable(wide).row(straight), Not(HasSubstr("-0.0")));
}

TEST(GaitctlFormat, BoutLine) {
  // Long '#' lines are wrapped to the terminal as '#' lines.
  const std::string wrapped = gaitctl::fit_comment("# " + std::string(50, 'a') + " " + std::string(50, 'b'), 80);
  EXPECT_EQ(wrapped, "# " + std::string(50, 'a') + "\n# " + std::string(50, 'b'));
  EXPECT_EQ(gaitctl::fit_comment("# short", 80), "# short");
  EXPECT_EQ(gaitctl::fit_comment("# " + std::string(100, 'c'), 0), "# " + std::string(100, 'c'));
  EXPECT_EQ(
      gaitctl::event_line(Json::parse(
          R"({"class":"BOUT","stream":"mti-01704F2A/acc","bout":1,"strides":11,"valid_strides":10,"t_start":2.24,"t_end":12.03,"duration":9.79,"distance":14.61,"cadence":134.8,"stride_length":1.328,"stride_time":0.89,"speed":1.49})")),
      "# bout mti-01704F2A/acc #1: 11 strides (10 valid), 14.61 m in 9.8 s, cadence 134.8 steps/min, stride "
      "1.328 m / 0.89 s, 1.49 m/s");
  // No valid stride: no means, and nothing made up.
  EXPECT_EQ(gaitctl::event_line(Json::parse(
                R"({"class":"BOUT","stream":"s","bout":2,"strides":1,"valid_strides":0,"duration":1.0,"distance":0,"cadence":120})")),
            "# bout s #2: 1 strides (0 valid), 0.00 m in 1.0 s, cadence 120.0 steps/min");
}

TEST(GaitctlFormat, DevicesTableSpacesLongPorts) {
  const std::string table = gaitctl::devices_table(Json::parse(
      R"({"class":"DEVICES","devices":[{"class":"DEVICE","device":"mti-0","driver":"xsens-mti","port":"emulate:paper,model=mti-legacy,seed=1","state":"streaming"}]})"));
  EXPECT_THAT(table, HasSubstr("emulate:paper,model=mti-legacy,seed=1  streaming"));
  const auto header_end = table.find('\n');
  EXPECT_EQ(table.find("STATE"), table.find("streaming") - header_end - 1) << table;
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
    return std::count(text.begin(), text.end(), '\n') >= 3;
  })) << read_file(dir_ / "watch.err");
  watch.signal(SIGINT);
  EXPECT_EQ(watch.wait(), 0);
  const std::string text = read_file(dir_ / "watch.txt");
  std::istringstream lines(text);
  std::string line;
  // No WATCH reply: `| jq .distance` sees DISTANCE objects only (--print-reply keeps it).
  for (const auto& expected : sent) {
    ASSERT_TRUE(std::getline(lines, line));
    EXPECT_EQ(line + "\n", expected) << "NDJSON output must be the server's bytes";
  }
  EXPECT_FALSE(std::getline(lines, line)) << "unexpected: " << line;
}

TEST_F(GaitctlTest, WatchJsonSaysWhenNothingMatchesAndCanKeepTheReply) {
  // Global options before the command, as the README writes them.
  Process watch(
      {GAITCTL_BINARY, "--socket", socket_, "--format", "json", "watch", "--stream", "nomatch*", "--print-reply"}, {},
      (dir_ / "watch.txt").string(), (dir_ / "watch.err").string());
  ASSERT_TRUE(eventually([&] { return read_file(dir_ / "watch.err").find("no stream matches") != std::string::npos; }))
      << read_file(dir_ / "watch.err");
  watch.signal(SIGINT);
  EXPECT_EQ(watch.wait(), 0);
  const std::string err = read_file(dir_ / "watch.err");
  EXPECT_THAT(err, HasSubstr("no stream matches 'nomatch*' yet"));
  // It lists the streams there are, so a typo shows.
  EXPECT_THAT(err, HasSubstr("streams now: "));
  const std::string out = read_file(dir_ / "watch.txt");
  ASSERT_FALSE(out.empty());
  EXPECT_EQ(Json::parse(out.substr(0, out.find('\n')))["class"], "WATCH");
}

TEST_F(GaitctlTest, WatchTableAndDaemonStop) {
  Process watch({GAITCTL_BINARY, "watch", "--socket", socket_, "--format", "table"}, {}, (dir_ / "watch.txt").string(),
                (dir_ / "watch.err").string());
  ASSERT_TRUE(eventually([&] { return server_->server().watched(proto::ServerClass::kDistance); }));
  // A table client asks for no SEGMENT objects unless --verbose: every segment has its row.
  EXPECT_FALSE(server_->server().watched(proto::ServerClass::kSegment));
  ASSERT_TRUE(backend_.sink()->publish(ScriptedBackend::distance("mti-03700123/acc", 9)));
  ASSERT_TRUE(eventually([&] { return read_file(dir_ / "watch.txt").find("10.90*") != std::string::npos; }))
      << read_file(dir_ / "watch.txt");
  const std::string table = read_file(dir_ / "watch.txt");
  EXPECT_THAT(table, HasSubstr("STREAM"));
  EXPECT_THAT(table, HasSubstr("mti-03700123/acc"));
  EXPECT_THAT(table, HasSubstr("# Distances in cm"));  // the legend
  EXPECT_THAT(table, HasSubstr("* marks the primary method"));
  EXPECT_THAT(table, Not(HasSubstr("LRA cm")));
  // Three streams exist: the count says so, and that later ones are added.
  EXPECT_THAT(read_file(dir_ / "watch.err"), HasSubstr("# watching 3 streams so far"));
  // When gaitd stops, watch ends cleanly.
  backend_.stop();
  server_->stop();
  EXPECT_EQ(watch.wait(), 0) << read_file(dir_ / "watch.err");
  EXPECT_THAT(read_file(dir_ / "watch.err"), HasSubstr("gaitd stopped"));
}

TEST_F(GaitctlTest, GlobalOptionsBeforeOrAfterTheCommand) {
  std::string out;
  std::string err;
  ASSERT_EQ(gaitctl({"--socket", socket_, "--format", "json", "devices"}, out, err), 0) << err;
  EXPECT_EQ(Json::parse(out)["class"], "DEVICES");
  ASSERT_EQ(gaitctl({"--socket", socket_, "devices", "--format", "table"}, out, err), 0) << err;
  EXPECT_THAT(out, HasSubstr("DEVICE"));
  ASSERT_EQ(gaitctl({"--format", "table", "record", "status", "--socket", socket_}, out, err), 0) << err;
  EXPECT_THAT(out, HasSubstr("record recording"));
  ASSERT_EQ(gaitctl({"record", "--socket", socket_, "start", "x"}, out, err), 0) << err;
  // The GAITD_SOCKET environment variable is the fallback.
  Process p({GAITCTL_BINARY, "stats"}, {"GAITD_SOCKET=" + socket_}, (dir_ / "o.txt").string(),
            (dir_ / "e.txt").string());
  EXPECT_EQ(p.wait(), 0) << read_file(dir_ / "e.txt");
  // The offline commands have no use for them and say so instead of ignoring them.
  EXPECT_EQ(gaitctl({"--socket", socket_, "capture", "info", "x.gaitcap"}, out, err), 2);
  EXPECT_THAT(err, HasSubstr("the global --socket is for the client commands"));
  // analyze keeps its own --format (csv|jsonl) after the command.
  EXPECT_EQ(gaitctl({"analyze", (dir_ / "absent.gaitcap").string(), "--format", "jsonl"}, out, err), 3);
}

TEST_F(GaitctlTest, HelpAndUsageMessages) {
  std::string out;
  std::string err;
  ASSERT_EQ(gaitctl({"--help"}, out, err), 0);
  EXPECT_THAT(out, HasSubstr("--socket PATH"));
  EXPECT_THAT(out, HasSubstr("--format table|json"));
  EXPECT_THAT(out, HasSubstr("Global options (before or after the command)"));
  // A command's help lists its own options and the global ones; `--help` before it works too.
  for (const std::vector<std::string>& args :
       {std::vector<std::string>{"watch", "--help"}, std::vector<std::string>{"--help", "watch"}}) {
    ASSERT_EQ(gaitctl(args, out, err), 0);
    EXPECT_THAT(out, HasSubstr("--class"));
    EXPECT_THAT(out, HasSubstr("--wide"));
    EXPECT_THAT(out, HasSubstr("--socket PATH"));
  }
  EXPECT_EQ(gaitctl({"frobnicate"}, out, err), 2);
  EXPECT_THAT(err, HasSubstr("unknown command 'frobnicate' (commands: watch, devices,"));
  EXPECT_EQ(gaitctl({"record"}, out, err), 2);
  EXPECT_THAT(err, HasSubstr("gaitctl record: needs one of: start, stop, status"));
  EXPECT_THAT(err, HasSubstr("Run 'gaitctl record --help'"));
  EXPECT_EQ(gaitctl({"analyze"}, out, err), 2);
  EXPECT_THAT(err, HasSubstr("Run 'gaitctl analyze --help'"));
  EXPECT_EQ(gaitctl({}, out, err), 2);
  EXPECT_THAT(err, HasSubstr("a command is required"));
  EXPECT_EQ(gaitctl({"watch", "--methods", "xyz", "--socket", socket_}, out, err), 2);
  EXPECT_THAT(err, HasSubstr("--methods: unknown method 'xyz'"));
}

TEST_F(GaitctlTest, SimulateDoesNotOverwriteWithoutForce) {
  std::string out;
  std::string err;
  const std::string file = (dir_ / "w.gaitcap").string();
  const std::vector<std::string> args = {"simulate",   "--scenario", "static",   "--device", "shimmer3",
                                         "--duration", "1",          "--output", file};
  ASSERT_EQ(gaitctl(args, out, err), 0) << err;
  const auto size = std::filesystem::file_size(file);
  EXPECT_EQ(gaitctl(args, out, err), 2);
  EXPECT_THAT(err, HasSubstr("w.gaitcap exists (--force overwrites it)"));
  EXPECT_FALSE(std::filesystem::exists(dir_ / "w-1.gaitcap")) << "no silent new name";
  EXPECT_EQ(std::filesystem::file_size(file), size);
  std::vector<std::string> forced = {"simulate",   "--scenario", "static",   "--device", "shimmer3",
                                     "--duration", "2",          "--output", file,       "--force"};
  ASSERT_EQ(gaitctl(forced, out, err), 0) << err;
  EXPECT_GT(std::filesystem::file_size(file), size);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "w-1.gaitcap"));
  // A Shimmer3 rate that is not 32768 Hz / N is said, with the rate it runs at.
  forced.insert(forced.end(), {"--rate", "500"});
  ASSERT_EQ(gaitctl(forced, out, err), 0) << err;
  EXPECT_THAT(err, HasSubstr("rate_hz = 500 is not 32768 Hz / N; the device runs at 496.485 Hz (N = 66)"));
}

std::vector<std::string> split(const std::string& line, char sep = ',') {
  std::vector<std::string> cells;
  std::stringstream in(line);
  for (std::string cell; std::getline(in, cell, sep);) cells.push_back(cell);
  if (!line.empty() && line.back() == sep) cells.emplace_back();
  return cells;
}

// CSV text as rows of named cells.
std::vector<std::map<std::string, std::string>> csv_rows(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = split(line);
  std::vector<std::map<std::string, std::string>> rows;
  while (std::getline(in, line)) {
    const std::vector<std::string> cells = split(line);
    EXPECT_EQ(cells.size(), header.size()) << line;
    std::map<std::string, std::string> row;
    for (std::size_t i = 0; i < header.size() && i < cells.size(); ++i) row[header[i]] = cells[i];
    rows.push_back(std::move(row));
  }
  return rows;
}

// A walk, end to end as a user runs it: `gaitctl simulate --scenario walk` records a foot-worthy
// MTi and gait-mode settings, `gaitctl analyze` re-runs them and finds every stride of the
// simulator's walk (its ground truth) with its length, turn and bout, and every bout.
TEST_F(GaitctlTest, AnalyzeASimulatedWalkGivesStridesAndBouts) {
  std::string out;
  std::string err;
  const std::string capture = (dir_ / "walk.gaitcap").string();
  ASSERT_EQ(gaitctl({"simulate", "--scenario", "walk", "--device", "xsens-mti", "--output", capture}, out, err), 0)
      << err;
  const std::string jsonl = (dir_ / "walk.jsonl").string();
  ASSERT_EQ(gaitctl({"analyze", capture, "--format", "jsonl", "--output", jsonl, "--no-progress"}, out, err), 0) << err;
  std::vector<Json> rows, bouts;
  {
    std::istringstream in(read_file(jsonl));
    for (std::string line; std::getline(in, line);) {
      Json j = Json::parse(line);
      (j.value("kind", "") == "bout" ? bouts : rows).push_back(std::move(j));
    }
  }
  // The truth: one period of the same walk (seed 1), strides only.
  const auto scenario = core::sim::Scenario::parse("walk", 1);
  ASSERT_TRUE(scenario);
  const std::vector<core::sim::Stroke>& truth = scenario->strokes();
  ASSERT_GE(truth.size(), 20u);

  std::vector<Json> msi;
  for (const Json& r : rows)
    if (r["method"] == "msi") msi.push_back(r);
  ASSERT_EQ(msi.size(), truth.size()) << "one segment per stride, none spurious";
  double sq = 0.0;
  std::uint32_t bout = 0, number = 0;
  for (std::size_t i = 0; i < msi.size(); ++i) {
    const Json& r = msi[i];
    SCOPED_TRACE("stride " + std::to_string(i + 1) + ": " + r.dump());
    EXPECT_EQ(r["axis"], "travel");
    EXPECT_TRUE(r["valid"].get<bool>());
    EXPECT_TRUE(r["attitude"]["tracked"].get<bool>());
    ASSERT_TRUE(r.contains("stride"));
    const Json& st = r["stride"];
    // The stride is the primary's displacement: its horizontal norm, its vertical part.
    const double horizontal = std::hypot(r["vector"][0].get<double>(), r["vector"][1].get<double>());
    EXPECT_DOUBLE_EQ(r["horizontal"].get<double>(), horizontal);
    EXPECT_DOUBLE_EQ(r["vertical"].get<double>(), r["vector"][2].get<double>());
    EXPECT_DOUBLE_EQ(st["length"].get<double>(), horizontal);
    EXPECT_DOUBLE_EQ(st["vertical"].get<double>(), r["vector"][2].get<double>());
    EXPECT_NEAR(st["speed"].get<double>(), st["length"].get<double>() / st["time"].get<double>(), 1e-9);
    EXPECT_NEAR(st["turn_deg"].get<double>(), r["attitude"]["turn_deg"].get<double>(), 1e-9);
    // Compass heading: clockwise from x towards east (−y).
    const double heading = std::atan2(-r["vector"][1].get<double>(), r["vector"][0].get<double>()) * 180 / M_PI;
    EXPECT_NEAR(r["heading_deg"].get<double>(), heading < 0 ? heading + 360 : heading, 1e-6);
    // Against the truth.
    const double rel = st["length"].get<double>() / truth[i].distance - 1.0;
    sq += rel * rel;
    EXPECT_NEAR(st["turn_deg"].get<double>(), truth[i].heading_change * 180 / M_PI, 3.0);
    // The highest point above the start: at least the start and the end; and the truth's, to what
    // the pipeline holds on this walk (flat ground: its vertical ends 0–6 cm high, clearance ≤ 3 cm).
    EXPECT_GE(st["clearance"].get<double>(), std::max(0.0, st["vertical"].get<double>()));
    EXPECT_NEAR(st["vertical"].get<double>(), truth[i].displacement.z(), 0.08);
    EXPECT_NEAR(st["clearance"].get<double>(), truth[i].clearance, 0.05);
    // Bouts and numbers count up.
    if (st["bout"].get<std::uint32_t>() != bout) {
      EXPECT_EQ(st["bout"].get<std::uint32_t>(), bout + 1);
      bout = st["bout"].get<std::uint32_t>();
      number = 0;
    }
    EXPECT_EQ(st["number"].get<std::uint32_t>(), ++number);
  }
  EXPECT_LE(std::sqrt(sq / static_cast<double>(msi.size())), 0.02) << "stride length RMS error";

  // One BOUT object per bout, after its last stride, with the protocol's fields.
  ASSERT_EQ(bouts.size(), bout);
  for (const Json& b : bouts) {
    SCOPED_TRACE(b.dump());
    std::uint32_t strides = 0;
    double distance = 0.0, time = 0.0;
    for (const Json& r : msi)
      if (r["stride"]["bout"] == b["bout"]) {
        ++strides;
        distance += r["stride"]["length"].get<double>();
        time += r["stride"]["time"].get<double>();
      }
    EXPECT_EQ(b["strides"].get<std::uint32_t>(), strides);
    EXPECT_EQ(b["valid_strides"].get<std::uint32_t>(), strides);
    EXPECT_NEAR(b["distance"].get<double>(), distance, 1e-9);
    EXPECT_NEAR(b["stride_length"].get<double>(), distance / strides, 1e-9);
    EXPECT_NEAR(b["stride_time"].get<double>(), time / strides, 1e-9);
    EXPECT_NEAR(b["speed"].get<double>(), distance / time, 1e-9);
    EXPECT_NEAR(b["cadence"].get<double>(), 120.0 * strides / b["duration"].get<double>(), 1e-9);
    for (const char* key : {"stream", "t_start", "t_end", "duration"}) EXPECT_TRUE(b.contains(key)) << key;
  }

  // CSV: the same numbers in the documented columns; bouts in their own file, or a note on stderr.
  const std::string csv = (dir_ / "walk.csv").string();
  ASSERT_EQ(gaitctl({"analyze", capture, "--methods", "msi", "--output", csv, "--no-progress"}, out, err), 0) << err;
  EXPECT_THAT(err, HasSubstr(std::to_string(bouts.size()) + " bouts of walking not written (--bouts FILE"));
  const std::string bouts_csv = (dir_ / "bouts.csv").string();
  ASSERT_EQ(gaitctl({"analyze", capture, "--methods", "msi", "--output", csv, "--bouts", bouts_csv, "--no-progress"},
                    out, err),
            0)
      << err;
  EXPECT_THAT(err, Not(HasSubstr("not written")));
  const auto csv_segments = csv_rows(read_file(csv));
  ASSERT_EQ(csv_segments.size(), msi.size());
  for (std::size_t i = 0; i < msi.size(); ++i) {
    const auto& c = csv_segments[i];
    const Json& j = msi[i];
    EXPECT_EQ(c.at("axis"), "travel");
    EXPECT_EQ(std::stod(c.at("horizontal")), j["horizontal"].get<double>());
    EXPECT_EQ(std::stod(c.at("heading_deg")), j["heading_deg"].get<double>());
    EXPECT_EQ(c.at("attitude_tracked"), "true");
    EXPECT_EQ(std::stod(c.at("turn_deg")), j["attitude"]["turn_deg"].get<double>());
    EXPECT_EQ(std::stod(c.at("correction_deg")), j["attitude"]["correction_deg"].get<double>());
    EXPECT_EQ(std::stod(c.at("stride_length")), j["stride"]["length"].get<double>());
    EXPECT_EQ(std::stod(c.at("stride_time")), j["stride"]["time"].get<double>());
    EXPECT_EQ(std::stod(c.at("stride_turn_deg")), j["stride"]["turn_deg"].get<double>());
    EXPECT_EQ(std::stod(c.at("stride_vertical")), j["stride"]["vertical"].get<double>());
    EXPECT_EQ(std::stod(c.at("stride_clearance")), j["stride"]["clearance"].get<double>());
    EXPECT_EQ(std::stod(c.at("stride_speed")), j["stride"]["speed"].get<double>());
    EXPECT_EQ(std::stoul(c.at("bout")), j["stride"]["bout"].get<std::uint32_t>());
    EXPECT_EQ(std::stoul(c.at("stride_number")), j["stride"]["number"].get<std::uint32_t>());
  }
  const auto csv_bouts = csv_rows(read_file(bouts_csv));
  ASSERT_EQ(csv_bouts.size(), bouts.size());
  for (std::size_t i = 0; i < bouts.size(); ++i)
    for (const char* key : {"strides", "valid_strides", "t_start", "t_end", "distance", "cadence", "stride_length",
                            "stride_time", "speed"})
      EXPECT_EQ(std::stod(csv_bouts[i].at(key)), bouts[i][key].get<double>()) << key;

  // --samples: each stride's motion acceleration and profiles, the published vector at their end.
  const std::string samples = (dir_ / "samples.jsonl").string();
  ASSERT_EQ(gaitctl({"analyze", capture, "--format", "jsonl", "--samples", "--methods", "msi", "--output", samples,
                     "--no-progress"},
                    out, err),
            0)
      << err;
  std::size_t profiles = 0;
  std::istringstream in(read_file(samples));
  for (std::string line; std::getline(in, line);) {
    const Json j = Json::parse(line);
    if (j.value("kind", "") != "segment_samples") continue;
    const Json& profile = j["profiles"]["msi"];
    ASSERT_EQ(profile.size(), j["acc"].size());
    const Json& row = msi.at(profiles++);
    for (int axis = 0; axis < 3; ++axis)
      EXPECT_NEAR(profile.back()[axis].get<double>(), row["vector"][axis].get<double>(), 1e-9) << line.substr(0, 80);
  }
  EXPECT_EQ(profiles, msi.size());
}

// A recording that stops while the subject still walks: the strides it holds form a bout all the
// same, and `analyze` gives its BOUT at the end of the input (issue 12: a bout still open at the end
// had none).
TEST_F(GaitctlTest, AWalkRecordingThatStopsMidBoutStillGivesItsBout) {
  const auto scenario = core::sim::Scenario::parse("walk", 1);
  ASSERT_TRUE(scenario);
  const std::vector<core::sim::Stroke>& truth = scenario->strokes();
  // The first stride after the third one that is followed by a stance, not by standing: stop the
  // recording in the middle of the swing after it.
  std::size_t k = 3;
  while (k + 1 < truth.size() && truth[k].rest_after > 1.0) ++k;
  ASSERT_LT(k + 1, truth.size());
  const double stop = 0.5 * (truth[k + 1].t_start + truth[k + 1].t_end);
  std::string out;
  std::string err;
  const std::string capture = (dir_ / "cut.gaitcap").string();
  ASSERT_EQ(gaitctl({"simulate", "--scenario", "walk", "--device", "xsens-mti", "--duration", std::to_string(stop),
                     "--output", capture},
                    out, err),
            0)
      << err;
  const std::string jsonl = (dir_ / "cut.jsonl").string();
  ASSERT_EQ(gaitctl({"analyze", capture, "--methods", "msi", "--format", "jsonl", "--output", jsonl, "--no-progress"},
                    out, err),
            0)
      << err;
  std::vector<Json> strides, bouts;
  std::istringstream in(read_file(jsonl));
  for (std::string line; std::getline(in, line);) {
    Json j = Json::parse(line);
    (j.value("kind", "") == "bout" ? bouts : strides).push_back(std::move(j));
  }
  ASSERT_FALSE(strides.empty());
  const std::uint32_t last_bout = strides.back()["stride"]["bout"].get<std::uint32_t>();
  ASSERT_EQ(bouts.size(), last_bout) << "every bout, the one the recording cut included";
  const Json& b = bouts.back();
  EXPECT_EQ(b["bout"].get<std::uint32_t>(), last_bout);
  std::uint32_t in_last = 0;
  for (const Json& s : strides) in_last += s["stride"]["bout"].get<std::uint32_t>() == last_bout ? 1 : 0;
  EXPECT_EQ(b["strides"].get<std::uint32_t>(), in_last) << b.dump();
  EXPECT_NEAR(b["t_end"].get<double>(), strides.back()["t_end"].get<double>(), 1e-9) << b.dump();
}

// Every published DDI can be recomputed from `analyze --samples` alone (issue 16): the line of a
// segment gives its acceleration, rest window and rest context; DDI is then METHODS.md's formula,
// written here from the document (cumulative trapezoid, windows extended by the context, drift line
// through the windows' mean times, velocity de-drifted by its end window), not by the production code.
TEST_F(GaitctlTest, SegmentSamplesLetDdiBeRecomputedFromTheOutputAlone) {
  std::string out;
  std::string err;
  const std::string capture = (dir_ / "paper.gaitcap").string();
  ASSERT_EQ(gaitctl({"simulate", "--scenario", "paper:exp2", "--device", "xsens-mti", "--output", capture}, out, err),
            0)
      << err;
  const std::string jsonl = (dir_ / "paper.jsonl").string();
  ASSERT_EQ(gaitctl({"analyze", capture, "--format", "jsonl", "--samples", "--methods", "ddi,ofi", "--output", jsonl,
                     "--no-progress"},
                    out, err),
            0)
      << err;
  std::map<std::pair<std::string, int>, Json> samples, ddi;
  std::istringstream in(read_file(jsonl));
  // The first line says what the rows were computed with: the rest context's and OFI's constants.
  std::string first;
  ASSERT_TRUE(std::getline(in, first));
  const Json analysis = Json::parse(first);
  ASSERT_EQ(analysis.value("kind", ""), "analysis") << first.substr(0, 200);
  EXPECT_EQ(analysis["driver"], "capture");
  EXPECT_EQ(analysis["pipeline_source"], "the capture's metadata");
  const core::PipelineConfig defaults;
  EXPECT_EQ(analysis["rest_context"]["rest_before_s"].get<double>(), defaults.segmentation.rest_before_s);
  EXPECT_EQ(analysis["rest_context"]["rest_after_s"].get<double>(), defaults.segmentation.rest_after_s);
  EXPECT_EQ(analysis["rest_context"]["rest_block_s"].get<double>(), defaults.segmentation.rest_block_s);
  EXPECT_EQ(analysis["ofi"]["closure_sigmas"].get<double>(), defaults.ofi.closure_sigmas);
  EXPECT_EQ(analysis["ofi"]["blend_sigmas"].get<double>(), defaults.ofi.blend_sigmas);
  EXPECT_THAT(analysis["pipeline_toml"].get<std::string>(), HasSubstr("rest_before_s"));
  for (std::string line; std::getline(in, line);) {
    Json j = Json::parse(line);
    const auto key = std::make_pair(j["stream"].get<std::string>(), j["segment"].get<int>());
    if (j.value("kind", "") == "segment_samples")
      samples[key] = std::move(j);
    else if (j.value("method", "") == "ddi")
      ddi[key] = std::move(j);
  }
  ASSERT_GE(ddi.size(), 2u);
  std::size_t with_context = 0;
  for (const auto& [key, row] : ddi) {
    SCOPED_TRACE(key.first + " segment " + std::to_string(key.second));
    ASSERT_TRUE(samples.contains(key));
    const Json& s = samples[key];
    ASSERT_TRUE(s.contains("ofi") && s["ofi"].contains("allowance") && s["ofi"]["allowance"].size() == 3u);
    const double h = 1.0 / s["fs"].get<double>();
    const Json& a = s["acc"];
    const auto big_n = static_cast<long>(a.size());
    const auto n = s["rest_window"].get<long>();
    const Json& c = s["rest_context"];
    const auto p = c["before"].get<long>(), q = c["after"].get<long>();
    with_context += p > 0 && q > 0 ? 1 : 0;
    const double t_s = h * static_cast<double>(n - 1 - p) / 2.0;                  // mean of t[-P..n-1]
    const double t_e = h * static_cast<double>((big_n - n) + (big_n + q - 1)) / 2.0;  // mean of t[N-n..N+Q-1]
    const double big_t = h * static_cast<double>(big_n - 1);
    for (int axis = 0; axis < 3; ++axis) {
      auto acc = [&](long k) { return a[static_cast<std::size_t>(k)][axis].get<double>(); };
      double a_s = static_cast<double>(p) * c["before_mean"][axis].get<double>();
      for (long k = 0; k < n; ++k) a_s += acc(k);
      a_s /= static_cast<double>(p + n);
      double a_e = static_cast<double>(q) * c["after_mean"][axis].get<double>();
      for (long k = big_n - n; k < big_n; ++k) a_e += acc(k);
      a_e /= static_cast<double>(q + n);
      auto drift = [&](long k) { return a_s + (a_e - a_s) * (h * static_cast<double>(k) - t_s) / (t_e - t_s); };
      std::vector<double> v(static_cast<std::size_t>(big_n), 0.0);
      for (long k = 1; k < big_n; ++k)
        v[k] = v[k - 1] + h * ((acc(k - 1) - drift(k - 1)) + (acc(k) - drift(k))) / 2.0;
      double v_e = 0.0;
      for (long k = big_n - n; k < big_n; ++k) v_e += v[k];
      v_e /= static_cast<double>(n);
      double d = 0.0;
      for (long k = 1; k < big_n; ++k) {
        auto vp = [&](long i) { return v[i] - v_e * h * static_cast<double>(i) / big_t; };
        d += h * (vp(k - 1) + vp(k)) / 2.0;
      }
      const double published = row["vector"][axis].get<double>();
      EXPECT_NEAR(d, published, 1e-9 + 1e-9 * std::abs(published)) << "axis " << axis;
    }
  }
  EXPECT_GT(with_context, 0u) << "motion segments carry rest before and after";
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
