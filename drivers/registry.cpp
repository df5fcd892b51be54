#include "drivers/registry.hpp"

#include <algorithm>
#include <array>
#include <iterator>

#include "drivers/transport/port.hpp"

namespace gaitd::drivers {

// Each family defines its entry in its own folder (drivers/<family>/factory.cpp); a new family adds
// its declaration here and its address to kFactories, whose order is the order of every list of
// names (messages, --help).
extern const DriverFactory kXsensMtiFactory;
extern const DriverFactory kShimmer3Factory;
extern const DriverFactory kShimmer3SdFactory;  // Shimmer3 SD-card files: offline only

namespace {
const DriverFactory* const kFactories[] = {&kXsensMtiFactory, &kShimmer3Factory, &kShimmer3SdFactory};
}  // namespace

const char* config_value_type(const ConfigValue& value) {
  static constexpr std::array<const char*, 4> kNames = {"a boolean", "an integer", "a float", "a string"};
  static_assert(std::variant_size_v<ConfigValue> == kNames.size());
  return kNames[value.index()];
}

bool DriverFactory::claims_usb(std::uint16_t vid, std::uint16_t pid) const {
  return std::any_of(usb.begin(), usb.end(),
                     [&](const UsbClaim& c) { return c.vid == vid && pid >= c.first_pid && pid <= c.last_pid; });
}

const FamilyKey* DriverFactory::find_key(std::string_view key) const {
  for (const FamilyKey& k : keys)
    if (k.key == key) return &k;
  return nullptr;
}

const DecodeOption* DriverFactory::find_decode_option(std::string_view flag) const {
  for (const DecodeOption& o : decode_options)
    if (o.flag == flag) return &o;
  return nullptr;
}

std::vector<DecodeFlag> decode_flags() {
  std::vector<DecodeFlag> flags;
  for (const DriverFactory* factory : kFactories)
    for (const DecodeOption& option : factory->decode_options) {
      auto known = std::find_if(flags.begin(), flags.end(), [&](const DecodeFlag& f) { return f.option->flag == option.flag; });
      if (known == flags.end()) known = flags.insert(flags.end(), DecodeFlag{&option, {}});
      known->families.emplace_back(factory->name);
    }
  return flags;
}

Expected<void> check_hints(std::string_view driver, const std::map<std::string, std::string>& hints) {
  const DriverFactory* factory = find_driver(driver);
  for (const auto& [flag, text] : hints) {
    const DecodeOption* option = factory != nullptr ? factory->find_decode_option(flag) : nullptr;
    if (option == nullptr) {
      std::string takers;
      for (const DecodeFlag& f : decode_flags())
        if (f.option->flag == flag)
          for (const std::string& name : f.families) takers += (takers.empty() ? "" : ", ") + name;
      return make_error(Errc::kInvalidArgument, "--" + flag + ": " + (takers.empty() ? "no family takes it" : "an option of " + takers) +
                                                    ", not of " + std::string(driver));
    }
    if (auto problem = option->check(text)) return make_error(Errc::kInvalidArgument, "--" + flag + ": " + *problem);
  }
  return {};
}

Expected<std::unique_ptr<Emulator>> make_port_emulator(const DriverFactory& factory, const std::string& port) {
  auto config = parse_emulated_port(port);
  if (!config) return config.error();
  auto emulator = factory.make_emulator(*config);
  if (!emulator) return make_error(emulator.error().code, "port '" + port + "': " + emulator.error().message);
  return emulator;
}

std::span<const DriverFactory* const> driver_factories() { return kFactories; }

const DriverFactory* find_driver(std::string_view name) {
  for (const DriverFactory* factory : kFactories)
    if (factory->name == name) return factory;
  return nullptr;
}

std::vector<std::string> driver_names(Families which) {
  std::vector<std::string> names;
  for (const DriverFactory* factory : kFactories)
    if (which == Families::kAll || factory->live) names.emplace_back(factory->name);
  return names;
}

std::string driver_list(Families which, std::string_view separator) {
  std::string out;
  for (const std::string& name : driver_names(which)) {
    if (!out.empty()) out += separator;
    out += name;
  }
  return out;
}

std::vector<std::string> families_with_key(std::string_view key) {
  std::vector<std::string> names;
  for (const DriverFactory* factory : kFactories)
    if (factory->live && factory->find_key(key) != nullptr) names.emplace_back(factory->name);
  return names;
}

bool claims_native_usb(std::uint16_t vid, std::uint16_t pid) {
  return std::any_of(std::begin(kFactories), std::end(kFactories), [&](const DriverFactory* factory) {
    return std::any_of(factory->usb.begin(), factory->usb.end(), [&](const UsbClaim& c) {
      return c.native && c.vid == vid && pid >= c.first_pid && pid <= c.last_pid;
    });
  });
}

}  // namespace gaitd::drivers
