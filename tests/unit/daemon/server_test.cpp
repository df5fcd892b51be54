// The server over real Unix and TCP sockets, with a scripted Backend at the backend boundary:
// VERSION, every request, malformed input, bounds, slow clients, many clients, fd hygiene, the
// socket file's life cycle and the graceful stop.
#include <fstream>
#include <future>
#include <gmock/gmock.h>
#include <sys/stat.h>

#include "proto/protocol_version.hpp"
#include "test_support.hpp"

namespace gaitd::daemon {
namespace {

using test::eventually;
using test::Json;
using test::LineClient;
using test::ScriptedBackend;
using test::ServerThread;
using ::testing::HasSubstr;

const std::vector<std::string> kStreams = {"mti-03700123/acc", "shimmer3-A1B2/accel_ln", "shimmer3-A1B2/accel_wr"};

class ServerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = test::unique_temp_dir("server");
    path_ = (dir_ / "run" / "gaitd.sock").string();
    config_.stuck_timeout_s = 10.0;
    config_.request_timeout_s = 10.0;
    config_.shutdown_flush_s = 0.5;
  }
  void TearDown() override {
    server_.reset();
    std::filesystem::remove_all(dir_);
  }
  ServerThread& start(Backend* backend = nullptr) {
    server_ = std::make_unique<ServerThread>(config_, path_, backend);
    auto r = server_->open();
    EXPECT_TRUE(r) << r.error().message;
    return *server_;
  }
  LineClient connect() {
    LineClient c = LineClient::unix_socket(path_);
    auto version = c.read_json();
    EXPECT_TRUE(version && (*version)["class"] == "VERSION");
    return c;
  }

  std::filesystem::path dir_;
  std::string path_;
  ServerConfig config_;
  std::unique_ptr<ServerThread> server_;
};

TEST_F(ServerTest, SendsVersionOnConnect) {
  start();
  LineClient c = LineClient::unix_socket(path_);
  auto v = c.read_json();
  ASSERT_TRUE(v);
  EXPECT_EQ((*v)["class"], "VERSION");
  EXPECT_EQ((*v)["proto_major"], 1);
  EXPECT_TRUE((*v)["release"].is_string());
}

TEST_F(ServerTest, SocketFileLifeCycle) {
  config_.socket_mode = 0660;
  start();
  // The missing parent directory was created; the socket has the configured mode.
  struct stat st {};
  ASSERT_EQ(::stat(path_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  EXPECT_EQ(server_->server().endpoints(), std::vector<std::string>{"unix:" + path_});
  // A second server does not steal a live socket.
  {
    asio::io_context io;
    Server second(io, config_, path_, true, nullptr);
    auto r = second.open();
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, Errc::kBusy);
    EXPECT_THAT(r.error().message, HasSubstr(path_));
  }
  server_->stop();
  EXPECT_FALSE(std::filesystem::exists(path_)) << "socket file left behind after stop";
}

TEST_F(ServerTest, ReplacesStaleSocketButNotOtherFiles) {
  std::filesystem::create_directories(dir_ / "run");
  {
    // A socket file nobody listens on: what a crashed daemon leaves.
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path_.c_str(), sizeof addr.sun_path - 1);
    ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
    ::close(fd);
  }
  start();
  connect();
  server_.reset();

  const std::string regular = (dir_ / "run" / "not-a-socket").string();
  std::ofstream(regular) << "data";
  asio::io_context io;
  Server s(io, config_, regular, true, nullptr);
  auto r = s.open();
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("is not a socket"));
  EXPECT_TRUE(std::filesystem::exists(regular));
}

TEST_F(ServerTest, RejectsOverlongSocketPath) {
  asio::io_context io;
  Server s(io, config_, "/tmp/" + std::string(200, 'x'), true, nullptr);
  auto r = s.open();
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("longer than"));
}

