// SHA-256 against the FIPS 180-4 / NIST example vectors and, for the padding boundaries, against
// digests computed independently with Python's hashlib.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "solver/json/sha256.h"

namespace tetragel::json {
namespace {

TEST(Sha256, NistVectors) {
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  // The 448-bit message: its padding needs a second block.
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(
      sha256_hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmn"
                 "opqklmnopqrlmnopqrsmnopqrstnopqrstu"),
      "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(sha256_hex(std::string(1000000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

std::string pattern_bytes(std::size_t n) {
  std::string s(n, '\0');
  for (std::size_t i = 0; i < n; ++i) s[i] = static_cast<char>((i * 7 + 3) % 256);
  return s;
}

// Lengths around the 55/56/64-byte points where the length field moves to an extra block;
// expected digests from hashlib.sha256(bytes((i*7+3)%256 for i in range(n))).
TEST(Sha256, PaddingBoundaries) {
  const std::pair<std::size_t, const char*> cases[] = {
      {55, "e7313d333c272e639f790978283f9eb392e843d0f29b7016828bb1daa4aac70b"},
      {56, "4324d65f3c103567f5589c710bc08f8523f929a9272e3af36fc968e52abc6c27"},
      {57, "35df609437dcfea3279283ab79fd554e2bf78f8f7ae2de532d8ee300b09e8f73"},
      {63, "81c80242132f230c3bd41b3e63bbcff16107339549214a99614ff26664625055"},
      {64, "39e3d7b6b5d075d37d053ad89b24b41bef4f3c29760c84447cab3f3be1882241"},
      {65, "aacca6ff74fdbb296d165a45cecfa04e5127bc008770fbbdd48006f2d2fae95e"},
      {119, "9ce7368e4daf32341631b492e80359dc9f594b48453cd0dd5bf0b19279cc177e"},
      {120, "7836b787757e95e58b3ca5aec90b1b004e8deba1e50e9675af9cabf1a13a04b5"},
  };
  for (const auto& [n, digest] : cases) EXPECT_EQ(sha256_hex(pattern_bytes(n)), digest) << n;
}

TEST(Sha256, IncrementalUpdatesInUnevenChunksMatchOneShot) {
  const std::string message = pattern_bytes(1000);
  Sha256 hash;
  std::size_t offset = 0;
  for (std::size_t chunk = 1; offset < message.size(); chunk = chunk * 3 % 97 + 1) {
    const std::size_t n = std::min(chunk, message.size() - offset);
    hash.update(std::string_view(message).substr(offset, n));
    offset += n;
  }
  EXPECT_EQ(hash.hex_digest(), sha256_hex(message));
}

TEST(Sha256, FileDigestEqualsDigestOfContents) {
  const auto path = std::filesystem::temp_directory_path() /
                    ("tetragel_sha256_" + std::to_string(::getpid()) + ".bin");
  const std::string content = pattern_bytes(200000);
  std::ofstream(path, std::ios::binary) << content;
  EXPECT_EQ(sha256_file_hex(path.string()), sha256_hex(content));
  std::filesystem::remove(path);
  EXPECT_THROW(sha256_file_hex(path.string()), std::runtime_error);
}

}  // namespace
}  // namespace tetragel::json
