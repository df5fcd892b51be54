// fanout_floor [--clients 50] [--rounds 200] [--bytes 1500] [--period-ms 20] [--epoll | --no-readers]
// The machine's floor under daemon_bench's all-watcher latency (docs/PERFORMANCE.md): one thread
// writes a line of `bytes` to each of `clients` Unix stream sockets in turn, as gaitd's server
// thread does with a DISTANCE, and the clients (a thread each, or with --epoll one thread reading
// them all) stamp the read() that completes it. No gaitd, no parsing, no pipeline: what remains is
// the kernel's send and wake-up and the scheduler sharing the cores between the sender and the
// readers. Reports the latency from the start of the round (one clock read before the first write)
// to each read, over all clients, for the first and for the last client, and the sender's own time
// per round (the last write's return), in the key=value form of daemon_bench. --no-readers: nobody
// waits on the sockets (the sender drains them after each round, untimed), so the round is the
// sends alone, without a wake-up; with the default run it splits the floor into both.
#include <algorithm>
#include <array>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>
#include <sys/epoll.h>
#include <sys/socket.h>
#include <thread>
#include <unistd.h>
#include <vector>

#include "tests/bench/latency_stats.hpp"

namespace {

using gaitd::bench::mono_ns;
using gaitd::bench::percentile;

void report(const char* name, const std::vector<double>& v) {
  std::printf("%s n=%zu p50=%.0f p90=%.0f p99=%.0f max=%.0f\n", name, v.size(), percentile(v, 50), percentile(v, 90),
              percentile(v, 99), v.empty() ? std::nan("") : *std::max_element(v.begin(), v.end()));
}

struct Client {
  int reader_fd = -1;  // the client's end
  int server_fd = -1;  // the sender's end
  std::size_t bytes = 0;
  std::vector<std::int64_t> done_ns;  // per round: when its line was complete
  std::array<char, 16384> buf{};

  // One read(); stamps every round it completes. False at EOF or error.
  bool read_once(std::size_t line_bytes) {
    const ssize_t n = ::read(reader_fd, buf.data(), buf.size());
    if (n <= 0) return n < 0 && errno == EINTR;
    const std::int64_t t = mono_ns();
    const std::size_t before = bytes / line_bytes;
    bytes += static_cast<std::size_t>(n);
    for (std::size_t r = before; r < bytes / line_bytes && r < done_ns.size(); ++r) done_ns[r] = t;
    return true;
  }
};

}  // namespace