TEST_F(ServerTest, PingStatsAndNoBackendReplies) {
  start();
  LineClient c = connect();
  auto pong = c.request(R"({"cmd":"ping","id":42})", "PONG");
  ASSERT_TRUE(pong);
  EXPECT_EQ((*pong)["id"], 42);

  auto devices = c.request(R"({"cmd":"devices","id":"d"})", "DEVICES");
  ASSERT_TRUE(devices);
  EXPECT_EQ((*devices)["id"], "d");

  auto mark = c.request(R"({"cmd":"mark","label":"x"})", "ERROR");
  ASSERT_TRUE(mark);
  EXPECT_EQ((*mark)["code"], "no_stream");
  auto cal = c.request(R"({"cmd":"calibrate"})", "ERROR");
  ASSERT_TRUE(cal);
  EXPECT_EQ((*cal)["code"], "no_stream");
  auto rec = c.request(R"({"cmd":"record","action":"start"})", "ERROR");
  ASSERT_TRUE(rec);
  EXPECT_EQ((*rec)["code"], "failed");
  auto rec_status = c.request(R"({"cmd":"record","action":"status"})", "RECORD");
  ASSERT_TRUE(rec_status);

  auto stats = c.request(R"({"cmd":"stats"})", "STATS");
  ASSERT_TRUE(stats);
  ASSERT_TRUE((*stats)["clients"].is_array());
  ASSERT_EQ((*stats)["clients"].size(), 1u);
  const Json& me = (*stats)["clients"][0];
  EXPECT_EQ(me["self"], true);
  EXPECT_EQ(me["requests"], 7);  // ping, devices, mark, calibrate, record ×2, stats
  EXPECT_EQ(me["errors"], 3);
  EXPECT_GT(me["pid"].get<long>(), 0);
}

TEST_F(ServerTest, EveryRequestReachesTheBackendOrTheServer) {
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient c = connect();
  auto devices = c.request(R"({"cmd":"devices"})", "DEVICES");
  ASSERT_TRUE(devices);
  EXPECT_EQ((*devices)["devices"][0]["device"], "mti-03700123");
  auto mark = c.request(R"({"cmd":"mark","label":"heel","streams":"shimmer3-*"})", "MARK");
  ASSERT_TRUE(mark);
  EXPECT_EQ((*mark)["streams"].size(), 2u);
  ASSERT_TRUE(c.request(R"({"cmd":"calibrate","ofi":true})", "CALIBRATE"));
  ASSERT_TRUE(c.request(R"({"cmd":"record","action":"start","name":"trial"})", "RECORD"));
  auto watch = c.request(R"({"cmd":"watch","classes":["DISTANCE"],"streams":"mti-*"})", "WATCH");
  ASSERT_TRUE(watch);
  EXPECT_EQ((*watch)["matched"], Json::array({"mti-03700123/acc"}));
  auto stats = c.request(R"({"cmd":"stats"})", "STATS");
  ASSERT_TRUE(stats);
  EXPECT_EQ((*stats)["devices"][0]["frames"], 1234);
  EXPECT_EQ((*stats)["pipeline"]["segments"], 7);
  ASSERT_TRUE(c.request(R"({"cmd":"ping"})", "PONG"));
  // watch, stats and ping are the server's own; the rest went to the backend.
  EXPECT_EQ(backend.handled(), (std::vector<std::string>{"devices", "mark", "calibrate", "record"}));
  backend.stop();
}

TEST_F(ServerTest, ARecordRequestWaitingOnTheDiskHoldsUpNoOtherClient) {
  // record start/stop may wait on the disk (a file created and synced): it runs off the server
  // thread. While it is held, another client is served; the requester's later requests wait for
  // its reply, so replies stay in request order.
  ScriptedBackend backend(kStreams);
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  backend.while_recording = [released] { released.wait(); };
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient a = connect();
  LineClient b = connect();
  ASSERT_TRUE(a.send("{\"cmd\":\"record\",\"action\":\"start\",\"id\":1}\n{\"cmd\":\"ping\",\"id\":2}\n"));
  ASSERT_TRUE(eventually([&] { return !backend.handled().empty(); }));
  EXPECT_TRUE(b.request(R"({"cmd":"ping"})", "PONG")) << "the server thread waited for a's record start";
  auto devices = b.request(R"({"cmd":"devices"})", "DEVICES");
  EXPECT_TRUE(devices);
  release.set_value();
  auto first = a.read_json();
  auto second = a.read_json();
  ASSERT_TRUE(first && second);
  EXPECT_EQ((*first)["class"], "RECORD") << first->dump();
  EXPECT_EQ((*first)["id"], 1);
  EXPECT_EQ((*second)["class"], "PONG") << second->dump();
  EXPECT_EQ((*second)["id"], 2);
  backend.stop();
}

// Profiles cost a second estimate before each DISTANCE (DaemonBackend::on_segment): they are wanted
// only while a client watches SEGMENT with "profile", not for every SEGMENT watcher.
TEST_F(ServerTest, ProfilesAreWatchedOnlyWhenAClientAsksForThem) {
  start(nullptr);
  EXPECT_FALSE(server_->server().profiles_watched());
  LineClient plain = connect();
  ASSERT_TRUE(plain.request(R"({"cmd":"watch","classes":["SEGMENT"]})", "WATCH"));
  EXPECT_TRUE(server_->server().watched(proto::ServerClass::kSegment));
  EXPECT_FALSE(server_->server().profiles_watched());
  LineClient profiled = connect();
  ASSERT_TRUE(profiled.request(R"({"cmd":"watch","classes":["SEGMENT"],"profile":true})", "WATCH"));
  EXPECT_TRUE(server_->server().profiles_watched());
  ASSERT_TRUE(profiled.request(R"({"cmd":"watch","classes":["DISTANCE"],"profile":true})", "WATCH"));
  EXPECT_FALSE(server_->server().profiles_watched());
}

