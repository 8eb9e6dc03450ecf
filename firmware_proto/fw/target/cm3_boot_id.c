/*
 * DEVICE_INFO.boot_id on a Cortex-M3 board (PROTOCOL.md 6.4), shared by the LPC1768 and MPS2 targets.
 *
 * The id lives in RAM that the reset handler neither copies nor clears (.noinit, below .bss, so the stack
 * paint does not reach it either): a reset that keeps RAM (REBOOT, the watchdog) finds the previous id,
 * checked by its complement, and counts on from it, so two boots in a row never share an id. At power-on
 * the pair does not check, and the id is a CRC of what the RAM words came up holding and of the device uid.
 */
#include <stdint.h>

#include "hs_crc32.h"
#include "cm3.h"
#include "hs_hal.h"

#define BOOT_ID_CHECK 0xB007AB1Eu
#define BOOT_NOISE_WORDS 16u /* SRAM powers up in a pattern that differs from part to part and boot to boot */

static volatile uint32_t boot_words[2 + BOOT_NOISE_WORDS] __attribute__((section(".noinit")));

uint32_t hs_hal_boot_id(void)
{
    uint32_t id;
    if (boot_words[1] == (boot_words[0] ^ BOOT_ID_CHECK) && boot_words[0] != 0u) {
        id = boot_words[0] + 1u;
    } else {
        uint8_t seed[4u * (2u + BOOT_NOISE_WORDS) + 16u];
        unsigned i;
        for (i = 0; i < 2u + BOOT_NOISE_WORDS; ++i) {
            uint32_t w = boot_words[i];
            seed[4u * i] = (uint8_t)w;
            seed[4u * i + 1u] = (uint8_t)(w >> 8);
            seed[4u * i + 2u] = (uint8_t)(w >> 16);
            seed[4u * i + 3u] = (uint8_t)(w >> 24);
        }
        hs_hal_device_uid(&seed[4u * (2u + BOOT_NOISE_WORDS)]);
        id = hs_crc32(0u, seed, sizeof seed);
    }
    if (id == 0u) {
        id = 1u;
    }
    boot_words[0] = id;
    boot_words[1] = id ^ BOOT_ID_CHECK;
    return id;
}

uint32_t cm3_boot_id(void)
{
    return boot_words[0];
}
