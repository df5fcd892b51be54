#pragma once
// Writes a usbmon capture (pcap, LINKTYPE_USB_LINUX_MMAPPED) of scripted bulk transfers for
// umockdev's pcap replay, which is strictly in order: a submit record is matched to the next URB
// the program submits with the same type, endpoint and length (and, for OUT, the same bytes), and
// a completion record completes the URB its submit record was matched to. A program that writes
// other bytes than scripted stalls the replay (its write times out), it does not abort it.
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace gaitd::testing {

class UsbmonScript {
 public:
  UsbmonScript(int bus, int device) : bus_(bus), device_(device) {}

  // Returns the id that the matching completion refers to.
  std::uint64_t submit_in(std::uint8_t endpoint, std::uint32_t length) {
    return add('S', endpoint, -EINPROGRESS, length, {}, next_id_++);
  }
  std::uint64_t submit_out(std::uint8_t endpoint, const std::vector<std::uint8_t>& bytes) {
    return add('S', endpoint, -EINPROGRESS, static_cast<std::uint32_t>(bytes.size()), bytes, next_id_++);
  }
  void complete_in(std::uint64_t id, std::uint8_t endpoint, const std::vector<std::uint8_t>& bytes) {
    add('C', endpoint, 0, static_cast<std::uint32_t>(bytes.size()), bytes, id);
  }
  void complete_out(std::uint64_t id, std::uint8_t endpoint, std::uint32_t length) {
    add('C', endpoint, 0, length, {}, id);
  }
  // A completion with an error status, e.g. -ENODEV for an unplugged device.
  void fail(std::uint64_t id, std::uint8_t endpoint, int status) { add('C', endpoint, status, 0, {}, id); }

  bool write(const std::string& path) const {
    std::ofstream out(path, std::ios::binary);
    const std::uint32_t magic = 0xA1B2C3D4;
    const std::uint16_t major = 2;
    const std::uint16_t minor = 4;
    const std::int32_t zone = 0;
    const std::uint32_t sigfigs = 0;
    const std::uint32_t snaplen = 65535;
    const std::uint32_t linktype = 220;  // LINKTYPE_USB_LINUX_MMAPPED
    put(out, magic);
    put(out, major);
    put(out, minor);
    put(out, zone);
    put(out, sigfigs);
    put(out, snaplen);
    put(out, linktype);
    std::uint32_t second = 1;
    for (const auto& record : records_) {
      const std::uint32_t size = static_cast<std::uint32_t>(record.size());
      put(out, second++);
      put(out, std::uint32_t{0});
      put(out, size);
      put(out, size);
      out.write(reinterpret_cast<const char*>(record.data()), static_cast<std::streamsize>(record.size()));
    }
    return static_cast<bool>(out);
  }

 private:
  template <class T>
  static void put(std::ofstream& out, T value) {
    out.write(reinterpret_cast<const char*>(&value), sizeof value);  // pcap and usbmon: host order (x86: LE)
  }

  std::uint64_t add(char event, std::uint8_t endpoint, std::int32_t status, std::uint32_t urb_length,
                    const std::vector<std::uint8_t>& data, std::uint64_t id) {
    // struct usbmon_packet (Documentation/usb/usbmon.rst), 64 bytes.
    std::vector<std::uint8_t> r(64, 0);
    const std::int64_t ts_sec = static_cast<std::int64_t>(records_.size()) + 1;
    const std::uint32_t data_length = static_cast<std::uint32_t>(data.size());
    std::memcpy(&r[0], &id, 8);
    r[8] = static_cast<std::uint8_t>(event);
    r[9] = 3;  // bulk
    r[10] = endpoint;
    r[11] = static_cast<std::uint8_t>(device_);
    const std::uint16_t bus = static_cast<std::uint16_t>(bus_);
    std::memcpy(&r[12], &bus, 2);
    r[14] = '-';                                                      // no setup packet
    r[15] = data.empty() ? ((endpoint & 0x80) != 0 ? '<' : '>') : 0;  // 0 = data present
    std::memcpy(&r[16], &ts_sec, 8);
    std::memcpy(&r[28], &status, 4);
    std::memcpy(&r[32], &urb_length, 4);
    std::memcpy(&r[36], &data_length, 4);
    r.insert(r.end(), data.begin(), data.end());
    records_.push_back(std::move(r));
    return id;
  }

  int bus_;
  int device_;
  std::uint64_t next_id_ = 0xFFFF888000001000ULL;  // kernel-pointer-looking ids, as usbmon writes
  std::vector<std::vector<std::uint8_t>> records_;
};

}  // namespace gaitd::testing
