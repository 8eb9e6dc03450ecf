#include "hs_i2c.h"

hs_i2c_status_t hs_i2c_write_reg(const hs_i2c_bus_t *bus, uint8_t addr, uint8_t reg, uint8_t value)
{
    const uint8_t bytes[2] = {reg, value};
    return bus->write(bus->ctx, addr, bytes, sizeof bytes);
}

hs_i2c_status_t hs_i2c_read_reg(const hs_i2c_bus_t *bus, uint8_t addr, uint8_t reg, uint8_t *value)
{
    return bus->write_read(bus->ctx, addr, reg, value, 1);
}

hs_i2c_status_t hs_i2c_write_verify(const hs_i2c_bus_t *bus, uint8_t addr, uint8_t reg, uint8_t value, uint8_t mask,
                                    int *same)
{
    uint8_t back = 0;
    hs_i2c_status_t s = hs_i2c_write_reg(bus, addr, reg, value);
    if (s == HS_I2C_OK) {
        s = hs_i2c_read_reg(bus, addr, reg, &back);
    }
    *same = s == HS_I2C_OK && (uint8_t)(back & mask) == (uint8_t)(value & mask);
    return s;
}
