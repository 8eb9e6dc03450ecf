/*
 * hilstation firmware HAL for QEMU's mps2-an385: the core's hardware as an emulated board offers it.
 *
 * - UART0 (CMSDK, one byte of buffer) carries the protocol: QEMU connects it to a pty or socket.
 * - The sensors are the ITG-3200 and ADXL345 drivers (fw/drivers/, as on the LPC1768) reading register-level
 *   models of both parts (fw/models/) at the paper board's addresses. What the models measure comes from a
 *   file of `hilstation sensor-feed` records, read through semihosting: 7 little-endian int16 (gyro x y z,
 *   accel x y z, temperature raw), one per produced sample, rewound at its end, as hs_fw_host --sensors
 *   reads them. Without a file: a level board at rest (accel 0 0 256). So the drivers' identity checks,
 *   configuration, burst reads and byte order run on the ARM binary too; only the I2C wire is not there.
 * - Flash: the two 4096-byte slots are the LPC1768's sectors 14 and 15 (0xE000, 0xF000), here in SSRAM1,
 *   outside the loaded image, so a reset (REBOOT, the watchdog) keeps them as flash would; programming can
 *   only clear bits, as on NOR flash, and has the LPC1768 IAP's size and alignment rules. They start erased
 *   (0xFF) when QEMU starts: a power cycle of the emulator is a board with blank flash.
 */
#include <string.h>

#include "hs_adxl345.h"
#include "hs_hal.h"
#include "hs_itg3200.h"
#include "hs_paper_sensors.h"
#include "mps2.h"
#include "semihost.h"
#include "sensor_models.h"

#define RECORD_BYTES 14u
#define FEED_RECORDS 128u /* records read per semihosting call */
#define SLOT_ADDR(slot) (0x0000E000u + (uint32_t)(slot) * HS_HAL_FLASH_SECTOR_BYTES)
#define FLASH_MARK (*(volatile uint32_t *)0x00010000u) /* just past the slots, outside the image */
#define FLASH_MARK_VALUE 0x48534D32u                    /* "HSM2": the slots were erased once */

size_t hs_hal_uart_write(const uint8_t *data, size_t len)
{
    if (len == 0u || (UART0_STATE & UART_STATE_TXFULL) != 0u) {
        return 0u; /* still sending: the transmit interrupt comes back for the rest */
    }
    UART0_DATA = data[0];
    return 1u;
}

/* -- sensors ------------------------------------------------------------------------------------ */

static struct {
    int32_t handle; /* -1: no file, a level board */
    uint8_t buf[FEED_RECORDS * RECORD_BYTES];
    uint32_t len, pos;
} feed = {-1, {0}, 0u, 0u};

static void feed_fail(const char *why)
{
    semihost_write0("hs_fw_mps2: --sensors ");
    semihost_write0(mps2_options.sensors);
    semihost_write0(": ");
    semihost_write0(why);
    semihost_write0("\n");
    semihost_exit(1u);
}

void mps2_feed_open(void)
{
    int32_t len;
    feed.handle = -1;
    feed.len = feed.pos = 0u;
    if (mps2_options.sensors == NULL) {
        return;
    }
    feed.handle = semihost_open_read(mps2_options.sensors);
    if (feed.handle < 0) {
        feed_fail("cannot open it");
    }
    len = semihost_flen(feed.handle);
    if (len <= 0 || (uint32_t)len % RECORD_BYTES != 0u) {
        feed_fail("not a whole number of 14-byte records");
    }
}

static int16_t le16(const uint8_t *p)
{
    return (int16_t)(uint16_t)((uint32_t)p[0] | ((uint32_t)p[1] << 8));
}

static sensor_model_t gyro_part, accel_part;
static fake_bus_t wire;
static hs_i2c_bus_t bus;

bool hs_hal_sensors_init(hs_hal_sensor_ids_t *ids)
{
    mps2_feed_open();
    model_itg3200(&gyro_part, HS_ITG3200_ADDR_AD0_HIGH); /* the paper board's addresses */
    model_adxl345(&accel_part, HS_ADXL345_ADDR_ALT_LOW);
    wire.models[0] = &gyro_part;
    wire.models[1] = &accel_part;
    wire.n = 2u;
    bus = fake_bus(&wire);
    return hs_paper_sensors_init(&bus, ids);
}

