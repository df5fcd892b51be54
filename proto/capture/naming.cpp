#include "proto/capture/naming.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>

#include "proto/capture/format.hpp"

namespace gaitd::proto::capture {
namespace {

bool is_kept(unsigned char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' || c == '_';
}

bool is_trimmed(char c) {
  return c == '.' || c == '_' || c == '-';
}

std::string utc_format(WallTime t, char kind) {  // kind: d(ate), t(ime), s(tart)
  using namespace std::chrono;
  const auto s = floor<seconds>(t);
  const auto day = floor<days>(s);
  const year_month_day ymd(day);
  const hh_mm_ss hms(s - day);
  char buf[32];
  const int y = static_cast<int>(ymd.year());
  const unsigned mo = static_cast<unsigned>(ymd.month());
  const unsigned d = static_cast<unsigned>(ymd.day());
  const int h = static_cast<int>(hms.hours().count());
  const int mi = static_cast<int>(hms.minutes().count());
  const int se = static_cast<int>(hms.seconds().count());
  if (kind == 'd') {
    std::snprintf(buf, sizeof buf, "%04d%02u%02u", y, mo, d);
  } else if (kind == 't') {
    std::snprintf(buf, sizeof buf, "%02d%02d%02d", h, mi, se);
  } else {
    std::snprintf(buf, sizeof buf, "%04d%02u%02uT%02d%02d%02dZ", y, mo, d, h, mi, se);
  }
  return buf;
}

// Calls on_text(literal) and on_field(name) in order; returns an error for an unclosed brace.
template <class Text, class Field>
Expected<void> walk_template(std::string_view t, Text&& on_text, Field&& on_field) {
  std::size_t i = 0;
  while (i < t.size()) {
    const std::size_t open = t.find('{', i);
    if (open == std::string_view::npos) {
      on_text(t.substr(i));
      break;
    }
    on_text(t.substr(i, open - i));
    const std::size_t close = t.find('}', open);
    if (close == std::string_view::npos)
      return make_error(Errc::kInvalidArgument, "file template: unclosed '{' at byte " + std::to_string(open));
    if (auto ok = on_field(t.substr(open + 1, close - open - 1)); !ok) return ok;
    i = close + 1;
  }
  return {};
}

bool known_field(std::string_view f) {
  return f == "name" || f == "start" || f == "date" || f == "time" || f == "host";
}

}  // namespace

std::string sanitize_name(std::string_view name, std::size_t max_bytes) {
  std::string out;
  out.reserve(std::min(name.size(), max_bytes));
  for (unsigned char c : name) {
    char keep = is_kept(c) ? static_cast<char>(c) : (c == '.' ? '.' : '_');
    if ((keep == '_' || keep == '.') && !out.empty() && out.back() == keep) continue;  // collapse runs
    out.push_back(keep);
    if (out.size() >= 4 * max_bytes) break;  // enough input to fill max_bytes after trimming
  }
  std::size_t begin = 0;
  while (begin < out.size() && is_trimmed(out[begin])) ++begin;
  out.erase(0, begin);
  if (out.size() > max_bytes) out.resize(max_bytes);
  while (!out.empty() && is_trimmed(out.back())) out.pop_back();
  if (out.empty()) out = std::string(kDefaultName);
  return out;
}

Expected<void> validate_template(std::string_view file_template) {
  if (file_template.empty()) return make_error(Errc::kInvalidArgument, "file template is empty");
  return walk_template(
      file_template, [](std::string_view) {},
      [](std::string_view field) -> Expected<void> {
        if (known_field(field)) return {};
        return make_error(Errc::kInvalidArgument, "file template: unknown placeholder {" + std::string(field) +
                                                      "} (known: {name} {start} {date} {time} {host})");
      });
}

Expected<std::string> expand_template(std::string_view file_template, const NameFields& fields) {
  if (auto ok = validate_template(file_template); !ok) return ok.error();
  std::string out;
  auto ok = walk_template(
      file_template, [&](std::string_view text) { out.append(text); },
      [&](std::string_view field) -> Expected<void> {
        if (field == "name") {
          out += sanitize_name(fields.name.empty() ? kDefaultName : std::string_view(fields.name));
        } else if (field == "host") {
          out += sanitize_name(fields.host.empty() ? std::string_view("host") : std::string_view(fields.host));
        } else {
          out += utc_format(fields.start, field.front());
        }
        return {};
      });
  if (!ok) return ok.error();
  return sanitize_name(out, kMaxBaseNameBytes);
}

std::string capture_file_name(std::string_view base, std::uint32_t index) {
  std::string name(base);
  if (index > 0) {
    char buf[16];
    std::snprintf(buf, sizeof buf, ".%03u", index);
    name += buf;
  }
  name += kFileExtension;
  return name;
}

bool is_safe_file_name(std::string_view name) {
  if (name.empty() || name.size() > 255 || is_trimmed(name.front())) return false;
  for (unsigned char c : name)
    if (!is_kept(c) && c != '.') return false;
  return name.find("..") == std::string_view::npos;
}

}  // namespace gaitd::proto::capture
