// The driver registry is the only list of families: names, family keys, USB claims.
#include "drivers/registry.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <gtest/gtest.h>
#include <map>
#include <set>

namespace gaitd::drivers {
namespace {

TEST(Registry, NamesComeFromTheEntriesInRegistryOrder) {
  EXPECT_EQ(driver_names(Families::kAll), (std::vector<std::string>{"xsens-mti", "shimmer3", "shimmer3-sd"}));
  EXPECT_EQ(driver_names(Families::kLive), (std::vector<std::string>{"xsens-mti", "shimmer3"}));
  EXPECT_EQ(driver_list(Families::kLive), "xsens-mti, shimmer3");
  EXPECT_EQ(driver_list(Families::kAll, "|"), "xsens-mti|shimmer3|shimmer3-sd");
  for (const DriverFactory* f : driver_factories()) {
    EXPECT_EQ(find_driver(f->name), f);
    EXPECT_NE(f->make_session, nullptr) << f->name;
    EXPECT_NE(f->make_driver, nullptr) << f->name;
    EXPECT_NE(f->make_emulator, nullptr) << f->name;
    EXPECT_NE(f->check_config, nullptr) << f->name;
    std::set<std::string_view> keys;
    for (const FamilyKey& k : f->keys) {
      EXPECT_TRUE(keys.insert(k.key).second) << f->name << " lists " << k.key << " twice";
      EXPECT_NE(k.store, nullptr) << f->name << "." << k.key;
    }
  }
  EXPECT_EQ(find_driver("mti"), nullptr);
}

TEST(Registry, EachFamilyStoresAndChecksItsOwnKeys) {
  const DriverFactory& xsens = *find_driver("xsens-mti");
  const DriverFactory& shimmer = *find_driver("shimmer3");
  ASSERT_NE(xsens.find_key("output"), nullptr);
  ASSERT_NE(shimmer.find_key("wr_range_g"), nullptr);
  EXPECT_EQ(xsens.find_key("wr_range_g"), nullptr);
  EXPECT_EQ(shimmer.find_key("output"), nullptr);
  EXPECT_EQ(families_with_key("wr_range_g"), (std::vector<std::string>{"shimmer3"}));
  EXPECT_EQ(families_with_key("output"), (std::vector<std::string>{"xsens-mti"}));
  EXPECT_TRUE(families_with_key("rate_hz").empty()) << "a common key is no family's own";

  DeviceConfig config;
  EXPECT_EQ(xsens.find_key("output")->store(config, std::string("legacy")), std::nullopt);
  EXPECT_EQ(family_value<std::string>(config, "output", ""), "legacy");
  EXPECT_EQ(xsens.find_key("output")->store(config, std::string("mtdata")),
            "must be one of auto, mtdata2, legacy (got \"mtdata\")");
  EXPECT_EQ(xsens.find_key("output")->store(config, std::int64_t{2}), "must be a string (got an integer)");
  EXPECT_EQ(family_value<std::string>(config, "output", ""), "legacy") << "a refused value is not stored";

  EXPECT_EQ(shimmer.find_key("wr_range_g")->store(config, std::int64_t{16}), std::nullopt);
  EXPECT_EQ(family_value(config, "wr_range_g", 0.0), 16.0);
  EXPECT_EQ(shimmer.find_key("wr_range_g")->store(config, 4.0), std::nullopt);
  EXPECT_EQ(family_value(config, "wr_range_g", 0.0), 4.0);
  EXPECT_EQ(shimmer.find_key("wr_range_g")->store(config, 6.0), "must be 2, 4, 8 or 16 (got 6)");
  EXPECT_EQ(shimmer.find_key("wr_range_g")->store(config, true), "must be a number (got a boolean)");
}

// The decoding hints of a raw stream are the families' too: each family lists its flags, gaitctl
// offers every flag once, and a hint given for a family that does not take it is refused by name.
TEST(Registry, DecodeHintsAreTheFamiliesOwn) {
  std::vector<std::string> flags;
  for (const DecodeFlag& f : decode_flags()) {
    std::string line = std::string(f.option->flag) + ":";
    for (const std::string& family : f.families) line += " " + family;
    flags.push_back(line);
    EXPECT_NE(f.option->check, nullptr);
  }
  EXPECT_EQ(flags, (std::vector<std::string>{"output-mode: xsens-mti", "output-settings: xsens-mti",
                                             "inquiry: shimmer3", "imu: shimmer3 shimmer3-sd",
                                             "timestamp-bytes: shimmer3"}));
  EXPECT_TRUE(check_hints("shimmer3", {{"inquiry", "ff 02 40 00"}, {"imu", "lsm303ahtr"}, {"timestamp-bytes", "2"}}));
  EXPECT_TRUE(check_hints("xsens-mti", {{"output-mode", "0x4000"}, {"output-settings", "1"}}));
  const auto refused = [](std::string_view driver, std::map<std::string, std::string> hints) {
    auto checked = check_hints(driver, hints);
    return checked ? std::string("accepted") : checked.error().message;
  };
  EXPECT_EQ(refused("xsens-mti", {{"inquiry", "ff"}}), "--inquiry: an option of shimmer3, not of xsens-mti");
  EXPECT_EQ(refused("shimmer3-sd", {{"inquiry", "ff"}}), "--inquiry: an option of shimmer3, not of shimmer3-sd");
  EXPECT_EQ(refused("shimmer3", {{"frobnicate", "1"}}), "--frobnicate: no family takes it, not of shimmer3");
  EXPECT_EQ(refused("shimmer3", {{"imu", "lsm9ds1"}}), "--imu: must be lsm303dlhc or lsm303ahtr (got 'lsm9ds1')");
  EXPECT_EQ(refused("shimmer3", {{"timestamp-bytes", "4"}}), "--timestamp-bytes: must be 2 or 3 (got '4')");
  EXPECT_EQ(refused("shimmer3", {{"inquiry", "ff 0"}}), "--inquiry: odd number of hex digits");
  EXPECT_EQ(refused("shimmer3", {{"inquiry", "zz"}}), "--inquiry: not a hex digit: 'z'");
  EXPECT_EQ(refused("xsens-mti", {{"output-mode", "0x1FFFF"}}), "--output-mode: not an integer: 0x1FFFF");
  EXPECT_EQ(refused("xsens-mti", {{"output-settings", "one"}}), "--output-settings: not an integer: one");
}

TEST(Registry, CheckConfigNamesTheKeyAndWhyAsSeparateFields) {
  DeviceConfig xsens;
  xsens.driver = "xsens-mti";
  xsens.sensors = {"accel_ln"};
  const std::optional<ConfigProblem> x = find_driver("xsens-mti")->check_config(xsens);
  ASSERT_TRUE(x);
  EXPECT_EQ(x->key, "sensors");
  EXPECT_EQ(x->why, "unknown Xsens MTi sensor 'accel_ln' (acc, gyr, mag)");

  DeviceConfig shimmer;
  shimmer.driver = "shimmer3";
  shimmer.rate_hz = 0.4;
  const std::optional<ConfigProblem> s = find_driver("shimmer3")->check_config(shimmer);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->key, "rate_hz");
  EXPECT_NE(s->why.find("is not a Shimmer3 rate"), std::string::npos) << s->why;
  EXPECT_EQ(s->why.find("rate_hz"), std::string::npos) << "the key is not repeated in the why: " << s->why;

