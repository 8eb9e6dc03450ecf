/*
 * libFuzzer target: the firmware core's receive path, hs_fw_rx (fw/hs_fw.c), with everything it reaches: the
 * request handler, the reply cache, the parameter table and transactions, SAVE to a flash in RAM, REBOOT, the
 * transmit ring. Built by `make fuzz-build` (clang, -fsanitize=fuzzer,address,undefined,
 * -DFUZZING_BUILD_MODE_UNSAFE_FOR_PRODUCTION: the CRC is not checked, so the fuzzer's frames reach the payloads).
 *
 * Input: one options byte, then the bytes the UART receives.
 *   bits 0-2: device time that passes after each 0x00 (the end of a frame): 0, 100 us, 1 ms, 10 ms, 100 ms,
 *             1 s, 2 s, 4 s (samples, STATUS, the transaction timeout, the reboot delay, the save stall),
 *             up to 10 s of device time in all
 *   bits 3-4: what the UART takes per drain: all, 16 bytes, 1 byte, nothing (a full link: frames dropped)
 *   bit 5:    the sensors fail (stale samples, SENSOR_ERROR)
 *   bit 6:    the flash fails to erase and program (SAVE answers FLASH_ERROR)
 *   bit 7:    time passes (and the core is polled) only at an idle line, 0x00 0x00, not after every frame
 * At each of those points the core is polled up to the new time and its ring drained, as hs_main.c's loop does.
 *
 * Beyond "no crash, no sanitizer report", it aborts when:
 * - the same input given to hs_fw_rx one byte per call and all at once between two polls (a frame, or with
 *   bit 7 several) gives different bytes on the UART (the receive path must not depend on how the UART
 *   driver hands bytes over);
 * - anything the firmware sends is not a whole frame that passes every receive check and whose payload
 *   decodes (frames go into the ring whole or not at all), but for the one a reset cut short.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "hs_fw.h"
#include "hs_hal.h"
#include "hs_proto.h"

#define FUZZ_CHECK(cond)                                                                                     \
    do {                                                                                                     \
        if (!(cond)) {                                                                                       \
            __builtin_trap();                                                                                \
        }                                                                                                    \
    } while (0)

/* -- a HAL in RAM --------------------------------------------------------------------------------------- */

static uint8_t flash[HS_HAL_FLASH_SLOTS][HS_HAL_FLASH_SECTOR_BYTES];
static size_t uart_take; /* bytes the UART takes per call */
static int sensors_fail;
static int flash_fails;
static uint32_t boot_ids;

/* what the UART sent: a running CRC and count (compared between runs), and a decoder (every frame valid) */
static uint32_t out_crc;
static size_t out_bytes;
static hs_decoder_t out_dec;
static unsigned long out_frames;

size_t hs_hal_uart_write(const uint8_t *data, size_t len)
{
    size_t n = len < uart_take ? len : uart_take;
    size_t i;
    for (i = 0; i < n; ++i) {
        hs_rx_frame_t fr;
        hs_msg_t msg;
        hs_rx_result_t r = hs_decoder_push(&out_dec, data[i], &fr);
        FUZZ_CHECK(r != HS_RX_ERROR);
        if (r == HS_RX_FRAME) {
            ++out_frames;
            FUZZ_CHECK(hs_msg_decode(fr.header.msg_type, fr.payload, fr.payload_len, &msg) == HS_OK);
            FUZZ_CHECK(!hs_msg_is_request(fr.header.msg_type)); /* a device sends replies and streams only */
        }
    }
    out_crc = hs_crc32(out_crc, data, n);
    out_bytes += n;
    return n;
}

bool hs_hal_sensors_init(hs_hal_sensor_ids_t *ids)
{
    ids->gyro_chip_id = 0x69;
    ids->accel_chip_id = 0xE5;
    return !sensors_fail;
}

void hs_hal_sensors_configure(uint32_t divider, uint32_t gyro_dlpf_cfg)
{
    FUZZ_CHECK(divider >= 1u && divider <= 100u && gyro_dlpf_cfg <= 6u);
}

unsigned hs_hal_read_sensors(int16_t gyro[3], int16_t accel[3], int16_t *temp)
{
    gyro[0] = 10;
    gyro[1] = -20;
    gyro[2] = 32767;
    accel[0] = 30;
    accel[1] = -4096;
    accel[2] = 256;
    *temp = -13200;
    return sensors_fail ? (HS_HAL_GYRO_FAILED | HS_HAL_ACCEL_FAILED) : 0u;
}

