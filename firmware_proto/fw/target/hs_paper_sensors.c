/* The paper board's ITG-3200 and ADXL345 on one I2C bus as the core's sensor HAL; see hs_paper_sensors.h. */
#include "hs_paper_sensors.h"

#include "hs_adxl345.h"
#include "hs_itg3200.h"

static hs_itg3200_t gyro_dev;
static hs_adxl345_t accel_dev;
static bool gyro_ok;

bool hs_paper_sensors_init(const hs_i2c_bus_t *bus, hs_hal_sensor_ids_t *ids)
{
    bool accel_ok;
    /* the core configures the rate and DLPF right after (hs_hal_sensors_configure): start at its defaults */
    gyro_ok = hs_itg3200_init(&gyro_dev, bus, HS_ITG3200_ADDR_AD0_HIGH, 9u, 3u) == HS_ITG3200_OK ||
              hs_itg3200_init(&gyro_dev, bus, HS_ITG3200_ADDR_AD0_LOW, 9u, 3u) == HS_ITG3200_OK;
    accel_ok = hs_adxl345_init(&accel_dev, bus, HS_ADXL345_ADDR_ALT_LOW, HS_ADXL345_RATE_100HZ) == HS_ADXL345_OK ||
               hs_adxl345_init(&accel_dev, bus, HS_ADXL345_ADDR_ALT_HIGH, HS_ADXL345_RATE_100HZ) == HS_ADXL345_OK;
    ids->gyro_chip_id = gyro_dev.who_am_i;
    ids->accel_chip_id = accel_dev.devid;
    return gyro_ok && accel_ok;
}

void hs_paper_sensors_configure(uint32_t divider, uint32_t gyro_dlpf_cfg)
{
    /* ITG-3200: 1 kHz internal rate (DLPF on) / (SMPLRT_DIV + 1) = the core's read rate */
    if (gyro_ok && divider >= 1u && divider <= 256u && gyro_dlpf_cfg <= 6u) {
        gyro_ok = hs_itg3200_configure(&gyro_dev, (uint8_t)(divider - 1u), (uint8_t)gyro_dlpf_cfg) == HS_ITG3200_OK;
    }
}

unsigned hs_paper_sensors_read(int16_t gyro[3], int16_t accel[3], int16_t *temp)
{
    unsigned failed = 0u;
    /* a part that failed is tried again every read: a loose wire that comes back is used again */
    if (hs_itg3200_read(&gyro_dev, temp, gyro) != HS_ITG3200_OK) {
        failed |= HS_HAL_GYRO_FAILED;
    }
    if (hs_adxl345_read(&accel_dev, accel) != HS_ADXL345_OK) {
        failed |= HS_HAL_ACCEL_FAILED;
    }
    return failed;
}
