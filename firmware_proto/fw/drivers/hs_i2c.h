/*
 * hilstation firmware: the I2C bus as the sensor drivers see it.
 *
 * A port supplies the two transfers (fw/target: the LPC1768's I2C state machine, with a timeout on every
 * wait and bus recovery; tests: a bus with register-level models of the sensors). Addresses are 7-bit.
 */
#ifndef HS_I2C_H
#define HS_I2C_H

#include <stddef.h>
#include <stdint.h>

typedef enum {
    HS_I2C_OK = 0,
    HS_I2C_NACK_ADDR = 1, /* nobody answered the address: the part is absent or at the other address */
    HS_I2C_NACK_DATA = 2, /* the part refused a byte */
    HS_I2C_TIMEOUT = 3,   /* the bus did not move within the port's timeout (a part holding SDA low) */
    HS_I2C_BUS_ERROR = 4  /* arbitration lost, an illegal start/stop: the port recovered the bus */
} hs_i2c_status_t;

typedef struct {
    /* START, addr+W, the n bytes (a register address, then the values to write), STOP. */
    hs_i2c_status_t (*write)(void *ctx, uint8_t addr, const uint8_t *data, size_t n);
    /* START, addr+W, reg, repeated START, addr+R, n bytes (ACK all but the last), STOP. */
    hs_i2c_status_t (*write_read)(void *ctx, uint8_t addr, uint8_t reg, uint8_t *dst, size_t n);
    void *ctx;
} hs_i2c_bus_t;

/* One register write: START, addr+W, reg, value, STOP. */
hs_i2c_status_t hs_i2c_write_reg(const hs_i2c_bus_t *bus, uint8_t addr, uint8_t reg, uint8_t value);

/* Write a register, then read it back: HS_I2C_OK with *same set to whether the bits under mask match
 * (a part that is there but not listening shows up as *same == 0). */
hs_i2c_status_t hs_i2c_write_verify(const hs_i2c_bus_t *bus, uint8_t addr, uint8_t reg, uint8_t value, uint8_t mask,
                                    int *same);

/* One register read. */
hs_i2c_status_t hs_i2c_read_reg(const hs_i2c_bus_t *bus, uint8_t addr, uint8_t reg, uint8_t *value);

#endif /* HS_I2C_H */
