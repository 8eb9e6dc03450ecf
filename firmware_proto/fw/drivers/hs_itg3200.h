/*
 * ITG-3200 gyro (InvenSense PS-ITG-3200A-00, rev 1.4): configuration and burst reads over I2C.
 *
 * Full scale is fixed by the part to +-2000 deg/s (DLPF_FS.FS_SEL = 3), 14.375 LSB per deg/s. The clock
 * is the PLL on the X gyro (PWR_MGM.CLK_SEL = 1), which the datasheet recommends over the internal
 * oscillator. Data registers are big-endian, TEMP_OUT_H .. GYRO_ZOUT_L read in one auto-incrementing burst.
 */
#ifndef HS_ITG3200_H
#define HS_ITG3200_H

#include <stdint.h>

#include "hs_i2c.h"

#define HS_ITG3200_ADDR_AD0_LOW 0x68u
#define HS_ITG3200_ADDR_AD0_HIGH 0x69u

#define HS_ITG3200_WHO_AM_I 0x00u
#define HS_ITG3200_SMPLRT_DIV 0x15u
#define HS_ITG3200_DLPF_FS 0x16u
#define HS_ITG3200_INT_CFG 0x17u
#define HS_ITG3200_TEMP_OUT_H 0x1Bu
#define HS_ITG3200_PWR_MGM 0x3Eu

#define HS_ITG3200_FS_SEL_2000DPS 0x18u /* DLPF_FS bits 4:3 = 3: the only full scale the part supports */
#define HS_ITG3200_CLK_PLL_XGYRO 0x01u  /* PWR_MGM CLK_SEL = 1 */
#define HS_ITG3200_H_RESET 0x80u
#define HS_ITG3200_LSB_PER_DPS 14.375f

typedef enum {
    HS_ITG3200_OK = 0,
    HS_ITG3200_BUS = 1,       /* an I2C transfer failed: see the bus status */
    HS_ITG3200_WRONG_ID = 2,  /* WHO_AM_I is not this part's address */
    HS_ITG3200_NOT_SET = 3,   /* a configuration register did not read back as written */
    HS_ITG3200_BAD_ARG = 4    /* DLPF_CFG above 6 */
} hs_itg3200_result_t;

typedef struct {
    const hs_i2c_bus_t *bus;
    uint8_t addr;
    uint8_t who_am_i;              /* as read at init (0x68 or 0x69) */
    hs_i2c_status_t last_bus;      /* the bus status of the last failed transfer */
} hs_itg3200_t;

/* Probe WHO_AM_I, select the PLL clock, set the sample-rate divider (rate = 1 kHz / (div + 1) with the
 * DLPF on) and DLPF_CFG (0..6) with FS_SEL = 3; every register is read back. */
hs_itg3200_result_t hs_itg3200_init(hs_itg3200_t *dev, const hs_i2c_bus_t *bus, uint8_t addr, uint8_t smplrt_div,
                                    uint8_t dlpf_cfg);

/* Change the divider and DLPF_CFG of a running part (between two samples). */
hs_itg3200_result_t hs_itg3200_configure(hs_itg3200_t *dev, uint8_t smplrt_div, uint8_t dlpf_cfg);

/* One burst of TEMP_OUT_H .. GYRO_ZOUT_L: raw temperature and x, y, z rates in counts. */
hs_itg3200_result_t hs_itg3200_read(hs_itg3200_t *dev, int16_t *temp_raw, int16_t gyro_raw[3]);

#endif /* HS_ITG3200_H */
