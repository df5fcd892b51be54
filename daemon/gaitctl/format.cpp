#include "daemon/gaitctl/format.hpp"

#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string_view>

namespace gaitd::gaitctl {
namespace {

constexpr std::array<std::string_view, 6> kMethods = {"cms", "lri", "lra", "msi", "ofi", "ddi"};
constexpr int kStreamWidth = 28;

std::string str(const Json& j, const char* key, std::string fallback = "") {
  const auto it = j.find(key);
  return it != j.end() && it->is_string() ? it->get<std::string>() : fallback;
}

std::optional<double> num(const Json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || !it->is_number()) return std::nullopt;
  return it->get<double>();
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

std::string pad(std::string s, std::size_t width) {
  if (s.size() < width) s.append(width - s.size(), ' ');
  return s;
}

std::string rpad(const std::string& s, std::size_t width) {
  return s.size() < width ? std::string(width - s.size(), ' ') + s : s;
}

std::string join(const Json& array, const char* sep = ",") {
  std::string out;
  if (!array.is_array()) return out;
  for (const auto& v : array) {
    if (!out.empty()) out += sep;
    out += v.is_string() ? v.get<std::string>() : v.dump();
  }
  return out;
}

std::string count(const Json& j, const char* key) {
  const auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->dump() : "-";
}

}  // namespace

std::string distance_header() {
  std::string h = pad("STREAM", kStreamWidth) + rpad("SEG", 6) + rpad("DUR s", 8);
  for (std::string_view m : kMethods) {
    std::string name(m);
    for (char& c : name) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
    h += rpad(name + " cm", 10);
  }
  h += rpad("NOISE cm", 10) + "  FLAGS";
  return h;
}

std::string distance_row(const Json& d) {
  std::string row = pad(str(d, "stream", "?"), kStreamWidth);
  row += rpad(count(d, "segment"), 6);
  const auto duration = num(d, "duration");
  row += rpad(duration ? fmt("%.2f", *duration) : "-", 8);
  const std::string primary = str(d, "primary");
  const Json empty = Json::object();
  const auto e = d.find("estimates");
  const Json& estimates = e != d.end() && e->is_object() ? *e : empty;
  std::optional<double> noise;
  for (std::string_view m : kMethods) {
    const auto it = estimates.find(std::string(m));
    std::string cell = "-";
    if (it != estimates.end() && it->is_object()) {
      if (const auto v = num(*it, "distance")) cell = fmt("%.2f", *v * 100.0);
      if (m == primary) {
        cell += "*";
        noise = num(*it, "noise");
      }
    }
    row += rpad(cell, 10);
  }
  row += rpad(noise ? fmt("%.2f", *noise * 100.0) : "-", 10);
  const auto q = d.find("quality");
  std::string flags;
  bool valid = true;
  if (q != d.end() && q->is_object()) {
    valid = q->value("valid", true);
    flags = join(q->value("flags", Json::array()));
  }
  if (!valid) flags = flags.empty() ? "INVALID" : "INVALID " + flags;
  row += "  " + (flags.empty() ? std::string("ok") : flags);
  return row;
}

std::string record_line(const Json& r) {
  std::string s = "record " + str(r, "state", "?");
  if (const std::string name = str(r, "name"); !name.empty()) s += " '" + name + "'";
  if (const std::string file = str(r, "file"); !file.empty()) s += ": " + file;
  if (const auto bytes = num(r, "bytes")) s += fmt(", %.0f bytes", *bytes);
  if (const auto duration = num(r, "duration")) s += fmt(", %.1f s", *duration);
  if (const std::string message = str(r, "message"); !message.empty()) s += " (" + message + ")";
  return s;
}

std::string event_line(const Json& o) {
  const std::string cls = str(o, "class");
  if (cls == "DEVICE") {
    std::string s = "# device " + str(o, "device", "?") + ": " + str(o, "state", "?");
    if (const std::string product = str(o, "product"); !product.empty()) s += " (" + product + ")";
    if (const auto streams = o.find("streams"); streams != o.end() && streams->is_array() && !streams->empty()) {
      std::string names;
      for (const auto& st : *streams)
        if (st.is_object()) names += (names.empty() ? "" : ", ") + str(st, "stream");
      s += " streams " + names;
    }
    if (const std::string message = str(o, "message"); !message.empty()) s += " — " + message;
    if (const auto retry = num(o, "retry_in")) s += fmt(" (next attempt in %.1f s)", *retry);
    return s;
  }
  if (cls == "CALIBRATION") {
    std::string s = "# calibration " + str(o, "stream", "?") + " " + str(o, "kind", "?") + ": " +
                    (o.value("ok", false) ? "ok" : "failed");
    if (const auto g = num(o, "gravity")) s += fmt(", |g| %.4f m/s²", *g);
    if (const auto fc = num(o, "fc")) s += fmt(", fc %.4g Hz", *fc);
    if (const std::string error = str(o, "error"); !error.empty()) s += " (" + error + ")";
    if (const std::string message = str(o, "message"); !message.empty()) s += " (" + message + ")";
    return s;
  }
  if (cls == "MARK") return "# mark '" + str(o, "label") + "' on " + join(o.value("streams", Json::array()), ", ");
  if (cls == "RECORD") return "# " + record_line(o);
  if (cls == "OVERFLOW")
    return "# overflow: " + count(o, "samples") + " SAMPLE and " + count(o, "other") +
           " other objects dropped (this client reads too slowly)";
  if (cls == "SEGMENT") {
    std::string s = "# segment " + str(o, "stream", "?") + " #" + count(o, "segment") + " " + str(o, "state", "?");
    if (const auto t = num(o, "t")) s += fmt(" at t = %.3f s", *t);
    return s;
  }
  if (cls == "SAMPLE") {
    std::string s = "# sample " + str(o, "stream", "?");
    if (const auto t = num(o, "t")) s += fmt(" t %.4f", *t);
    if (const auto acc = o.find("acc"); acc != o.end() && acc->is_array() && acc->size() == 3)
      s += fmt(" acc %.4f", (*acc)[0].get<double>()) + fmt(" %.4f", (*acc)[1].get<double>()) +
           fmt(" %.4f m/s²", (*acc)[2].get<double>());
    return s;
  }
  if (cls == "ERROR") return "# gaitd: " + str(o, "code") + ": " + str(o, "message");
  return "";
}

std::string devices_table(const Json& reply) {
  const auto list = reply.find("devices");
  if (list == reply.end() || !list->is_array() || list->empty()) return "no devices";
  std::string out = pad("DEVICE", 22) + pad("DRIVER", 11) + pad("PORT", 24) + pad("STATE", 14) + "STREAMS";
  for (const Json& d : *list) {
    std::string streams;
    if (const auto s = d.find("streams"); s != d.end() && s->is_array())
      for (const Json& st : *s) {
        if (!st.is_object()) continue;
        streams += (streams.empty() ? "" : ", ") + str(st, "stream");
        if (const auto rate = num(st, "rate")) streams += fmt(" @%g Hz", *rate);
        if (const std::string sensor = str(st, "sensor"); !sensor.empty()) streams += " " + sensor;
        if (st.contains("calibrated")) streams += st.value("calibrated", false) ? " (calibrated)" : " (uncalibrated)";
      }
    out += "\n" + pad(str(d, "device", "?"), 22) + pad(str(d, "driver"), 11) + pad(str(d, "port"), 24) +
           pad(str(d, "state", "?"), 14) + (streams.empty() ? "-" : streams);
    if (const std::string message = str(d, "message"); !message.empty()) out += "\n    " + message;
    if (const auto retry = num(d, "retry_in")) out += fmt("\n    next attempt in %.1f s", *retry);
  }
  if (const auto omitted = num(reply, "omitted")) out += fmt("\n(%.0f more devices not listed)", *omitted);
  return out;
}

std::string stats_table(const Json& s) {
  std::string out = "uptime " + (num(s, "uptime") ? fmt("%.1f s", *num(s, "uptime")) : std::string("-"));
  if (const auto p = s.find("pipeline"); p != s.end() && p->is_object())
    out += "\npipeline: " + count(*p, "samples") + " samples, " + count(*p, "segments") + " segments, " +
           count(*p, "discarded_segments") + " discarded, " + count(*p, "dropped_results") + " results dropped";
  if (const auto d = s.find("devices"); d != s.end() && d->is_array() && !d->empty()) {
    out += "\n" + pad("DEVICE", 22) + rpad("BYTES IN", 12) + rpad("FRAMES", 10) + rpad("BAD", 8) + rpad("RESYNC", 8) +
           rpad("SAMPLES", 10) + rpad("LOST", 8) + rpad("DROPPED", 9) + rpad("RECONN", 8);
    for (const Json& dev : *d) {
      // Bad frames: checksum failures plus impossible lengths (both are counted separately on the wire).
      const double bad = dev.value("bad_frames", 0.0) + dev.value("bad_length", 0.0);
      out += "\n" + pad(str(dev, "device", "?"), 22) + rpad(count(dev, "bytes_in"), 12) +
             rpad(count(dev, "frames"), 10) + rpad(fmt("%.0f", bad), 8) + rpad(count(dev, "resyncs"), 8) +
             rpad(count(dev, "samples"), 10) + rpad(count(dev, "lost_samples"), 8) +
             rpad(count(dev, "dropped_samples"), 9) + rpad(count(dev, "reconnects"), 8);
    }
  }
  if (const auto c = s.find("clients"); c != s.end() && c->is_array() && !c->empty()) {
    out += "\n" + pad("CLIENT", 10) + rpad("PID", 8) + rpad("CONN s", 10) + rpad("REQ", 7) + rpad("ERR", 6) +
           rpad("SENT", 10) + rpad("DROP SMP", 10) + rpad("DROP OTH", 10) + rpad("QUEUED", 10);
    for (const Json& cl : *c) {
      const auto connected = num(cl, "connected");
      out += "\n" + pad(count(cl, "client") + (cl.value("self", false) ? " (you)" : ""), 10) +
             rpad(count(cl, "pid"), 8) + rpad(connected ? fmt("%.1f", *connected) : "-", 10) +
             rpad(count(cl, "requests"), 7) + rpad(count(cl, "errors"), 6) + rpad(count(cl, "messages"), 10) +
             rpad(count(cl, "dropped_samples"), 10) + rpad(count(cl, "dropped_other"), 10) +
             rpad(count(cl, "queued_bytes"), 10);
    }
  }
  if (const auto omitted = num(s, "omitted")) out += fmt("\n(%.0f entries not listed)", *omitted);
  return out;
}

}  // namespace gaitd::gaitctl
