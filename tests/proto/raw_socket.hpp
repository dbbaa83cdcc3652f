// Shared by the wire's unit tests: a raw ZeroMQ socket that plays a misbehaving counterpart
// (a fake hub, a peer that sends hand-made frames).
#pragma once

#include <string>

#include <gtest/gtest.h>
#include <zmq.h>

namespace bedsim::wire::testing {

class RawSocket {
 public:
  explicit RawSocket(int type) : context_(zmq_ctx_new()), socket_(zmq_socket(context_, type)) {
    int linger = 0;
    zmq_setsockopt(socket_, ZMQ_LINGER, &linger, sizeof linger);
  }
  ~RawSocket() {
    zmq_close(socket_);
    zmq_ctx_term(context_);
  }
  RawSocket(const RawSocket&) = delete;
  RawSocket& operator=(const RawSocket&) = delete;
  void* get() { return socket_; }
  /// A DEALER posing as a peer: routing id `id`, connected to `endpoint`.
  void connect_as(const std::string& id, const std::string& endpoint) {
    ASSERT_EQ(zmq_setsockopt(socket_, ZMQ_ROUTING_ID, id.data(), id.size()), 0);
    ASSERT_EQ(zmq_connect(socket_, endpoint.c_str()), 0);
  }
  /// One message in three frames, cut after 3 and 23 bytes (a receiver must join them).
  void send_in_three_frames(const std::string& bytes) {
    send(bytes.substr(0, 3), true);
    send(bytes.substr(3, 20), true);
    send(bytes.substr(23));
  }
  void send(const std::string& bytes, bool more = false) {
    ASSERT_GE(zmq_send(socket_, bytes.data(), bytes.size(), more ? ZMQ_SNDMORE : 0), 0);
  }
  /// The next frame, waiting at most 5 s (an empty string and a test failure after that).
  std::string receive() {
    zmq_msg_t m;
    zmq_msg_init(&m);
    int timeout = 5000;
    zmq_setsockopt(socket_, ZMQ_RCVTIMEO, &timeout, sizeof timeout);
    EXPECT_GE(zmq_msg_recv(&m, socket_, 0), 0);
    std::string s(static_cast<const char*>(zmq_msg_data(&m)), zmq_msg_size(&m));
    zmq_msg_close(&m);
    return s;
  }

 private:
  void* context_;
  void* socket_;
};

}  // namespace bedsim::wire::testing
