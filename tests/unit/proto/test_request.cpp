// parse_request: every request form, every error code, and hostile input (PROTOCOL.md "Requests").
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <random>
#include <string>

#include "proto/messages/encode.hpp"
#include "proto/messages/request.hpp"
#include "proto/protocol_version.hpp"

namespace gaitd::proto {
namespace {

Request parse_ok(std::string_view line) {
  auto r = parse_request(line);
  EXPECT_TRUE(r.has_value()) << line << " → " << (r ? "" : r.error().message);
  return r ? *r : Request{};
}

ErrorCode parse_fail(std::string_view line, std::string* message = nullptr) {
  auto r = parse_request(line);
  EXPECT_FALSE(r.has_value()) << line;
  if (r) return ErrorCode::kFailed;
  EXPECT_FALSE(r.error().message.empty());
  if (message) *message = r.error().message;
  return error_code_for(r.error());
}

TEST(ParseRequest, WatchDefaults) {
  const Request r = parse_ok(R"({"cmd":"watch"})");
  const auto* w = std::get_if<WatchRequest>(&r.body);
  ASSERT_NE(w, nullptr);
  EXPECT_TRUE(w->enable);
  EXPECT_EQ(w->classes, kDefaultWatchClasses);
  EXPECT_FALSE(w->classes.contains(ServerClass::kSample));
  EXPECT_EQ(w->streams, StreamSelection::all());
  EXPECT_EQ(w->profile_points, 0u);
  EXPECT_EQ(w->sample_decimation, 1u);
  EXPECT_TRUE(r.id.empty());
  EXPECT_EQ(command_name(r.body), "watch");
}

TEST(ParseRequest, WatchEveryField) {
  const Request r = parse_ok(R"({"cmd":"watch","id":7,"enable":true,"classes":["distance","SAMPLE"],)"
                             R"("streams":["shimmer3-*/accel_ln","mti-*"],"profile":64,"sample_decimation":10})");
  const auto& w = std::get<WatchRequest>(r.body);
  EXPECT_EQ(r.id, "7");
  EXPECT_EQ(w.classes, (ClassSet{ServerClass::kDistance, ServerClass::kSample}));
  ASSERT_EQ(w.streams.globs().size(), 2u);
  EXPECT_TRUE(w.streams.matches("shimmer3-A1B2/accel_ln"));
  EXPECT_TRUE(w.streams.matches("mti-03700123/acc"));
  EXPECT_FALSE(w.streams.matches("shimmer3-A1B2/accel_wr"));
  EXPECT_EQ(w.profile_points, 64u);
  EXPECT_EQ(w.sample_decimation, 10u);
}

TEST(ParseRequest, WatchProfileBooleanAndDisable) {
  EXPECT_EQ(std::get<WatchRequest>(parse_ok(R"({"cmd":"watch","profile":true})").body).profile_points,
            kDefaultProfilePoints);
  EXPECT_EQ(std::get<WatchRequest>(parse_ok(R"({"cmd":"watch","profile":false})").body).profile_points, 0u);
  EXPECT_FALSE(std::get<WatchRequest>(parse_ok(R"({"cmd":"watch","enable":false})").body).enable);
  EXPECT_EQ(std::get<WatchRequest>(parse_ok(R"({"cmd":"watch","streams":"x/y"})").body).streams.globs(),
            std::vector<std::string>{"x/y"});
}

TEST(ParseRequest, BareCommands) {
  EXPECT_TRUE(std::holds_alternative<DevicesRequest>(parse_ok(R"({"cmd":"devices"})").body));
  EXPECT_TRUE(std::holds_alternative<StatsRequest>(parse_ok(R"({"cmd":"stats"})").body));
  const Request ping = parse_ok(" {\"cmd\":\"ping\",\"id\":\"a\\\"b\"} \r");
  EXPECT_TRUE(std::holds_alternative<PingRequest>(ping.body));
  EXPECT_EQ(ping.id, R"("a\"b")");
  EXPECT_EQ(parse_fail(R"({"cmd":"ping","x":1})"), ErrorCode::kBadArg);
}

TEST(ParseRequest, Mark) {
  const auto m = std::get<MarkRequest>(parse_ok(R"({"cmd":"mark","label":"trial 3 – start","streams":"mti-*"})").body);
  EXPECT_EQ(m.label, "trial 3 – start");
  EXPECT_EQ(m.streams.globs(), std::vector<std::string>{"mti-*"});
  const auto d = std::get<MarkRequest>(parse_ok(R"({"cmd":"mark"})").body);
  EXPECT_TRUE(d.label.empty());
  EXPECT_EQ(d.streams, StreamSelection::all());
}

TEST(ParseRequest, Calibrate) {
  EXPECT_FALSE(std::get<CalibrateRequest>(parse_ok(R"({"cmd":"calibrate"})").body).ofi);
  const auto c = std::get<CalibrateRequest>(parse_ok(R"({"cmd":"calibrate","ofi":true,"streams":["a/*"]})").body);
  EXPECT_TRUE(c.ofi);
  EXPECT_TRUE(c.streams.matches("a/acc"));
}

TEST(ParseRequest, Record) {
  const auto start = std::get<RecordRequest>(parse_ok(R"({"cmd":"record","action":"start","name":"s01"})").body);
  EXPECT_EQ(start.action, RecordAction::kStart);
  EXPECT_EQ(start.name, "s01");
  EXPECT_EQ(std::get<RecordRequest>(parse_ok(R"({"cmd":"record","action":"start"})").body).name, "");
  EXPECT_EQ(std::get<RecordRequest>(parse_ok(R"({"cmd":"record","action":"stop"})").body).action, RecordAction::kStop);
  EXPECT_EQ(std::get<RecordRequest>(parse_ok(R"({"cmd":"record","action":"status"})").body).action,
            RecordAction::kStatus);
  EXPECT_EQ(parse_fail(R"({"cmd":"record"})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"record","action":"pause"})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"record","action":"stop","name":"x"})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"record","action":"start","name":7})"), ErrorCode::kBadArg);
}

TEST(ParseRequest, BadJson) {
  for (const char* line : {"",
                           "{",
                           "}",
                           "{\"cmd\":\"ping\"",
                           "{\"cmd\":\"ping\"}}",
                           "{\"cmd\":\"ping\"}{}",
                           "[1,2]",
                           "\"ping\"",
                           "42",
                           "null",
                           "{cmd:\"ping\"}",
                           "{\"cmd\":'ping'}",
                           "{\"cmd\":\"ping\",}",
                           "?WATCH={\"enable\":true}",
                           "{\"cmd\":\"ping\"} x",
                           "{\"a\":01}",
                           "{\"a\":1.}",
                           "{\"a\":NaN}",
                           "{\"a\":Infinity}",
                           "{\"a\":\"\\x41\"}",
                           "{\"a\":\"\\ud800\"}",
                           "/* c */ {\"cmd\":\"ping\"}"}) {
    SCOPED_TRACE(line);
    EXPECT_EQ(parse_fail(line), ErrorCode::kBadJson);
  }
}

TEST(ParseRequest, NulByteIsBadJson) {
  // nlohmann's lexer ends its input at a NUL: without the check the first object would be taken.
  using namespace std::string_literals;
  for (const std::string& line : {"{\"cmd\":\"ping\"}\0garbage"s, "{\"cmd\":\"ping\"}\0"s, "\0{\"cmd\":\"ping\"}"s,
                                  "{\"cmd\":\"mark\",\"label\":\"a\0b\"}"s}) {
    SCOPED_TRACE(testing::PrintToString(line));
    std::string message;
    EXPECT_EQ(parse_fail(line, &message), ErrorCode::kBadJson);
    EXPECT_NE(message.find("NUL byte"), std::string::npos) << message;
  }
}

TEST(ParseRequest, InvalidUtf8IsBadJson) {
  // Overlong '/', a lone continuation byte, a surrogate, beyond U+10FFFF, a truncated sequence.
  for (const char* bad : {"\xC0\xAF", "\x80", "\xED\xA0\x80", "\xF4\x90\x80\x80", "\xE2\x82", "\xFF"}) {
    const std::string line = std::string(R"({"cmd":"mark","label":")") + bad + "\"}";
    SCOPED_TRACE(line);
    std::string message;
    EXPECT_EQ(parse_fail(line, &message), ErrorCode::kBadJson);
    // The ERROR line itself is valid UTF-8 JSON even though the message may quote those bytes.
    const std::string reply = encode_error(ErrorCode::kBadJson, message);
    EXPECT_TRUE(nlohmann::json::accept(reply)) << reply;
  }
  // Valid multi-byte text, including 4-byte and escaped astral characters, is accepted as is.
  const auto m = std::get<MarkRequest>(parse_ok("{\"cmd\":\"mark\",\"label\":\"Δx 😀 \\ud83d\\ude00\"}").body);
  EXPECT_EQ(m.label, "Δx 😀 😀");
}

TEST(ParseRequest, DeepNestingRefusedWithoutRecursion) {
  for (int depth : {9, 100, 30000}) {
    std::string line = R"({"cmd":"ping","x":)";
    line += std::string(static_cast<std::size_t>(depth), '[');
    line += std::string(static_cast<std::size_t>(depth), ']');
    line += "}";
    std::string message;
    EXPECT_EQ(parse_fail(line, &message), ErrorCode::kBadJson) << depth;
    EXPECT_NE(message.find("nesting"), std::string::npos) << message;
  }
  // Within the limit the nesting is accepted by the JSON layer and refused by the field check.
  EXPECT_EQ(parse_fail(R"({"cmd":"ping","x":[[[[[[1]]]]]]})"), ErrorCode::kBadArg);
}

TEST(ParseRequest, HugeNumbers) {
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","sample_decimation":1e400})"), ErrorCode::kBadJson);  // overflow
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","sample_decimation":-1e400})"), ErrorCode::kBadJson);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","sample_decimation":99999999999999999999999})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","sample_decimation":18446744073709551615})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","sample_decimation":-9223372036854775808})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","sample_decimation":0})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","sample_decimation":10001})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","sample_decimation":2.0})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","profile":513})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","profile":1})"), ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","profile":"yes"})"), ErrorCode::kBadArg);
  const std::string digits(60000, '9');
  EXPECT_EQ(parse_fail(R"({"cmd":"ping","id":)" + digits + "}"), ErrorCode::kBadJson);  // overflows a double
  EXPECT_EQ(parse_fail(R"({"cmd":"ping","id":1)" + std::string(30, '0') + "}"), ErrorCode::kBadArg);  // a float
  EXPECT_EQ(parse_ok(R"({"cmd":"ping","id":-9223372036854775808})").id, "-9223372036854775808");
  EXPECT_EQ(parse_ok(R"({"cmd":"ping","id":18446744073709551615})").id, "18446744073709551615");
}

