// Names of the wire's error kinds.
#include "bedsim/wire/error.hpp"

namespace bedsim::wire {

const char* to_string(ErrorKind kind) {
  switch (kind) {
    case ErrorKind::Timeout:
      return "timeout";
    case ErrorKind::PeerGone:
      return "peer gone";
    case ErrorKind::Malformed:
      return "malformed";
    case ErrorKind::VersionMismatch:
      return "version mismatch";
    case ErrorKind::SchemaMismatch:
      return "schema mismatch";
    case ErrorKind::CaseMismatch:
      return "case mismatch";
    case ErrorKind::ArrayLength:
      return "array length";
    case ErrorKind::NonFinite:
      return "non-finite";
    case ErrorKind::Protocol:
      return "protocol";
    case ErrorKind::Remote:
      return "remote";
    case ErrorKind::Io:
      return "io";
    case ErrorKind::Corrupt:
      return "corrupt";
    case ErrorKind::Refused:
      return "refused";
  }
  return "unknown";
}

}  // namespace bedsim::wire
