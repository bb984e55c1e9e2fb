// SPDX-License-Identifier: Apache-2.0
// From a device URI to the byte streams of its gloves (one per wrist controller).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "protocol/gk_protocol.h"
#include "transport/byte_stream.hpp"

namespace gk::device {

/// Opens the transports that @p uri names. Throws util::Error: Errc::invalid_argument for a
/// malformed URI or parameter, Errc::not_found for a missing file, Errc::corrupt_data for a
/// damaged recording.
std::vector<std::unique_ptr<transport::ByteStream>> open_streams(const std::string &uri);

/// Whether the gloves of @p uri load their stored calibration when opened: yes for every glove
/// but a recording's (replay://PATH?calibration=store|none, default none). Throws util::Error
/// (Errc::invalid_argument) for a malformed URI or value.
bool loads_stored_calibration(const std::string &uri);

/// The sample frames asked for by @p uri's `mode` key (sim://, serial://, hid://): raw (the
/// default) or compact (docs/transports.md "Compact mode"). Throws util::Error
/// (Errc::invalid_argument) for a malformed URI or value; the transports refuse the key where
/// it does not apply (replay://: a recording holds the frames it holds).
gk_proto_mode requested_mode(const std::string &uri);

}  // namespace gk::device