TEST_F(ServerTest, WatchFiltersClassesStreamsAndDecimation) {
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  EXPECT_FALSE(server_->server().watched(proto::ServerClass::kSample));
  LineClient all = connect();
  LineClient mti = connect();
  LineClient samples = connect();
  ASSERT_TRUE(all.request(R"({"cmd":"watch"})", "WATCH"));
  ASSERT_TRUE(mti.request(R"({"cmd":"watch","classes":["DISTANCE"],"streams":["mti-*"]})", "WATCH"));
  ASSERT_TRUE(samples.request(R"({"cmd":"watch","classes":["SAMPLE"],"sample_decimation":10})", "WATCH"));
  EXPECT_TRUE(server_->server().watched(proto::ServerClass::kSample));
  EXPECT_TRUE(server_->server().watched(proto::ServerClass::kDistance));
  EXPECT_FALSE(server_->server().watched(proto::ServerClass::kStats));

  EventSink& sink = *backend.sink();
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(sink.publish(ScriptedBackend::sample("mti-03700123/acc", i * 0.01)));
  ASSERT_TRUE(sink.publish(ScriptedBackend::distance("shimmer3-A1B2/accel_ln", 1)));
  ASSERT_TRUE(sink.publish(ScriptedBackend::distance("mti-03700123/acc", 2)));
  ASSERT_TRUE(sink.publish(
      Event{proto::ServerClass::kDevice, "", proto::encode_device(proto::DeviceState{}, std::nullopt), nullptr, {}}));
  // A marker so each client knows the burst is over.
  const auto marker = [](LineClient& c) { return c.request(R"({"cmd":"ping"})", "PONG"); };

  // Default classes: no SAMPLE; both DISTANCE objects and the DEVICE object.
  std::vector<std::string> got;
  for (int i = 0; i < 3; ++i) {
    auto j = all.read_json();
    ASSERT_TRUE(j);
    got.push_back((*j)["class"]);
  }
  EXPECT_EQ(got, (std::vector<std::string>{"DISTANCE", "DISTANCE", "DEVICE"}));
  // Only the mti stream's DISTANCE.
  auto d = mti.read_json();
  ASSERT_TRUE(d);
  EXPECT_EQ((*d)["class"], "DISTANCE");
  EXPECT_EQ((*d)["stream"], "mti-03700123/acc");
  ASSERT_TRUE(mti.send("{\"cmd\":\"ping\"}\n"));
  auto next = mti.read_json();
  ASSERT_TRUE(next);
  EXPECT_EQ((*next)["class"], "PONG") << "a filtered object leaked through";
  // Every 10th SAMPLE.
  int sample_count = 0;
  ASSERT_TRUE(samples.send("{\"cmd\":\"ping\"}\n"));
  while (auto j = samples.read_json()) {
    if ((*j)["class"] == "PONG") break;
    EXPECT_EQ((*j)["class"], "SAMPLE");
    ++sample_count;
  }
  EXPECT_EQ(sample_count, 10);
  ASSERT_TRUE(marker(all));

  // Turning a watch off stops the objects.
  ASSERT_TRUE(all.request(R"({"cmd":"watch","enable":false})", "WATCH"));
  ASSERT_TRUE(sink.publish(ScriptedBackend::distance("mti-03700123/acc", 3)));
  ASSERT_TRUE(all.send("{\"cmd\":\"ping\"}\n"));
  auto after = all.read_json();
  ASSERT_TRUE(after);
  EXPECT_EQ((*after)["class"], "PONG");
  backend.stop();
}

