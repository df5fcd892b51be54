# Test layers (DESIGN.md §3): unit, device (drivers against emulators/ptys/umockdev), system (real
# daemon + real clients), fuzz, bench. Each area folder registers its own executables.
foreach(dir unit/core unit/proto unit/drivers unit/daemon device/transport device/xsens_mti device/shimmer3
            system fuzz bench)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
