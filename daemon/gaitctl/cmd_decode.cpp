// gaitctl decode --driver FAMILY (any registry family) [--inquiry HEX] [--imu …] FILE|-
// Raw device bytes → one JSON line per sample and a summary line (drivers' Session decoding).
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>
#include <memory>

#include "daemon/gaitctl/command.hpp"
#include "daemon/gaitctl/offline_options.hpp"
#include "daemon/offline/decode.hpp"
#include "daemon/offline/raw_file_feed.hpp"
#include "drivers/registry.hpp"

namespace gaitd::gaitctl {
namespace {

struct DecodeOptions {
  std::string driver;
  std::string input;
  RawStreamOptions raw;
};

int run_decode(const DecodeOptions& o) {
  auto options = session_options(o.raw, o.driver);
  if (!options) {
    std::fprintf(stderr, "gaitctl decode: %s\n", options.error().message.c_str());
    return kExitUsage;
  }
  auto feed = offline::RawFileFeed::open(o.input, o.driver, *options);
  if (!feed) {
    std::fprintf(stderr, "gaitctl decode: %s\n", feed.error().message.c_str());
    return kExitInput;
  }
  std::ios::sync_with_stdio(false);
  auto summary = offline::decode_feed(**feed, std::cout);
  if (!summary) {
    std::fprintf(stderr, "gaitctl decode: %s\n", summary.error().message.c_str());
    return offline_exit_code(summary.error());
  }
  return kExitOk;
}

Run setup(CLI::App& sub, const GlobalOptions& /*global*/) {
  auto o = std::make_shared<DecodeOptions>();
  sub.add_option("--driver", o->driver, "device family of the bytes")
      ->required()
      ->check(CLI::IsMember(drivers::driver_names(drivers::Families::kAll)));
  add_raw_stream_options(sub, o->raw);
  sub.add_option("input", o->input, "raw device byte stream (a file, or - for stdin)")->required();
  return [o] { return run_decode(*o); };
}

}  // namespace

extern const Command kDecodeCommand;
const Command kDecodeCommand{"decode", "raw device bytes to JSON lines, one per sample, and a summary", &setup};

}  // namespace gaitd::gaitctl
