#pragma once
// Human-readable renderings of server objects for a terminal (`--format table`). Pure functions of
// the JSON, so they are unit-tested without a daemon.
#include <string>

#include "daemon/gaitctl/connection.hpp"

namespace gaitd::gaitctl {

// The live table of `gaitctl watch`: one row per segment — stream, segment number, duration, each
// method's distance in cm (primary marked '*', "-" when not computed), the primary's predicted
// noise in cm, and the quality flags ("ok" when valid and unflagged).
std::string distance_header();
std::string distance_row(const Json& distance);
// A '#'-prefixed line for the other watch objects (DEVICE, CALIBRATION, MARK, RECORD, OVERFLOW,
// SEGMENT, SAMPLE, unsolicited ERROR); "" for objects that do not belong in the table.
std::string event_line(const Json& object);

std::string devices_table(const Json& devices);
std::string stats_table(const Json& stats);
std::string record_line(const Json& record);

}  // namespace gaitd::gaitctl
