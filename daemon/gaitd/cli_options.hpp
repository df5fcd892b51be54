#pragma once
// gaitd's command line, exactly DESIGN.md §4:
//   gaitd [--config FILE] [--simulate[=SCENARIO]] [--replay CAPTURE [--speed X|max]]
//         [--socket PATH] [--record DIR] [--log-level L] [--foreground]
#include <filesystem>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include "daemon/config/config.hpp"

namespace gaitd::daemon {

inline constexpr const char* kDefaultScenario = "paper";

struct RunOptions {
  std::optional<std::filesystem::path> config;  // --config
  std::optional<std::string> simulate;          // --simulate[=SCENARIO]; kDefaultScenario without a value
  std::optional<std::filesystem::path> replay;  // --replay CAPTURE
  std::optional<double> speed;                  // --speed X; nullopt with --replay = real time (1.0)
  bool speed_max = false;                       // --speed max: as fast as the CPU allows
  std::string socket;                           // --socket ("" = resolution in socket_path.hpp)
  std::optional<std::filesystem::path> record;  // --record DIR
  std::optional<LogLevel> log_level;            // --log-level
  bool foreground = false;                      // --foreground: log to stderr even under systemd
};

// What main does when the command line does not describe a run: print and exit.
struct CommandLineExit {
  int code = 0;     // 0 for --help/--version, 2 for usage errors
  std::string out;  // for stdout
  std::string err;  // for stderr (names the flag)
};

using CommandLine = std::variant<RunOptions, CommandLineExit>;

CommandLine parse_command_line(const std::vector<std::string>& args);  // args without argv[0]
CommandLine parse_command_line(int argc, const char* const* argv);

// Scenario names the simulator accepts: static, paper, paper:expN (N = 1..8), walk.
bool valid_scenario(std::string_view name);

}  // namespace gaitd::daemon
