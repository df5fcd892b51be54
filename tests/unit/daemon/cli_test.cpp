// gaitd's command line (DESIGN.md §4): every flag, and usage errors that exit 2 naming the flag.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "daemon/gaitd/cli_options.hpp"

namespace gaitd::daemon {
namespace {

using ::testing::HasSubstr;

RunOptions run(std::vector<std::string> args) {
  CommandLine c = parse_command_line(args);
  if (auto* exit = std::get_if<CommandLineExit>(&c)) {
    ADD_FAILURE() << "unexpected exit " << exit->code << ": " << exit->err;
    return {};
  }
  return std::get<RunOptions>(c);
}

CommandLineExit exit_of(std::vector<std::string> args) {
  CommandLine c = parse_command_line(args);
  if (auto* exit = std::get_if<CommandLineExit>(&c)) return *exit;
  ADD_FAILURE() << "the command line was accepted";
  return {};
}

TEST(CommandLine, NoArguments) {
  const RunOptions o = run({});
  EXPECT_FALSE(o.config);
  EXPECT_FALSE(o.simulate);
  EXPECT_FALSE(o.replay);
  EXPECT_FALSE(o.speed);
  EXPECT_FALSE(o.speed_max);
  EXPECT_EQ(o.socket, "");
  EXPECT_FALSE(o.record);
  EXPECT_FALSE(o.log_level);
  EXPECT_FALSE(o.foreground);
}

TEST(CommandLine, EveryFlag) {
  const RunOptions o = run({"--config", "/etc/x.toml", "--socket", "/tmp/s.sock", "--record", "/data", "--log-level",
                            "debug", "--foreground", "--simulate=walk"});
  EXPECT_EQ(o.config->string(), "/etc/x.toml");
  EXPECT_EQ(o.socket, "/tmp/s.sock");
  EXPECT_EQ(o.record->string(), "/data");
  EXPECT_EQ(o.log_level, LogLevel::kDebug);
  EXPECT_TRUE(o.foreground);
  EXPECT_EQ(o.simulate, "walk");
  EXPECT_EQ(run({"--config=/a.toml"}).config->string(), "/a.toml");
}

TEST(CommandLine, SimulateValueIsOptional) {
  EXPECT_EQ(run({"--simulate"}).simulate, "paper");
  EXPECT_EQ(run({"--simulate", "--foreground"}).simulate, "paper");
  EXPECT_EQ(run({"--simulate=paper:exp3"}).simulate, "paper:exp3");
  EXPECT_EQ(run({"--simulate", "static"}).simulate, "static");
  for (const char* s : {"paper:exp1", "paper:exp8", "walk", "static", "paper"}) EXPECT_TRUE(valid_scenario(s)) << s;
  for (const char* s : {"paper:exp0", "paper:exp9", "paper:", "run", ""}) EXPECT_FALSE(valid_scenario(s)) << s;
}

TEST(CommandLine, Replay) {
  const RunOptions o = run({"--replay", "a.gaitcap"});
  EXPECT_EQ(o.replay->string(), "a.gaitcap");
  EXPECT_FALSE(o.speed);
  EXPECT_DOUBLE_EQ(*run({"--replay", "a.gaitcap", "--speed", "2.5"}).speed, 2.5);
  EXPECT_TRUE(run({"--replay", "a.gaitcap", "--speed", "max"}).speed_max);
}

TEST(CommandLine, UsageErrorsNameTheFlag) {
  auto check = [](std::vector<std::string> args, const std::string& needle) {
    const CommandLineExit e = exit_of(std::move(args));
    EXPECT_EQ(e.code, 2);
    EXPECT_THAT(e.err, HasSubstr(needle));
    EXPECT_EQ(e.out, "");
  };
  check({"--simulate=jog"}, "--simulate: unknown scenario 'jog'");
  check({"--speed", "2"}, "--speed");
  check({"--replay", "a", "--speed", "fast"}, "--speed: must be a factor");
  check({"--replay", "a", "--speed", "0"}, "--speed");
  check({"--replay", "a", "--speed", "-1"}, "--speed");
  check({"--replay", "a", "--speed", "nan"}, "--speed");
  check({"--replay", "a", "--simulate"}, "--simulate");
  check({"--log-level", "loud"}, "--log-level: must be one of");
  check({"--socket", ""}, "--socket: needs a path");
  check({"--record", ""}, "--record: needs a directory");
  check({"--config"}, "--config");
  check({"--frobnicate"}, "--frobnicate");
  check({"extra"}, "extra");
}

TEST(CommandLine, HelpAndVersion) {
  const CommandLineExit help = exit_of({"--help"});
  EXPECT_EQ(help.code, 0);
  for (const char* flag :
       {"--config", "--simulate", "--replay", "--speed", "--socket", "--record", "--log-level", "--foreground"})
    EXPECT_THAT(help.out, HasSubstr(flag));
  const CommandLineExit version = exit_of({"--version"});
  EXPECT_EQ(version.code, 0);
  EXPECT_THAT(version.out, HasSubstr("gaitd "));
}

}  // namespace
}  // namespace gaitd::daemon
