// The transport: the orchestrator is the hub. It binds one ZeroMQ ROUTER socket; the DEM
// server and the fluid backend each connect a DEALER whose routing id is its role name
// ("dem", "fluid"). The hub forwards frames between them without re-encoding (so a
// recording is a byte copy) and sends its own Control messages. docs/transport.md says why.
//
// Liveness: ZMTP heartbeats (ZMQ_HEARTBEAT_IVL / _TIMEOUT / _TTL) close a connection whose
// peer stopped answering; a socket monitor turns disconnects into PeerGone errors (the hub
// maps a connection to its peer through the file descriptor a peer's first message came in
// on). Progress: every receive has a deadline, polled in short slices.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "bedsim/wire/error.hpp"
#include "bedsim/wire/message.hpp"

namespace bedsim::wire {

class EnvelopeView;  // view.hpp

/// CURVE security (CurveZMQ: every connection encrypted, and each end proves it holds the
/// secret key of a public key the other end knows). Keys are Z85 text, 40 characters.
/// docs/transport.md, "Security".
struct CurveSettings {
  std::string public_key;  ///< this socket's key pair
  std::string secret_key;
  std::string server_key;               ///< a peer's: the hub's public key
  std::vector<std::string> authorized;  ///< the hub's: the peers' public keys it lets in
  bool enabled() const { return !secret_key.empty(); }
};

struct ChannelOptions {
  int heartbeat_interval_ms = 1000;  ///< ZMQ_HEARTBEAT_IVL
  int heartbeat_timeout_ms = 5000;   ///< ZMQ_HEARTBEAT_TIMEOUT (and TTL)
  int linger_ms = 2000;              ///< ZMQ_LINGER: finite, so the last reply is delivered
  int poll_slice_ms = 50;            ///< receives poll in slices of this length
  /// None by default. A hub that binds beyond loopback requires it; a Peer left without it
  /// takes it from the environment (curve_from_environment).
  CurveSettings curve;
  /// A Peer's messages go through shared memory instead of the socket (only a 64-byte
  /// descriptor crosses it), and the hub answers such a peer the same way: for processes on
  /// one host, whatever the endpoint. Off by default; BEDSIM_SHARED_MEMORY=1 in a Peer's
  /// environment turns it on (bedsim sets it for the processes it starts). A Hub reads both
  /// kinds always and needs no option. docs/transport.md, "Shared memory".
  bool shared_memory = false;
};

/// How many messages an end sent and received through shared memory and inline (through the
/// socket), since it was made.
struct TransferCounts {
  std::uint64_t sent_shared = 0;
  std::uint64_t sent_inline = 0;
  std::uint64_t received_shared = 0;
  std::uint64_t received_inline = 0;
};

/// A fresh CURVE key pair (zmq_curve_keypair). Throws Io if libzmq was built without CURVE.
struct CurveKeyPair {
  std::string public_key;
  std::string secret_key;
};
CurveKeyPair curve_keypair();

/// Writes a key file: the public key, and the secret key unless `public_only` (mode 0600 for
/// a file with a secret, 0644 without). Throws Io naming the file.
void write_curve_key_file(const std::string& path, const CurveKeyPair& keys, bool public_only);
/// Reads a key file written by write_curve_key_file. With `need_secret`, the file must hold
/// the secret key and be private to its owner (no group or other permission bits, like an
/// ssh key). Throws Io naming the file and what is wrong.
CurveKeyPair read_curve_key_file(const std::string& path, bool need_secret);

/// A Peer's CURVE settings from the environment: BEDSIM_CURVE_KEY names its key file (public
/// and secret), BEDSIM_CURVE_SERVER the hub's public key file. Both or neither; none: CURVE
/// off. bedsim sets them for the processes it starts; a peer started by hand sets them too.
/// Throws Io for one without the other or an unreadable file.
CurveSettings curve_from_environment();

/// BEDSIM_SHARED_MEMORY from the environment: true for 1, false for 0, empty or unset. Throws
/// Io naming the variable and its two values for anything else.
bool shared_memory_from_environment();

/// True for a tcp endpoint whose address is not a loopback one (127.0.0.0/8, ::1, localhost):
/// "*" and 0.0.0.0 listen on every interface. ipc and inproc endpoints never leave the host.
bool reaches_beyond_loopback(const std::string& endpoint);

/// Endpoint helpers. ipc endpoints live in a private directory (created with mode 0700);
/// tcp endpoints bind to 127.0.0.1 unless an address is given.
/// Throws WireError(Io) if the directory cannot be created or is not private, or if the
/// socket path exceeds the ipc path limit (107 bytes on Linux).
std::string ipc_endpoint(const std::string& private_dir, const std::string& name);
std::string tcp_endpoint(const std::string& address = "127.0.0.1", int port = 0);

/// A message as received: who sent it, its raw bytes, and (once parsed) the envelope.
struct Frame {
  pb::Role from = pb::ROLE_UNSPECIFIED;
  std::string bytes;
};

/// The orchestrator's socket.
class Hub {
 public:
  /// Binds `endpoint`. For tcp with port 0 the bound endpoint is reported by endpoint().
  /// Throws Io if it cannot bind, if an ipc endpoint's socket file exists already (a
  /// second bind would take it over from a hub still there), or if a tcp endpoint reaches
  /// beyond loopback without options.curve (an unauthenticated hub open to the network).
  /// With options.curve the hub is a CURVE server that lets in only the authorized keys.
  Hub(const std::string& endpoint, ChannelOptions options = {});
  ~Hub();
  Hub(const Hub&) = delete;
  Hub& operator=(const Hub&) = delete;

