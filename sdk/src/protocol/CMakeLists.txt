# SPDX-License-Identifier: Apache-2.0
# The wire protocol (DESIGN.md "The wire protocol", docs/protocol.md): pure C99, no dependencies,
# compiled unchanged by the STM32 firmware. Bytes in, packets out; no allocation, no I/O.
# The calibration blob codec (gk_calib_blob.c, docs/formats.md "Calibration blob") is here too:
# the SDK store and the firmware read and write the device copy with the same code.
# The service protocol (gk_service_proto*.c, docs/service-protocol.md) shares the framing and CRC;
# the firmware does not compile it.
gk_stage(protocol SOURCES gk_protocol.c gk_crc32c.c gk_decoder.c gk_hid_report.c gk_skeleton_table.c
                         gk_calib_blob.c gk_service_proto.c gk_service_proto_wire.c
                         gk_service_proto_body.c gk_service_proto_decoder.c
                         gk_service_proto_ring.c)
# The ring defines _GNU_SOURCE before its first include (memfd seals, nanosleep): in a unity batch
# the files before it would have included the system headers without it.
set_source_files_properties(gk_service_proto_ring.c PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
