#include "sensor_models.h"

#include <string.h>

#include "hs_adxl345.h"
#include "hs_itg3200.h"

/* Which registers exist and which the host may write, per part (datasheet register maps). */
static int itg_exists(uint8_t r) { return r == 0x00u || (r >= 0x15u && r <= 0x17u) || (r >= 0x1Au && r <= 0x22u) || r == 0x3Eu; }
static int itg_writable(uint8_t r) { return r == 0x00u || (r >= 0x15u && r <= 0x17u) || r == 0x3Eu; }
static int adxl_exists(uint8_t r) { return r == 0x00u || (r >= 0x1Du && r <= 0x39u); }
static int adxl_writable(uint8_t r) { return (r >= 0x1Du && r <= 0x2Au) || (r >= 0x2Cu && r <= 0x2Fu) || r == 0x31u || r == 0x38u; }

void model_itg3200(sensor_model_t *m, uint8_t addr)
{
    memset(m, 0, sizeof *m);
    m->kind = MODEL_ITG3200;
    m->addr = addr;
    m->regs[HS_ITG3200_WHO_AM_I] = addr; /* bits 6:1 = 110100, bit 0 = AD0 */
}

void model_adxl345(sensor_model_t *m, uint8_t addr)
{
    memset(m, 0, sizeof *m);
    m->kind = MODEL_ADXL345;
    m->addr = addr;
    m->regs[HS_ADXL345_DEVID] = HS_ADXL345_DEVID_VALUE;
    m->regs[HS_ADXL345_BW_RATE] = 0x0Au;
}

/* The data registers as the part shows them now: the sample only when configured as the drivers promise. */
static void refresh(sensor_model_t *m)
{
    if (m->kind == MODEL_ITG3200) {
        const int configured = (m->regs[HS_ITG3200_DLPF_FS] & 0x18u) == 0x18u; /* FS_SEL = 3 */
        const int16_t v[4] = {m->temp_raw, m->axes[0], m->axes[1], m->axes[2]};
        for (int i = 0; i < 4; i++) {
            const uint16_t u = configured ? (uint16_t)v[i] : 0x5A5Au;
            m->regs[0x1B + 2 * i] = (uint8_t)(u >> 8); /* big-endian */
            m->regs[0x1C + 2 * i] = (uint8_t)(u & 0xFFu);
        }
        return;
    }
    {
        const int measuring = (m->regs[HS_ADXL345_POWER_CTL] & HS_ADXL345_MEASURE) != 0;
        const int full_res_16g = m->regs[HS_ADXL345_DATA_FORMAT] == HS_ADXL345_FULL_RES_16G;
        for (int i = 0; i < 3; i++) {
            /* 10-bit mode at +-2 g would report the same counts only for small values: show it as wrong */
            int16_t shown = 0;
            if (measuring) {
                shown = (int16_t)(full_res_16g ? m->axes[i] : m->axes[i] / 2);
            }
            const uint16_t u = (uint16_t)shown;
            m->regs[0x32 + 2 * i] = (uint8_t)(u & 0xFFu); /* little-endian */
            m->regs[0x33 + 2 * i] = (uint8_t)(u >> 8);
        }
    }
}

static sensor_model_t *find(fake_bus_t *bus, uint8_t addr)
{
    for (size_t i = 0; i < bus->n; i++) {
        if (bus->models[i]->addr == addr && !bus->models[i]->absent) {
            return bus->models[i];
        }
    }
    return NULL;
}

static int held(const fake_bus_t *bus)
{
    for (size_t i = 0; i < bus->n; i++) {
        if (bus->models[i]->hold_bus) {
            return 1;
        }
    }
    return 0;
}

/* The start of every transfer: counted, then the bus held or the address unanswered; else the part. */
static hs_i2c_status_t address(fake_bus_t *bus, uint8_t addr, sensor_model_t **m)
{
    bus->transfers++;
    if (held(bus)) {
        return HS_I2C_TIMEOUT;
    }
    *m = find(bus, addr);
    return *m == NULL ? HS_I2C_NACK_ADDR : HS_I2C_OK;
}

static hs_i2c_status_t bus_write(void *ctx, uint8_t addr, const uint8_t *data, size_t n)
{
    sensor_model_t *m = NULL;
    const hs_i2c_status_t s = address(ctx, addr, &m);
    if (s != HS_I2C_OK) {
        return s;
    }
    if (n == 0) {
        return HS_I2C_OK;
    }
    m->pointer = data[0];
    for (size_t i = 1; i < n; i++) { /* each further byte is written at the pointer, which then advances */
        const uint8_t r = m->pointer;
        const int writable = m->kind == MODEL_ITG3200 ? itg_writable(r) : adxl_writable(r);
        if (m->nack_writes) {
            return HS_I2C_NACK_DATA;
        }
        if (!writable) {
            m->illegal_writes++;
        } else {
            m->regs[r] = data[i];
            if (m->writes < sizeof m->log_reg) {
                m->log_reg[m->writes] = r;
            }
            m->writes++;
        }
        m->pointer = (uint8_t)(m->pointer + 1u);
    }
    return HS_I2C_OK;
}

static hs_i2c_status_t bus_write_read(void *ctx, uint8_t addr, uint8_t reg, uint8_t *dst, size_t n)
{
    sensor_model_t *m = NULL;
    const hs_i2c_status_t s = address(ctx, addr, &m);
    if (s != HS_I2C_OK) {
        return s;
    }
    refresh(m);
    m->pointer = reg;
    for (size_t i = 0; i < n; i++) { /* auto-increment: both parts advance the pointer on a burst read */
        const uint8_t r = m->pointer;
        const int exists = m->kind == MODEL_ITG3200 ? itg_exists(r) : adxl_exists(r);
        dst[i] = exists ? m->regs[r] : 0u;
        m->pointer = (uint8_t)(m->pointer + 1u);
    }
    return HS_I2C_OK;
}

hs_i2c_bus_t fake_bus(fake_bus_t *bus)
{
    hs_i2c_bus_t out;
    out.write = bus_write;
    out.write_read = bus_write_read;
    out.ctx = bus;
    return out;
}
