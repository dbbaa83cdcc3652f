// Shared by the fuzz targets of the wire: libFuzzer's initialisation, which quiets Protobuf's
// log (it prints every string field that is not UTF-8 before the parse fails), and the check
// that a WireError is of a kind the path documents (any other is a finding: abort).
#pragma once

#include <cstdlib>
#include <initializer_list>
#include <string>

#include <google/protobuf/stubs/logging.h>

#include "bedsim/wire/error.hpp"

extern "C" int LLVMFuzzerInitialize(int* /*argc*/, char*** /*argv*/) {
  google::protobuf::SetLogHandler(
      [](google::protobuf::LogLevel, const char*, int, const std::string&) {});
  return 0;
}

namespace bedsim::fuzz {

inline void expect(const wire::WireError& e, std::initializer_list<wire::ErrorKind> kinds) {
  for (wire::ErrorKind k : kinds) {
    if (e.kind() == k) return;
  }
  std::abort();  // a kind this path does not document
}

}  // namespace bedsim::fuzz
