/*
 * The ITG-3200 and ADXL345 register models (sensor_models.c) at the paper board's addresses, as a shared
 * library for the LPC1768 emulator (hilstation/emu/): the same models the driver tests and the QEMU board
 * read, called through ctypes one transfer at a time. The emulator's I2C1 model turns the controller's
 * register writes into these transfers; what the parts measure is set per sample from the sensor feed.
 */
#include <stdlib.h>
#include <string.h>

#include "hs_adxl345.h"
#include "hs_itg3200.h"
#include "sensor_models.h"

typedef struct {
    sensor_model_t gyro, accel;
    fake_bus_t wire;
    hs_i2c_bus_t bus;
} hs_bench_bus_t;

/* Both parts at the paper board's addresses (ITG-3200 AD0 high, ADXL345 ALT low). */
hs_bench_bus_t *hs_bench_bus_new(void)
{
    hs_bench_bus_t *b = calloc(1u, sizeof *b);
    if (b == NULL) {
        return NULL;
    }
    model_itg3200(&b->gyro, HS_ITG3200_ADDR_AD0_HIGH);
    model_adxl345(&b->accel, HS_ADXL345_ADDR_ALT_LOW);
    b->wire.models[0] = &b->gyro;
    b->wire.models[1] = &b->accel;
    b->wire.n = 2u;
    b->bus = fake_bus(&b->wire);
    return b;
}

void hs_bench_bus_free(hs_bench_bus_t *b)
{
    free(b);
}

/* What the parts measure now: counts as correctly configured parts report them. */
void hs_bench_bus_measure(hs_bench_bus_t *b, const int16_t gyro[3], const int16_t accel[3], int16_t temp_raw)
{
    memcpy(b->gyro.axes, gyro, sizeof b->gyro.axes);
    memcpy(b->accel.axes, accel, sizeof b->accel.axes);
    b->gyro.temp_raw = temp_raw;
}

int hs_bench_bus_write(hs_bench_bus_t *b, uint8_t addr, const uint8_t *data, size_t n)
{
    return (int)b->bus.write(b->bus.ctx, addr, data, n);
}

int hs_bench_bus_write_read(hs_bench_bus_t *b, uint8_t addr, uint8_t reg, uint8_t *dst, size_t n)
{
    return (int)b->bus.write_read(b->bus.ctx, addr, reg, dst, n);
}

static sensor_model_t *part_at(hs_bench_bus_t *b, uint8_t addr)
{
    if (b->gyro.addr == addr) {
        return &b->gyro;
    }
    return b->accel.addr == addr ? &b->accel : NULL;
}

/* 1 when a part answers addr (present, not made absent). */
int hs_bench_bus_answers(hs_bench_bus_t *b, uint8_t addr)
{
    const sensor_model_t *m = part_at(b, addr);
    return m != NULL && !m->absent;
}

/* 1 when the part at addr refuses written data bytes. */
int hs_bench_bus_nacks_data(hs_bench_bus_t *b, uint8_t addr)
{
    const sensor_model_t *m = part_at(b, addr);
    return m != NULL && m->nack_writes;
}

/* Faults of the part at addr: absent (NACK of its address), NACK of written data. -1: no such part. */
int hs_bench_bus_fault(hs_bench_bus_t *b, uint8_t addr, int absent, int nack_writes)
{
    sensor_model_t *m = part_at(b, addr);
    if (m == NULL) {
        return -1;
    }
    m->absent = absent;
    m->nack_writes = nack_writes;
    return 0;
}

/* Writes to read-only or missing registers, both parts. */
unsigned hs_bench_bus_illegal_writes(const hs_bench_bus_t *b)
{
    return b->gyro.illegal_writes + b->accel.illegal_writes;
}
