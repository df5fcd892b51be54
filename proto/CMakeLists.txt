# gaitd_proto: socket protocol messages and JSON codec, capture format reader/writer.
add_library(gaitd_proto STATIC protocol_version.cpp)
target_link_libraries(gaitd_proto PUBLIC gaitd_core gaitd_warnings nlohmann_json::nlohmann_json)
foreach(dir messages capture)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${dir}/CMakeLists.txt)
    add_subdirectory(${dir})
  endif()
endforeach()
