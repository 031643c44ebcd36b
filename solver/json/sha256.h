#pragma once
// SHA-256 (FIPS 180-4), written here because job identities must not depend on which crypto
// library a machine happens to have. Not constant-time; use it for content hashes, not secrets.
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

namespace tetragel::json {

// Incremental form, for hashing files without reading them whole.
class Sha256 {
 public:
  Sha256();
  void update(std::string_view bytes);
  // Finishes the hash; the object must not be updated afterwards.
  std::array<std::uint8_t, 32> digest();
  std::string hex_digest();

 private:
  void compress(const std::uint8_t* block);

  std::array<std::uint32_t, 8> state_;
  std::array<std::uint8_t, 64> buffer_{};
  std::size_t buffered_ = 0;
  std::uint64_t total_bytes_ = 0;
};

// Lower-case hex digest of `bytes` (64 characters).
std::string sha256_hex(std::string_view bytes);

// Lower-case hex digest of a file's contents; throws std::runtime_error naming the path if it
// cannot be read.
std::string sha256_file_hex(const std::string& path);

}  // namespace tetragel::json
