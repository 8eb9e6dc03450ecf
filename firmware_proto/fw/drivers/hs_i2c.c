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
