#include "drivers/transport/replay_transport.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <thread>
#include <utility>

namespace gaitd::drivers {
namespace {

constexpr std::size_t kRawChunkMax = std::size_t{64} * 1024;

}  // namespace

// ---------------------------------------------------------------------------------------------
// RawFileSource

Expected<std::unique_ptr<RawFileSource>> RawFileSource::open(const std::string& path, double byte_rate) {
  if (!(byte_rate >= 0.0) || !std::isfinite(byte_rate))
    return make_error(Errc::kInvalidArgument, path + ": byte rate must be a finite number >= 0");
  std::FILE* file = std::fopen(path.c_str(), "rb");
  if (file == nullptr) {
    const int err = errno;
    return make_error(err == ENOENT ? Errc::kNotFound : Errc::kIo, path + ": " + std::strerror(err));
  }
  return std::unique_ptr<RawFileSource>(new RawFileSource(file, path, byte_rate));
}

RawFileSource::RawFileSource(std::FILE* file, std::string path, double byte_rate)
    : file_(file),
      path_(std::move(path)),
      byte_rate_(byte_rate),
      // About 1 ms of data per chunk at a byte rate, so pacing is smooth rather than bursty.
      chunk_bytes_(byte_rate > 0.0
                       ? std::clamp<std::size_t>(static_cast<std::size_t>(byte_rate / 1000.0), 1, kRawChunkMax)
                       : kRawChunkMax),
      buffer_(chunk_bytes_) {}

RawFileSource::~RawFileSource() {
  std::fclose(file_);
}

Expected<bool> RawFileSource::next(ReplayChunk& chunk) {
  const std::size_t n = std::fread(buffer_.data(), 1, chunk_bytes_, file_);
  if (n == 0) {
    if (std::ferror(file_) != 0) {
      return make_error(
          Errc::kIo, path_ + ": read failed at byte offset " + std::to_string(offset_) + ": " + std::strerror(errno));
    }
    return false;
  }
  offset_ += n;
  chunk.bytes = std::span<const std::uint8_t>(buffer_.data(), n);
  chunk.host_ns =
      byte_rate_ > 0.0 ? static_cast<std::int64_t>(std::llround(static_cast<double>(offset_) * 1e9 / byte_rate_)) : 0;
  return true;
}

// ---------------------------------------------------------------------------------------------
// ReplayTransport

Expected<std::unique_ptr<ReplayTransport>> ReplayTransport::create(std::unique_ptr<ReplaySource> source,
                                                                   const core::Clock& clock, Options options) {
  if (source == nullptr) return make_error(Errc::kInvalidArgument, "replay: no source");
  if (!(options.speed >= 0.0) || !std::isfinite(options.speed)) {
    return make_error(
        Errc::kInvalidArgument,
        "replay: speed must be a finite number >= 0 (0 = as fast as possible), got " + std::to_string(options.speed));
  }
  return std::unique_ptr<ReplayTransport>(new ReplayTransport(std::move(source), clock, std::move(options)));
}

Expected<std::unique_ptr<ReplayTransport>> ReplayTransport::open_raw_file(const std::string& path,
                                                                          const core::Clock& clock, double byte_rate,
                                                                          double speed) {
  auto source = RawFileSource::open(path, byte_rate);
  if (!source) return source.error();
  return create(std::move(*source), clock, Options{speed, "replay:" + path});
}

ReplayTransport::ReplayTransport(std::unique_ptr<ReplaySource> source, const core::Clock& clock, Options options)
    : source_(std::move(source)),
      clock_(&clock),
      speed_(options.speed),
      name_(options.name.empty() ? "replay:" + source_->describe() : std::move(options.name)) {}

Expected<bool> ReplayTransport::load_chunk() {
  if (have_chunk_) return true;
  if (ended_) return false;
  while (true) {
    auto got = source_->next(chunk_);
    if (!got) {
      ended_ = true;
      end_error_ = got.error();
      return false;
    }
    if (!*got) {
      ended_ = true;
      end_error_ =
          make_error(Errc::kClosed, name_ + ": end of recording after " + std::to_string(bytes_read_) + " bytes");
      return false;
    }
    if (!chunk_.bytes.empty()) break;  // an empty record carries nothing to pace
  }
  if (chunks_started_ == 0) first_host_ns_ = chunk_.host_ns;
  ++chunks_started_;
  have_chunk_ = true;
  chunk_offset_ = 0;
  if (speed_ == 0.0) {
    due_ns_ = std::numeric_limits<std::int64_t>::min();
  } else {
    // Recorded times are untrusted (a capture may hold anything that passed its CRC): the offset is
    // computed in double and saturated, never in overflowing integers. A time earlier than the
    // first (clock step, interleaved devices) is simply due now.
    // 4e18 ns is 126 years, beyond any recording; the clamp keeps the conversion defined.
    const double offset =
        std::clamp((static_cast<double>(chunk_.host_ns) - static_cast<double>(first_host_ns_)) / speed_, 0.0, 4e18);
    if (__builtin_add_overflow(start_ns_, static_cast<std::int64_t>(offset), &due_ns_)) {
      due_ns_ = std::numeric_limits<std::int64_t>::max();
    }
  }
  return true;
}

Expected<std::size_t> ReplayTransport::read(std::span<std::uint8_t> buffer, std::int64_t timeout_ns) {
  if (!started_) {
    started_ = true;
    start_ns_ = clock_->now_ns();
  }
  if (auto loaded = load_chunk(); !loaded) {
    return loaded.error();
  } else if (!*loaded) {
    return end_error_;
  }
  if (buffer.empty()) return std::size_t{0};
  std::int64_t now = clock_->now_ns();
  if (now < due_ns_) {
    if (timeout_ns <= 0) return std::size_t{0};
    // The injected clock says how long to wait; a real sleep does the waiting. With a ManualClock
    // the sleep ends without the clock moving and the read times out, which is what a test wants.
    std::int64_t wait_ns = timeout_ns;
    if (std::int64_t until_due = 0; !__builtin_sub_overflow(due_ns_, now, &until_due)) {
      wait_ns = std::min(wait_ns, until_due);
    }
    std::this_thread::sleep_for(std::chrono::nanoseconds(wait_ns));
    now = clock_->now_ns();
    if (now < due_ns_) return std::size_t{0};
  }
  const std::size_t n = std::min(buffer.size(), chunk_.bytes.size() - chunk_offset_);
  std::memcpy(buffer.data(), chunk_.bytes.data() + chunk_offset_, n);
  chunk_offset_ += n;
  bytes_read_ += n;
  last_host_ns_ = chunk_.host_ns;
  if (chunk_offset_ == chunk_.bytes.size()) have_chunk_ = false;
  return n;
}

Expected<void> ReplayTransport::write(std::span<const std::uint8_t> bytes) {
  ++writes_;
  bytes_discarded_ += bytes.size();
  return {};
}

Expected<void> ReplayTransport::set_baud(std::uint32_t baud) {
  baud_ = baud;
  return {};
}

}  // namespace gaitd::drivers
