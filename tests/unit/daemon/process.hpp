#pragma once
// Child processes for the tests that run the real gaitd and gaitctl binaries.
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "test_support.hpp"

extern char** environ;

namespace gaitd::daemon::test {

// A child process with its output in files.
class Process {
 public:
  // stdout goes to `log`, stderr too unless `err_log` names another file.
  Process(const std::vector<std::string>& argv, const std::vector<std::string>& extra_env, const std::string& log,
          const std::string& err_log = "") {
    std::vector<std::string> env;
    // An entry of `extra_env` replaces the inherited variable of that name (getenv takes the first).
    auto overridden = [&](std::string_view v) {
      for (const auto& e : extra_env) {
        const auto eq = e.find('=');
        if (eq != std::string::npos && v.substr(0, eq + 1) == std::string_view(e).substr(0, eq + 1)) return true;
      }
      return false;
    };
    for (char** e = environ; *e != nullptr; ++e) {
      const std::string_view v(*e);
      // The test controls these; inherited values would change what gaitd does.
      if (v.rfind("NOTIFY_SOCKET=", 0) == 0 || v.rfind("LISTEN_", 0) == 0 || v.rfind("GAITD_SOCKET=", 0) == 0 ||
          v.rfind("INVOCATION_ID=", 0) == 0 || v.rfind("JOURNAL_STREAM=", 0) == 0 || v.rfind("WATCHDOG_", 0) == 0 ||
          overridden(v))
        continue;
      env.emplace_back(v);
    }
    for (const auto& e : extra_env) env.push_back(e);
    std::vector<char*> args;
    for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
    args.push_back(nullptr);
    std::vector<char*> envp;
    for (auto& e : env) envp.push_back(e.data());
    envp.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err_log.empty())
      posix_spawn_file_actions_adddup2(&actions, STDOUT_FILENO, STDERR_FILENO);
    else
      posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int r = posix_spawn(&pid_, args[0], &actions, nullptr, args.data(), envp.data());
    posix_spawn_file_actions_destroy(&actions);
    if (r != 0) {
      ADD_FAILURE() << "posix_spawn " << argv[0] << ": " << std::strerror(r);
      pid_ = -1;
    }
  }
  ~Process() {
    if (pid_ > 0 && !exited_) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
  }
  pid_t pid() const { return pid_; }
  void signal(int sig) { ::kill(pid_, sig); }
  // The exit code, or -1 on timeout / abnormal end.
  int wait(std::chrono::seconds timeout = std::chrono::seconds(30)) {
    int status = 0;
    const bool done = eventually([&] { return ::waitpid(pid_, &status, WNOHANG) == pid_; },
                                 std::chrono::duration_cast<std::chrono::milliseconds>(timeout));
    if (!done) return -1;
    exited_ = true;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

 private:
  pid_t pid_ = -1;
  bool exited_ = false;
};

inline std::string read_file(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

}  // namespace gaitd::daemon::test