bool hs_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *dst, size_t len)
{
    FUZZ_CHECK(slot < HS_HAL_FLASH_SLOTS && offset + len <= HS_HAL_FLASH_SECTOR_BYTES);
    memcpy(dst, &flash[slot][offset], len);
    return true;
}

bool hs_hal_flash_erase(uint8_t slot)
{
    FUZZ_CHECK(slot < HS_HAL_FLASH_SLOTS);
    if (flash_fails) {
        return false;
    }
    memset(flash[slot], 0xFF, HS_HAL_FLASH_SECTOR_BYTES);
    return true;
}

bool hs_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *src, size_t len)
{
    size_t i;
    FUZZ_CHECK(slot < HS_HAL_FLASH_SLOTS && offset + len <= HS_HAL_FLASH_SECTOR_BYTES);
    FUZZ_CHECK(offset % HS_HAL_FLASH_PAGE_BYTES == 0u && len % HS_HAL_FLASH_PAGE_BYTES == 0u);
    if (flash_fails) {
        return false;
    }
    for (i = 0; i < len; ++i) {
        flash[slot][offset + i] &= src[i]; /* NOR flash: programming only clears bits */
    }
    return true;
}

uint32_t hs_hal_boot_id(void)
{
    return 0x1000u + ++boot_ids;
}

void hs_hal_device_uid(uint8_t uid[16])
{
    memset(uid, 0xA5, 16);
}

void hs_hal_reboot(void)
{
    /* the reset loses what the ring still held, perhaps the rest of a frame half sent: the new boot's first
     * byte, a lone 0x00, ends it and a host refuses it (PROTOCOL.md 6.4). The check starts again from there. */
    hs_decoder_init(&out_dec);
}

/* -- the target ------------------------------------------------------------------------------------------ */

static const hs_fw_config_t cfg = {300000u, "fuzz-board", 0x3Fu, 0.0f};
#define MAX_DEVICE_TIME_US 10000000u
static const uint64_t steps_us[8] = {0u, 100u, 1000u, 10000u, 100000u, 1000000u, 2000000u, 4000000u};
static const size_t takes[4] = {(size_t)-1, 16u, 1u, 0u};
static hs_fw_t fw;

static void run_to(uint64_t now_us)
{
    while (!hs_fw_poll(&fw, now_us)) {
    }
    hs_fw_tx_drain(&fw);
}

/* Runs the stream through a fresh board; bytewise: one byte per hs_fw_rx call, else all the bytes between two
 * poll points in one call. */
static void run(uint8_t options, const uint8_t *data, size_t size, int bytewise)
{
    uint64_t now = 0;
    size_t start = 0, i, k;
    int batched = (options & 0x80u) != 0u;

    memset(flash, 0xFF, sizeof flash);
    uart_take = takes[(options >> 3) & 3u];
    sensors_fail = (options & 0x20u) != 0u;
    flash_fails = (options & 0x40u) != 0u;
    boot_ids = 0;
    out_crc = 0;
    out_bytes = 0;
    out_frames = 0;
    hs_decoder_init(&out_dec);

    hs_fw_init(&fw, &cfg, now);
    now = cfg.boot_us;
    run_to(now);
    for (i = 0; i < size; ++i) {
        /* a poll point: the end of the input, the end of a frame, or with bit 7 only an idle line (0x00 0x00),
         * so that one hs_fw_rx call holds several frames */
        int last = i + 1u == size;
        if (!last && (data[i] != 0u || (batched && (i == 0u || data[i - 1u] != 0u)))) {
            continue;
        }
        if (bytewise) {
            for (k = start; k <= i; ++k) {
                hs_fw_rx(&fw, &data[k], 1u, now);
            }
        } else {
            hs_fw_rx(&fw, &data[start], i + 1u - start, now);
        }
        start = i + 1u;
        if (now < MAX_DEVICE_TIME_US) { /* past it, more time adds samples (cost), not paths */
            now += steps_us[options & 7u];
        }
        run_to(now);
    }
    FUZZ_CHECK(hs_fw_tx_pending(&fw) <= HS_FW_TX_BYTES);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    uint32_t crc;
    size_t bytes;
    unsigned long frames;
    if (size < 1u || size > 4096u) {
        return 0; /* longer inputs add time, not paths: every frame is at most 256 bytes */
    }
    run(data[0], &data[1], size - 1u, 0);
    crc = out_crc;
    bytes = out_bytes;
    frames = out_frames;
    run(data[0], &data[1], size - 1u, 1);
    FUZZ_CHECK(out_bytes == bytes && out_crc == crc && out_frames == frames);
    return 0;
}
