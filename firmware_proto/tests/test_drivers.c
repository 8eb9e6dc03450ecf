/*
 * The ITG-3200 and ADXL345 drivers against register-level models of both parts (sensor_models.c):
 * configuration registers, byte order, scaling, both I2C addresses, and every bus fault ending in a result
 * code, never a hang. Prints one line per check group; exits non-zero on the first failure.
 */
#include <stdio.h>
#include <stdlib.h>

#include "hs_adxl345.h"
#include "hs_itg3200.h"
#include "sensor_models.h"

static unsigned checks;

#define CHECK(cond)                                                                     \
    do {                                                                                \
        checks++;                                                                       \
        if (!(cond)) {                                                                  \
            fprintf(stderr, "%s:%d: check failed: %s\n", __FILE__, __LINE__, #cond);    \
            exit(1);                                                                    \
        }                                                                               \
    } while (0)

static void itg3200_configures_and_reads_big_endian_counts(uint8_t addr)
{
    sensor_model_t gyro;
    fake_bus_t bus = {{&gyro}, 1, 0};
    hs_i2c_bus_t i2c = fake_bus(&bus);
    hs_itg3200_t dev;
    int16_t temp = 0, rate[3] = {0, 0, 0};
    model_itg3200(&gyro, addr);
    gyro.temp_raw = -13200; /* 35 degC */
    gyro.axes[0] = -1234;
    gyro.axes[1] = 32767;
    gyro.axes[2] = -32768;
    CHECK(hs_itg3200_init(&dev, &i2c, addr, 9, 3) == HS_ITG3200_OK);
    CHECK(dev.who_am_i == addr);
    CHECK((gyro.regs[HS_ITG3200_PWR_MGM] & 0x07u) == HS_ITG3200_CLK_PLL_XGYRO);
    CHECK(gyro.regs[HS_ITG3200_SMPLRT_DIV] == 9u);
    CHECK(gyro.regs[HS_ITG3200_DLPF_FS] == (HS_ITG3200_FS_SEL_2000DPS | 3u));
    CHECK(gyro.illegal_writes == 0);
    CHECK(hs_itg3200_read(&dev, &temp, rate) == HS_ITG3200_OK);
    CHECK(temp == -13200 && rate[0] == -1234 && rate[1] == 32767 && rate[2] == -32768);
    /* 1000 deg/s is 14375 counts at FS_SEL = 3 */
    gyro.axes[0] = 14375;
    CHECK(hs_itg3200_read(&dev, &temp, rate) == HS_ITG3200_OK);
    CHECK((float)rate[0] / HS_ITG3200_LSB_PER_DPS == 1000.0f);
    CHECK(hs_itg3200_configure(&dev, 0, 6) == HS_ITG3200_OK);
    CHECK(gyro.regs[HS_ITG3200_SMPLRT_DIV] == 0u && gyro.regs[HS_ITG3200_DLPF_FS] == 0x1Eu);
    CHECK(hs_itg3200_configure(&dev, 0, 7) == HS_ITG3200_BAD_ARG);
}

static void adxl345_configures_in_standby_and_reads_little_endian_counts(uint8_t addr)
{
    sensor_model_t accel;
    fake_bus_t bus = {{&accel}, 1, 0};
    hs_i2c_bus_t i2c = fake_bus(&bus);
    hs_adxl345_t dev;
    int16_t a[3] = {0, 0, 0};
    model_adxl345(&accel, addr);
    accel.axes[0] = 256; /* 1 g */
    accel.axes[1] = -256;
    accel.axes[2] = -4096; /* -16 g, the end of the 13-bit full-resolution range */
    CHECK(hs_adxl345_init(&dev, &i2c, addr, HS_ADXL345_RATE_100HZ) == HS_ADXL345_OK);
    CHECK(dev.devid == HS_ADXL345_DEVID_VALUE);
    CHECK(accel.regs[HS_ADXL345_DATA_FORMAT] == HS_ADXL345_FULL_RES_16G);
    CHECK(accel.regs[HS_ADXL345_BW_RATE] == HS_ADXL345_RATE_100HZ);
    CHECK(accel.regs[HS_ADXL345_POWER_CTL] == HS_ADXL345_MEASURE);
    CHECK(accel.writes == 4 && accel.log_reg[0] == HS_ADXL345_POWER_CTL && accel.log_reg[3] == HS_ADXL345_POWER_CTL);
    CHECK(accel.illegal_writes == 0);
    CHECK(hs_adxl345_read(&dev, a) == HS_ADXL345_OK);
    CHECK(a[0] == 256 && a[1] == -256 && a[2] == -4096);
    CHECK((float)a[0] / HS_ADXL345_LSB_PER_G == 1.0f);
    accel.axes[0] = 0x0102; /* the two bytes differ: a swapped order reads 0x0201 */
    CHECK(hs_adxl345_read(&dev, a) == HS_ADXL345_OK && a[0] == 0x0102);
    CHECK(hs_adxl345_init(&dev, &i2c, addr, 0x10) == HS_ADXL345_BAD_ARG);
}

static void both_on_one_bus_at_the_other_addresses(void)
{
    sensor_model_t gyro, accel;
    fake_bus_t bus = {{&gyro, &accel}, 2, 0};
    hs_i2c_bus_t i2c = fake_bus(&bus);
    hs_itg3200_t g;
    hs_adxl345_t x;
    model_itg3200(&gyro, HS_ITG3200_ADDR_AD0_HIGH);
    model_adxl345(&accel, HS_ADXL345_ADDR_ALT_HIGH);
    /* the wrong address of each part: nobody answers */
    CHECK(hs_itg3200_init(&g, &i2c, HS_ITG3200_ADDR_AD0_LOW, 9, 3) == HS_ITG3200_BUS && g.last_bus == HS_I2C_NACK_ADDR);
    CHECK(hs_adxl345_init(&x, &i2c, HS_ADXL345_ADDR_ALT_LOW, 0x0A) == HS_ADXL345_BUS && x.last_bus == HS_I2C_NACK_ADDR);
    CHECK(hs_itg3200_init(&g, &i2c, HS_ITG3200_ADDR_AD0_HIGH, 9, 3) == HS_ITG3200_OK);
    CHECK(hs_adxl345_init(&x, &i2c, HS_ADXL345_ADDR_ALT_HIGH, 0x0A) == HS_ADXL345_OK);
    CHECK(gyro.illegal_writes == 0 && accel.illegal_writes == 0);
}

static void faults_end_in_a_result_never_a_hang(void)
{
    sensor_model_t gyro, accel;
    fake_bus_t bus = {{&gyro, &accel}, 2, 0};
    hs_i2c_bus_t i2c = fake_bus(&bus);
    hs_itg3200_t g;
    hs_adxl345_t x;
    int16_t t, v[3];
    model_itg3200(&gyro, HS_ITG3200_ADDR_AD0_LOW);
    model_adxl345(&accel, HS_ADXL345_ADDR_ALT_LOW);
    /* a part that answers with another identity */
    gyro.regs[HS_ITG3200_WHO_AM_I] = 0x00u;
    CHECK(hs_itg3200_init(&g, &i2c, HS_ITG3200_ADDR_AD0_LOW, 9, 3) == HS_ITG3200_WRONG_ID);
    accel.regs[HS_ADXL345_DEVID] = 0x00u;
    CHECK(hs_adxl345_init(&x, &i2c, HS_ADXL345_ADDR_ALT_LOW, 0x0A) == HS_ADXL345_WRONG_ID);
    CHECK(gyro.writes == 0 && accel.writes == 0); /* nothing is written to a part that is not ours */
    model_itg3200(&gyro, HS_ITG3200_ADDR_AD0_LOW);
    model_adxl345(&accel, HS_ADXL345_ADDR_ALT_LOW);
    /* a part that NACKs what it is sent */
    gyro.nack_writes = 1;
    CHECK(hs_itg3200_init(&g, &i2c, HS_ITG3200_ADDR_AD0_LOW, 9, 3) == HS_ITG3200_BUS && g.last_bus == HS_I2C_NACK_DATA);
    gyro.nack_writes = 0;
    CHECK(hs_itg3200_init(&g, &i2c, HS_ITG3200_ADDR_AD0_LOW, 9, 3) == HS_ITG3200_OK);
    CHECK(hs_adxl345_init(&x, &i2c, HS_ADXL345_ADDR_ALT_LOW, 0x0A) == HS_ADXL345_OK);
    /* a part holding the bus: every transfer ends in the port's timeout, and the drivers say so */
    accel.hold_bus = 1;
    bus.transfers = 0;
    CHECK(hs_itg3200_read(&g, &t, v) == HS_ITG3200_BUS && g.last_bus == HS_I2C_TIMEOUT);
    CHECK(hs_adxl345_read(&x, v) == HS_ADXL345_BUS && x.last_bus == HS_I2C_TIMEOUT);
    CHECK(bus.transfers == 2); /* one attempt each: retrying is the caller's decision */
    accel.hold_bus = 0;
    CHECK(hs_itg3200_read(&g, &t, v) == HS_ITG3200_OK && hs_adxl345_read(&x, v) == HS_ADXL345_OK);
    /* a part that lost power (absent) in the middle of a run */
    gyro.absent = 1;
    CHECK(hs_itg3200_read(&g, &t, v) == HS_ITG3200_BUS && g.last_bus == HS_I2C_NACK_ADDR);
}

int main(void)
{
    itg3200_configures_and_reads_big_endian_counts(HS_ITG3200_ADDR_AD0_LOW);
    itg3200_configures_and_reads_big_endian_counts(HS_ITG3200_ADDR_AD0_HIGH);
    printf("drivers: ITG-3200 at 0x68 and 0x69: PLL clock, FS_SEL 3, divider, DLPF, big-endian burst: ok\n");
    adxl345_configures_in_standby_and_reads_little_endian_counts(HS_ADXL345_ADDR_ALT_LOW);
    adxl345_configures_in_standby_and_reads_little_endian_counts(HS_ADXL345_ADDR_ALT_HIGH);
    printf("drivers: ADXL345 at 0x53 and 0x1D: full resolution +-16 g, 100 Hz, measure last, little-endian: ok\n");
    both_on_one_bus_at_the_other_addresses();
    faults_end_in_a_result_never_a_hang();
    printf("drivers: wrong address, wrong identity, NACK, a held bus, a part gone: a result code each: ok\n");
    printf("drivers: %u checks passed\n", checks);
    return 0;
}
