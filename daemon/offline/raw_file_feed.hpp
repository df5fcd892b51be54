#pragma once
// A raw device byte stream from a file (or stdin) as one device's feed: a device-added record for
// the given driver and decode options, then the bytes in chunks. No host timing: host_ns advances
// as if the bytes arrived at `bytes_per_second` (default: 115200 baud 8N1), only for pacing.
#include <cstdio>
#include <memory>
#include <string>

#include "daemon/offline/feed.hpp"

namespace gaitd::offline {

class RawFileFeed final : public Feed {
 public:
  // path "-" reads stdin. kNotFound / kIo errors name the file.
  static Expected<std::unique_ptr<RawFileFeed>> open(const std::string& path, const std::string& driver,
                                                     drivers::SessionOptions options);
  ~RawFileFeed() override;
  Expected<bool> next(FeedRecord& record) override;
  std::uint64_t position() const override { return position_; }
  std::uint64_t size() const override { return size_; }

 private:
  RawFileFeed() = default;
  std::FILE* file_ = nullptr;
  bool owns_ = false;
  bool announced_ = false;
  std::string path_;
  std::string driver_;
  drivers::SessionOptions options_;
  std::uint64_t position_ = 0;
  std::uint64_t size_ = 0;
};

}  // namespace gaitd::offline