TEST_F(ServerTest, MarkGoesToClientsWatchingAnyOfItsStreams) {
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient shimmer = connect();
  LineClient mti = connect();
  ASSERT_TRUE(shimmer.request(R"({"cmd":"watch","classes":["MARK","RECORD"],"streams":"shimmer3-*"})", "WATCH"));
  ASSERT_TRUE(mti.request(R"({"cmd":"watch","classes":["MARK","RECORD"],"streams":"mti-*"})", "WATCH"));
  proto::MarkInfo info;
  info.label = "heel";
  info.streams = {"shimmer3-A1B2/accel_ln", "shimmer3-A1B2/accel_wr"};
  Event mark{proto::ServerClass::kMark, "", proto::encode_mark(info, "", std::nullopt), nullptr, info.streams};
  ASSERT_TRUE(backend.sink()->publish(std::move(mark)));
  // RECORD is not tied to streams: both get it.
  ASSERT_TRUE(backend.sink()->publish(Event{
      proto::ServerClass::kRecord, "", proto::encode_record(proto::RecordState{}, "", std::nullopt), nullptr, {}}));
  auto m = shimmer.read_json();
  ASSERT_TRUE(m);
  EXPECT_EQ((*m)["class"], "MARK");
  ASSERT_TRUE(shimmer.read_class("RECORD"));
  auto r = mti.read_json();
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["class"], "RECORD") << "the MARK of shimmer streams reached an mti-only watcher";
  backend.stop();
}

// A CALIBRATION object as the backend publishes it.
Event calibration_result(const std::string& stream, bool ofi, bool ok) {
  core::CalibrationResult r;
  r.kind = ofi ? core::CalibrationKind::kOfi : core::CalibrationKind::kOrientation;
  r.ok = ok;
  r.t = ok ? 2.0 : 1.0;
  return Event{proto::ServerClass::kCalibration,
               stream,
               proto::encode_calibration(r, stream, std::nullopt),
               nullptr,
               {},
               ofi,
               ok};
}

TEST_F(ServerTest, BackendFailureBecomesTheRequestsErrorWithItsIdAndCmd) {
  // Backend::handle reports a failure as code + message; the server writes the ERROR.
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient c = connect();
  auto error = c.request(R"({"cmd":"mark","id":9,"label":"x","streams":"nothing-*"})", "ERROR");
  ASSERT_TRUE(error);
  EXPECT_EQ((*error)["code"], "no_stream") << error->dump();
  EXPECT_EQ((*error)["message"], "no stream");
  EXPECT_EQ((*error)["id"], 9);
  EXPECT_EQ((*error)["cmd"], "mark");
  backend.stop();
}

TEST_F(ServerTest, TheRequesterIsSentResultsOnTheStreamsTheTypedReplyNames) {
  // The server takes the calibration's streams from BackendReply::calibrating, not from the reply's
  // JSON: here the line names all three streams and the typed field only the second.
  ScriptedBackend backend(kStreams);
  backend.calibrating = std::vector<std::string>{kStreams[1]};
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient asker = connect();
  auto reply = asker.request(R"({"cmd":"calibrate","id":1})", "CALIBRATE");
  ASSERT_TRUE(reply);
  EXPECT_EQ((*reply)["streams"].size(), 3u) << "the line is the backend's, unchanged";
  ASSERT_TRUE(backend.sink()->publish(calibration_result(kStreams[0], false, true)));
  ASSERT_TRUE(backend.sink()->publish(calibration_result(kStreams[1], false, true)));
  auto first = asker.read_json();
  ASSERT_TRUE(first);
  EXPECT_EQ((*first)["class"], "CALIBRATION");
  EXPECT_EQ((*first)["stream"], kStreams[1]);
  ASSERT_TRUE(asker.send("{\"cmd\":\"ping\"}\n"));
  auto pong = asker.read_json();
  ASSERT_TRUE(pong);
  EXPECT_EQ((*pong)["class"], "PONG") << "no result of the first stream came: " << pong->dump();
  backend.stop();
}

TEST_F(ServerTest, CalibrationResultsReachTheRequesterWithoutAWatch) {
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient asker = connect();
  LineClient other = connect();
  ASSERT_TRUE(asker.request(R"({"cmd":"calibrate","id":1})", "CALIBRATE"));
  const auto result = calibration_result;
  const std::string stream = kStreams.front();
  // An OFI result was not asked for; a failed orientation attempt and then the successful one are.
  ASSERT_TRUE(backend.sink()->publish(result(stream, true, true)));
  ASSERT_TRUE(backend.sink()->publish(result(stream, false, false)));
  ASSERT_TRUE(backend.sink()->publish(result(stream, false, true)));
  // After its successful result the stream is no longer the requester's business.
  ASSERT_TRUE(backend.sink()->publish(result(stream, false, true)));
  auto first = asker.read_json();
  ASSERT_TRUE(first);
  EXPECT_EQ((*first)["class"], "CALIBRATION");
  EXPECT_EQ((*first)["kind"], "orientation");
  EXPECT_EQ((*first)["ok"], false);
  auto second = asker.read_json();
  ASSERT_TRUE(second);
  EXPECT_EQ((*second)["class"], "CALIBRATION");
  EXPECT_EQ((*second)["ok"], true);
  ASSERT_TRUE(asker.send("{\"cmd\":\"ping\"}\n"));
  auto third = asker.read_json();
  ASSERT_TRUE(third);
  EXPECT_EQ((*third)["class"], "PONG") << third->dump();
  // A client that neither asked nor watches gets none of them.
  ASSERT_TRUE(other.send("{\"cmd\":\"ping\"}\n"));
  auto pong = other.read_json();
  ASSERT_TRUE(pong);
  EXPECT_EQ((*pong)["class"], "PONG");
  backend.stop();
}

