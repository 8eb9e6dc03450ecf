/*
 * The paper board's two sensors, an ITG-3200 and an ADXL345 on one I2C bus, as the core's sensor HAL
 * functions (hs_hal.h) need them. A board gives the bus: the LPC1768 its I2C1 (lpc1768_hal.c), the emulated
 * mps2-an385 a bus of register-level models (mps2_hal.c).
 */
#ifndef HS_PAPER_SENSORS_H
#define HS_PAPER_SENSORS_H

#include <stdint.h>

#include "hs_hal.h"
#include "hs_i2c.h"

/* Probes both parts, each at the paper board's address first (ITG-3200 AD0 high, ADXL345 SDO low), then at
 * its other one, and configures them. False if either failed. The bus must outlive the sensors. */
bool hs_paper_sensors_init(const hs_i2c_bus_t *bus, hs_hal_sensor_ids_t *ids);

/* hs_hal_sensors_configure: the ITG-3200's SMPLRT_DIV (divider - 1 of its 1 kHz) and DLPF_CFG. */
void hs_paper_sensors_configure(uint32_t divider, uint32_t gyro_dlpf_cfg);

/* hs_hal_read_sensors: both burst reads; HS_HAL_*_FAILED bits for a part that did not answer. */
unsigned hs_paper_sensors_read(int16_t gyro[3], int16_t accel[3], int16_t *temp);

#endif /* HS_PAPER_SENSORS_H */
