/*
 * hilstation firmware core: the protocol handler and the main state machine (PROTOCOL.md 3, 5, 6).
 *
 * Portable C99, no heap, no clock of its own, bounded work per call. The caller owns one hs_fw_t
 * (about 5 KiB), passes the current time (microseconds, any monotonic origin) into every call, and
 * reaches the hardware only through hs_hal.h. A main loop does:
 *
 *   hs_fw_init(&fw, &cfg, now);
 *   for (;;) {
 *       now = ...;
 *       while (!hs_fw_poll(&fw, now)) {}          sampling, STATUS, timeouts, reboot
 *       hs_fw_rx(&fw, bytes, n, now);              whatever the UART received
 *       hs_fw_tx_drain(&fw);                       hand queued frames to hs_hal_uart_write
 *   }
 *
 * Sampling runs from boot whether or not the SAMPLE stream does, at base 1000 Hz / sample_rate_divider;
 * parameter changes take effect between two samples because requests are only handled between polls.
 */
#ifndef HS_FW_H
#define HS_FW_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "hs_filter.h"
#include "hs_frame.h"
#include "hs_hal.h"
#include "hs_ptable.h"

#define HS_FW_VERSION_MAJOR 0u
#define HS_FW_VERSION_MINOR 1u
#define HS_FW_VERSION_PATCH 0u
#ifndef HS_FW_BUILD
#define HS_FW_BUILD 0u /* the Makefile passes the first 8 hex digits of the git revision */
#endif

#define HS_FW_TX_BYTES 2048u
/* Room an unsolicited frame (SAMPLE, STATUS, LOG) must leave for one maximum-size reply. */
#define HS_FW_REPLY_RESERVE HS_MAX_WIRE
#define HS_FW_BASE_RATE_HZ 1000u
#define HS_FW_REBOOT_DELAY_US 20000u   /* lets the UART drain the ACK before the reset */
#define HS_FW_SAVE_STALL_US 100000u    /* LPC1768 sector erase + program: the CPU stalls, no sample is read */
#define HS_FW_TXN_TIMEOUT_US 5000000u  /* an open transaction without any request for this long is aborted */
#define HS_FW_STATUS_PERIOD_US 1000000u
/* Events (samples, STATUS) one hs_fw_poll handles before returning, so a caller is never held long. */
#define HS_FW_POLL_MAX_EVENTS 256u
/* Largest reply payload kept in the reply cache (STATUS, 54 bytes, is the largest cached one). */
#define HS_FW_CACHE_REPLY_BYTES 64u
#define HS_FW_CACHE_KEY_BYTES 16u

/* Sensor scales the firmware assumes (DEVICE_INFO and the filter chain). */
#define HS_FW_GYRO_LSB_PER_DPS 14.375f        /* ITG-3200 sensitivity scale factor */
#define HS_FW_ACCEL_LSB_PER_G 256.0f          /* ADXL345 full resolution, 3.9 mg/LSB */
#define HS_FW_TEMP_LSB_PER_DEGC 280.0f        /* ITG-3200 temperature sensitivity */
#define HS_FW_TEMP_OFFSET_DEGC 82.142857142857f /* 35 + 13200/280: ITG-3200 reads -13200 at 35 degC */
#define HS_FW_GYRO_SATURATED_LSB 32767        /* |raw| at or above: the axis is at full scale */
#define HS_FW_ACCEL_SATURATED_LSB 4095

typedef struct {
    uint32_t boot_us;       /* from reset until the firmware answers (and samples) */
    const char *board_name; /* DEVICE_INFO board_name, at most 16 bytes (longer is cut to 16) */
    uint32_t capabilities;  /* DEVICE_INFO capability bits (hs_capability_t) */
    /* Test hook, 0 in real firmware: added to b in the complementary filter, so tests can prove that a
     * cross-check between implementations catches a wrong filter (hs_fw_host --fault-filter). */
    float test_cf_b_offset;
} hs_fw_config_t;

