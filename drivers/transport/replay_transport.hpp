#pragma once
// Serves recorded device bytes as if a device were sending them, with their recorded timing.
//
// Two sources: a sequence of (host_ns, bytes) chunks from a ReplaySource (the capture reader
// implements it: every "device bytes in" record of one device), or a raw byte file (an `.mtb` log,
// a `gaitctl simulate --raw` stream), which has no timing and is served as fast as it is read or at
// a fixed byte rate. Pacing: chunk i becomes readable when the injected clock reaches
// start + (host_ns[i] - host_ns[0]) / speed, where start is the time of the first read; speed 0
// means as fast as possible. One read returns bytes of one chunk only (split across reads if the
// buffer is smaller, never merged with the next chunk), so a Session sees the recorded read
// boundaries and host times again; last_host_ns() is the recorded time of the bytes just returned.
//
// Writes are accepted and discarded (counted): a replay has no device to answer them.
// flush_input() discards nothing (counted): a capture holds only the bytes the live driver actually
// read, after its own flushes, so replaying them all is what makes the replay identical to the run.
// The end of the recording reads as Errc::kClosed, like a device that went away.
//
// One thread at a time (the device's I/O thread), like every Transport.
#include <cstdint>
#include <cstdio>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "core/clock.hpp"
#include "drivers/transport/transport.hpp"

namespace gaitd::drivers {

// One read of the recorded device: the bytes and the host monotonic time they were read at.
struct ReplayChunk {
  std::int64_t host_ns = 0;
  std::span<const std::uint8_t> bytes;  // borrowed: valid until the next call to next()
};

class ReplaySource {
 public:
  virtual ~ReplaySource() = default;
  // Fills `chunk` with the next chunk and returns true, or returns false at the end of the
  // recording. An error (unreadable or corrupt input, message naming the place) ends the replay.
  virtual Expected<bool> next(ReplayChunk& chunk) = 0;
  // For messages: the file or capture this source reads.
  virtual std::string describe() const = 0;
};

// A raw byte file as a ReplaySource. With byte_rate 0 every chunk has host_ns 0 (no timing). With a
// byte rate, chunks are small (about 1 ms of data) and stamped with the time their last byte would
// have arrived at that rate, so pacing follows the rate closely.
class RawFileSource final : public ReplaySource {
 public:
  // kNotFound if the file does not exist, kIo if it cannot be read.
  static Expected<std::unique_ptr<RawFileSource>> open(const std::string& path, double byte_rate = 0.0);
  ~RawFileSource() override;
  RawFileSource(const RawFileSource&) = delete;
  RawFileSource& operator=(const RawFileSource&) = delete;

  Expected<bool> next(ReplayChunk& chunk) override;
  std::string describe() const override { return path_; }

 private:
  RawFileSource(std::FILE* file, std::string path, double byte_rate);
  std::FILE* file_;
  std::string path_;
  double byte_rate_;
  std::size_t chunk_bytes_;
  std::uint64_t offset_ = 0;
  std::vector<std::uint8_t> buffer_;
};

class ReplayTransport final : public Transport {
 public:
  struct Options {
    double speed = 1.0;  // 1 = recorded pace, 2 = twice as fast, 0 = as fast as possible
    std::string name;    // describe(); default "replay:" + source->describe()
  };

  // The clock is kept (it must outlive the transport). kInvalidArgument for a negative or
  // non-finite speed.
  static Expected<std::unique_ptr<ReplayTransport>> create(std::unique_ptr<ReplaySource> source,
                                                           const core::Clock& clock, Options options);
  // A raw byte file at `byte_rate` bytes per second (0 = no timing) and `speed`.
  static Expected<std::unique_ptr<ReplayTransport>> open_raw_file(const std::string& path, const core::Clock& clock,
                                                                  double byte_rate = 0.0, double speed = 1.0);

  Expected<std::size_t> read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) override;
  Expected<void> write(std::span<const std::uint8_t> bytes) override;
  Expected<void> set_baud(std::uint32_t baud) override;
  void flush_input() override { ++flushes_; }
  std::string describe() const override { return name_; }

  // Counters for STATS and tests.
  std::uint64_t bytes_read() const { return bytes_read_; }
  std::uint64_t chunks_read() const { return chunks_started_; }
  std::uint64_t bytes_discarded() const { return bytes_discarded_; }  // written by the host, dropped
  std::uint64_t writes() const { return writes_; }
  std::uint64_t flushes() const { return flushes_; }
  std::uint32_t baud() const { return baud_; }
  // Recorded host time of the chunk the last read returned bytes from.
  std::int64_t last_host_ns() const { return last_host_ns_; }
  // Clock time at which the pending chunk is due (valid after a read returned 0 on a timeout).
  std::int64_t next_due_ns() const { return due_ns_; }

 private:
  ReplayTransport(std::unique_ptr<ReplaySource> source, const core::Clock& clock, Options options);
  // Makes sure a chunk is pending; false at the end of the recording.
  Expected<bool> load_chunk();

  std::unique_ptr<ReplaySource> source_;
  const core::Clock* clock_;
  double speed_;
  std::string name_;

  ReplayChunk chunk_;
  std::size_t chunk_offset_ = 0;
  bool have_chunk_ = false;
  bool ended_ = false;
  Error end_error_;  // kClosed at the end, or the source's error
  bool started_ = false;
  std::int64_t start_ns_ = 0;       // clock time of the first read
  std::int64_t first_host_ns_ = 0;  // host_ns of the first chunk
  std::int64_t due_ns_ = 0;         // clock time the pending chunk becomes readable
  std::int64_t last_host_ns_ = 0;

  std::uint64_t bytes_read_ = 0;
  std::uint64_t chunks_started_ = 0;
  std::uint64_t bytes_discarded_ = 0;
  std::uint64_t writes_ = 0;
  std::uint64_t flushes_ = 0;
  std::uint32_t baud_ = 115200;
};

}  // namespace gaitd::drivers
