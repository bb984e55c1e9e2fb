// SPDX-License-Identifier: Apache-2.0
// The vendor public key compiled into the library: images are checked against it unless the
// caller names another key (gk_firmware_verify, `glovekit firmware verify --pubkey`).
//
// This is the DEVELOPMENT vendor key, generated for this repository. Only its public half is
// here; the secret half is not in the repository. Release images are signed with the vendor's
// production key, kept offline, and a release build replaces this key with the production public
// key (docs/firmware-update.md "Keys").
#include "update/gkfw.hpp"

namespace gk::update {

const PublicKey &vendor_public_key() {
  // glovekit-ed25519-public-v1 72ce5d3bd8c4a41be2189497e61ea613857090fe1120af721e0fb14dcca993ef
  static const PublicKey key = {0x72, 0xce, 0x5d, 0x3b, 0xd8, 0xc4, 0xa4, 0x1b, 0xe2, 0x18, 0x94,
                                0x97, 0xe6, 0x1e, 0xa6, 0x13, 0x85, 0x70, 0x90, 0xfe, 0x11, 0x20,
                                0xaf, 0x72, 0x1e, 0x0f, 0xb1, 0x4d, 0xcc, 0xa9, 0x93, 0xef};
  return key;
}

}  // namespace gk::update
