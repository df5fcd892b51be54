#include "daemon/offline/raw_file_feed.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

namespace gaitd::offline {

Expected<std::unique_ptr<RawFileFeed>> RawFileFeed::open(const std::string& path, const std::string& driver,
                                                         drivers::SessionOptions options) {
  std::unique_ptr<RawFileFeed> feed(new RawFileFeed());
  feed->path_ = path == "-" ? "<stdin>" : path;
  feed->driver_ = driver;
  feed->options_ = std::move(options);
  feed->options_.host_clock = false;  // next_record() makes the times up from the byte count
  if (path == "-") {
    feed->file_ = stdin;
  } else {
    // Without O_NONBLOCK, opening a FIFO waits for a writer (maybe forever); a stream from a pipe is
    // read from stdin ("-") instead.
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK | O_NOCTTY);
    if (fd < 0) {
      const int err = errno;
      return make_error(err == ENOENT ? Errc::kNotFound : Errc::kIo, path + ": " + std::strerror(err));
    }
    struct stat st {};
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      ::close(fd);
      return make_error(Errc::kIo, path + ": not a regular file (read a pipe or a device from stdin: -)");
    }
    feed->file_ = ::fdopen(fd, "rb");
    if (feed->file_ == nullptr) {
      const int err = errno;
      ::close(fd);
      return make_error(Errc::kIo, path + ": " + std::strerror(err));
    }
    feed->owns_ = true;
    feed->size_ = static_cast<std::uint64_t>(st.st_size);
  }
  return feed;
}

RawFileFeed::~RawFileFeed() {
  if (owns_ && file_ != nullptr) std::fclose(file_);
}

Expected<bool> RawFileFeed::next(FeedRecord& record) {
  record.reset();
  if (!announced_) {
    announced_ = true;
    record.kind = FeedRecord::Kind::kDeviceAdded;
    record.driver = driver_;
    record.port = path_;
    record.options = options_;
    if (record.options.source.empty()) record.options.source = path_;
    return true;
  }
  record.kind = FeedRecord::Kind::kBytesIn;
  record.bytes.resize(4096);
  const std::size_t n = std::fread(record.bytes.data(), 1, record.bytes.size(), file_);
  if (n == 0) {
    if (std::ferror(file_)) return make_error(Errc::kIo, path_ + ": read error at byte " + std::to_string(position_));
    return false;
  }
  record.bytes.resize(n);
  // 115200 baud 8N1 = 11520 bytes/s: a plausible host time for each chunk.
  record.host_ns = static_cast<std::int64_t>(static_cast<double>(position_) * 1e9 / 11520.0);
  position_ += n;
  return true;
}

}  // namespace gaitd::offline