TEST_F(ServerTest, SegmentProfilesPerClient) {
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient plain = connect();
  LineClient profiled = connect();
  ASSERT_TRUE(plain.request(R"({"cmd":"watch","classes":["SEGMENT"]})", "WATCH"));
  ASSERT_TRUE(profiled.request(R"({"cmd":"watch","classes":["SEGMENT"],"profile":20})", "WATCH"));

  auto data = std::make_shared<SegmentProfileData>();
  data->event.segment = 4;
  data->event.state = core::SegmentState::kClosed;
  data->event.t = 2.0;
  data->dt = 0.01;
  for (int i = 0; i < 200; ++i) {
    data->acc.push_back(std::sin(i * 0.05));
    data->velocity.push_back(0.01 * i);
    data->position.push_back(0.0001 * i * i);
  }
  const std::string stream = "mti-03700123/acc";
  Event e{proto::ServerClass::kSegment,
          stream,
          proto::encode_segment(data->event, stream, nullptr, 0, std::nullopt),
          data,
          {}};
  ASSERT_TRUE(backend.sink()->publish(std::move(e)));
  auto p = plain.read_class("SEGMENT");
  auto q = profiled.read_class("SEGMENT");
  ASSERT_TRUE(p && q);
  EXPECT_FALSE(p->contains("profile"));
  ASSERT_TRUE(q->contains("profile")) << q->dump();
  backend.stop();
}

TEST_F(ServerTest, MalformedInputGetsErrorsAndTheConnectionStays) {
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient bystander = connect();
  ASSERT_TRUE(bystander.request(R"({"cmd":"watch","classes":["DISTANCE"]})", "WATCH"));
  LineClient c = connect();

  auto bad_json = c.request("{\"cmd\":", "ERROR");
  ASSERT_TRUE(bad_json);
  EXPECT_EQ((*bad_json)["code"], "bad_json");
  auto unknown = c.request(R"({"cmd":"dance","id":7})", "ERROR");
  ASSERT_TRUE(unknown);
  EXPECT_EQ((*unknown)["code"], "unknown_cmd");
  EXPECT_EQ((*unknown)["id"], 7);
  auto bad_arg = c.request(R"({"cmd":"watch","classes":["NOPE"]})", "ERROR");
  ASSERT_TRUE(bad_arg);
  EXPECT_EQ((*bad_arg)["code"], "bad_arg");
  // Blank lines are ignored without a reply; CRLF is tolerated.
  ASSERT_TRUE(c.send("\n   \n\r\n"));
  auto pong = c.request("{\"cmd\":\"ping\",\"id\":1}\r", "PONG");
  ASSERT_TRUE(pong);

  // Random bytes, newlines included: every non-blank line gets exactly one reply.
  std::mt19937 rng(1234);
  std::string junk;
  std::size_t lines = 0;
  for (int i = 0; i < 200; ++i) {
    junk += static_cast<char>('!' + rng() % 90);  // never blank
    for (int k = rng() % 300; k > 0; --k) {
      char ch = static_cast<char>(rng() % 256);
      if (ch == '\n') ch = 'x';
      junk += ch;
    }
    junk += '\n';
    ++lines;
  }
  ASSERT_TRUE(c.send(junk));
  for (std::size_t i = 0; i < lines; ++i) {
    auto j = c.read_json();
    ASSERT_TRUE(j) << "reply " << i << " of " << lines << " missing";
    EXPECT_EQ((*j)["class"], "ERROR");
  }
  ASSERT_TRUE(c.request(R"({"cmd":"ping"})", "PONG"));

  // The bystander was not affected.
  ASSERT_TRUE(backend.sink()->publish(ScriptedBackend::distance("mti-03700123/acc", 1)));
  ASSERT_TRUE(bystander.read_class("DISTANCE"));
  backend.stop();
}