TEST(ParseRequest, DuplicateKeysRefused) {
  std::string message;
  EXPECT_EQ(parse_fail(R"({"cmd":"ping","cmd":"record"})", &message), ErrorCode::kBadJson);
  EXPECT_NE(message.find("duplicate key \"cmd\""), std::string::npos) << message;
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","x":{"a":1,"a":2}})"), ErrorCode::kBadJson);
  EXPECT_EQ(parse_fail(R"({"cmd":"ping","id":1,"id":1})"), ErrorCode::kBadJson);
}

TEST(ParseRequest, UnknownCmd) {
  std::string message;
  EXPECT_EQ(parse_fail(R"({"cmd":"reboot"})", &message), ErrorCode::kUnknownCmd);
  EXPECT_NE(message.find("reboot"), std::string::npos);
  EXPECT_EQ(parse_fail(R"({"cmd":"PING"})"), ErrorCode::kUnknownCmd);  // commands are case-sensitive
  EXPECT_EQ(parse_fail(R"({"cmd":""})"), ErrorCode::kUnknownCmd);
}

TEST(ParseRequest, BadArgNamesTheField) {
  struct Case {
    const char* line;
    const char* field;
  };
  for (const Case& c : {Case{R"({})", "cmd"},
                        Case{R"({"cmd":1})", "cmd"},
                        Case{R"({"cmd":"watch","enable":1})", "enable"},
                        Case{R"({"cmd":"watch","classes":"DISTANCE"})", "classes"},
                        Case{R"({"cmd":"watch","classes":[]})", "classes"},
                        Case{R"({"cmd":"watch","classes":["TPV"]})", "classes"},
                        Case{R"({"cmd":"watch","classes":["PONG"]})", "classes"},
                        Case{R"({"cmd":"watch","classes":[1]})", "classes"},
                        Case{R"({"cmd":"watch","streams":""})", "streams"},
                        Case{R"({"cmd":"watch","streams":[]})", "streams"},
                        Case{R"({"cmd":"watch","streams":"a[b"})", "streams"},
                        Case{R"({"cmd":"watch","streams":7})", "streams"},
                        Case{R"({"cmd":"watch","stream":"*"})", "stream"},
                        Case{R"({"cmd":"mark","label":7})", "label"},
                        Case{R"({"cmd":"mark","label":"a\nb"})", "label"},
                        Case{R"({"cmd":"calibrate","ofi":"yes"})", "ofi"},
                        Case{R"({"cmd":"ping","id":null})", "id"},
                        Case{R"({"cmd":"ping","id":1.5})", "id"},
                        Case{R"({"cmd":"ping","id":[1]})", "id"},
                        Case{R"({"cmd":"ping","id":true})", "id"}}) {
    SCOPED_TRACE(c.line);
    std::string message;
    EXPECT_EQ(parse_fail(c.line, &message), ErrorCode::kBadArg);
    EXPECT_NE(message.find(std::string("\"") + c.field + "\""), std::string::npos) << message;
  }
}

TEST(ParseRequest, LengthLimits) {
  EXPECT_EQ(parse_fail(R"({"cmd":"ping","id":")" + std::string(kMaxIdBytes + 1, 'x') + "\"}"), ErrorCode::kBadArg);
  parse_ok(R"({"cmd":"ping","id":")" + std::string(kMaxIdBytes, 'x') + "\"}");
  EXPECT_EQ(parse_fail(R"({"cmd":"mark","label":")" + std::string(kMaxLabelBytes + 1, 'x') + "\"}"),
            ErrorCode::kBadArg);
  EXPECT_EQ(parse_fail(R"({"cmd":"watch","streams":")" + std::string(kMaxGlobBytes + 1, 'x') + "\"}"),
            ErrorCode::kBadArg);
  std::string many = R"({"cmd":"watch","streams":[)";
  for (std::size_t i = 0; i <= kMaxGlobsPerSelection; ++i) many += std::string(i ? "," : "") + "\"a\"";
  EXPECT_EQ(parse_fail(many + "]}"), ErrorCode::kBadArg);

  // The line limit counts the newline: kMaxLineBytes − 1 bytes of request is the most allowed.
  std::string fits = R"({"cmd":"ping","pad":")";
  fits += std::string(kMaxLineBytes - 1 - fits.size() - 2, ' ');
  fits += "\"}";
  ASSERT_EQ(fits.size(), kMaxLineBytes - 1);
  EXPECT_EQ(parse_fail(fits), ErrorCode::kBadArg);  // parsed: "pad" is an unknown field
  EXPECT_EQ(parse_fail(fits + " "), ErrorCode::kTooLong);
  EXPECT_EQ(parse_fail(std::string(1 << 20, '{')), ErrorCode::kTooLong);
}

