#pragma once
// What the two self-contained HTML reports share (`gaitctl analyze --report` here,
// `gaitctl reproduce --report` in daemon/study/): the page head with its inline style, numbers as
// the tables print them, the method labels and the date stamp.
#include <string>

#include "core/estimate/method.hpp"

namespace gaitd::offline {

// <!DOCTYPE html> … <body><h1>title</h1>, the style inline (no external assets).
std::string html_head(const std::string& title);
// `precision` significant digits; "–" for NaN and infinities (a cell with no value).
std::string format_number(double value, int precision = 4);
// "CMS", "MSI", … (core::method_name in capitals).
std::string method_label(core::Method method);
// ISO-8601 UTC of now, "2026-12-24T08:00:00Z".
std::string utc_now();

}  // namespace gaitd::offline
