/*
 * Register-level models of the ITG-3200 and the ADXL345 on a fake I2C bus: what the driver tests
 * (tests/test_drivers.c) run the drivers against, and the sensors of the emulated board (QEMU's mps2-an385,
 * fw/target/mps2_hal.c), where the drivers read each recorded sample through them.
 *
 * Each model holds its part's register map: which registers exist, which may be written, the reset values,
 * auto-increment on burst reads, and the data registers' byte order (ITG-3200 big-endian, ADXL345
 * little-endian). Data only reads back as the loaded sample when the part is configured the way the
 * drivers promise (ITG-3200: FS_SEL = 3; ADXL345: measure mode, full resolution), so a driver that forgets
 * a register reads wrong values. Faults: an absent part (address NACK), a part holding the bus (timeout),
 * NACK on a written byte. A write to a register that is read-only or does not exist is counted, never
 * silently taken.
 */
#ifndef SENSOR_MODELS_H
#define SENSOR_MODELS_H

#include <stddef.h>
#include <stdint.h>

#include "hs_i2c.h"

typedef enum { MODEL_ITG3200, MODEL_ADXL345 } model_kind_t;

typedef struct {
    model_kind_t kind;
    uint8_t addr;
    uint8_t regs[256];
    uint8_t pointer;
    int absent;              /* NACK the address */
    int hold_bus;            /* every transfer times out */
    int nack_writes;         /* NACK the data byte of every register write */
    unsigned illegal_writes; /* writes to read-only or missing registers */
    unsigned writes;
    uint8_t log_reg[64];     /* the registers written, in order */
    /* the sample the part has measured: counts as a correctly configured part reports them */
    int16_t temp_raw;
    int16_t axes[3];
} sensor_model_t;

typedef struct {
    sensor_model_t *models[4];
    size_t n;
    unsigned transfers;
} fake_bus_t;

void model_itg3200(sensor_model_t *m, uint8_t addr);
void model_adxl345(sensor_model_t *m, uint8_t addr);

/* A bus with these models on it; the hs_i2c_bus_t the drivers are given. */
hs_i2c_bus_t fake_bus(fake_bus_t *bus);

#endif /* SENSOR_MODELS_H */
