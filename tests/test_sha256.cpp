// SPDX-License-Identifier: MIT
// SHA-256 (service/include/bluenoise/service/sha256.h) against the FIPS 180-4 / NIST CAVS
// known answers, and against coreutils' sha256sum at every length around the padding
// boundaries (55/56/63/64 bytes mod 64), where a hand-written padding goes wrong.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "bluenoise/service/sha256.h"
#include "cli_runner.h"
#include "test_support.h"

namespace {

using bluenoise::service::sha256_hex;

TEST(Sha256, Fips180KnownAnswers) {
  // FIPS 180-4 examples (NIST "SHA256.pdf" example values): one block, two blocks.
  EXPECT_EQ(sha256_hex("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(sha256_hex(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(sha256_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),  // 448 bits
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
  EXPECT_EQ(sha256_hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjk"
                       "lmnopqklmnopqrlmnopqrsmnopqrstnopqrstu"),  // 896 bits
            "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
  EXPECT_EQ(sha256_hex(std::string(1'000'000, 'a')),
            "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, EmbeddedZeroBytesAndHighBitBytesCount) {
  // A C-string implementation would stop at the first NUL; a signed-char one would garble 0x80+.
  EXPECT_NE(sha256_hex(std::string("a\0b", 3)), sha256_hex("a"));
  EXPECT_EQ(sha256_hex(std::string(1, '\0')),
            "6e340b9cffb37a989ca544e6bb780a2c78901d3fb33738768511a30617afa01d");
  EXPECT_EQ(sha256_hex(std::string(1, '\xff')),
            "a8100ae6aa1940d0b663bb31cd466142ebbdbd5187131b92d93818987832eb89");
}

std::string sha256sum_of(const std::filesystem::path& file) {
  const std::string cmd = "sha256sum " + bluenoise::testing::quoted(file);
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (pipe == nullptr) return {};
  char buf[128] = {};
  const std::size_t n = std::fread(buf, 1, 64, pipe);
  ::pclose(pipe);
  return std::string(buf, n);
}

TEST(Sha256, AgreesWithSha256sumAcrossThePaddingBoundaries) {
  const auto dir = bluenoise::testing::fresh_temp_dir("sha256");
  const auto file = dir / "bytes.bin";
  std::size_t compared = 0;
  for (std::size_t len = 0; len <= 200; ++len) {
    std::string bytes(len, '\0');
    for (std::size_t i = 0; i < len; ++i) bytes[i] = static_cast<char>((i * 37 + len) & 0xff);
    {
      FILE* f = std::fopen(file.c_str(), "wb");
      ASSERT_NE(f, nullptr);
      ASSERT_EQ(std::fwrite(bytes.data(), 1, bytes.size(), f), bytes.size());
      std::fclose(f);
    }
    const std::string reference = sha256sum_of(file);
    ASSERT_EQ(reference.size(), 64u) << "sha256sum (coreutils) is needed for this test";
    EXPECT_EQ(sha256_hex(bytes), reference) << "length " << len;
    ++compared;
  }
  EXPECT_EQ(compared, 201u);
  std::filesystem::remove_all(dir);
}

}  // namespace