  /// The endpoint actually bound (resolves tcp port 0).
  const std::string& endpoint() const;

  /// Waits at most `timeout` for the next message from any peer and returns its raw bytes.
  /// Throws Timeout, PeerGone (naming the role that disconnected) or Protocol (unknown
  /// routing id).
  Frame receive(std::chrono::milliseconds timeout);
  /// The same into a caller's frame, whose byte buffer is reused (no allocation per message
  /// once it has grown to the largest message).
  void receive(Frame& frame, std::chrono::milliseconds timeout);
  /// The same parsed into `envelope` (cleared first) and the sender returned: for a hub that
  /// reads a message rather than forwarding it. A message in a peer's shared memory is parsed
  /// where it lies, without the copy into a Frame. Throws as receive(), and Malformed or
  /// VersionMismatch as parse_envelope() (the message still counts as its sender's word).
  pb::Role receive(pb::Envelope& envelope, std::chrono::milliseconds timeout);

  /// Sends raw bytes to a connected peer (a forward: no re-encoding). Throws PeerGone if the
  /// peer is not connected() (every peer speaks first), Protocol for a role other than dem
  /// or fluid, Timeout if the peer has not taken its queued messages within the heartbeat
  /// time-out.
  void send_bytes(pb::Role to, const std::string& bytes);
  /// Stamps version, the hub's sequence number, sender = orchestrator, receiver, and sends;
  /// throws as send_bytes().
  void send(pb::Role to, pb::Envelope& envelope);

  /// True once the peer has sent at least one message and has not disconnected since.
  bool connected(pb::Role role) const;

  /// Messages through shared memory and inline so far (all peers together).
  TransferCounts counts() const;

  /// The connections refused by CURVE authentication so far, one line each (the address and
  /// the public key offered, or the mechanism): for the hub's owner to report.
  std::vector<std::string> refused() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A DEM server's or a fluid backend's socket.
class Peer {
 public:
  /// Connects to the hub at `endpoint` with routing id role_name(role); the hub need not be
  /// there yet. Throws Protocol for a role other than dem or fluid, Io for a bad endpoint.
  Peer(const std::string& endpoint, pb::Role role, ChannelOptions options = {});
  ~Peer();
  Peer(const Peer&) = delete;
  Peer& operator=(const Peer&) = delete;

  pb::Role role() const;

  /// Stamps version, sequence, sender = role() and receiver, serializes and sends.
  /// The envelope keeps its payload, so callers reuse one envelope across steps. Throws
  /// PeerGone once the connection to the hub was lost, Timeout if the hub has not taken the
  /// queued messages within the heartbeat time-out.
  void send(pb::Envelope& envelope, pb::Role to);

  /// Receives into `envelope` (cleared first). Throws Timeout, PeerGone, Malformed (bytes
  /// that do not parse), VersionMismatch (another protocol version) or Remote (an Error
  /// payload, with its code and message).
  void receive(pb::Envelope& envelope, std::chrono::milliseconds timeout);
  /// The same into a view whose step arrays are read where they lie (view.hpp): in the hub's
  /// shared memory (that message stays unread for the hub until this peer's next receive) or
  /// in the received frame. The view's arrays are valid until the next receive on this peer.
  void receive(EnvelopeView& view, std::chrono::milliseconds timeout);

  /// True if this peer sends through shared memory (ChannelOptions::shared_memory or
  /// BEDSIM_SHARED_MEMORY=1).
  bool shared_memory() const;
  /// Messages through shared memory and inline so far.
  TransferCounts counts() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Makes glibc keep the memory of large messages, process-wide, once: blocks up to 32 MiB
/// come from the heap rather than fresh mmap()s, freed memory stays with the process instead
/// of going back to the kernel, and all threads share one arena (so that the heaps ZeroMQ's
/// I/O thread fills with incoming frames are not unmapped when they fall empty). Without it
/// every step of a large exchange faults its pages in again (DESIGN.md; on the project's
/// virtual machines a page fault costs about 28 us, so 80 MB take 0.6 s; docs/performance.md).
/// Messages travel in frames below 32 MiB for the same reason. Hub and Peer call it before
/// they create their ZeroMQ context; a program that starts threads of its own before that
/// should call it first. The cost: the process's resident memory stays at its peak.
void keep_large_message_memory();

/// Parses bytes into `envelope` (cleared first); throws Malformed or VersionMismatch.
void parse_envelope(const std::string& bytes, pb::Envelope& envelope);

}  // namespace bedsim::wire
