#pragma once
// Per-component spdlog loggers (docs/CODING_STYLE.md, "Comments and tests"): daemon, server,
// pipeline, capture, xsens, shimmer3, all writing to one sink — the journal when systemd started us
// (so journalctl shows priorities and `-t gaitd` finds every line), stderr otherwise.
#include <memory>
#include <optional>
#include <spdlog/logger.h>
#include <string>
#include <string_view>

#include "daemon/config/config.hpp"

namespace gaitd::daemon {

// What decides the sink, read once from the environment (injected in tests).
struct LogEnvironment {
  bool stderr_is_journal = false;  // $JOURNAL_STREAM names stderr's device:inode (systemd.exec(5))
  bool invocation_id = false;      // $INVOCATION_ID is set: started by systemd
  bool journal_socket = false;     // /run/systemd/journal/socket exists (journald is running)
  bool stderr_is_tty = false;

  static LogEnvironment current();
};

// True if the journal sink is to be used: [log] sink, --foreground (forces stderr) and environment.
bool use_journal(LogSink sink, bool foreground, const LogEnvironment& env);

// Creates (or re-creates) the component loggers and registers them with spdlog, so other areas
// can fetch them with spdlog::get("xsens"). `level_override` (--log-level) replaces every level.
void init_logging(const LogConfig& config, std::optional<LogLevel> level_override, bool journal);

// The logger of one component (kLogComponents); creates a stderr logger if init_logging has not
// run (tests, tools), so callers never get nullptr.
std::shared_ptr<spdlog::logger> component_logger(std::string_view component);

}  // namespace gaitd::daemon
