# Test layers (DESIGN.md §3): unit, device (drivers against emulators/ptys/umockdev), system (real
# daemon + real clients), fuzz, bench. Every folder with a CMakeLists.txt registers its own tests.
# Labels: unit, device, system, concurrency (also run under TSan), slow.
gaitd_add_subdirectories()
