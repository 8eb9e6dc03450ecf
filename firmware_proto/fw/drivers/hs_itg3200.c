#include "hs_itg3200.h"

static hs_itg3200_result_t bus_failed(hs_itg3200_t *dev, hs_i2c_status_t status)
{
    dev->last_bus = status;
    return HS_ITG3200_BUS;
}

static hs_itg3200_result_t set(hs_itg3200_t *dev, uint8_t reg, uint8_t value, uint8_t mask)
{
    int same = 0;
    const hs_i2c_status_t s = hs_i2c_write_verify(dev->bus, dev->addr, reg, value, mask, &same);
    if (s != HS_I2C_OK) {
        return bus_failed(dev, s);
    }
    return same ? HS_ITG3200_OK : HS_ITG3200_NOT_SET;
}

hs_itg3200_result_t hs_itg3200_configure(hs_itg3200_t *dev, uint8_t smplrt_div, uint8_t dlpf_cfg)
{
    hs_itg3200_result_t r;
    if (dlpf_cfg > 6u) {
        return HS_ITG3200_BAD_ARG;
    }
    r = set(dev, HS_ITG3200_SMPLRT_DIV, smplrt_div, 0xFFu);
    if (r != HS_ITG3200_OK) {
        return r;
    }
    return set(dev, HS_ITG3200_DLPF_FS, (uint8_t)(HS_ITG3200_FS_SEL_2000DPS | dlpf_cfg), 0x1Fu);
}

hs_itg3200_result_t hs_itg3200_init(hs_itg3200_t *dev, const hs_i2c_bus_t *bus, uint8_t addr, uint8_t smplrt_div,
                                    uint8_t dlpf_cfg)
{
    hs_itg3200_result_t r;
    hs_i2c_status_t s;
    dev->bus = bus;
    dev->addr = addr;
    dev->who_am_i = 0;
    dev->last_bus = HS_I2C_OK;
    s = hs_i2c_read_reg(bus, addr, HS_ITG3200_WHO_AM_I, &dev->who_am_i);
    if (s != HS_I2C_OK) {
        return bus_failed(dev, s);
    }
    /* bits 6:1 hold the address's upper six bits (110100); bit 0 is not defined by the register */
    if ((dev->who_am_i & 0x7Eu) != (HS_ITG3200_ADDR_AD0_LOW & 0x7Eu)) {
        return HS_ITG3200_WRONG_ID;
    }
    r = set(dev, HS_ITG3200_PWR_MGM, HS_ITG3200_CLK_PLL_XGYRO, 0x07u);
    if (r != HS_ITG3200_OK) {
        return r;
    }
    return hs_itg3200_configure(dev, smplrt_div, dlpf_cfg);
}

static int16_t be16(const uint8_t *p)
{
    return (int16_t)(uint16_t)(((uint16_t)p[0] << 8) | p[1]);
}

hs_itg3200_result_t hs_itg3200_read(hs_itg3200_t *dev, int16_t *temp_raw, int16_t gyro_raw[3])
{
    uint8_t raw[8];
    const hs_i2c_status_t s = dev->bus->write_read(dev->bus->ctx, dev->addr, HS_ITG3200_TEMP_OUT_H, raw, sizeof raw);
    if (s != HS_I2C_OK) {
        return bus_failed(dev, s);
    }
    *temp_raw = be16(&raw[0]);
    gyro_raw[0] = be16(&raw[2]);
    gyro_raw[1] = be16(&raw[4]);
    gyro_raw[2] = be16(&raw[6]);
    return HS_ITG3200_OK;
}
