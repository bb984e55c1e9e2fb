/* SPDX-License-Identifier: Apache-2.0 */
#ifndef GK_FW_BOARD_SPI_H
#define GK_FW_BOARD_SPI_H

#include "app/gk_fw_hal.h"

/** Clocks, pins and chip selects of the six strings. */
void gk_fw_board_spi_init(void);
/** The strings as the application's bus interface. */
void gk_fw_board_spi_bus(gk_fw_spi_bus *out);

#endif
