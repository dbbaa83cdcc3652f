// Typed errors of the wire: every failure of the transport, the message checks and the
// recorder is a WireError whose kind says what went wrong and whose message says what was
// found, what was expected and what to do.
#pragma once

#include <stdexcept>
#include <string>

namespace bedsim::wire {

enum class ErrorKind {
  Timeout,          ///< no message within the deadline
  PeerGone,         ///< the peer disconnected, died or stopped answering heartbeats
  Malformed,        ///< bytes that do not parse as the expected message
  VersionMismatch,  ///< protocol version differs
  SchemaMismatch,   ///< schema hash differs (peers built from different coupling.proto)
  CaseMismatch,     ///< case hash differs (peers were given different cases)
  ArrayLength,      ///< a field array whose length does not match the cell count
  NonFinite,        ///< a field array holding a NaN or an infinity
  Protocol,         ///< a valid message at the wrong moment (unexpected payload, role)
  Remote,           ///< the peer sent an Error message
  Io,               ///< file or socket I/O failed (endpoint, recording)
  Corrupt,          ///< a recording that is truncated or whose checksum does not match
  Refused,          ///< the other end refused the CURVE handshake (keys not authorized)
};

/// Short name of an error kind, e.g. "timeout", for messages and tests.
const char* to_string(ErrorKind kind);

class WireError : public std::runtime_error {
 public:
  WireError(ErrorKind kind, const std::string& message)
      : std::runtime_error(message), kind_(kind) {}
  ErrorKind kind() const noexcept { return kind_; }

 private:
  ErrorKind kind_;
};

}  // namespace bedsim::wire
