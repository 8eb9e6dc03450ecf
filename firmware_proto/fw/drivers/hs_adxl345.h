/*
 * ADXL345 accelerometer (Analog Devices, rev E): configuration and burst reads over I2C.
 *
 * Full resolution (DATA_FORMAT.FULL_RES): 3.9 mg per LSB (256 LSB per g) at every range; the range is set
 * to +-16 g so a knock does not clip. Data registers are little-endian, DATAX0 .. DATAZ1 read in one burst
 * (the datasheet's recommendation: a multi-byte read keeps the three axes from the same conversion).
 */
#ifndef HS_ADXL345_H
#define HS_ADXL345_H

#include <stdint.h>

#include "hs_i2c.h"

#define HS_ADXL345_ADDR_ALT_LOW 0x53u
#define HS_ADXL345_ADDR_ALT_HIGH 0x1Du

#define HS_ADXL345_DEVID 0x00u
#define HS_ADXL345_BW_RATE 0x2Cu
#define HS_ADXL345_POWER_CTL 0x2Du
#define HS_ADXL345_DATA_FORMAT 0x31u
#define HS_ADXL345_DATAX0 0x32u

#define HS_ADXL345_DEVID_VALUE 0xE5u
#define HS_ADXL345_MEASURE 0x08u       /* POWER_CTL bit 3 */
#define HS_ADXL345_FULL_RES_16G 0x0Bu  /* DATA_FORMAT: FULL_RES | range +-16 g, right-justified */
#define HS_ADXL345_RATE_100HZ 0x0Au    /* BW_RATE: 100 Hz output data rate, 50 Hz bandwidth */
#define HS_ADXL345_LSB_PER_G 256.0f

typedef enum {
    HS_ADXL345_OK = 0,
    HS_ADXL345_BUS = 1,      /* an I2C transfer failed: see the bus status */
    HS_ADXL345_WRONG_ID = 2, /* DEVID is not 0xE5 */
    HS_ADXL345_NOT_SET = 3,  /* a configuration register did not read back as written */
    HS_ADXL345_BAD_ARG = 4   /* a BW_RATE code above 0x0F */
} hs_adxl345_result_t;

typedef struct {
    const hs_i2c_bus_t *bus;
    uint8_t addr;
    uint8_t devid;            /* as read at init */
    hs_i2c_status_t last_bus; /* the bus status of the last failed transfer */
} hs_adxl345_t;

/* Probe DEVID, full resolution at +-16 g, the output data rate (BW_RATE code, 0x0A = 100 Hz), then measure
 * mode last (the datasheet: configure in standby); every register is read back. */
hs_adxl345_result_t hs_adxl345_init(hs_adxl345_t *dev, const hs_i2c_bus_t *bus, uint8_t addr, uint8_t rate_code);

/* One burst of DATAX0 .. DATAZ1: x, y, z in counts (3.9 mg each). */
hs_adxl345_result_t hs_adxl345_read(hs_adxl345_t *dev, int16_t accel_raw[3]);

#endif /* HS_ADXL345_H */