TEST(ParseRequest, BlankLines) {
  EXPECT_TRUE(is_blank_line(""));
  EXPECT_TRUE(is_blank_line(" \t\r"));
  EXPECT_FALSE(is_blank_line(" x"));
}

TEST(ParseRequest, RequestErrorEchoesIdAndCmd) {
  const std::string line = R"({"cmd":"watch","id":"w1","classes":["NOPE"]})";
  auto r = parse_request(line);
  ASSERT_FALSE(r);
  const auto j = nlohmann::json::parse(encode_request_error(r.error(), line));
  EXPECT_EQ(j["class"], "ERROR");
  EXPECT_EQ(j["code"], "bad_arg");
  EXPECT_EQ(j["id"], "w1");
  EXPECT_EQ(j["cmd"], "watch");
  EXPECT_NE(j["message"].get<std::string>().find("NOPE"), std::string::npos);

  const std::string unknown = R"({"cmd":"fly","id":3})";
  const auto u = nlohmann::json::parse(encode_request_error(parse_request(unknown).error(), unknown));
  EXPECT_EQ(u["code"], "unknown_cmd");
  EXPECT_EQ(u["id"], 3);
  EXPECT_FALSE(u.contains("cmd"));

  const std::string broken = R"({"cmd":"ping","id":3)";
  const auto b = nlohmann::json::parse(encode_request_error(parse_request(broken).error(), broken));
  EXPECT_EQ(b["code"], "bad_json");
  EXPECT_FALSE(b.contains("id"));
}

