#include "daemon/gaitd/logging.hpp"

#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <spdlog/sinks/ansicolor_sink.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>
#include <sys/stat.h>
#include <unistd.h>

namespace gaitd::daemon {
namespace {

spdlog::level::level_enum to_spdlog(LogLevel level) {
  return static_cast<spdlog::level::level_enum>(level);
}

std::mutex& init_mutex() {
  static std::mutex m;
  return m;
}

}  // namespace

LogEnvironment LogEnvironment::current() {
  LogEnvironment e;
  if (const char* js = std::getenv("JOURNAL_STREAM")) {
    unsigned long long dev = 0;
    unsigned long long ino = 0;
    struct stat st {};
    if (std::sscanf(js, "%llu:%llu", &dev, &ino) == 2 && ::fstat(STDERR_FILENO, &st) == 0)
      e.stderr_is_journal = st.st_dev == dev && st.st_ino == ino;
  }
  e.invocation_id = std::getenv("INVOCATION_ID") != nullptr;
  struct stat st {};
  e.journal_socket = ::stat("/run/systemd/journal/socket", &st) == 0 && S_ISSOCK(st.st_mode);
  e.stderr_is_tty = ::isatty(STDERR_FILENO) == 1;
  return e;
}

bool use_journal(LogSink sink, bool foreground, const LogEnvironment& env) {
  if (foreground) return false;
  switch (sink) {
    case LogSink::kStderr:
      return false;
    case LogSink::kJournal:
      return env.journal_socket;
    case LogSink::kAuto:
      return (env.stderr_is_journal || env.invocation_id) && env.journal_socket;
  }
  return false;
}

void init_logging(const LogConfig& config, std::optional<LogLevel> level_override, bool journal) {
  const std::lock_guard lock(init_mutex());
  spdlog::sink_ptr sink;
  if (journal) {
    // The journal adds time, host and priority itself; the component tag stays in the message.
    sink = std::make_shared<spdlog::sinks::systemd_sink_mt>("gaitd", true);
    sink->set_pattern("[%n] %v");
  } else {
    sink = std::make_shared<spdlog::sinks::ansicolor_stderr_sink_mt>();
    sink->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%-5l%$ [%n] %v");
  }
  for (std::string_view component : kLogComponents) {
    const std::string name(component);
    spdlog::drop(name);
    auto logger = std::make_shared<spdlog::logger>(name, sink);
    const LogLevel level = level_override ? *level_override : config.level_of(component);
    logger->set_level(to_spdlog(level));
    // Warnings and errors reach the journal at once; info may wait for the next line.
    logger->flush_on(spdlog::level::warn);
    spdlog::register_logger(logger);
  }
  spdlog::set_default_logger(spdlog::get("daemon"));
}

std::shared_ptr<spdlog::logger> component_logger(std::string_view component) {
  const std::string name(component);
  if (auto logger = spdlog::get(name)) return logger;
  const std::lock_guard lock(init_mutex());
  if (auto logger = spdlog::get(name)) return logger;
  auto logger = std::make_shared<spdlog::logger>(name, std::make_shared<spdlog::sinks::ansicolor_stderr_sink_mt>());
  logger->set_pattern("%Y-%m-%d %H:%M:%S.%e %^%-5l%$ [%n] %v");
  logger->set_level(spdlog::level::warn);
  spdlog::register_logger(logger);
  return logger;
}

}  // namespace gaitd::daemon
