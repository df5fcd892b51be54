#pragma once
// A capture (proto/CAPTURE.md), followed across its rotated files, as a Feed. A torn or corrupt
// tail ends the feed with an Error naming the file, the offset and how many records were recovered,
// after every complete record before it has been delivered.
#include <filesystem>
#include <memory>
#include <optional>

#include "daemon/offline/feed.hpp"
#include "proto/capture/reader.hpp"

namespace gaitd::offline {

class CaptureFeed final : public Feed {
 public:
  static Expected<std::unique_ptr<CaptureFeed>> open(const std::filesystem::path& path);
  Expected<bool> next(FeedRecord& record) override;
  std::uint64_t position() const override { return position_; }
  std::uint64_t size() const override { return size_; }
  const proto::capture::CaptureHeader& header() const { return sequence_->first_header(); }
  std::uint64_t records() const { return sequence_->records(); }
  std::uint64_t skipped_unknown() const { return sequence_->skipped_unknown(); }
  std::uint32_t files() const { return sequence_->files(); }

 private:
  explicit CaptureFeed(proto::capture::CaptureSequence sequence) : sequence_(std::move(sequence)) {}
  std::optional<proto::capture::CaptureSequence> sequence_;
  std::uint64_t position_ = 0;
  std::uint64_t size_ = 0;
};

}  // namespace gaitd::offline
