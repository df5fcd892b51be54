// Issue 5 §6: captures against the real daemon. Golden replays (record → replay → the same output),
// replay twice → byte-identical output, a recording killed with SIGKILL, client-given recording names
// that try to leave the capture directory, a disk that fills up while recording, and damaged captures
// given to `gaitd --replay` and `gaitctl analyze`.
#include <gmock/gmock.h>
#include <sys/resource.h>

#include "proto/capture/reader.hpp"
#include "tests/system/support/golden.hpp"

namespace gaitd::system_test {
namespace {

using ::testing::HasSubstr;
using ::testing::MatchesRegex;

std::filesystem::path golden_dir() {
  return source_dir() / "tests" / "data" / "golden";
}

std::vector<std::filesystem::path> golden_captures() {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(golden_dir(), ec))
    if (e.path().extension() == ".gaitcap") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<std::filesystem::path> captures_in(const std::filesystem::path& dir) {
  std::vector<std::filesystem::path> out;
  std::error_code ec;
  for (const auto& e : std::filesystem::recursive_directory_iterator(dir, ec))
    if (e.path().extension() == ".gaitcap") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

class Captures : public ::testing::Test {
 protected:
  void SetUp() override { dir_ = daemon::test::unique_temp_dir("captures"); }
  void TearDown() override {
    if (!HasFailure()) std::filesystem::remove_all(dir_);
  }
  std::filesystem::path dir_;
};

// §6.7: every golden capture replays to exactly its .chk; the .chk names the capture's size and
// CRC so a changed capture cannot pass against an old expectation.
TEST_F(Captures, GoldenReplaysMatchTheirChecksumFiles) {
  const auto captures = golden_captures();
  ASSERT_FALSE(captures.empty()) << "no golden captures in " << golden_dir();
  for (const auto& capture : captures) {
    SCOPED_TRACE(capture.string());
    auto chk_path = capture;
    chk_path.replace_extension(".chk");
    ASSERT_TRUE(std::filesystem::exists(chk_path)) << "no " << chk_path << " (run the regen_golden target)";
    const auto expected = split_lines(read_file(chk_path));
    ASSERT_GE(expected.size(), 2u);
    EXPECT_EQ(expected.front(), golden_header(capture)) << "the capture is not the one the .chk was made from";
    const ReplayRun run = replay_capture(dir_ / capture.stem(), capture);
    ASSERT_TRUE(run.output.finished) << run.log;
    EXPECT_EQ(run.exit_code, 0) << run.log;
    const auto got = golden_lines(run.output.lines);
    const std::vector<std::string> want(expected.begin() + 1, expected.end());
    ASSERT_EQ(got.size(), want.size()) << "objects replayed";
    for (std::size_t i = 0; i < want.size(); ++i) EXPECT_EQ(got[i], want[i]) << "object " << i;
    // The golden file holds real results: distances, and the marks recorded in the capture.
    EXPECT_FALSE(of_class(run.output.lines, "DISTANCE").empty());
  }
}

// §6.8: two replays of the same capture give the same objects, byte for byte apart from `time`, in
// the same order per stream.
TEST_F(Captures, ReplayTwiceIsByteIdentical) {
  const auto captures = golden_captures();
  ASSERT_FALSE(captures.empty());
  const ReplayRun first = replay_capture(dir_ / "first", captures.front());
  const ReplayRun second = replay_capture(dir_ / "second", captures.front());
  ASSERT_TRUE(first.output.finished && second.output.finished) << first.log << second.log;
  const auto a = golden_lines(first.output.lines);
  const auto b = golden_lines(second.output.lines);
  ASSERT_FALSE(a.empty());
  EXPECT_EQ(a, b);
  // DEVICE objects too (decode statistics included).
  std::vector<std::string> da, db;
  for (const auto& l : of_class(first.output.lines, "DEVICE")) da.push_back(strip_time(l));
  for (const auto& l : of_class(second.output.lines, "DEVICE")) db.push_back(strip_time(l));
  EXPECT_EQ(da, db);
}

// Records a session of the built-in emulated devices into `captures` until `distances` DISTANCE
// objects arrived, then kills gaitd with `sig`.
struct Recording {
  std::vector<std::string> distances;
  int exit_code = -1;
  std::string log;
};

Recording record_session(const std::filesystem::path& dir, const std::filesystem::path& captures, std::size_t distances,
                         int sig) {
  Recording r;
  Gaitd gaitd(dir, {"--simulate=paper", "--record", captures.string()});
  if (!gaitd.ready()) {
    ADD_FAILURE() << gaitd.log();
    return r;
  }
  LineClient c = gaitd.connect();
  if (!c.request(R"({"cmd":"watch","classes":["DISTANCE"]})", "WATCH")) {
    ADD_FAILURE() << "no WATCH reply";
    return r;
  }
  while (r.distances.size() < distances) {
    auto d = c.read_class("DISTANCE", std::chrono::seconds(40));
    if (!d) break;
    r.distances.push_back(d->dump());
  }
  // The recorder writes buffered records at least every flush_ms (200 ms): let the last segment's
  // bytes reach the file before the kill.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  r.exit_code = gaitd.stop(sig);
  r.log = gaitd.log();
  return r;
}

// §6.9: SIGKILL while recording leaves a capture that reads to its last complete record; `gaitctl
// capture info` says how many were recovered and `gaitd --replay` serves them.
TEST_F(Captures, SigkilledRecordingReplaysToItsLastCompleteRecord) {
  const auto captures = dir_ / "captures";
  const Recording rec = record_session(dir_ / "live", captures, 3, SIGKILL);
  ASSERT_EQ(rec.distances.size(), 3u) << rec.log;
  EXPECT_EQ(rec.exit_code, -1) << "SIGKILL is not an exit";
  const auto files = captures_in(captures);
  ASSERT_EQ(files.size(), 1u);

  const auto info = run_command(dir_, {gaitctl_binary(), "capture", "info", "--json", files[0].string()});
  const Json j = Json::parse(info.out, nullptr, false);
  ASSERT_TRUE(j.is_object()) << info.out << info.err;
  const std::uint64_t records = j["records"];
  EXPECT_GT(records, 10u);
  EXPECT_EQ(j["record_types"].value("end", 0), 0) << "a killed writer wrote no end record";
  if (j["intact"].get<bool>()) {
    // Cut between two records (the usual case: whole buffers reach write(2)).
    EXPECT_EQ(info.code, 0);
  } else {
    EXPECT_EQ(info.code, 3);
    EXPECT_THAT(j["problem"].get<std::string>(), HasSubstr("recovered " + std::to_string(records) + " records"));
  }

  // What a replay of it serves: the segments the live session published, identically (minus time).
  const ReplayRun run = replay_capture(dir_ / "replay", files[0], R"(["DISTANCE","DEVICE"])");
  ASSERT_TRUE(run.output.finished) << run.log;
  const auto replayed = of_class(run.output.lines, "DISTANCE");
  ASSERT_GE(replayed.size(), 1u) << run.log;
  std::set<std::string> replayed_set;
  for (const auto& l : replayed) replayed_set.insert(strip_time(Json::parse(l).dump()));
  // The recording started before the client watched, so every live DISTANCE is in the capture.
  for (const auto& live : rec.distances) EXPECT_TRUE(replayed_set.count(strip_time(live))) << live;
}

// A recording rotated by time: one file per interval, although each continuation repeats the
// devices' handshakes as context with their original (old) times; each continuation opens with that
// context, the files read back as one recording, and the SIGTERM stop ends each link as "stopped".
TEST_F(Captures, TimeRotationStartsOneFilePerInterval) {
  const auto captures = dir_ / "captures";
  std::filesystem::create_directories(dir_ / "live");
  std::ofstream(dir_ / "gaitd.toml") << "[capture]\nrotate_interval_s = 1\n";
  const auto started = std::chrono::steady_clock::now();
  Gaitd gaitd(dir_ / "live",
              {"--simulate=paper", "--config", (dir_ / "gaitd.toml").string(), "--record", captures.string()});
  ASSERT_TRUE(gaitd.ready()) << gaitd.log();
  LineClient c = gaitd.connect();
  ASSERT_TRUE(c.request(R"({"cmd":"watch","classes":["DISTANCE"]})", "WATCH"));
  std::vector<Json> live;
  while (live.size() < 3) {
    auto d = c.read_class("DISTANCE", std::chrono::seconds(40));
    if (!d) break;
    live.push_back(*d);
  }
  ASSERT_EQ(live.size(), 3u) << gaitd.log();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_EQ(gaitd.stop(), 0) << gaitd.log();
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();

  const auto files = captures_in(captures);
  EXPECT_GE(files.size(), 3u);
  EXPECT_LE(static_cast<double>(files.size()), seconds + 2.0) << files.size() << " files in " << seconds << " s";
  std::optional<std::filesystem::path> first;
  for (const auto& file : files) {
    auto reader = proto::capture::CaptureReader::open(file);
    ASSERT_TRUE(reader) << reader.error().message;
    if (reader->header().file_index == 0) {
      first = file;
      continue;
    }
    // A continuation: both devices' context first (device_added, then the handshake), then live data.
    proto::capture::RecordView v;
    std::set<std::uint16_t> added;
    std::size_t context = 0, live_records = 0;
    bool context_after_live = false;
    while (reader->next(v)) {
      if (v.context()) {
        ++context;
        context_after_live = context_after_live || live_records > 0;
        if (v.type() == proto::capture::RecordType::kDeviceAdded) added.insert(v.device);
      } else if (v.type() != proto::capture::RecordType::kEnd) {
        ++live_records;
      }
    }
    EXPECT_TRUE(reader->status()) << reader->status().error().message;
    EXPECT_EQ(added, (std::set<std::uint16_t>{0, 1})) << file;
    EXPECT_FALSE(context_after_live) << file;
    EXPECT_GT(live_records, context) << file << ": a continuation of mostly context";
  }
  ASSERT_TRUE(first);
  auto sequence = proto::capture::CaptureSequence::open(*first);
  ASSERT_TRUE(sequence) << sequence.error().message;
  proto::capture::RecordView v;
  std::vector<std::string> reasons;
  while (sequence->next(v)) {
    if (v.type() != proto::capture::RecordType::kDeviceRemoved) continue;
    const Json removed = Json::parse(std::string(v.payload.begin(), v.payload.end()));
    reasons.push_back(removed["reason"]);
  }
  EXPECT_TRUE(sequence->status()) << sequence->status().error().message;
  EXPECT_EQ(sequence->files(), files.size());
  EXPECT_EQ(reasons, (std::vector<std::string>{"stopped", "stopped"}));

  // Offline, the rotated recording is one session: every live DISTANCE is in its analysis.
  const auto analyzed = run_command(dir_, {gaitctl_binary(), "analyze", first->string(), "--format", "jsonl"});
  ASSERT_EQ(analyzed.code, 0) << analyzed.err;
  std::set<std::pair<std::string, std::int64_t>> offline;
  for (const auto& line : split_lines(analyzed.out)) {
    const Json row = Json::parse(line);
    offline.emplace(row["stream"].get<std::string>(), row["segment"].get<std::int64_t>());
  }
  for (const Json& d : live)
    EXPECT_TRUE(offline.count({d["stream"].get<std::string>(), d["segment"].get<std::int64_t>()})) << d.dump();
}

// A torn copy of a capture (cut inside a record, as a power loss can leave it): `capture info` and
// `gaitctl analyze` exit 3 naming the file, the offset and the recovered count; `gaitd --replay`
// serves up to the damage, reports it on the devices and exits 3.
TEST_F(Captures, TornCaptureIsRecoveredUpToTheDamage) {
  const auto captures = golden_captures();
  ASSERT_FALSE(captures.empty());
  auto bytes = read_bytes(captures.front());
  const auto torn = dir_ / "torn.gaitcap";
  bytes.resize(bytes.size() - 7);  // inside the end record, after every data record
  std::ofstream(torn, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
  const auto info = run_command(dir_, {gaitctl_binary(), "capture", "info", torn.string()});
  EXPECT_EQ(info.code, 3) << info.out << info.err;
  EXPECT_THAT(info.out, MatchesRegex("(.|\n)*torn record at byte [0-9]+(.|\n)*recovered [0-9]+ records(.|\n)*"));
  const auto analyzed =
      run_command(dir_, {gaitctl_binary(), "analyze", torn.string(), "--output", (dir_ / "torn.csv").string()});
  EXPECT_EQ(analyzed.code, 3);
  EXPECT_THAT(analyzed.err, HasSubstr(torn.string()));
  EXPECT_THAT(analyzed.err, MatchesRegex("(.|\n)*at byte [0-9]+(.|\n)*"));
  // Every data record survived, so the rows are those of the intact capture.
  const auto intact = run_command(dir_, {gaitctl_binary(), "analyze", captures.front().string()});
  ASSERT_EQ(intact.code, 0) << intact.err;
  EXPECT_EQ(read_file(dir_ / "torn.csv"), intact.out);

  const ReplayRun run = replay_capture(dir_ / "replay", torn, R"(["DISTANCE","DEVICE"])");
  ASSERT_TRUE(run.output.finished) << run.log;
  EXPECT_FALSE(of_class(run.output.lines, "DISTANCE").empty());
  const auto devices = of_class(run.output.lines, "DEVICE");
  ASSERT_FALSE(devices.empty());
  EXPECT_THAT(devices.back(), HasSubstr("torn record at byte"));
  EXPECT_EQ(run.exit_code, 3) << run.log;
  EXPECT_THAT(run.log, HasSubstr(torn.string()));
}

// §6.12: captures that cannot be read at all — not a capture, a cut header, a corrupt header, a
// corrupt record, a missing file: `gaitd --replay` and `gaitctl analyze` exit 3 and say where.
TEST_F(Captures, CorruptCapturesExitThreeNamingFileAndOffset) {
  const auto captures = golden_captures();
  ASSERT_FALSE(captures.empty());
  const auto good = read_bytes(captures.front());
  struct Case {
    std::string name;
    std::vector<std::uint8_t> bytes;
    std::string where;  // expected in the message
  };
  std::vector<Case> cases;
  cases.push_back({"garbage.gaitcap", std::vector<std::uint8_t>(4096, 0x5a), "byte 0"});
  cases.push_back({"empty.gaitcap", {}, "byte 0"});
  cases.push_back({"cut_header.gaitcap", std::vector<std::uint8_t>(good.begin(), good.begin() + 20), "byte"});
  auto bad_header = good;
  bad_header[30] ^= 0x01;  // inside the metadata: the header CRC fails
  cases.push_back({"bad_header.gaitcap", bad_header, "byte"});
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    const auto path = dir_ / c.name;
    std::ofstream(path, std::ios::binary)
        .write(reinterpret_cast<const char*>(c.bytes.data()), static_cast<std::streamsize>(c.bytes.size()));
    const auto replay = run_command(dir_, {gaitd_binary(), "--replay", path.string(), "--speed", "max", "--socket",
                                           (dir_ / "never.sock").string(), "--foreground"});
    EXPECT_EQ(replay.code, 3) << replay.out << replay.err;
    EXPECT_THAT(replay.err, HasSubstr(path.string()));
    EXPECT_THAT(replay.err, HasSubstr(c.where));
    const auto analyzed = run_command(dir_, {gaitctl_binary(), "analyze", path.string()});
    EXPECT_EQ(analyzed.code, 3) << analyzed.err;
    EXPECT_THAT(analyzed.err, HasSubstr(path.string()));
    EXPECT_THAT(analyzed.err, HasSubstr(c.where));
  }

  // A record whose CRC fails in the middle of the data: analyze stops there with exit 3; the
  // replay serves what came before and exits 3 when stopped.
  auto flipped = good;
  flipped[good.size() / 2] ^= 0x40;
  const auto path = dir_ / "bad_record.gaitcap";
  std::ofstream(path, std::ios::binary)
      .write(reinterpret_cast<const char*>(flipped.data()), static_cast<std::streamsize>(flipped.size()));
  const auto analyzed = run_command(dir_, {gaitctl_binary(), "analyze", path.string()});
  EXPECT_EQ(analyzed.code, 3);
  EXPECT_THAT(analyzed.err, HasSubstr(path.string()));
  EXPECT_THAT(analyzed.err, MatchesRegex("(.|\n)*byte [0-9]+(.|\n)*"));
  const ReplayRun run = replay_capture(dir_ / "replay", path, R"(["DEVICE"])");
  ASSERT_TRUE(run.output.finished) << run.log;
  EXPECT_EQ(run.exit_code, 3) << run.log;
  EXPECT_THAT(run.log, HasSubstr(path.string()));

  const auto missing = run_command(dir_, {gaitd_binary(), "--replay", (dir_ / "absent.gaitcap").string(), "--socket",
                                          (dir_ / "never.sock").string(), "--foreground"});
  EXPECT_EQ(missing.code, 3);
  EXPECT_FALSE(std::filesystem::exists(dir_ / "never.sock"));
}

// §6.10: a client-given recording name cannot leave the capture directory.
TEST_F(Captures, RecordNamesCannotEscapeTheCaptureDirectory) {
  const auto captures = dir_ / "captures";
  std::filesystem::create_directories(dir_ / "cfg");
  std::ofstream(dir_ / "cfg" / "gaitd.toml") << "[capture]\ndirectory = \"" << captures.string() << "\"\n";
  Gaitd gaitd(dir_ / "cfg", {"--simulate=static", "--config", (dir_ / "cfg" / "gaitd.toml").string()});
  ASSERT_TRUE(gaitd.ready()) << gaitd.log();
  LineClient c = gaitd.connect();
  const std::vector<std::pair<std::string, std::string>> names = {
      {"../../etc/x", "etc_x"}, {"/abs", "abs"}, {"a/b", "a_b"},     {"..", "capture"},
      {".hidden", "hidden"},    {"-rf", "rf"},   {"a b;c", "a_b_c"}, {"../..", "capture"}};
  // Where the names would lead if they were used as paths.
  const std::filesystem::path escape_etc = captures.parent_path().parent_path() / "etc";
  const bool etc_existed = std::filesystem::exists(escape_etc);
  for (const auto& [name, sanitised] : names) {
    SCOPED_TRACE(name);
    auto started = c.request(R"({"cmd":"record","action":"start","name":")" + name + R"("})", "RECORD");
    ASSERT_TRUE(started);
    ASSERT_EQ((*started)["state"], "recording") << started->dump();
    EXPECT_EQ((*started)["name"], sanitised);
    const std::filesystem::path file = (*started)["file"].get<std::string>();
    EXPECT_EQ(file.parent_path(), std::filesystem::weakly_canonical(captures)) << file;
    EXPECT_THAT(file.filename().string(), MatchesRegex(sanitised + "-[0-9]{8}T[0-9]{6}Z(-[0-9]+)?\\.gaitcap"));
    auto stopped = c.request(R"({"cmd":"record","action":"stop"})", "RECORD");
    ASSERT_TRUE(stopped);
    EXPECT_EQ((*stopped)["state"], "stopped");
  }
  EXPECT_EQ(gaitd.stop(), 0);
  // No capture file anywhere but in the capture directory.
  for (const auto& file : captures_in(dir_))
    EXPECT_EQ(file.parent_path(), captures) << "capture outside the capture directory: " << file;
  EXPECT_EQ(std::filesystem::exists(escape_etc), etc_existed) << escape_etc;
  EXPECT_EQ(captures_in(captures).size(), names.size());
  EXPECT_FALSE(std::filesystem::exists(dir_ / "etc"));
  EXPECT_FALSE(std::filesystem::exists("/abs.gaitcap"));
}

// §6.11: the disk fills up while recording (RLIMIT_FSIZE on the daemon: writes past it fail with
// EFBIG) → the recording stops with RECORD "failed" to clients while DISTANCE streaming continues,
// and the file reads up to its last complete record.
TEST_F(Captures, DiskFullStopsTheRecordingButNotTheStream) {
  Gaitd gaitd(dir_, {"--simulate=paper"});
  ASSERT_TRUE(gaitd.ready()) << gaitd.log();
  LineClient c = gaitd.connect();
  ASSERT_TRUE(c.request(R"({"cmd":"watch","classes":["DISTANCE","RECORD"]})", "WATCH"));
  // A file-size limit just above what the log holds: the capture is the first file to reach it.
  const long log_bytes = static_cast<long>(gaitd.log().size());
  rlimit limit{};
  limit.rlim_cur = limit.rlim_max = static_cast<rlim_t>(log_bytes + 192 * 1024);
  ASSERT_EQ(::prlimit(gaitd.pid(), RLIMIT_FSIZE, &limit, nullptr), 0) << std::strerror(errno);
  auto started = c.request(R"({"cmd":"record","action":"start","name":"full"})", "RECORD");
  ASSERT_TRUE(started);
  ASSERT_EQ((*started)["state"], "recording") << started->dump();

  std::optional<Json> failed;
  std::size_t distances_before = 0, distances_after = 0;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (std::chrono::steady_clock::now() < deadline && distances_after < 3) {
    auto j = c.read_json(std::chrono::seconds(30));
    if (!j) break;
    if ((*j)["class"] == "RECORD" && (*j)["state"] == "failed") failed = j;
    if ((*j)["class"] == "DISTANCE") ++(failed ? distances_after : distances_before);
  }
  ASSERT_TRUE(failed) << "no RECORD failed; log: " << gaitd.log();
  EXPECT_THAT((*failed)["message"].get<std::string>(), HasSubstr((*started)["file"].get<std::string>()));
  EXPECT_GE(distances_after, 3u) << "DISTANCE streaming stopped with the recording";
  auto ping = c.request(R"({"cmd":"ping"})", "PONG");
  EXPECT_TRUE(ping);
  auto status = c.request(R"({"cmd":"record","action":"status"})", "RECORD");
  ASSERT_TRUE(status);
  EXPECT_EQ((*status)["state"], "failed");
  EXPECT_EQ(gaitd.stop(), 0) << gaitd.log();

  const std::filesystem::path file = (*started)["file"].get<std::string>();
  EXPECT_LE(std::filesystem::file_size(file), static_cast<std::uintmax_t>(limit.rlim_cur));
  const auto info = run_command(dir_, {gaitctl_binary(), "capture", "info", "--json", file.string()});
  const Json j = Json::parse(info.out, nullptr, false);
  ASSERT_TRUE(j.is_object()) << info.out << info.err;
  EXPECT_GT(j["records"].get<std::uint64_t>(), 0u);
}

}  // namespace
}  // namespace gaitd::system_test
