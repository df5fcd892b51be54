#include "daemon/config/export.hpp"

#include "daemon/config/settings.hpp"

namespace gaitd::daemon {

std::string export_pipeline_toml(const core::PipelineConfig& p) {
  // Table by table in settings.cpp's order, which is the order captures have always recorded.
  std::string out;
  std::string_view table;
  for (const Setting& s : pipeline_settings()) {
    const std::optional<std::string> value = toml_value(s, p);
    if (s.table != table) {
      out += (table.empty() ? "[" : "\n[") + std::string(s.table) + "]\n";
      table = s.table;
    }
    if (value) out += std::string(s.key) + " = " + *value + '\n';
  }
  return out;
}

}  // namespace gaitd::daemon
