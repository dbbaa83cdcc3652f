# The wire contract: the .proto schemas, the transport (ZeroMQ) and the recorder.
# Shared by every process; knows no physics.

set(BEDSIM_PROTO_FILES ${CMAKE_CURRENT_SOURCE_DIR}/coupling.proto
                       ${CMAKE_CURRENT_SOURCE_DIR}/recording.proto)
set(BEDSIM_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/generated)
file(MAKE_DIRECTORY ${BEDSIM_PROTO_OUT}/bedsim/proto)

# The handshake compares this hash: it changes whenever the schema changes.
file(SHA256 ${CMAKE_CURRENT_SOURCE_DIR}/coupling.proto BEDSIM_SCHEMA_HASH)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
             ${CMAKE_CURRENT_SOURCE_DIR}/coupling.proto)
configure_file(schema_hash.hpp.in ${BEDSIM_PROTO_OUT}/bedsim/proto/schema_hash.hpp @ONLY)

set(BEDSIM_PROTO_SRCS "")
set(BEDSIM_PROTO_HDRS "")
foreach(proto ${BEDSIM_PROTO_FILES})
  get_filename_component(stem ${proto} NAME_WE)
  set(src ${BEDSIM_PROTO_OUT}/bedsim/proto/${stem}.pb.cc)
  set(hdr ${BEDSIM_PROTO_OUT}/bedsim/proto/${stem}.pb.h)
  add_custom_command(
    OUTPUT ${src} ${hdr}
    COMMAND protobuf::protoc --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
            --cpp_out=${BEDSIM_PROTO_OUT}/bedsim/proto ${proto}
    DEPENDS ${proto} protobuf::protoc
    COMMENT "protoc ${stem}.proto"
    VERBATIM)
  list(APPEND BEDSIM_PROTO_SRCS ${src})
  list(APPEND BEDSIM_PROTO_HDRS ${hdr})
endforeach()

# Generated code: compiled without our warning flags, seen by users as a system header.
add_library(bedsim_proto_gen STATIC ${BEDSIM_PROTO_SRCS} ${BEDSIM_PROTO_HDRS})
target_include_directories(bedsim_proto_gen SYSTEM PUBLIC ${BEDSIM_PROTO_OUT}
                                                       ${BEDSIM_PROTO_OUT}/bedsim/proto)
target_link_libraries(bedsim_proto_gen PUBLIC protobuf::libprotobuf)
set_target_properties(bedsim_proto_gen PROPERTIES POSITION_INDEPENDENT_CODE ON)
bedsim_sanitize(bedsim_proto_gen)

add_subdirectory(config)

file(GLOB BEDSIM_WIRE_SRCS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(NOT BEDSIM_WIRE_SRCS)
  return()
endif()
add_library(bedsim_wire STATIC ${BEDSIM_WIRE_SRCS})
target_include_directories(bedsim_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
# zlib for the recorder's CRC-32 (already a dependency of libprotobuf).
find_package(ZLIB REQUIRED)
target_link_libraries(bedsim_wire PUBLIC bedsim_proto_gen PkgConfig::ZMQ Threads::Threads
                                  PRIVATE ZLIB::ZLIB)
set_target_properties(bedsim_wire PROPERTIES POSITION_INDEPENDENT_CODE ON)
bedsim_target_options(bedsim_wire)
