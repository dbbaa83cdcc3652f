// SHA-256 against the test vectors of FIPS 180-4 (NIST "Example Algorithm" documents,
// SHA256.pdf) and against CMake's own SHA-256 of coupling.proto (file(SHA256), an
// independent implementation).
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

#include "bedsim/proto/schema_hash.hpp"
#include "bedsim/wire/message.hpp"

namespace bedsim::wire {
namespace {

// Scenario: the one-block message "abc" (FIPS 180-4 example B.1).
TEST(Sha256, OneBlockMessage) {
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

// Scenario: the empty message, whose padding alone fills the block.
TEST(Sha256, EmptyMessage) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

// Scenario: the 448-bit message (example B.2), whose length field spills into a second block.
TEST(Sha256, TwoBlockMessage) {
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

// Scenario: one million 'a' (example B.3): many full blocks.
TEST(Sha256, MillionAs) {
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

// Scenario: lengths around the block and padding boundaries (55, 56, 63, 64, 65 bytes),
// checked against values from coreutils' sha256sum.
TEST(Sha256, PaddingBoundaries) {
  EXPECT_EQ(sha256_hex(std::string(55, 'a')),
            "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318");
  EXPECT_EQ(sha256_hex(std::string(56, 'a')),
            "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a");
  EXPECT_EQ(sha256_hex(std::string(63, 'a')),
            "7d3e74a05d7db15bce4ad9ec0658ea98e3f06eeecf16b4c6fff2da457ddc2f34");
  EXPECT_EQ(sha256_hex(std::string(64, 'a')),
            "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb");
  EXPECT_EQ(sha256_hex(std::string(65, 'a')),
            "635361c48bb9eab14198e76ea8ab7f1a41685d6ad62aa9146d301d4f17eb0ae0");
}

// Scenario: the schema hash CMake computed for this build equals our hash of the same file.
TEST(Sha256, MatchesCmakeSchemaHash) {
  std::ifstream in(std::string(BEDSIM_SOURCE_DIR) + "/proto/coupling.proto", std::ios::binary);
  ASSERT_TRUE(in.good());
  std::ostringstream text;
  text << in.rdbuf();
  EXPECT_EQ(sha256_hex(text.str()), kSchemaHash);
}

}  // namespace
}  // namespace bedsim::wire