void hs_hal_sensors_configure(uint32_t divider, uint32_t gyro_dlpf_cfg)
{
    hs_paper_sensors_configure(divider, gyro_dlpf_cfg);
}

/* The next record, as the parts would measure it; false when the feed has no more. */
static bool next_record(int16_t gyro[3], int16_t accel[3], int16_t *temp)
{
    const uint8_t *r;
    unsigned i;
    if (feed.handle < 0) {
        gyro[0] = gyro[1] = gyro[2] = 0;
        accel[0] = accel[1] = 0;
        accel[2] = 256;
        *temp = -16000;
        return true;
    }
    if (feed.pos + RECORD_BYTES > feed.len) {
        int32_t n = semihost_read(feed.handle, feed.buf, sizeof feed.buf);
        if (n == 0 && semihost_seek(feed.handle, 0u) == 0) { /* the end: from the start again */
            n = semihost_read(feed.handle, feed.buf, sizeof feed.buf);
        }
        if (n < (int32_t)RECORD_BYTES) {
            return false;
        }
        feed.len = (uint32_t)n - (uint32_t)n % RECORD_BYTES;
        feed.pos = 0u;
    }
    r = &feed.buf[feed.pos];
    feed.pos += RECORD_BYTES;
    for (i = 0; i < 3u; ++i) {
        gyro[i] = le16(&r[2u * i]);
        accel[i] = le16(&r[6u + 2u * i]);
    }
    *temp = le16(&r[12]);
    return true;
}

unsigned hs_hal_read_sensors(int16_t gyro[3], int16_t accel[3], int16_t *temp)
{
    if (!next_record(gyro_part.axes, accel_part.axes, &gyro_part.temp_raw)) {
        return HS_HAL_NO_SAMPLE;
    }
    return hs_paper_sensors_read(gyro, accel, temp);
}

/* -- flash -------------------------------------------------------------------------------------- */

static void slots_erase_at_power_on(void)
{
    if (FLASH_MARK != FLASH_MARK_VALUE) {
        memset((void *)SLOT_ADDR(0), 0xFF, HS_HAL_FLASH_SLOTS * HS_HAL_FLASH_SECTOR_BYTES);
        FLASH_MARK = FLASH_MARK_VALUE;
    }
}

bool hs_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *dst, size_t len)
{
    slots_erase_at_power_on();
    if (slot >= HS_HAL_FLASH_SLOTS || offset > HS_HAL_FLASH_SECTOR_BYTES || len > HS_HAL_FLASH_SECTOR_BYTES - offset) {
        return false;
    }
    memcpy(dst, (const void *)(SLOT_ADDR(slot) + offset), len);
    return true;
}

bool hs_hal_flash_erase(uint8_t slot)
{
    slots_erase_at_power_on();
    if (slot >= HS_HAL_FLASH_SLOTS) {
        return false;
    }
    memset((void *)SLOT_ADDR(slot), 0xFF, HS_HAL_FLASH_SECTOR_BYTES);
    return true;
}

bool hs_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *src, size_t len)
{
    volatile uint8_t *dst = (volatile uint8_t *)(SLOT_ADDR(slot) + offset);
    size_t i;
    slots_erase_at_power_on();
    /* the LPC1768 IAP's rules: 256, 512, 1024 or 4096 bytes, page-aligned, from word-aligned RAM */
    if (slot >= HS_HAL_FLASH_SLOTS || (len != 256u && len != 512u && len != 1024u && len != 4096u) ||
        offset % HS_HAL_FLASH_PAGE_BYTES != 0u || offset + len > HS_HAL_FLASH_SECTOR_BYTES || ((uintptr_t)src & 3u) != 0u) {
        return false;
    }
    for (i = 0; i < len; ++i) {
        dst[i] = (uint8_t)(dst[i] & src[i]); /* NOR flash: programming clears bits, only erasing sets them */
    }
    return true;
}

void hs_hal_device_uid(uint8_t uid[16])
{
    memcpy(uid, mps2_options.uid, 16u);
}

void hs_hal_reboot(void)
{
    cm3_system_reset(); /* QEMU resets the machine: the image is loaded again, SSRAM (the slots) is kept */
}
