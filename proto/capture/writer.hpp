#pragma once
// Append-only, crash-safe capture writer (CAPTURE.md "Writing"). Not thread-safe: one capture
// thread owns it, takes device bytes from the rings and calls append*/poll. Every failure
// (ENOSPC, EIO, EFBIG, …) is returned as an Error naming the file, never thrown; after a write
// error the writer stays failed and returns that error from every later call.
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "core/clock.hpp"
#include "core/expected.hpp"
#include "proto/capture/format.hpp"
#include "proto/capture/records.hpp"
#include "proto/messages/state.hpp"

namespace gaitd::proto::capture {

class CaptureWriter;

struct WriterOptions {
  std::filesystem::path directory;   // must exist
  std::string base_name;             // from expand_template(); files are capture_file_name(base, i)
  std::uint64_t max_file_bytes = 0;  // rotate before a file would pass this size (0 = never)
  // Rotate once a file has been open this long on the writer's clock (0 = never). Not by the
  // records' host_ns: a continuation's context records carry the handshake's original times.
  std::int64_t max_file_ns = 0;
  std::int64_t flush_ns = 200'000'000;  // buffered records reach the OS within this (flush_ms)
  // fdatasync at most this often after a flush (0 = after every flush, < 0 = only at rotation and
  // close). Headers, rotation and close are always synced.
  std::int64_t sync_ns = 1'000'000'000;
  std::size_t buffer_bytes = 256 * 1024;  // a full buffer is flushed at once
  // Called right after each continuation file's header is written, so the recorder can repeat
  // the state a reader of that file alone needs (device_added, handshake bytes) as context records.
  std::function<Expected<void>(CaptureWriter&)> on_new_file;
};

// What goes into each file's JSON metadata (the writer adds "file_index", "previous", "start").
struct CaptureMetadata {
  std::string release;              // gaitd release
  std::string host;                 // host name
  std::string name;                 // recording name (sanitised)
  WallTime start;                   // wall time of the recording start
  std::string devices_json = "[]";  // JSON array: the configured devices
  std::string config_json = "{}";   // JSON object: the effective configuration
};

struct WriterStats {
  std::uint32_t files = 0;    // files created so far
  std::uint64_t bytes = 0;    // bytes handed to the OS plus buffered, all files
  std::uint64_t records = 0;  // records appended, all files (headers not counted)
  std::uint64_t flushes = 0;
  std::uint64_t syncs = 0;
  std::filesystem::path file;  // current file
};

class CaptureWriter {
 public:
  // Creates the first file "<base>.gaitcap" (never overwriting: an existing name gets "-1", "-2", …
  // appended to the base), writes and syncs its header. `clock` is kept (flush and sync timing).
  static Expected<std::unique_ptr<CaptureWriter>> create(WriterOptions options, CaptureMetadata metadata,
                                                         const core::Clock& clock);
  ~CaptureWriter();  // best effort close() if the owner did not close
  CaptureWriter(const CaptureWriter&) = delete;
  CaptureWriter& operator=(const CaptureWriter&) = delete;

  // Appends one record. Byte payloads (kBytesIn/kBytesOut) longer than kMaxPayloadBytes are split
  // into several records; other payloads must fit. Device, mark, calibration and note records are
  // flushed at once. `context`: the record repeats earlier state for a reader of this file alone.
  Expected<void> append(RecordType type, std::uint16_t device, std::int64_t host_ns,
                        std::span<const std::uint8_t> payload, bool context = false);
  Expected<void> bytes_in(std::uint16_t device, std::int64_t host_ns, std::span<const std::uint8_t> bytes);
  Expected<void> bytes_out(std::uint16_t device, std::int64_t host_ns, std::span<const std::uint8_t> bytes);
  Expected<void> device_added(const DeviceRecord& device, std::int64_t host_ns, bool context = false);
  Expected<void> device_removed(const DeviceRemovedRecord& device, std::int64_t host_ns);
  Expected<void> mark(const MarkRecord& mark, std::int64_t host_ns);
  Expected<void> calibration(const CalibrationRecord& calibration, std::int64_t host_ns);
  Expected<void> note(std::string_view text, std::int64_t host_ns);

  // Flushes when the oldest buffered record is flush_ns old, syncs when due, rotates by time.
  // The owner calls this at least every flush_ns while recording (a timer, or after each batch).
  Expected<void> poll();
  // Writes buffered records to the OS now.
  Expected<void> flush();
  // Writes the end record, flushes, syncs and closes. Idempotent; later appends fail (kClosed).
  Expected<void> close(std::string_view reason = "stop");

  const WriterStats& stats() const { return stats_; }
  bool failed() const { return failed_.has_value(); }

 private:
  CaptureWriter(WriterOptions options, CaptureMetadata metadata, const core::Clock& clock);
  Expected<void> open_file(std::uint32_t index, const std::string& previous);
  Expected<void> append_one(RecordType type, std::uint8_t flags, std::uint16_t device, std::int64_t host_ns,
                            std::span<const std::uint8_t> payload);
  Expected<void> rotate();
  Expected<void> write_all(std::span<const std::uint8_t> bytes);
  Expected<void> sync();
  Error fail(const std::string& what, int err);
  void close_fd();

  WriterOptions options_;
  CaptureMetadata metadata_;
  const core::Clock& clock_;
  int dir_fd_ = -1;
  int fd_ = -1;
  std::string base_;
  std::uint32_t index_ = 0;
  std::vector<std::uint8_t> buffer_;
  std::uint64_t file_bytes_ = 0;  // this file, including buffered bytes
  std::uint64_t file_records_ = 0;
  std::int64_t file_opened_ns_ = 0;  // clock_ when the current file was created
  std::int64_t last_host_ns_ = 0;
  int open_errno_ = 0;                   // errno of the last failed openat (name taken?)
  std::int64_t oldest_buffered_ns_ = 0;  // clock time of the first buffered record
  std::int64_t last_sync_ns_ = 0;
  bool unsynced_ = false;
  bool in_new_file_callback_ = false;
  bool closed_ = false;
  std::optional<Error> failed_;
  WriterStats stats_;
};

}  // namespace gaitd::proto::capture
