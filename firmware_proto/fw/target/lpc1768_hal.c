/*
 * hilstation firmware HAL for the mbed LPC1768 (Cortex-M3, 100 MHz, 512 KiB flash, 32 KiB RAM).
 *
 * Register addresses and IAP commands are the LPC17xx user manual's (UM10360); the sensors are read by
 * fw/drivers/ over lpc1768_i2c.c, the clocks, UART interrupts, timer and watchdog are lpc1768_board.c's.
 * Flash slots are the 4 KiB sectors 14 and 15 (0xE000, 0xF000); the linker script keeps code below them.
 */
#include "hs_hal.h"

#include <string.h>

#include "cm3.h"
#include "hs_paper_sensors.h"
#include "lpc1768_board.h"
#include "lpc1768_i2c.h"

/* -- registers (UM10360) ------------------------------------------------------------------------ */
#define U0THR REG32(0x4000C000u) /* UART0 transmit holding register */
#define U0LSR REG32(0x4000C014u) /* UART0 line status */
#define U0LSR_THRE 0x20u         /* transmit FIFO empty */
#define UART_FIFO_BYTES 16u

/* -- IAP (in-application programming) ROM entry ------------------------------------------------- */
#define IAP_ENTRY 0x1FFF1FF1u
#define IAP_PREPARE 50u
#define IAP_COPY_RAM_TO_FLASH 51u
#define IAP_ERASE 52u
#define IAP_READ_SERIAL 58u
#define IAP_CMD_SUCCESS 0u
#define SLOT_SECTOR0 14u
#define SLOT_ADDR(slot) (0x0000E000u + (uint32_t)(slot) * HS_HAL_FLASH_SECTOR_BYTES)

typedef void (*iap_fn_t)(uint32_t *command, uint32_t *result);

static uint32_t iap(uint32_t cmd, uint32_t p1, uint32_t p2, uint32_t p3, uint32_t p4, uint32_t *out)
{
    uint32_t command[5];
    uint32_t result[5] = {0u, 0u, 0u, 0u, 0u};
    iap_fn_t entry = (iap_fn_t)IAP_ENTRY; /* the ROM routine, Thumb address */
    command[0] = cmd;
    command[1] = p1;
    command[2] = p2;
    command[3] = p3;
    command[4] = p4;
    uint32_t primask;
    /* IAP needs interrupts off: the flash (and so the vector table) is not readable while it programs */
    __asm volatile("mrs %0, primask" : "=r"(primask));
    cm3_irq_off();
    entry(command, result);
    if ((primask & 1u) == 0u) {
        cm3_irq_on();
    }
    if (out != NULL) {
        memcpy(out, &result[1], 4u * sizeof(uint32_t));
    }
    return result[0];
}

size_t hs_hal_uart_write(const uint8_t *data, size_t len)
{
    size_t n = 0;
    if ((U0LSR & U0LSR_THRE) == 0u) {
        return 0u; /* FIFO still busy: its THRE interrupt comes back for the rest (lpc1768_board.c) */
    }
    while (n < len && n < UART_FIFO_BYTES) {
        U0THR = data[n++];
    }
    return n;
}

/* -- sensors: ITG-3200 and ADXL345 on I2C1 (mbed p9 SDA, p10 SCL) ----------------------------------- */

bool hs_hal_sensors_init(hs_hal_sensor_ids_t *ids)
{
    lpc1768_i2c_init();
    return hs_paper_sensors_init(&lpc1768_i2c1, ids);
}

void hs_hal_sensors_configure(uint32_t divider, uint32_t gyro_dlpf_cfg)
{
    hs_paper_sensors_configure(divider, gyro_dlpf_cfg);
}

unsigned hs_hal_read_sensors(int16_t gyro[3], int16_t accel[3], int16_t *temp)
{
    return hs_paper_sensors_read(gyro, accel, temp);
}

bool hs_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *dst, size_t len)
{
    if (slot >= HS_HAL_FLASH_SLOTS || offset > HS_HAL_FLASH_SECTOR_BYTES || len > HS_HAL_FLASH_SECTOR_BYTES - offset) {
        return false;
    }
    memcpy(dst, (const void *)(SLOT_ADDR(slot) + offset), len); /* flash is memory-mapped */
    return true;
}

bool hs_hal_flash_erase(uint8_t slot)
{
    uint32_t sector = SLOT_SECTOR0 + slot;
    if (slot >= HS_HAL_FLASH_SLOTS) {
        return false;
    }
    return iap(IAP_PREPARE, sector, sector, 0u, 0u, NULL) == IAP_CMD_SUCCESS &&
           iap(IAP_ERASE, sector, sector, lpc1768_cclk_hz / 1000u, 0u, NULL) == IAP_CMD_SUCCESS;
}

bool hs_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *src, size_t len)
{
    uint32_t sector = SLOT_SECTOR0 + slot;
    /* IAP copies 256, 512, 1024 or 4096 bytes from word-aligned RAM */
    if (slot >= HS_HAL_FLASH_SLOTS || (len != 256u && len != 512u && len != 1024u && len != 4096u) || offset % HS_HAL_FLASH_PAGE_BYTES != 0u ||
        ((uintptr_t)src & 3u) != 0u) {
        return false;
    }
    return iap(IAP_PREPARE, sector, sector, 0u, 0u, NULL) == IAP_CMD_SUCCESS &&
           iap(IAP_COPY_RAM_TO_FLASH, SLOT_ADDR(slot) + offset, (uint32_t)(uintptr_t)src, (uint32_t)len,
               lpc1768_cclk_hz / 1000u,
               NULL) == IAP_CMD_SUCCESS;
}

void hs_hal_device_uid(uint8_t uid[16])
{
    uint32_t words[4] = {0u, 0u, 0u, 0u};
    unsigned i;
    (void)iap(IAP_READ_SERIAL, 0u, 0u, 0u, 0u, words);
    for (i = 0; i < 16u; ++i) {
        uid[i] = (uint8_t)(words[i / 4u] >> (8u * (i % 4u))); /* 4 words, little-endian */
    }
}

void hs_hal_reboot(void)
{
    cm3_system_reset();
}
