/* The LPC1768's I2C1 (mbed p9 SDA, p10 SCL) as the sensor drivers' bus; see lpc1768_i2c.c. */
#ifndef LPC1768_I2C_H
#define LPC1768_I2C_H

#include "hs_i2c.h"

/* Power, pins, 400 kHz, enable. */
void lpc1768_i2c_init(void);

/* Free a bus a sensor holds (SCL clocked until SDA is released, then a STOP). */
void lpc1768_i2c_recover(void);

extern const hs_i2c_bus_t lpc1768_i2c1;

#endif /* LPC1768_I2C_H */