TEST_F(ServerTest, TenThousandRandomLines) {
  start();
  LineClient c = connect();
  std::mt19937 rng(99);
  constexpr int kLines = 10000;
  std::atomic<int> replies{0};
  std::atomic<int> non_error{0};
  std::thread reader([&] {
    while (replies < kLines) {
      auto j = c.read_json(std::chrono::seconds(30));
      if (!j) break;
      if ((*j)["class"] != "ERROR") ++non_error;
      ++replies;
    }
  });
  std::string batch;
  for (int i = 0; i < kLines; ++i) {
    const int kind = static_cast<int>(rng() % 4);
    if (kind == 0) {
      batch += "{\"cmd\":" + std::to_string(rng()) + "}";
    } else if (kind == 1) {
      batch.append(1 + rng() % 50, '[');
    } else if (kind == 2) {
      batch += "{\"cmd\":\"watch\",\"classes\":" + std::to_string(rng() % 1000) + "}";
    } else {
      batch += "#";
      for (int k = rng() % 80; k > 0; --k) batch += static_cast<char>(' ' + rng() % 95);
    }
    batch += '\n';
    if (batch.size() > 8192) {
      ASSERT_TRUE(c.send(batch));
      batch.clear();
    }
  }
  ASSERT_TRUE(c.send(batch));
  reader.join();
  EXPECT_EQ(replies.load(), kLines);
  EXPECT_EQ(non_error.load(), 0);
  auto stats = c.request(R"({"cmd":"stats"})", "STATS");
  ASSERT_TRUE(stats);
  EXPECT_EQ((*stats)["clients"][0]["errors"], kLines);
}

TEST_F(ServerTest, OversizedLineGetsTooLongAndClose) {
  start();
  LineClient other = connect();
  LineClient c = connect();
  // Exactly at the limit (65535 bytes + newline) is still a line: bad JSON, connection stays.
  std::string at_limit = "{\"cmd\":\"ping\",\"pad\":\"" + std::string(proto::kMaxLineBytes - 1 - 23, 'a') + "\"}";
  ASSERT_EQ(at_limit.size(), proto::kMaxLineBytes - 1);
  auto ok = c.request(at_limit, "ERROR");
  ASSERT_TRUE(ok);
  EXPECT_NE((*ok)["code"], "too_long");
  ASSERT_TRUE(c.request(R"({"cmd":"ping"})", "PONG"));
  // One byte more, without a newline at all.
  ASSERT_TRUE(c.send(std::string(proto::kMaxLineBytes, 'x')));
  auto err = c.read_json();
  ASSERT_TRUE(err);
  EXPECT_EQ((*err)["class"], "ERROR");
  EXPECT_EQ((*err)["code"], "too_long");
  EXPECT_TRUE(c.closed_by_peer());
  EXPECT_TRUE(eventually([&] { return server_->server().totals().closed_too_long == 1; }));
  ASSERT_TRUE(other.request(R"({"cmd":"ping"})", "PONG"));
}

TEST_F(ServerTest, HalfOpenConnectionsTimeOut) {
  config_.request_timeout_s = 0.3;
  start();
  LineClient other = connect();
  LineClient c = connect();
  ASSERT_TRUE(c.send("{\"cmd\":\"pi"));  // and never the rest
  auto err = c.read_json();
  ASSERT_TRUE(err);
  EXPECT_EQ((*err)["class"], "ERROR");
  EXPECT_THAT((*err)["message"].get<std::string>(), HasSubstr("not finished"));
  EXPECT_TRUE(c.closed_by_peer());
  // The count is taken when the server's side of the close completes, which may be after the peer saw it.
  EXPECT_TRUE(eventually([&] { return server_->server().totals().closed_timeout == 1; }))
      << server_->server().totals().closed_timeout;
  ASSERT_TRUE(other.request(R"({"cmd":"ping"})", "PONG"));

  // A client that closes its sending side still gets its reply, then EOF.
  LineClient oneshot = connect();
  ASSERT_TRUE(oneshot.send("{\"cmd\":\"ping\",\"id\":5}\n"));
  oneshot.shutdown_write();
  auto pong = oneshot.read_json();
  ASSERT_TRUE(pong);
  EXPECT_EQ((*pong)["class"], "PONG");
  EXPECT_TRUE(oneshot.closed_by_peer());
}

