#include "hs_adxl345.h"

static hs_adxl345_result_t bus_failed(hs_adxl345_t *dev, hs_i2c_status_t status)
{
    dev->last_bus = status;
    return HS_ADXL345_BUS;
}

static hs_adxl345_result_t set(hs_adxl345_t *dev, uint8_t reg, uint8_t value)
{
    int same = 0;
    const hs_i2c_status_t s = hs_i2c_write_verify(dev->bus, dev->addr, reg, value, 0xFFu, &same);
    if (s != HS_I2C_OK) {
        return bus_failed(dev, s);
    }
    return same ? HS_ADXL345_OK : HS_ADXL345_NOT_SET;
}

hs_adxl345_result_t hs_adxl345_init(hs_adxl345_t *dev, const hs_i2c_bus_t *bus, uint8_t addr, uint8_t rate_code)
{
    hs_adxl345_result_t r;
    hs_i2c_status_t s;
    dev->bus = bus;
    dev->addr = addr;
    dev->devid = 0;
    dev->last_bus = HS_I2C_OK;
    if (rate_code > 0x0Fu) {
        return HS_ADXL345_BAD_ARG;
    }
    s = hs_i2c_read_reg(bus, addr, HS_ADXL345_DEVID, &dev->devid);
    if (s != HS_I2C_OK) {
        return bus_failed(dev, s);
    }
    if (dev->devid != HS_ADXL345_DEVID_VALUE) {
        return HS_ADXL345_WRONG_ID;
    }
    r = set(dev, HS_ADXL345_POWER_CTL, 0x00u); /* standby while configuring */
    if (r == HS_ADXL345_OK) {
        r = set(dev, HS_ADXL345_DATA_FORMAT, HS_ADXL345_FULL_RES_16G);
    }
    if (r == HS_ADXL345_OK) {
        r = set(dev, HS_ADXL345_BW_RATE, rate_code);
    }
    if (r == HS_ADXL345_OK) {
        r = set(dev, HS_ADXL345_POWER_CTL, HS_ADXL345_MEASURE);
    }
    return r;
}

static int16_t le16(const uint8_t *p)
{
    return (int16_t)(uint16_t)(((uint16_t)p[1] << 8) | p[0]);
}

hs_adxl345_result_t hs_adxl345_read(hs_adxl345_t *dev, int16_t accel_raw[3])
{
    uint8_t raw[6];
    const hs_i2c_status_t s = dev->bus->write_read(dev->bus->ctx, dev->addr, HS_ADXL345_DATAX0, raw, sizeof raw);
    if (s != HS_I2C_OK) {
        return bus_failed(dev, s);
    }
    accel_raw[0] = le16(&raw[0]);
    accel_raw[1] = le16(&raw[2]);
    accel_raw[2] = le16(&raw[4]);
    return HS_ADXL345_OK;
}