  shimmer.rate_hz = 0.0;
  EXPECT_EQ(find_driver("shimmer3")->check_config(shimmer), std::nullopt);
  const std::optional<ConfigProblem> sd = find_driver("shimmer3-sd")->check_config(shimmer);
  ASSERT_TRUE(sd);
  EXPECT_EQ(sd->key, "driver");
  EXPECT_NE(sd->why.find("offline"), std::string::npos) << sd->why;
}

TEST(Registry, UsbClaimsAreTheFamiliesOwn) {
  const DriverFactory& xsens = *find_driver("xsens-mti");
  // xbus.md §5: Xsens VID except the body pack, and the FTDI-based Xsens converters.
  EXPECT_TRUE(xsens.claims_usb(0x2639, 0x0017));
  EXPECT_TRUE(xsens.claims_usb(0x2639, 0x0300));
  EXPECT_FALSE(xsens.claims_usb(0x2639, 0x0100));
  EXPECT_TRUE(xsens.claims_usb(0x0403, 0xD388));
  EXPECT_FALSE(xsens.claims_usb(0x0403, 0x6001));
  EXPECT_FALSE(find_driver("shimmer3")->claims_usb(0x0403, 0x6010));
  // Native (libusb) only where a family says so: xsens_mt binds 2639:0001…0017; 0x0100 and above
  // are Awinda, MTw and FTDI-based boards, reached through their ttys; an FTDI converter is a tty.
  for (std::uint16_t pid : {0x0001, 0x0002, 0x0003, 0x0011, 0x0012, 0x0013, 0x0017, 0x00FF})
    EXPECT_TRUE(claims_native_usb(0x2639, pid)) << std::hex << pid;
  for (std::uint16_t pid : {0x0100, 0x0101, 0x0102, 0x0200, 0x0300, 0x0301, 0xD00D})
    EXPECT_FALSE(claims_native_usb(0x2639, pid)) << std::hex << pid;
  EXPECT_FALSE(claims_native_usb(0x0403, 0xD388)) << "an FTDI converter is a serial port";
}

// The udev rules grant what the registry claims (docs/ARCHITECTURE.md "Adding a device family"):
// a tty rule tagged with the family for every claimed VID, and a USB-node rule where gaitd opens the
// device itself.
TEST(Registry, TheUdevRulesGrantEveryClaimedVendor) {
  std::ifstream file(std::string(GAITD_SOURCE_DIR) + "/systemd/70-gaitd.rules");
  ASSERT_TRUE(file) << "systemd/70-gaitd.rules";
  std::vector<std::string> rules;
  std::string line, rule;
  while (std::getline(file, line)) {
    if (!line.empty() && line.back() == '\\') {
      rule += line.substr(0, line.size() - 1);
      continue;
    }
    rules.push_back(rule + line);
    rule.clear();
  }
  const auto has_rule = [&](std::initializer_list<std::string> parts) {
    return std::any_of(rules.begin(), rules.end(), [&](const std::string& r) {
      return std::all_of(parts.begin(), parts.end(), [&](const std::string& p) { return r.find(p) != std::string::npos; });
    });
  };
  for (const DriverFactory* f : driver_factories()) {
    for (const UsbClaim& c : f->usb) {
      char vid[8];
      std::snprintf(vid, sizeof vid, "%04x", c.vid);
      EXPECT_TRUE(has_rule({"SUBSYSTEM==\"tty\"", "ATTRS{idVendor}==\"" + std::string(vid) + "\"",
                            "ENV{ID_GAITD_DRIVER}=\"" + std::string(f->name) + "\""}))
          << f->name << " claims " << vid << " but no tty rule grants it";
      if (c.native) {
        EXPECT_TRUE(has_rule({"SUBSYSTEM==\"usb\"", "ATTR{idVendor}==\"" + std::string(vid) + "\""}))
            << f->name << " opens " << vid << " natively but no USB-node rule grants it";
      }
    }
  }
}

}  // namespace
}  // namespace gaitd::drivers