TEST_F(ServerTest, SlowClientGetsOverflowThenDisconnectWhileOthersGetEveryDistance) {
  config_.client_queue_bytes = 64 * 1024;
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  EventSink& sink = *backend.sink();
  LineClient slow = connect();
  ASSERT_TRUE(slow.request(R"({"cmd":"watch","classes":["SAMPLE","DISTANCE"]})", "WATCH"));
  LineClient good = connect();
  ASSERT_TRUE(good.request(R"({"cmd":"watch","classes":["DISTANCE"]})", "WATCH"));

  // Phase 1: SAMPLE objects far beyond the kernel buffer and the queue; `slow` does not read.
  // Published in batches, each awaited, so the hand-off to the server thread never overflows.
  int published = 0;
  auto publish_samples = [&](int n) {
    for (int i = 0; i < n; ++i) {
      while (!sink.publish(ScriptedBackend::sample("mti-03700123/acc", published * 0.0025))) std::this_thread::yield();
      ++published;
    }
  };
  const auto dropped_samples = [&] {
    LineClient probe = LineClient::unix_socket(path_);
    auto stats = probe.request(R"({"cmd":"stats"})", "STATS");
    std::uint64_t n = 0;
    if (stats)
      for (const Json& c : (*stats)["clients"]) n += c.value("dropped_samples", 0ull);
    return n;
  };
  for (int round = 0; round < 50 && dropped_samples() == 0; ++round) publish_samples(2000);
  ASSERT_GT(dropped_samples(), 0u) << "the slow client's queue never overflowed";

  // `slow` reads now and finds OVERFLOW, with counts, after what it could be sent.
  std::optional<Json> overflow;
  int samples_seen = 0;
  while (auto j = slow.read_json(std::chrono::seconds(5))) {
    if ((*j)["class"] == "OVERFLOW") {
      overflow = j;
      break;
    }
    if ((*j)["class"] == "SAMPLE") ++samples_seen;
  }
  ASSERT_TRUE(overflow) << "no OVERFLOW after " << samples_seen << " samples";
  EXPECT_GT((*overflow)["samples"].get<std::uint64_t>(), 0u);
  EXPECT_EQ((*overflow)["other"], 0);
  EXPECT_EQ(server_->server().totals().closed_queue_full + server_->server().totals().closed_stuck, 0u);

  // Phase 2: DISTANCE objects `slow` does not read. They are never dropped: `slow` is cut off,
  // `good` receives every one of them.
  constexpr int kDistances = 3000;
  std::atomic<int> good_distances{0};
  std::thread reader([&] {
    while (good_distances < kDistances) {
      auto j = good.read_json(std::chrono::seconds(30));
      if (!j) break;
      if ((*j)["class"] == "DISTANCE") {
        EXPECT_EQ((*j)["segment"], good_distances + 1) << "a DISTANCE was lost or reordered";
        ++good_distances;
      }
    }
  });
  for (int i = 1; i <= kDistances; ++i) {
    while (!sink.publish(ScriptedBackend::distance("mti-03700123/acc", static_cast<std::uint32_t>(i))))
      std::this_thread::yield();
    // Paced like a pipeline (a few segments in flight), so `good` is never the slow one.
    if (i % 10 == 0) {
      ASSERT_TRUE(eventually([&] { return good_distances >= i - 20; }));
    }
  }
  reader.join();
  EXPECT_EQ(good_distances.load(), kDistances);
  EXPECT_TRUE(eventually([&] { return server_->server().totals().closed_queue_full == 1; }));
  EXPECT_TRUE(slow.closed_by_peer());
  EXPECT_EQ(server_->server().totals().distances_dropped, 0u);
  backend.stop();
}

TEST_F(ServerTest, StuckClientIsDisconnectedAfterTimeout) {
  config_.client_queue_bytes = 64 * 1024;
  config_.stuck_timeout_s = 0.3;
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient stuck = connect();
  ASSERT_TRUE(stuck.request(R"({"cmd":"watch","classes":["SAMPLE"]})", "WATCH"));
  // Only SAMPLE objects: they can always be dropped, so only the stuck timer ends this client.
  for (int i = 0; i < 400000 && server_->server().totals().closed_stuck == 0; ++i)
    while (!backend.sink()->publish(ScriptedBackend::sample("mti-03700123/acc", i * 0.002))) std::this_thread::yield();
  EXPECT_TRUE(eventually([&] { return server_->server().totals().closed_stuck == 1; }));
  EXPECT_TRUE(stuck.closed_by_peer());
  backend.stop();
}

