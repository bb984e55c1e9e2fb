/* SPDX-License-Identifier: Apache-2.0 */
#ifndef GK_FW_BOARD_FLASH_H
#define GK_FW_BOARD_FLASH_H

#include "app/gk_fw_hal.h"

/** The calibration slots: flash sectors 10 and 11 (128 KiB each at 0x080C0000 and
 *  0x080E0000), kept out of the image by the linker script. */
void gk_fw_board_flash(gk_fw_flash *out);

#endif
