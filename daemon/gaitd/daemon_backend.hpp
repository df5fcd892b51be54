#pragma once
// The backend gaitd runs (backend.hpp): the pipeline engine, and either the device manager (live
// devices, emulated ones for --simulate) with the capture recorder, or a replay source. It is the
// engine's output: it turns each pipeline event into its protocol object on the thread that runs the
// pipelines (a device thread, or the pipeline thread) and puts it straight into the server's hand-off.
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <thread>
#include <vector>

#include "core/pipeline/engine.hpp"
#include "daemon/config/config.hpp"
#include "daemon/gaitd/backend.hpp"
#include "daemon/gaitd/cli_options.hpp"
#include "daemon/gaitd/device_manager.hpp"
#include "daemon/gaitd/recorder.hpp"
#include "daemon/gaitd/replay_source.hpp"

namespace gaitd::daemon {

class DaemonBackend final : public Backend, public DeviceObserver, private core::EngineOutput {
 public:
  DaemonBackend(DaemonConfig config, RunOptions options);
  ~DaemonBackend() override;

  Expected<void> start(EventSink& sink) override;
  void stop() override;
  BackendReply handle(const proto::Request& request) override;
  std::vector<std::string> stream_names() const override;
  void fill_stats(proto::StatsState& stats) const override;
  BackendSummary summary() const override;
  void client_watching() override;
  std::optional<Error> input_error() const override;

  void on_device_status(const DeviceStatus& status) override;
  void on_stream_added(core::StreamId id, const core::StreamInfo& info) override;
  void on_replayed_mark(const proto::MarkInfo& mark) override;

 private:
  // core::EngineOutput: whichever thread runs the pipelines, one at a time.
  bool publish(const core::PipelineEvent& event) override;
  void flush() override;
  void on_segment(core::StreamId id, const core::SegmentResult& result, std::span<const core::Vec3> acc,
                  const core::EstimatorParams& params);  // pipeline thread
  void housekeeping();                                   // SAMPLE output on/off as watchers come and go
  std::string stream_name(core::StreamId id) const;
  std::vector<DeviceStatus> device_status() const;
  proto::DeviceState device_state(const DeviceStatus& status) const;
  // Client-started calibrations (busy while one of the same kind runs on a stream), and the
  // `calibrated` flag DEVICE reports.
  std::optional<std::string> calibration_running(const DeviceManager::StreamFilter& select, bool ofi) const;
  void calibration_started(const std::vector<std::string>& streams, bool ofi);
  void calibration_done(const std::string& stream, bool ofi, bool ok);

  DaemonConfig config_;
  RunOptions options_;
  EventSink* sink_ = nullptr;
  std::unique_ptr<core::PipelineEngine> engine_;
  std::unique_ptr<Recorder> recorder_;
  std::unique_ptr<DeviceManager> devices_;
  std::unique_ptr<ReplaySource> replay_;

  mutable std::mutex mutex_;                                      // streams_, descriptions_, calibrating_
  std::vector<std::string> streams_;                              // by StreamId
  std::map<std::string, proto::StreamDescription> descriptions_;  // DEVICE's streams[], by stream name
  // Calibrations a client started and whose CALIBRATION has not come yet: (stream, ofi).
  std::set<std::pair<std::string, bool>> calibrating_;
  std::uint32_t mark_id_ = 0;

  // The thread that runs the pipelines only (one at a time, EngineOutput).
  std::map<core::StreamId, std::shared_ptr<SegmentProfileData>> pending_profiles_;
  core::EstimatorWorkspace profile_workspace_;
  std::vector<core::Vec3> profile_buffer_;

  std::atomic<bool> sample_output_{false};
  std::atomic<bool> stop_{false};
  std::mutex housekeeping_mutex_;
  std::condition_variable housekeeping_wake_;
  std::thread housekeeping_;
};

}  // namespace gaitd::daemon