/* Transmit ring: frames go in whole or not at all; nothing ever blocks. */
typedef struct {
    uint8_t buf[HS_FW_TX_BYTES];
    uint16_t head; /* index of the oldest byte */
    uint16_t len;
    uint16_t highwater;
} hs_tx_ring_t;

typedef struct {
    uint32_t samples_produced;
    uint32_t samples_dropped;
    uint32_t frames_dropped;
    uint32_t nacks_sent;
    uint32_t samples_out_of_cal; /* compensated at a clipped temperature (thermal_t_min_c/max_c) */
} hs_fw_counters_t;

typedef struct {
    hs_fw_config_t cfg;
    uint64_t boot_at_us;  /* time of the last reset */
    uint64_t ready_at_us; /* when the firmware starts answering and sampling */
    bool ready;
    bool hello_seen;
    uint32_t boot_id; /* DEVICE_INFO.boot_id of this boot (hs_hal_boot_id) */
    hs_decoder_t dec;
    hs_tx_ring_t tx;
    uint16_t seq; /* header seq of the next frame sent */
    uint32_t sample_seq;
    hs_fw_counters_t counters;
    uint8_t streams; /* hs_stream_mask_t bits */

    /* one-entry reply cache, keyed by (seq, type, payload as re-encoded) */
    bool cache_valid;
    uint16_t cache_seq;
    uint8_t cache_type;
    uint8_t cache_key_len;
    uint8_t cache_key[HS_FW_CACHE_KEY_BYTES];
    uint8_t cache_reply_type;
    uint8_t cache_reply_len;
    uint8_t cache_reply[HS_FW_CACHE_REPLY_BYTES];

    bool reboot_pending;
    uint64_t reboot_at_us;
    uint64_t stall_until_us; /* samples due before this are produced and dropped (flash stall) */
    uint64_t last_request_us;

    bool flash_error;
    bool sensor_error;
    uint8_t flash_slot; /* loaded from or last saved to; HS_STORE_NO_SLOT: defaults */
    uint32_t boot_save_counter;
    hs_hal_sensor_ids_t sensor_ids;

    hs_ptable_t params;
    hs_chain_t chain;
    bool filter_reset; /* the next sample is the first of a restarted chain */
    bool out_of_cal;   /* the latest sample's die temperature was outside the thermal calibration */
    uint32_t period_us;
    uint64_t next_sample_us;
    uint64_t next_status_us;
    int16_t gyro[3], accel[3], temp; /* last good reads, repeated when a read fails */
} hs_fw_t;

/* Power-on reset at time now_us: volatile state cleared, parameters loaded from flash. */
void hs_fw_init(hs_fw_t *fw, const hs_fw_config_t *cfg, uint64_t now_us);

/* Runs the firmware up to now_us: samples, STATUS, the transaction timeout, a pending reboot. Returns
 * true when caught up, false when it stopped after HS_FW_POLL_MAX_EVENTS (call again). */
bool hs_fw_poll(hs_fw_t *fw, uint64_t now_us);

/* Bytes the UART received at now_us (after hs_fw_poll(now_us)). Ignored while booting, and from the ACK
 * to REBOOT until the reset (PROTOCOL.md 6.4). */
void hs_fw_rx(hs_fw_t *fw, const uint8_t *data, size_t len, uint64_t now_us);

/* Hands queued bytes to hs_hal_uart_write until it takes no more or the ring is empty. */
void hs_fw_tx_drain(hs_fw_t *fw);

/* Bytes waiting in the transmit ring. */
size_t hs_fw_tx_pending(const hs_fw_t *fw);

/* When hs_fw_poll next has something to do (a sample, STATUS, the end of boot, a reboot). */
uint64_t hs_fw_next_event_us(const hs_fw_t *fw);

#endif /* HS_FW_H */
