/*
 * hilstation firmware: the hardware the core needs, behind a handful of functions.
 *
 * The core (hs_fw.c, hs_store.c) calls these; a port supplies them: fw/target/lpc1768_hal.c for the
 * mbed LPC1768, fw/host/hs_fw_host.c for the Linux pty device. Time is not here: the caller passes the
 * current time into every hs_fw_* call (see hs_fw.h), so the core stays testable and has no clock of its
 * own. None of these may block for long except the flash functions, which stall the CPU on a real part
 * (the core accounts for that, see HS_FW_SAVE_STALL_US).
 */
#ifndef HS_HAL_H
#define HS_HAL_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* Flash: two sectors ("slots") of this many bytes each; erased bytes read 0xFF. */
#define HS_HAL_FLASH_SLOTS 2u
#define HS_HAL_FLASH_SECTOR_BYTES 4096u
/* Programming happens in pages of this size (the LPC1768 IAP "copy RAM to flash" minimum). */
#define HS_HAL_FLASH_PAGE_BYTES 256u

/* hs_hal_read_sensors() result bits. */
#define HS_HAL_GYRO_FAILED 1u  /* the gyro did not answer: its values are not valid */
#define HS_HAL_ACCEL_FAILED 2u /* the accelerometer did not answer */
#define HS_HAL_NO_SAMPLE 4u    /* there is no sample at all (host build: the sensor stream ended) */

/* Identities read from the sensors at boot (DEVICE_INFO gyro_chip_id / accel_chip_id). */
typedef struct {
    uint8_t gyro_chip_id;  /* ITG-3200 WHO_AM_I: 0x68 or 0x69 */
    uint8_t accel_chip_id; /* ADXL345 DEVID: 0xE5 */
} hs_hal_sensor_ids_t;

/*
 * Non-blocking UART transmit: accepts up to len bytes, returns how many it took (0 when the UART's
 * FIFO or the host's buffer is full). The core keeps what was not taken in its transmit ring.
 */
size_t hs_hal_uart_write(const uint8_t *data, size_t len);

/* Probes and configures both sensors at boot. False if either failed (STATUS shows SENSOR_ERROR). */
bool hs_hal_sensors_init(hs_hal_sensor_ids_t *ids);

/*
 * Applies the sensor-side parameters between two samples: the read period (base 1000 Hz divided by
 * divider, 1..100) and the ITG-3200 DLPF_CFG register (0..6). Called at boot and whenever one changes.
 */
void hs_hal_sensors_configure(uint32_t divider, uint32_t gyro_dlpf_cfg);

/*
 * Reads one sample: raw gyro x, y, z (ITG-3200 counts), accelerometer x, y, z (ADXL345 counts) and
 * the gyro die temperature (raw). Returns 0 or HS_HAL_* failure bits; the values of a failed sensor
 * are ignored (the core repeats the previous ones and marks the sample stale).
 */
unsigned hs_hal_read_sensors(int16_t gyro[3], int16_t accel[3], int16_t *temp);

/* Reads len bytes at offset of a slot's sector. False on a hardware error. */
bool hs_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *dst, size_t len);

/* Erases a slot's sector to 0xFF. False on a hardware error. */
bool hs_hal_flash_erase(uint8_t slot);

/* Programs len bytes (a multiple of HS_HAL_FLASH_PAGE_BYTES, offset page-aligned) into an erased
 * sector. False on a hardware error. A power cut may leave any prefix of the bytes written. */
bool hs_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *src, size_t len);

/*
 * DEVICE_INFO.boot_id (PROTOCOL.md 6.4): never 0, and different from the previous boot's, so a host can tell
 * a reply of the new boot from one of the old. hs_fw_init calls it once per boot. Cortex-M3 boards keep it
 * in RAM that no reset clears (fw/target/cm3_boot_id.c); the host build counts in its process.
 */
uint32_t hs_hal_boot_id(void);

/* The board's 16-byte unique id (LPC1768: the IAP serial number, 4 words little-endian). */
void hs_hal_device_uid(uint8_t uid[16]);

/*
 * Resets the MCU. On hardware it does not return. A host build may return: the core then re-initialises
 * itself as a reset would (volatile state lost, flash kept).
 */
void hs_hal_reboot(void);

#endif /* HS_HAL_H */
