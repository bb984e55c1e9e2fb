// SPDX-License-Identifier: Apache-2.0
// The .gkfw container: pack, parse, verify; every refusal (truncated, trailing bytes, altered
// header or payload, foreign key, bad fields) with its kind and a message that names it.
#include <gtest/gtest.h>

#include <numeric>

#include "update/bytes.hpp"
#include "update/gkfw.hpp"
#include "util/error.hpp"
#include "util/version.hpp"

namespace gk::update {
namespace {

struct Keys {
  PublicKey pub{};
  SecretKey secret{};
  Keys() { keygen(pub, secret); }
};

std::vector<std::uint8_t> payload_of(std::size_t n) {
  std::vector<std::uint8_t> p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>(i * 31 + 7);
  return p;
}

constexpr std::uint32_t kV123 = (1u << 22) | (2u << 12) | 3u;

TEST(Gkfw, PackParseVerifyRoundTrip) {
  Keys k;
  const auto payload = payload_of(5000);
  const auto bytes = pack(payload, kV123, 0x47420001u, kImageAreaStart, k.secret);
  ASSERT_EQ(bytes.size(), kHeaderSize + payload.size() + kSignatureSize);
  Image image;
  ImageError e{};
  ASSERT_TRUE(parse(bytes, image, e)) << e.message;
  EXPECT_EQ(image.header.hardware_id, 0x47420001u);
  EXPECT_EQ(image.header.firmware_version, kV123);
  EXPECT_EQ(image.header.load_address, kImageAreaStart);
  EXPECT_EQ(image.header.payload_length, 5000u);
  EXPECT_EQ(image.header.payload_sha256, sha256(payload));
  EXPECT_EQ(image.header.key_id, key_id(k.pub));
  EXPECT_EQ(image.payload, payload);
  EXPECT_TRUE(verify(image, k.pub, e)) << e.message;
}

TEST(Gkfw, Sha256MatchesTheStandardVector) {
  const std::string abc = "abc";
  const Sha256 h = sha256(std::span(reinterpret_cast<const std::uint8_t *>(abc.data()), 3));
  EXPECT_EQ(h[0], 0xba);
  EXPECT_EQ(h[1], 0x78);
  EXPECT_EQ(h[31], 0xad);
}

TEST(Gkfw, ForeignKeyIsABadSignatureNamingTheKeys) {
  Keys signer, other;
  const auto bytes = pack(payload_of(100), kV123, 1, kImageAreaStart, signer.secret);
  Image image;
  ImageError e{};
  ASSERT_TRUE(parse(bytes, image, e));
  EXPECT_FALSE(verify(image, other.pub, e));
  EXPECT_EQ(e.failure, Failure::Signature);
  EXPECT_NE(e.message.find("signed by key"), std::string::npos) << e.message;
  EXPECT_FALSE(verify(image, vendor_public_key(), e));
}

TEST(Gkfw, AlteredPayloadIsRefusedByTheHash) {
  Keys k;
  auto bytes = pack(payload_of(300), kV123, 1, kImageAreaStart, k.secret);
  bytes[kHeaderSize + 17] ^= 0x40;
  Image image;
  ImageError e{};
  EXPECT_FALSE(parse(bytes, image, e));
  EXPECT_EQ(e.failure, Failure::Hash);
  EXPECT_NE(e.message.find("SHA-256"), std::string::npos);
}

TEST(Gkfw, AlteredHeaderIsABadSignature) {
  Keys k;
  auto bytes = pack(payload_of(300), kV123, 1, kImageAreaStart, k.secret);
  bytes[16] ^= 0x01;  // the firmware version: a downgrade passed off as an upgrade
  Image image;
  ImageError e{};
  ASSERT_TRUE(parse(bytes, image, e)) << e.message;
  EXPECT_FALSE(verify(image, k.pub, e));
  EXPECT_EQ(e.failure, Failure::Signature);
  EXPECT_NE(e.message.find("altered"), std::string::npos) << e.message;
}

TEST(Gkfw, AlteredSignatureIsRefused) {
  Keys k;
  auto bytes = pack(payload_of(300), kV123, 1, kImageAreaStart, k.secret);
  bytes.back() ^= 0x80;
  Image image;
  ImageError e{};
  ASSERT_TRUE(parse(bytes, image, e));
  EXPECT_FALSE(verify(image, k.pub, e));
  EXPECT_EQ(e.failure, Failure::Signature);
}

TEST(Gkfw, TruncatedAnywhereIsMalformed) {
  Keys k;
  const auto bytes = pack(payload_of(3000), kV123, 1, kImageAreaStart, k.secret);
  for (std::size_t n : {std::size_t{0}, std::size_t{5}, std::size_t{8}, std::size_t{127},
                        std::size_t{128}, std::size_t{1000}, bytes.size() - 1}) {
    Image image;
    ImageError e{};
    EXPECT_FALSE(parse(std::span(bytes.data(), n), image, e)) << n;
    EXPECT_EQ(e.failure, Failure::Malformed) << n;
    if (n >= 128) {
      EXPECT_NE(e.message.find("truncated"), std::string::npos) << e.message;
    }
  }
  auto longer = bytes;
  longer.push_back(0);
  Image image;
  ImageError e{};
  EXPECT_FALSE(parse(longer, image, e));
  EXPECT_NE(e.message.find("after the signature"), std::string::npos) << e.message;
}

TEST(Gkfw, BadFieldsAreMalformed) {
  Keys k;
  const auto good = pack(payload_of(64), kV123, 1, kImageAreaStart, k.secret);
  struct Case {
    std::size_t offset;
    std::uint8_t value;
    const char *says;
  };
  for (const Case &c : {Case{0, 'X', "magic"}, Case{8, 2, "format version"},
                        Case{10, 64, "header size"}, Case{28, 1, "flags"}, Case{100, 1, "reserved"},
                        Case{23, 0x09, "image area"}, Case{20, 0x02, "word-aligned"}}) {
    auto bytes = good;
    bytes[c.offset] = c.value;
    Image image;
    ImageError e{};
    EXPECT_FALSE(parse(bytes, image, e)) << c.says;
    EXPECT_EQ(e.failure, Failure::Malformed) << c.says;
    EXPECT_NE(e.message.find(c.says), std::string::npos) << e.message;
  }
}

TEST(Gkfw, PackRefusesWhatCannotBeFlashed) {
  Keys k;
  EXPECT_THROW(pack({}, kV123, 1, kImageAreaStart, k.secret), util::Error);
  EXPECT_THROW(pack(payload_of(16), kV123, 1, 0x08000002u, k.secret), util::Error);
  // The calibration slots (sectors 10-11) are never part of an image.
  EXPECT_THROW(pack(payload_of(16), kV123, 1, kImageAreaEnd, k.secret), util::Error);
  EXPECT_THROW(
      pack(payload_of(kImageAreaEnd - kImageAreaStart + 1), kV123, 1, kImageAreaStart, k.secret),
      util::Error);
  EXPECT_NO_THROW(pack(payload_of(16), kV123, 1, kImageAreaEnd - 16, k.secret));
}

TEST(Gkfw, KeyFilesRoundTripAndDamageIsCaught) {
  Keys k;
  PublicKey pub{};
  SecretKey secret{};
  std::string why;
  ASSERT_TRUE(parse_public_key(format_public_key(k.pub), pub, why)) << why;
  EXPECT_EQ(pub, k.pub);
  ASSERT_TRUE(parse_secret_key(format_secret_key(k.secret), secret, why)) << why;
  EXPECT_EQ(secret, k.secret);
  EXPECT_FALSE(parse_public_key(format_secret_key(k.secret), pub, why));  // a secret key: no
  EXPECT_FALSE(parse_public_key("glovekit-ed25519-public-v1 zz\n", pub, why));
  std::string damaged = format_secret_key(k.secret);
  damaged[40] = damaged[40] == '0' ? '1' : '0';  // the seed changes, the public half does not
  EXPECT_FALSE(parse_secret_key(damaged, secret, why));
  EXPECT_NE(why.find("damaged"), std::string::npos) << why;
}

TEST(Gkfw, Versions) {
  std::uint32_t v = 0;
  ASSERT_TRUE(parse_version("1.2.3", v));
  EXPECT_EQ(v, kV123);
  EXPECT_EQ(version_string(v), "1.2.3");
  for (const char *bad :
       {"", "1", "1.2", "1.2.3.4", "a.b.c", "1.2.", "1024.0.0", "0.0.4096", "-1.2.3", "1.2.3x"}) {
    EXPECT_FALSE(parse_version(bad, v)) << bad;
  }
  // The boundaries: what an image may claim is at most 255.255.4095 (a glove reports major and
  // minor in 8 bits; the packed field has 12 bits of patch).
  ASSERT_TRUE(parse_version("255.255.4095", v));
  EXPECT_EQ(version_string(v), "255.255.4095");
  for (const char *bad : {"256.0.0", "0.256.0", "1023.0.0", "0.0.4096", "0.1.65535"}) {
    EXPECT_FALSE(parse_version(bad, v)) << bad;
  }
}

// A version is a tuple at the width its source carries; packing saturates.
TEST(Versions, TuplesCompareAtFullWidth) {
  using util::Version;
  EXPECT_LT((Version{0, 1, 5}), (Version{0, 1, 4096}));
  EXPECT_LT((Version{0, 1, 65535}), (Version{0, 2, 0}));
  EXPECT_LT((Version{0, 255, 65535}), (Version{1, 0, 0}));
  EXPECT_EQ((Version{2, 3, 4}), util::unpack(util::pack_saturated({2, 3, 4})));
}

TEST(Versions, PackingSaturatesInsteadOfCarrying) {
  using util::Version;
  // A plain (major << 22) | (minor << 12) | patch made 0.1.4096 into 0.2.0 and 0.1.8192 into
  // 0.3.0; masked (GK_VERSION_PATCH_OF), 0.1.4096 read as 0.1.0.
  EXPECT_EQ(util::pack_saturated({0, 1, 4096}), util::pack_saturated({0, 1, 4095}));
  EXPECT_EQ(util::unpack(util::pack_saturated({0, 1, 4096})), (Version{0, 1, 4095}));
  EXPECT_EQ(util::unpack(util::pack_saturated({0, 1, 65535})), (Version{0, 1, 4095}));
  EXPECT_EQ(util::unpack(util::pack_saturated({2000, 3000, 5})), (Version{1023, 1023, 5}));
  EXPECT_EQ(util::pack_saturated({1023, 1023, 4095}), 0xFFFFFFFFu);
  EXPECT_EQ(util::pack_saturated({0, 0, 0}), 0u);
  EXPECT_TRUE(util::fits_packed({1023, 1023, 4095}));
  EXPECT_FALSE(util::fits_packed({0, 0, 4096}));
  EXPECT_FALSE(util::fits_packed({1024, 0, 0}));
  // Order is kept (ties allowed) across every 16-bit patch of a minor and the next minor.
  std::uint32_t last = 0;
  for (std::uint32_t patch = 0; patch <= 0xFFFFu; ++patch) {
    const std::uint32_t p = util::pack_saturated({0, 1, patch});
    EXPECT_GE(p, last) << patch;
    last = p;
  }
  EXPECT_GT(util::pack_saturated({0, 2, 0}), last);
}

TEST(Gkfw, ImageVersionMustBeOneAGloveCanReport) {
  Keys k;
  const auto payload = payload_of(100);
  // pack() refuses a major or minor above 255.
  for (std::uint32_t bad : {(256u << 22), (255u << 22) | (256u << 12), 0xFFFFFFFFu}) {
    EXPECT_THROW(pack(payload, bad, 1, kImageAreaStart, k.secret), util::Error) << bad;
  }
  const std::uint32_t top = (255u << 22) | (255u << 12) | 4095u;
  auto bytes = pack(payload, top, 1, kImageAreaStart, k.secret);
  Image image;
  ImageError e{};
  ASSERT_TRUE(parse(bytes, image, e)) << e.message;
  EXPECT_EQ(image.header.firmware_version, top);
  // A header claiming 256.0.0 (as another tool might write) is refused as malformed, before
  // its hash or signature are looked at.
  set_u32(bytes.data() + 16, (256u << 22) | (255u << 12) | 4095u);  // firmware_version
  EXPECT_FALSE(parse(bytes, image, e));
  EXPECT_EQ(e.failure, Failure::Malformed);
  EXPECT_NE(e.message.find("256.255.4095"), std::string::npos) << e.message;
  EXPECT_NE(e.message.find("offset 16"), std::string::npos) << e.message;
}

}  // namespace
}  // namespace gk::update
