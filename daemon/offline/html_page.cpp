#include "daemon/offline/html_page.hpp"

#include <cctype>
#include <chrono>
#include <cmath>
#include <ctime>
#include <iomanip>
#include <sstream>

#include "daemon/offline/svg_plot.hpp"

namespace gaitd::offline {
namespace {

constexpr const char* kStyle =
    "body{font-family:sans-serif;margin:24px;color:#222;max-width:1360px}"
    "h1{font-size:22px}h2{font-size:18px;margin-top:32px;border-bottom:1px solid #ccc}"
    "h3{font-size:15px}.grid{display:flex;flex-wrap:wrap;gap:12px}"
    "table{border-collapse:collapse;font-size:12px;margin:8px 0}"
    "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right;white-space:nowrap}th{background:#f2f2f2}"
    "table.meta td{white-space:normal}"
    "td.l,th.l{text-align:left}.note{color:#555;font-size:13px;max-width:1000px}"
    "table.meta th{width:130px}table.meta{font-size:13px}tr.invalid td{color:#a33}"
    "details{margin:8px 0;font-size:13px}pre{background:#f7f7f7;padding:8px;font-size:12px}";

}  // namespace

std::string html_head(const std::string& title) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + xml_escape(title) +
         "</title><style>" + kStyle + "</style></head><body>\n<h1>" + xml_escape(title) + "</h1>\n";
}

std::string format_number(double value, int precision) {
  if (!std::isfinite(value)) return "–";
  std::ostringstream os;
  os << std::setprecision(precision) << value;
  return os.str();
}

std::string method_label(core::Method method) {
  std::string s(core::method_name(method));
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string utc_now() {
  const std::time_t t = std::chrono::system_clock::to_time_t(std::chrono::system_clock::now());
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace gaitd::offline