TEST_F(ServerTest, TwoHundredConcurrentClients) {
  config_.max_clients = 200;
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  std::vector<LineClient> clients;
  for (int i = 0; i < 200; ++i) {
    clients.push_back(connect());
    ASSERT_TRUE(clients.back().send(R"({"cmd":"watch","classes":["DISTANCE"]})"
                                    "\n"));
  }
  for (auto& c : clients) ASSERT_TRUE(c.read_class("WATCH"));
  EXPECT_EQ(server_->server().clients(), 200u);

  // One more is refused with a reason.
  LineClient extra = LineClient::unix_socket(path_);
  auto refused = extra.read_json();
  ASSERT_TRUE(refused);
  EXPECT_EQ((*refused)["class"], "ERROR");
  EXPECT_EQ((*refused)["code"], "busy");
  EXPECT_TRUE(extra.closed_by_peer());
  EXPECT_EQ(server_->server().totals().rejected, 1u);

  // Every client receives every DISTANCE, with clients reading in parallel.
  constexpr int kDistances = 20;
  for (int i = 1; i <= kDistances; ++i)
    ASSERT_TRUE(backend.sink()->publish(ScriptedBackend::distance("mti-03700123/acc", static_cast<std::uint32_t>(i))));
  std::atomic<int> complete{0};
  std::vector<std::thread> readers;
  for (int t = 0; t < 4; ++t)
    readers.emplace_back([&, t] {
      for (std::size_t k = t; k < clients.size(); k += 4) {
        int n = 0;
        while (n < kDistances) {
          auto j = clients[k].read_class("DISTANCE");
          if (!j) break;
          ++n;
        }
        if (n == kDistances) ++complete;
      }
    });
  for (auto& r : readers) r.join();
  EXPECT_EQ(complete.load(), 200);
  backend.stop();
}

TEST_F(ServerTest, ThousandConnectCyclesLeakNoDescriptors) {
  start();
  { LineClient warm = connect(); }
  ASSERT_TRUE(eventually([&] { return server_->server().clients() == 0; }));
  const std::size_t before = test::open_fd_count();
  for (int i = 0; i < 1000; ++i) {
    LineClient c = LineClient::unix_socket(path_);
    if (i % 3 == 0) {
      ASSERT_TRUE(c.read_json());  // read VERSION
    } else if (i % 3 == 1) {
      ASSERT_TRUE(c.send("{\"cmd\":\"pi"));  // leave a partial line
    }
    // i % 3 == 2: close at once
  }
  ASSERT_TRUE(eventually([&] { return server_->server().clients() == 0; }));
  EXPECT_EQ(test::open_fd_count(), before);
  EXPECT_EQ(server_->server().totals().connections, 1001u);
}

TEST_F(ServerTest, LoopbackTcp) {
  // An ephemeral port the kernel just handed out is almost surely free again.
  const int probe = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(probe, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
  socklen_t len = sizeof addr;
  ::getsockname(probe, reinterpret_cast<sockaddr*>(&addr), &len);
  const std::uint16_t port = ntohs(addr.sin_port);
  ::close(probe);

  config_.tcp = true;
  config_.tcp_port = port;
  start();
  EXPECT_EQ(server_->server().endpoints().size(), 2u);
  LineClient c = LineClient::tcp_loopback(port);
  auto v = c.read_json();
  ASSERT_TRUE(v);
  EXPECT_EQ((*v)["class"], "VERSION");
  ASSERT_TRUE(c.request(R"({"cmd":"ping"})", "PONG"));
  auto stats = c.request(R"({"cmd":"stats"})", "STATS");
  ASSERT_TRUE(stats);
  EXPECT_EQ((*stats)["clients"].size(), 1u);

  // A second listener on the same port fails with a message naming address and keys.
  asio::io_context io;
  ServerConfig clash = config_;
  Server s(io, clash, (dir_ / "other.sock").string(), true, nullptr);
  auto r = s.open();
  ASSERT_FALSE(r);
  EXPECT_THAT(r.error().message, HasSubstr("127.0.0.1:" + std::to_string(port)));
  EXPECT_THAT(r.error().message, HasSubstr("server.tcp_address"));
}

TEST_F(ServerTest, GracefulStopTellsClientsAndRemovesSocket) {
  ScriptedBackend backend(kStreams);
  start(&backend);
  ASSERT_TRUE(backend.start(server_->server()));
  LineClient c = connect();
  ASSERT_TRUE(c.request(R"({"cmd":"watch","classes":["DISTANCE"]})", "WATCH"));
  // Published just before the stop: still delivered.
  ASSERT_TRUE(backend.sink()->publish(ScriptedBackend::distance("mti-03700123/acc", 1)));
  backend.stop();
  server_->stop();
  auto d = c.read_json();
  ASSERT_TRUE(d);
  EXPECT_EQ((*d)["class"], "DISTANCE");
  auto bye = c.read_json();
  ASSERT_TRUE(bye);
  EXPECT_EQ((*bye)["class"], "ERROR");
  EXPECT_THAT((*bye)["message"].get<std::string>(), HasSubstr("stopping"));
  EXPECT_TRUE(c.closed_by_peer());
  EXPECT_FALSE(std::filesystem::exists(path_));
  // After the stop, publish refuses and counts.
  EXPECT_FALSE(server_->server().publish(ScriptedBackend::distance("mti-03700123/acc", 2)));
  EXPECT_EQ(server_->server().totals().events_dropped, 1u);
}

}  // namespace
}  // namespace gaitd::daemon
