// Configuration (0x0D) 118-byte layout, output configuration entries, identity payloads.
#include <gtest/gtest.h>
#include <vector>

#include "drivers/xsens_mti/messages.hpp"
#include "drivers/xsens_mti/xbus.hpp"

namespace gaitd::drivers::xsens {
namespace {

using Bytes = std::vector<std::uint8_t>;

TEST(Configuration, LayoutOffsetsOfTable13) {
  Configuration c;
  c.master_id = 0x037003F8;
  c.period = 0x0480;
  c.skip_factor = 2;
  c.syncin_mode = 3;
  c.syncin_skip_factor = 4;
  c.syncin_offset = 0x01020304;
  c.date = {'2', '0', '2', '4', '0', '5', '0', '1'};
  c.time = {'1', '2', '3', '4', '5', '6', '0', '0'};
  c.device_id = 0x037003F8;
  c.data_length = 0;
  c.output_mode = 0;
  c.output_settings = 1;
  c.tail = {0x00, 0x27, 0x01, 0x08, 0x02, 0x49, 0x05, 0x01};  // MTi-300 FW 1.8.2 tail (xbus.md §2)
  const Bytes p = c.serialize();
  ASSERT_EQ(p.size(), 118u);
  EXPECT_EQ((Bytes{p.begin(), p.begin() + 4}), (Bytes{0x03, 0x70, 0x03, 0xF8}));
  EXPECT_EQ(p[4], 0x04);
  EXPECT_EQ(p[5], 0x80);
  EXPECT_EQ(p[7], 2);
  EXPECT_EQ(p[16], '2');
  EXPECT_EQ(p[24], '1');
  EXPECT_EQ(p[96], 0);
  EXPECT_EQ(p[97], 1);
  EXPECT_EQ((Bytes{p.begin() + 98, p.begin() + 102}), (Bytes{0x03, 0x70, 0x03, 0xF8}));
  EXPECT_EQ(p[109], 1);
  EXPECT_EQ(p[111], 0x27);
  auto back = Configuration::parse(p);
  ASSERT_TRUE(back.has_value());
  EXPECT_EQ(back->period, 1152);
  EXPECT_EQ(back->skip_factor, 2);
  EXPECT_EQ(back->syncin_offset, 0x01020304u);
  EXPECT_EQ(back->device_id, 0x037003F8u);
  EXPECT_EQ(back->output_settings, 1u);
  EXPECT_EQ(back->tail, c.tail);
  EXPECT_EQ(back->date, c.date);
  EXPECT_DOUBLE_EQ(back->rate_hz(), 100.0 / 3.0);
}

TEST(Configuration, RejectsWrongSizes) {
  Bytes p = Configuration{}.serialize();
  EXPECT_FALSE(Configuration::parse(Bytes(p.begin(), p.end() - 1)).has_value());
  p.push_back(0);
  EXPECT_FALSE(Configuration::parse(p).has_value());
  // Two devices behind an Xbus Master: 98 + 2·20 bytes is valid and the first block is read.
  Bytes two = Configuration{}.serialize();
  two[97] = 2;
  two.insert(two.end(), 20, 0);
  EXPECT_TRUE(Configuration::parse(two).has_value());
  two[97] = 0;
  EXPECT_FALSE(Configuration::parse(two).has_value());
}

TEST(OutputConfiguration, EntriesRoundTrip) {
  const std::vector<OutputEntry> entries = {{0x1020, 0xFFFF}, {0x4020, 400}, {0xC020, 100}};
  const Bytes p = serialize_output_configuration(entries);
  EXPECT_EQ(p, (Bytes{0x10, 0x20, 0xFF, 0xFF, 0x40, 0x20, 0x01, 0x90, 0xC0, 0x20, 0x00, 0x64}));
  auto back = parse_output_configuration(p);
  ASSERT_TRUE(back.has_value());
  ASSERT_EQ(back->size(), 3u);
  EXPECT_EQ((*back)[1].xdi, 0x4020);
  EXPECT_EQ((*back)[1].frequency, 400);
  EXPECT_FALSE(parse_output_configuration(Bytes{1, 2, 3}).has_value());
  EXPECT_FALSE(parse_output_configuration(Bytes(33 * 4, 0)).has_value());
}

TEST(Identity, DeviceIdProductFirmwareHardware) {
  EXPECT_EQ(parse_device_id(Bytes{0x03, 0x70, 0x01, 0x23}), 0x03700123u);
  EXPECT_EQ(parse_device_id(Bytes{0, 0, 0, 0, 0x08, 0x80, 0x00, 0x01}), 0x08800001u);  // MTi-600 form
  EXPECT_FALSE(parse_device_id(Bytes{1, 2, 3}).has_value());
  EXPECT_EQ(device_name(0x03700123), "mti-03700123");
  EXPECT_EQ(device_name(0x00300543), "mti-00300543");
  EXPECT_TRUE(is_legacy_device_id(0x00300543));   // type nibble 0x3: MTi/MTx
  EXPECT_TRUE(is_legacy_device_id(0x00500001));   // 0x5: MTi-G
  EXPECT_FALSE(is_legacy_device_id(0x037003F8));  // 0x7: 100-series
  EXPECT_EQ(parse_firmware(Bytes{2, 8, 1}), "2.8.1");
  EXPECT_EQ(parse_firmware(Bytes{1, 8, 2, 0, 0, 0, 51, 0, 1, 2, 3}), "1.8.2");
  EXPECT_EQ(parse_firmware(Bytes{1, 2}), "");
  const std::string code = "MTi-28A53G35        ";
  EXPECT_EQ(parse_product_code(Bytes(code.begin(), code.end())), "MTi-28A53G35");
  EXPECT_EQ(parse_product_code(Bytes{'M', 'T', 0x01, 0}), "MT?");
  EXPECT_EQ(parse_hardware_version(Bytes{2, 0}), "2.0");
}

}  // namespace
}  // namespace gaitd::drivers::xsens