// Random bytes and random mutations of valid requests: always a value or an error, never a crash.
TEST(ParseRequest, RandomInputNeverCrashes) {
  std::mt19937 rng(12345);
  const std::vector<std::string> seeds = {
      R"({"cmd":"watch","id":7,"classes":["DISTANCE","SAMPLE"],"streams":["a*","[!b]?"],"profile":64})",
      R"({"cmd":"mark","label":"Δ","streams":"*"})", R"({"cmd":"record","action":"start","name":"x"})"};
  std::size_t ok = 0;
  for (int i = 0; i < 20000; ++i) {
    std::string line = seeds[static_cast<std::size_t>(i) % seeds.size()];
    const int edits = 1 + static_cast<int>(rng() % 8);
    for (int e = 0; e < edits; ++e) {
      const std::size_t pos = rng() % (line.size() + 1);
      switch (rng() % 3) {
        case 0:
          line.insert(pos, 1, static_cast<char>(rng() & 0xFF));
          break;
        case 1:
          if (pos < line.size()) line.erase(pos, 1);
          break;
        default:
          if (pos < line.size()) line[pos] = static_cast<char>(rng() & 0xFF);
      }
    }
    auto r = parse_request(line);
    if (r) {
      ++ok;
    } else {
      const auto reply = nlohmann::json::parse(encode_request_error(r.error(), line));
      ASSERT_EQ(reply["class"], "ERROR");
    }
  }
  EXPECT_GT(ok, 0u);  // some mutations stay valid (e.g. inside a label): the parser is not refusing everything
}

}  // namespace
}  // namespace gaitd::proto