int main(int argc, char** argv) {
  int clients = 50, rounds = 200;
  std::size_t line_bytes = 1500;
  double period_ms = 20.0;
  bool epoll = false;
  bool no_readers = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--clients" && has_value)
      clients = std::atoi(argv[++i]);
    else if (a == "--rounds" && has_value)
      rounds = std::atoi(argv[++i]);
    else if (a == "--bytes" && has_value)
      line_bytes = static_cast<std::size_t>(std::atol(argv[++i]));
    else if (a == "--period-ms" && has_value)
      period_ms = std::atof(argv[++i]);
    else if (a == "--no-readers")
      no_readers = true;
    else if (a == "--epoll")
      epoll = true;
    else {
      std::fprintf(stderr,
                   "usage: fanout_floor [--clients N] [--rounds R] [--bytes B] [--period-ms MS] [--epoll | "
                   "--no-readers]\n");
      return 2;
    }
  }
  if (epoll && no_readers) {
    std::fprintf(stderr, "fanout_floor: --epoll and --no-readers exclude each other\n");
    return 2;
  }
  if (clients < 1 || rounds < 1 || line_bytes < 1 || period_ms <= 0) {
    std::fprintf(stderr, "fanout_floor: every value must be positive\n");
    return 2;
  }

  std::vector<Client> cs(static_cast<std::size_t>(clients));
  for (Client& c : cs) {
    int fds[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, fds) != 0) {
      std::perror("socketpair");
      return 1;
    }
    c.server_fd = fds[0];
    c.reader_fd = fds[1];
    c.done_ns.assign(static_cast<std::size_t>(rounds), 0);
  }

  std::vector<std::thread> readers;
  int epfd = -1;
  if (epoll) {
    epfd = ::epoll_create1(EPOLL_CLOEXEC);
    for (Client& c : cs) {
      epoll_event ev{};
      ev.events = EPOLLIN;
      ev.data.ptr = &c;
      ::epoll_ctl(epfd, EPOLL_CTL_ADD, c.reader_fd, &ev);
    }
    readers.emplace_back([&] {
      std::array<epoll_event, 64> events{};
      int open = clients;
      while (open > 0) {
        const int n = ::epoll_wait(epfd, events.data(), static_cast<int>(events.size()), 1000);
        for (int i = 0; i < n; ++i) {
          auto* c = static_cast<Client*>(events[static_cast<std::size_t>(i)].data.ptr);
          if (!c->read_once(line_bytes)) {
            ::epoll_ctl(epfd, EPOLL_CTL_DEL, c->reader_fd, nullptr);
            --open;
          }
        }
      }
    });
  } else if (!no_readers) {
    for (Client& c : cs)
      readers.emplace_back([&c, line_bytes] {
        while (c.read_once(line_bytes)) {
        }
      });
  }

  const std::string line = std::string(line_bytes - 1, 'x') + "\n";
  std::vector<std::int64_t> start_ns(static_cast<std::size_t>(rounds));
  std::vector<double> sender_us;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // every reader blocked in read()
  bool failed = false;
  for (int r = 0; r < rounds && !failed; ++r) {
    std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(period_ms));
    const std::int64_t t0 = mono_ns();
    start_ns[static_cast<std::size_t>(r)] = t0;
    for (Client& c : cs) {
      // The sockets' buffers hold many lines: a write does not block unless a reader stalls.
      const ssize_t n = ::send(c.server_fd, line.data(), line.size(), MSG_NOSIGNAL);
      if (n != static_cast<ssize_t>(line.size())) {
        std::perror("fanout_floor: send");
        failed = true;
        break;
      }
    }
    sender_us.push_back(1e-3 * static_cast<double>(mono_ns() - t0));
    if (no_readers)
      for (Client& c : cs)
        while (c.bytes / line_bytes < static_cast<std::size_t>(r) + 1 && c.read_once(line_bytes)) {
        }
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  for (Client& c : cs) ::shutdown(c.server_fd, SHUT_WR);  // the readers see EOF
  for (std::thread& t : readers) t.join();
  if (failed) return 1;
  if (no_readers) {
    std::printf("clients=%d rounds=%d bytes=%zu no_readers=1 cores=%u\n", clients, rounds, line_bytes,
                std::thread::hardware_concurrency());
    report("sender_round_us", sender_us);
    std::printf("send_us p50=%.2f\n", percentile(sender_us, 50) / clients);
    return 0;
  }

  std::vector<double> all, first, last;
  for (int r = 0; r < rounds; ++r) {
    const auto ri = static_cast<std::size_t>(r);
    double lo = 1e300, hi = 0;
    for (const Client& c : cs) {
      if (c.done_ns[ri] == 0) {
        std::fprintf(stderr, "fanout_floor: a line of round %d never arrived\n", r);
        return 1;
      }
      const double us = 1e-3 * static_cast<double>(c.done_ns[ri] - start_ns[ri]);
      all.push_back(us);
      lo = std::min(lo, us);
      hi = std::max(hi, us);
    }
    first.push_back(lo);
    last.push_back(hi);
  }
  std::printf("clients=%d rounds=%d bytes=%zu period_ms=%g epoll=%d cores=%u\n", clients, rounds, line_bytes, period_ms,
              epoll ? 1 : 0, std::thread::hardware_concurrency());
  report("latency_all_us", all);
  report("latency_first_us", first);
  report("latency_last_us", last);
  report("sender_round_us", sender_us);
  for (Client& c : cs) {
    ::close(c.server_fd);
    ::close(c.reader_fd);
  }
  if (epfd >= 0) ::close(epfd);
  return 0;
}
