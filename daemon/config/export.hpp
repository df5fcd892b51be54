#pragma once
// The effective [pipeline] configuration written back as TOML text. Captures store it in their
// metadata so `gaitctl analyze` re-runs a capture with the settings it was recorded with, through
// the same strict parser as gaitd.toml (parse_config), instead of a second format and validator.
#include <string>

#include "core/config.hpp"

namespace gaitd::daemon {

// A complete `[pipeline]` table with its sub-tables; parse_config(export_pipeline_toml(p)).pipeline == p
// for every valid p.
std::string export_pipeline_toml(const core::PipelineConfig& pipeline);

}  // namespace gaitd::daemon
