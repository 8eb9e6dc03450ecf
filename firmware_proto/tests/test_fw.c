/*
 * Unit tests of the firmware core (fw/): parameter table result codes, transactions, generation rules,
 * the two-slot store (save, load, a torn save, blank flash) and a few protocol paths through hs_fw_rx.
 * Runs under ASan/UBSan (make fw-test). Prints "fw: N passed, M failed"; exit status 1 on a failure.
 * This file is the HAL too: flash in RAM with fault injection, a constant level board, a captured UART.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>

#include "hs_fw.h"
#include "hs_hal.h"
#include "hs_messages.h"
#include "hs_params.h"
#include "hs_ptable.h"
#include "hs_schema.h"
#include "hs_store.h"

static unsigned passed, failed;

#define CHECK(cond)                                                                  \
    do {                                                                             \
        if (cond) {                                                                  \
            ++passed;                                                                \
        } else {                                                                     \
            ++failed;                                                                \
            printf("FAIL %s:%d: %s\n", __FILE__, __LINE__, #cond);                   \
        }                                                                            \
    } while (0)

/* -- the test HAL ------------------------------------------------------------------------------- */

static uint8_t flash[HS_HAL_FLASH_SLOTS][HS_HAL_FLASH_SECTOR_BYTES];
static long program_cut_after = -1; /* >= 0: a power cut after this many programmed bytes */
static int flash_fail_erase;
static uint8_t uart[16384];
static size_t uart_len;
static size_t uart_room = sizeof uart; /* bytes the UART accepts before it is "full" */
static unsigned reboots;

size_t hs_hal_uart_write(const uint8_t *data, size_t len)
{
    size_t n = len < uart_room - uart_len ? len : uart_room - uart_len;
    memcpy(&uart[uart_len], data, n);
    uart_len += n;
    return n;
}

bool hs_hal_sensors_init(hs_hal_sensor_ids_t *ids)
{
    ids->gyro_chip_id = 0x69;
    ids->accel_chip_id = 0xE5;
    return true;
}

void hs_hal_sensors_configure(uint32_t divider, uint32_t gyro_dlpf_cfg)
{
    (void)divider;
    (void)gyro_dlpf_cfg;
}

static int16_t sensor_temp_raw = -13200; /* 35 degC on the ITG-3200's scale */

unsigned hs_hal_read_sensors(int16_t gyro[3], int16_t accel[3], int16_t *temp)
{
    gyro[0] = gyro[1] = gyro[2] = 0;
    accel[0] = accel[1] = 0;
    accel[2] = 256;
    *temp = sensor_temp_raw;
    return 0u;
}

bool hs_hal_flash_read(uint8_t slot, uint32_t offset, uint8_t *dst, size_t len)
{
    if (slot >= HS_HAL_FLASH_SLOTS || offset + len > HS_HAL_FLASH_SECTOR_BYTES) {
        return false;
    }
    memcpy(dst, &flash[slot][offset], len);
    return true;
}

bool hs_hal_flash_erase(uint8_t slot)
{
    if (flash_fail_erase) {
        return false;
    }
    memset(flash[slot], 0xFF, HS_HAL_FLASH_SECTOR_BYTES);
    return true;
}

bool hs_hal_flash_program(uint8_t slot, uint32_t offset, const uint8_t *src, size_t len)
{
    size_t i;
    for (i = 0; i < len; ++i) {
        if (program_cut_after >= 0 && (long)i >= program_cut_after) {
            return true; /* the power went: the rest never reached the flash, nobody noticed */
        }
        flash[slot][offset + i] &= src[i]; /* NOR flash: programming only clears bits */
    }
    return true;
}

void hs_hal_device_uid(uint8_t uid[16])
{
    memset(uid, 0xA5, 16);
}

void hs_hal_reboot(void)
{
    ++reboots;
}

static uint32_t boot_ids;
uint32_t hs_hal_boot_id(void)
{
    return 0x1000u + ++boot_ids; /* never 0, one more per boot */
}

/* -- helpers ------------------------------------------------------------------------------------ */

static uint32_t f32_bits(float f)
{
    uint32_t b;
    memcpy(&b, &f, sizeof b);
    return b;
}

static unsigned idx(uint16_t id)
{
    return (unsigned)hs_ptable_index(id);
}

static void blank_flash(void)
{
    memset(flash, 0xFF, sizeof flash);
    program_cut_after = -1;
    flash_fail_erase = 0;
}

/* -- parameter table ---------------------------------------------------------------------------- */

static void test_set_result_codes(void)
{
    hs_ptable_t t;
    hs_set_outcome_t o;
    unsigned i;
    hs_ptable_init(&t);
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        CHECK(t.active[i] == hs_param_specs[i].default_bits);
    }
    CHECK(t.generation == 0u && !hs_ptable_dirty(&t));

    o = hs_ptable_set(&t, HS_PARAM_GYRO_MEDIAN_LEN, HS_PARAM_TYPE_U32, 7u);
    CHECK(o.result == HS_RESULT_CODE_OK && o.value_bits == 7u && !o.staged && o.param_type == HS_PARAM_TYPE_U32);
    CHECK(o.changed == (1uL << idx(HS_PARAM_GYRO_MEDIAN_LEN)));
    CHECK(t.generation == 1u && hs_ptable_dirty(&t));
    CHECK(hs_ptable_value_flags(&t, idx(HS_PARAM_GYRO_MEDIAN_LEN)) == HS_VALUE_FLAG_NOT_FLASH);

    /* the same value again: OK, no new generation */
    o = hs_ptable_set(&t, HS_PARAM_GYRO_MEDIAN_LEN, HS_PARAM_TYPE_U32, 7u);
    CHECK(o.result == HS_RESULT_CODE_OK && o.changed == 0u && t.generation == 1u);

    o = hs_ptable_set(&t, HS_PARAM_GYRO_MEDIAN_LEN, HS_PARAM_TYPE_U32, 32u);
    CHECK(o.result == HS_RESULT_CODE_OUT_OF_RANGE && o.value_bits == 7u && o.changed == 0u);
    o = hs_ptable_set(&t, HS_PARAM_GYRO_MEDIAN_LEN, HS_PARAM_TYPE_U32, 0u);
    CHECK(o.result == HS_RESULT_CODE_OUT_OF_RANGE);
    o = hs_ptable_set(&t, HS_PARAM_CF_B, HS_PARAM_TYPE_F32, 0x7FC00000u); /* NaN */
    CHECK(o.result == HS_RESULT_CODE_OUT_OF_RANGE && o.value_bits == t.active[idx(HS_PARAM_CF_B)]);
    o = hs_ptable_set(&t, HS_PARAM_CF_B, HS_PARAM_TYPE_F32, f32_bits(1.0f));
    CHECK(o.result == HS_RESULT_CODE_OUT_OF_RANGE);
    o = hs_ptable_set(&t, HS_PARAM_GYRO_BIAS_X_DPS, HS_PARAM_TYPE_F32, f32_bits(-100.5f));
    CHECK(o.result == HS_RESULT_CODE_OUT_OF_RANGE);
    o = hs_ptable_set(&t, HS_PARAM_GYRO_BIAS_X_DPS, HS_PARAM_TYPE_F32, f32_bits(-0.0f));
    CHECK(o.result == HS_RESULT_CODE_OK); /* -0.0 is inside [-100, 100] */

    o = hs_ptable_set(&t, 999u, HS_PARAM_TYPE_U32, 1u);
    CHECK(o.result == HS_RESULT_CODE_UNKNOWN_PARAM && o.param_type == 0u && o.value_bits == 0u);
    o = hs_ptable_set(&t, HS_PARAM_BASE_RATE_HZ, HS_PARAM_TYPE_U32, 1000u);
    CHECK(o.result == HS_RESULT_CODE_READ_ONLY && o.value_bits == 1000u);
    o = hs_ptable_set(&t, HS_PARAM_CF_B, HS_PARAM_TYPE_U32, 1u);
    CHECK(o.result == HS_RESULT_CODE_WRONG_TYPE && o.param_type == HS_PARAM_TYPE_F32);
    CHECK(t.generation == 2u); /* only the two real changes counted */
}

static void test_generation_wraps(void)
{
    hs_ptable_t t;
    hs_ptable_init(&t);
    t.generation = 0xFFFFu;
    (void)hs_ptable_set(&t, HS_PARAM_GYRO_AVG_LEN, HS_PARAM_TYPE_U32, 9u);
    CHECK(t.generation == 0u);
    CHECK(hs_ptable_load_defaults(&t) == (1uL << idx(HS_PARAM_GYRO_AVG_LEN)) && t.generation == 1u);
    CHECK(hs_ptable_load_defaults(&t) == 0u && t.generation == 1u); /* nothing changed: no step */
}

static void test_transactions(void)
{
    hs_ptable_t t;
    hs_txn_outcome_t o;
    hs_set_outcome_t s;
    uint16_t gen;
    hs_ptable_init(&t);

    CHECK(hs_ptable_begin(&t, 0u).result == HS_RESULT_CODE_BAD_ARGUMENT);
    CHECK(hs_ptable_abort(&t, 7u).result == HS_RESULT_CODE_NO_TRANSACTION);
    CHECK(hs_ptable_commit(&t, 7u, 0u).result == HS_RESULT_CODE_NO_TRANSACTION);
    o = hs_ptable_begin(&t, 0x1234u);
    CHECK(o.result == HS_RESULT_CODE_OK && o.staged_count == 0u && o.staged_crc == 0u);
    CHECK(hs_ptable_begin(&t, 0x1235u).result == HS_RESULT_CODE_TRANSACTION_OPEN);

    /* vectors/params.json "staged" #3: cf_b 0.985, gyro_median_len 7, gyro_bias_x -0.05 -> 4220513101;
     * staged out of order and gyro_median_len twice, which must count once with its last value */
    s = hs_ptable_set(&t, HS_PARAM_GYRO_BIAS_X_DPS, HS_PARAM_TYPE_F32, 3146358823u);
    CHECK(s.result == HS_RESULT_CODE_OK && s.staged && s.changed == 0u);
    (void)hs_ptable_set(&t, HS_PARAM_GYRO_MEDIAN_LEN, HS_PARAM_TYPE_U32, 9u);
    (void)hs_ptable_set(&t, HS_PARAM_CF_B, HS_PARAM_TYPE_F32, 1065101558u);
    s = hs_ptable_set(&t, HS_PARAM_GYRO_MEDIAN_LEN, HS_PARAM_TYPE_U32, 7u);
    CHECK(s.staged && s.value_bits == 7u);
    s = hs_ptable_set(&t, HS_PARAM_GYRO_MEDIAN_LEN, HS_PARAM_TYPE_U32, 40u);
    CHECK(s.result == HS_RESULT_CODE_OUT_OF_RANGE && !s.staged && s.value_bits == 7u); /* the staged value */
    CHECK(t.generation == 0u && t.active[idx(HS_PARAM_GYRO_MEDIAN_LEN)] == 5u); /* nothing applied yet */
    CHECK(hs_ptable_value_flags(&t, idx(HS_PARAM_GYRO_MEDIAN_LEN)) == HS_VALUE_FLAG_STAGED);
    CHECK(hs_ptable_staged_crc(&t) == 4220513101u);
    o = hs_ptable_begin(&t, 0x1234u); /* begin again: idempotent, the staged set stays */
    CHECK(o.result == HS_RESULT_CODE_OK && o.staged_count == 3u);

    o = hs_ptable_commit(&t, 0x1234u, 0xDEADBEEFu);
    CHECK(o.result == HS_RESULT_CODE_CRC_MISMATCH && o.staged_crc == 4220513101u && hs_ptable_txn_open(&t));
    CHECK(t.generation == 0u);
    o = hs_ptable_commit(&t, 0x1234u, 4220513101u);
    CHECK(o.result == HS_RESULT_CODE_OK && o.staged_count == 3u && !hs_ptable_txn_open(&t));
    CHECK(t.generation == 1u); /* one step for the whole set */
    CHECK(o.changed == ((1uL << idx(HS_PARAM_GYRO_MEDIAN_LEN)) | (1uL << idx(HS_PARAM_GYRO_BIAS_X_DPS))));
    CHECK(t.active[idx(HS_PARAM_GYRO_MEDIAN_LEN)] == 7u && t.active[idx(HS_PARAM_GYRO_BIAS_X_DPS)] == 3146358823u);

    gen = t.generation;
    o = hs_ptable_commit(&t, 0x1234u, 0u); /* a retried commit: OK again, same figures, not re-applied */
    CHECK(o.result == HS_RESULT_CODE_OK && o.staged_count == 3u && o.staged_crc == 4220513101u && o.changed == 0u);
    CHECK(t.generation == gen);
    CHECK(hs_ptable_abort(&t, 0x1234u).result == HS_RESULT_CODE_NO_TRANSACTION);

    /* abort discards; an empty commit is OK with CRC 0 and changes nothing */
    (void)hs_ptable_begin(&t, 9u);
    (void)hs_ptable_set(&t, HS_PARAM_ACCEL_AVG_LEN, HS_PARAM_TYPE_U32, 20u);
    CHECK(hs_ptable_abort(&t, 9u).result == HS_RESULT_CODE_OK && t.active[idx(HS_PARAM_ACCEL_AVG_LEN)] == 5u);
    (void)hs_ptable_begin(&t, 10u);
    o = hs_ptable_commit(&t, 10u, 0u);
    CHECK(o.result == HS_RESULT_CODE_OK && o.staged_count == 0u && t.generation == gen);
    /* a commit of the same values as active is OK without a generation step */
    (void)hs_ptable_begin(&t, 11u);
    (void)hs_ptable_set(&t, HS_PARAM_GYRO_MEDIAN_LEN, HS_PARAM_TYPE_U32, 7u);
    o = hs_ptable_commit(&t, 11u, hs_ptable_staged_crc(&t));
    CHECK(o.result == HS_RESULT_CODE_OK && o.staged_count == 1u && o.changed == 0u && t.generation == gen);
}

static void test_flash_entries(void)
{
    hs_ptable_t t;
    hs_ptable_init(&t);
    CHECK(hs_ptable_load_entry(&t, HS_PARAM_GYRO_AVG_LEN, 12u));
    CHECK(!hs_ptable_load_entry(&t, HS_PARAM_ACCEL_AVG_LEN, 65u)); /* out of range: keeps its default */
    CHECK(!hs_ptable_load_entry(&t, 200u, 1u));                    /* unknown id: ignored */
    CHECK(!hs_ptable_load_entry(&t, HS_PARAM_BASE_RATE_HZ, 1000u)); /* not persistent */
    CHECK(t.active[idx(HS_PARAM_GYRO_AVG_LEN)] == 12u);
    CHECK(t.active[idx(HS_PARAM_ACCEL_AVG_LEN)] == hs_param_specs[idx(HS_PARAM_ACCEL_AVG_LEN)].default_bits);
    CHECK(!hs_ptable_dirty(&t) && t.generation == 0u);
    (void)hs_ptable_load_defaults(&t); /* defaults differ from flash now */
    CHECK(hs_ptable_dirty(&t));
    hs_ptable_saved(&t);
    CHECK(!hs_ptable_dirty(&t));
}

/* -- store -------------------------------------------------------------------------------------- */

static hs_store_result_t save_values(uint32_t avg_len, uint8_t *slot, hs_image_info_t *info)
{
    uint16_t ids[2] = {HS_PARAM_CF_B, HS_PARAM_GYRO_AVG_LEN};
    uint32_t bits[2];
    bits[0] = f32_bits(0.5f);
    bits[1] = avg_len;
    return hs_store_save(HS_SCHEMA_HASH, ids, bits, 2u, slot, info);
}

static void load_into(void *ctx, uint16_t id, uint32_t bits)
{
    (void)hs_ptable_load_entry((hs_ptable_t *)ctx, id, bits);
}

static void test_store(void)
{
    hs_image_info_t info, newest;
    uint8_t slot = 99u;
    bool read_error = true;
    hs_ptable_t t;

    blank_flash();
    CHECK(hs_store_newest(HS_SCHEMA_HASH, &newest, &read_error) == HS_STORE_NO_SLOT && !read_error);
    CHECK(save_values(11u, &slot, &info) == HS_STORE_OK && slot == 0u && info.save_counter == 1u);
    /* the layout of hilstation/sim/flash.py: magic, counter, schema, count, (id, bits)..., crc */
    CHECK(flash[0][0] == 0x48 && flash[0][1] == 0x53 && flash[0][2] == 0x43 && flash[0][3] == 0x46);
    CHECK(flash[0][4] == 1 && flash[0][12] == 2 && flash[0][13] == 0);
    CHECK(flash[0][14] == HS_PARAM_CF_B && flash[0][19] == 0x3F && flash[0][20] == HS_PARAM_GYRO_AVG_LEN);
    CHECK(flash[0][22] == 11u && flash[0][26] == (uint8_t)info.image_crc && flash[0][30] == 0xFF);
    CHECK(save_values(12u, &slot, &info) == HS_STORE_OK && slot == 1u && info.save_counter == 2u);
    CHECK(save_values(13u, &slot, &info) == HS_STORE_OK && slot == 0u && info.save_counter == 3u);
    CHECK(hs_store_newest(HS_SCHEMA_HASH, &newest, &read_error) == 0u && newest.save_counter == 3u);
    hs_ptable_init(&t);
    CHECK(hs_store_load(0u, load_into, &t) && t.active[idx(HS_PARAM_GYRO_AVG_LEN)] == 13u);
    CHECK(t.active[idx(HS_PARAM_CF_B)] == f32_bits(0.5f));
    /* another schema never loads */
    CHECK(hs_store_newest(HS_SCHEMA_HASH ^ 1u, &newest, &read_error) == HS_STORE_NO_SLOT);

    /* a torn save (power cut mid-program) into slot 1 leaves slot 0 the newest */
    program_cut_after = 20;
    CHECK(save_values(14u, &slot, &info) == HS_STORE_FLASH_ERROR);
    program_cut_after = -1;
    CHECK(!hs_store_check(1u, HS_SCHEMA_HASH, &info));
    CHECK(hs_store_newest(HS_SCHEMA_HASH, &newest, &read_error) == 0u && newest.save_counter == 3u);
    /* the next save takes the torn slot again, counter continuing from the newest valid one */
    CHECK(save_values(15u, &slot, &info) == HS_STORE_OK && slot == 1u && info.save_counter == 4u);
    flash_fail_erase = 1;
    CHECK(save_values(16u, &slot, &info) == HS_STORE_FLASH_ERROR);
    flash_fail_erase = 0;
    CHECK(hs_store_newest(HS_SCHEMA_HASH, &newest, &read_error) == 1u && newest.save_counter == 4u);

    /* one flipped bit in either image: both invalid, nothing loads */
    flash[0][15] ^= 0x01u;
    flash[1][4] ^= 0x80u;
    CHECK(hs_store_newest(HS_SCHEMA_HASH, &newest, &read_error) == HS_STORE_NO_SLOT);
    /* a count running past the sector is invalid, not a crash */
    memset(flash, 0xFF, sizeof flash);
    flash[0][0] = 0x48;
    flash[0][1] = 0x53;
    flash[0][2] = 0x43;
    flash[0][3] = 0x46;
    CHECK(hs_store_newest(HS_SCHEMA_HASH, &newest, &read_error) == HS_STORE_NO_SLOT);
}

/* -- through the core --------------------------------------------------------------------------- */

static hs_fw_t fw;
static const hs_fw_config_t cfg = {300000u, "test-board", 0x3Fu, 0.0f};
static uint16_t host_seq = 100;
static unsigned clipped_samples; /* SAMPLEs read_uart saw with THERMAL_CLIPPED */

static void send_msg(const hs_msg_t *msg, uint16_t seq, uint64_t now)
{
    uint8_t wire[HS_MAX_WIRE];
    size_t len = 0;
    hs_header_t h = {1u, 0u, 0u, 0u, 0u};
    h.seq = seq;
    CHECK(hs_frame_encode_msg(&h, msg, wire, sizeof wire, &len) == HS_OK);
    hs_fw_rx(&fw, wire, len, now);
}

/* Decodes the frames in the captured UART; the last reply goes to *reply. Returns frames seen. */
static unsigned read_uart(hs_msg_t *reply, hs_header_t *reply_header, unsigned *samples)
{
    hs_decoder_t dec;
    hs_rx_frame_t f;
    size_t i;
    unsigned frames = 0;
    hs_decoder_init(&dec);
    *samples = 0;
    for (i = 0; i < uart_len; ++i) {
        if (hs_decoder_push(&dec, uart[i], &f) == HS_RX_FRAME) {
            hs_msg_t m;
            ++frames;
            if (hs_msg_decode(f.header.msg_type, f.payload, f.payload_len, &m) != HS_OK) {
                continue;
            }
            if ((f.header.flags & HS_FRAME_FLAG_REPLY) != 0u) {
                *reply = m;
                *reply_header = f.header;
            } else if (m.type == HS_MSG_SAMPLE) {
                ++*samples;
                clipped_samples += (m.u.sample.sample_flags & HS_SAMPLE_FLAG_THERMAL_CLIPPED) != 0u;
            }
        }
    }
    uart_len = 0;
    return frames;
}

static void test_core_protocol(void)
{
    hs_msg_t msg, reply;
    hs_header_t rh;
    unsigned samples;
    uint64_t now = 0;
    uint16_t gen;

    blank_flash();
    uart_len = 0;
    uart_room = sizeof uart;
    hs_fw_init(&fw, &cfg, now);
    CHECK(fw.flash_error && fw.flash_slot == HS_STORE_NO_SLOT); /* PROTOCOL.md 5.4: no valid slot */
    now = 300000u;
    CHECK(hs_fw_poll(&fw, now));
    hs_fw_tx_drain(&fw);
    (void)read_uart(&reply, &rh, &samples);

    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_PARAM_GET;
    msg.u.param_get.param_id = HS_PARAM_CF_B;
    send_msg(&msg, host_seq, now);
    hs_fw_tx_drain(&fw);
    (void)read_uart(&reply, &rh, &samples);
    CHECK(reply.type == HS_MSG_NACK && reply.u.nack.reason == HS_NACK_REASON_WRONG_STATE && rh.ack_seq == host_seq);

    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_HELLO;
    msg.u.hello.proto_major = 1u;
    send_msg(&msg, ++host_seq, now);
    hs_fw_tx_drain(&fw);
    (void)read_uart(&reply, &rh, &samples);
    CHECK(reply.type == HS_MSG_DEVICE_INFO && reply.u.device_info.param_count == HS_PARAM_COUNT);
    CHECK(reply.u.device_info.sample_period_us == 10000u && strcmp(reply.u.device_info.board_name, "test-board") == 0);

    /* a retried PARAM_SET (same seq and payload) answers again without executing again */
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_PARAM_SET;
    msg.u.param_set.param_id = HS_PARAM_GYRO_AVG_LEN;
    msg.u.param_set.param_type = HS_PARAM_TYPE_U32;
    msg.u.param_set.value_bits = 8u;
    send_msg(&msg, ++host_seq, now);
    gen = fw.params.generation;
    CHECK(gen == 1u);
    (void)hs_ptable_set(&fw.params, HS_PARAM_GYRO_AVG_LEN, HS_PARAM_TYPE_U32, 5u); /* behind the cache's back */
    send_msg(&msg, host_seq, now);
    hs_fw_tx_drain(&fw);
    (void)read_uart(&reply, &rh, &samples);
    CHECK(reply.type == HS_MSG_PARAM_SET_RESULT && reply.u.param_set_result.generation == gen);
    CHECK(fw.params.active[idx(HS_PARAM_GYRO_AVG_LEN)] == 5u); /* not executed again */

    /* streaming into a UART that takes nothing: samples stop at the reply reserve, a reply still fits */
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_STREAM_START;
    msg.u.stream_start.streams = HS_STREAM_MASK_SAMPLE;
    send_msg(&msg, ++host_seq, now);
    uart_len = 0;
    uart_room = 0;
    now += 2000000u; /* 200 samples, far more than 2048 bytes */
    while (!hs_fw_poll(&fw, now)) {
    }
    hs_fw_tx_drain(&fw);
    CHECK(fw.counters.samples_produced >= 200u && fw.counters.samples_dropped > 100u);
    CHECK(hs_fw_tx_pending(&fw) <= HS_FW_TX_BYTES - HS_FW_REPLY_RESERVE);
    CHECK(fw.tx.highwater <= HS_FW_TX_BYTES - HS_FW_REPLY_RESERVE);
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_STATUS_REQUEST;
    send_msg(&msg, ++host_seq, now);
    CHECK(fw.counters.frames_dropped == 0u); /* the STATUS reply went into the reserve */
    uart_room = sizeof uart;
    hs_fw_tx_drain(&fw);
    hs_fw_tx_drain(&fw);
    (void)read_uart(&reply, &rh, &samples);
    CHECK(reply.type == HS_MSG_STATUS && rh.ack_seq == host_seq && samples > 20u);
    CHECK(reply.u.status.samples_dropped == fw.counters.samples_dropped);
    CHECK((reply.u.status.status_flags & HS_STATUS_FLAG_FLASH_ERROR) != 0u);
    CHECK((reply.u.status.status_flags & HS_STATUS_FLAG_SAMPLING) != 0u);
    CHECK(reply.u.status.uptime_ms == (uint32_t)(now / 1000u));

    /* SAVE clears FLASH_ERROR and stalls sampling 100 ms: 10 samples produced and dropped */
    {
        uint32_t dropped = fw.counters.samples_dropped, produced;
        now += 5000u; /* between two samples: the stall covers exactly ten sample times */
        while (!hs_fw_poll(&fw, now)) {
        }
        hs_fw_tx_drain(&fw);
        (void)read_uart(&reply, &rh, &samples);
        memset(&msg, 0, sizeof msg);
        msg.type = HS_MSG_SAVE;
        send_msg(&msg, ++host_seq, now);
        hs_fw_tx_drain(&fw);
        (void)read_uart(&reply, &rh, &samples);
        CHECK(reply.type == HS_MSG_SAVE_RESULT && reply.u.save_result.result == HS_RESULT_CODE_OK);
        CHECK(reply.u.save_result.slot == 0u && reply.u.save_result.save_counter == 1u && !fw.flash_error);
        produced = fw.counters.samples_produced;
        now += 200000u;
        while (!hs_fw_poll(&fw, now)) {
        }
        hs_fw_tx_drain(&fw);
        (void)read_uart(&reply, &rh, &samples);
        CHECK(fw.counters.samples_produced - produced == 20u);
        CHECK(fw.counters.samples_dropped - dropped == 10u && samples == 10u);
    }

    /* REBOOT: ACK, 20 ms later a fresh boot that loads slot 0 */
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_REBOOT;
    msg.u.reboot.magic = 0x12345678u;
    send_msg(&msg, ++host_seq, now);
    hs_fw_tx_drain(&fw);
    (void)read_uart(&reply, &rh, &samples);
    CHECK(reply.type == HS_MSG_ACK && reply.u.ack.result == HS_RESULT_CODE_BAD_ARGUMENT && !fw.reboot_pending);
    msg.u.reboot.magic = HS_REBOOT_MAGIC;
    send_msg(&msg, ++host_seq, now);
    hs_fw_tx_drain(&fw);
    (void)read_uart(&reply, &rh, &samples);
    CHECK(reply.type == HS_MSG_ACK && reply.u.ack.result == HS_RESULT_CODE_OK);
    {
        /* from the ACK to the reset nothing is read: a HELLO now gets no reply from the old boot */
        uint32_t old_boot = fw.boot_id;
        uint32_t ok_before = fw.dec.stats.frames_ok;
        memset(&msg, 0, sizeof msg);
        msg.type = HS_MSG_HELLO;
        msg.u.hello.proto_major = HS_PROTOCOL_MAJOR;
        send_msg(&msg, ++host_seq, now + 1000u);
        CHECK(hs_fw_tx_pending(&fw) == 0u && fw.dec.stats.frames_ok == ok_before);
        while (!hs_fw_poll(&fw, now + 19999u)) {
        }
        CHECK(reboots == 0u);
        while (!hs_fw_poll(&fw, now + 20000u)) {
        }
        CHECK(fw.boot_id != old_boot && fw.boot_id != 0u);
    }
    CHECK(reboots == 1u && !fw.ready && !fw.hello_seen && fw.flash_slot == 0u && !fw.flash_error);
    CHECK(fw.counters.samples_produced == 0u && fw.boot_at_us == now + 20000u);
}

static void set_param(uint16_t id, uint8_t type, uint32_t bits, uint64_t now)
{
    hs_msg_t msg;
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_PARAM_SET;
    msg.u.param_set.param_id = id;
    msg.u.param_set.param_type = type;
    msg.u.param_set.value_bits = bits;
    send_msg(&msg, ++host_seq, now);
}

/* Runs the firmware from *now for us microseconds, draining its UART as a host reading it would. */
static void run_for(uint64_t *now, uint64_t us)
{
    uint64_t end = *now + us;
    while (*now < end) {
        *now += 10000u;
        while (!hs_fw_poll(&fw, *now)) {
        }
        hs_fw_tx_drain(&fw);
    }
}

static hs_msg_status_t status_now(uint64_t now)
{
    hs_msg_t msg, reply;
    hs_header_t rh;
    unsigned samples;
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_STATUS_REQUEST;
    send_msg(&msg, ++host_seq, now);
    hs_fw_tx_drain(&fw);
    (void)read_uart(&reply, &rh, &samples);
    CHECK(reply.type == HS_MSG_STATUS);
    return reply.u.status;
}

/* A board at 35 degC calibrated over 5..30 degC: every sample says it is outside (THERMAL_CLIPPED), STATUS says
 * so (OUT_OF_CAL) and counts them; widened to 45 degC the flags stop and the counter stays. */
static void test_thermal_range(void)
{
    hs_msg_t msg, reply;
    hs_header_t rh;
    unsigned samples;
    uint64_t now = 0;
    hs_msg_status_t st;
    uint32_t counted;

    blank_flash();
    uart_len = 0;
    uart_room = sizeof uart;
    hs_fw_init(&fw, &cfg, now);
    now = 300000u;
    CHECK(hs_fw_poll(&fw, now));
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_HELLO;
    msg.u.hello.proto_major = 1u;
    send_msg(&msg, ++host_seq, now);
    hs_fw_tx_drain(&fw);
    (void)read_uart(&reply, &rh, &samples);
    set_param(HS_PARAM_THERMAL_T_MAX_C, HS_PARAM_TYPE_F32, f32_bits(30.0f), now);
    set_param(HS_PARAM_THERMAL_T_MIN_C, HS_PARAM_TYPE_F32, f32_bits(5.0f), now);
    set_param(HS_PARAM_GYRO_TC1_X_DPS_PER_C, HS_PARAM_TYPE_F32, f32_bits(0.1f), now);
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_STREAM_START;
    msg.u.stream_start.streams = HS_STREAM_MASK_SAMPLE;
    send_msg(&msg, ++host_seq, now);
    run_for(&now, 500000u);
    st = status_now(now);
    CHECK(st.samples_out_of_cal == 0u && (st.status_flags & HS_STATUS_FLAG_OUT_OF_CAL) == 0u); /* not enabled */
    CHECK(fw.chain.p.thermal.t_max_c == 30.0f && fw.chain.p.thermal.gyro_c[0][0] == 0.1f);

    clipped_samples = 0;
    set_param(HS_PARAM_THERMAL_ENABLE, HS_PARAM_TYPE_U32, 1u, now);
    run_for(&now, 1000000u);
    st = status_now(now);
    CHECK((st.status_flags & HS_STATUS_FLAG_OUT_OF_CAL) != 0u);
    CHECK(st.samples_out_of_cal >= 99u && st.samples_out_of_cal == clipped_samples);
    counted = st.samples_out_of_cal;

    set_param(HS_PARAM_THERMAL_T_MAX_C, HS_PARAM_TYPE_F32, f32_bits(45.0f), now);
    clipped_samples = 0;
    run_for(&now, 1000000u);
    st = status_now(now);
    CHECK((st.status_flags & HS_STATUS_FLAG_OUT_OF_CAL) == 0u && clipped_samples == 0u);
    CHECK(st.samples_out_of_cal == counted);
}

static uint32_t rng_state = 12345u;
static uint32_t rng(void)
{
    rng_state = rng_state * 1664525u + 1013904223u; /* LCG: reproducible, no libc state */
    return rng_state >> 8;
}

/* Nothing a host sends may crash or wedge the device (PROTOCOL.md 6.4): random bytes, then frames with a
 * valid CRC, a request type and a random payload (random ids, values, txn ids, stream bits ...). */
static void test_core_survives_garbage(void)
{
    static const uint8_t types[] = {HS_MSG_HELLO, HS_MSG_STREAM_START, HS_MSG_STREAM_STOP, HS_MSG_STATUS_REQUEST,
                                    HS_MSG_PARAM_DESCRIBE, HS_MSG_PARAM_GET, HS_MSG_PARAM_SET, HS_MSG_TXN_BEGIN,
                                    HS_MSG_TXN_COMMIT, HS_MSG_TXN_ABORT, HS_MSG_SAVE, HS_MSG_LOAD_DEFAULTS,
                                    HS_MSG_REBOOT, HS_MSG_LOG, HS_MSG_SAMPLE};
    uint8_t buf[300], wire[HS_MAX_WIRE];
    hs_msg_t msg, reply;
    hs_header_t rh;
    unsigned i, k, samples;
    uint64_t now = 0;
    size_t len;

    blank_flash();
    uart_len = 0;
    uart_room = sizeof uart;
    hs_fw_init(&fw, &cfg, now);
    for (i = 0; i < 2000u; ++i) {
        now += 1000u;
        while (!hs_fw_poll(&fw, now)) {
        }
        for (k = 0; k < 100u; ++k) {
            buf[k] = (rng() % 16u == 0u) ? 0u : (uint8_t)rng();
        }
        hs_fw_rx(&fw, buf, 100u, now);
        uart_len = 0;
        hs_fw_tx_drain(&fw);
    }
    for (i = 0; i < 20000u; ++i) {
        hs_header_t h = {1u, 0u, 0u, 0u, 0u};
        size_t plen = rng() % 12u;
        h.msg_type = types[rng() % sizeof types];
        h.seq = (uint16_t)rng();
        for (k = 0; k < plen; ++k) {
            buf[k] = (uint8_t)rng();
        }
        if (h.msg_type == HS_MSG_REBOOT) {
            buf[0] = 0u; /* a real reboot now and then is fine, but not every time */
        }
        len = 0;
        if (hs_frame_encode(&h, buf, plen, wire, sizeof wire, &len) != HS_OK) {
            ++failed;
            printf("FAIL: cannot encode fuzz frame %u\n", i);
            return;
        }
        now += 500u;
        while (!hs_fw_poll(&fw, now)) {
        }
        hs_fw_rx(&fw, wire, len, now);
        uart_len = 0;
        hs_fw_tx_drain(&fw);
    }
    CHECK(fw.counters.samples_produced > 0u);
    /* still answering: HELLO, then a STATUS */
    now += 1000000u;
    while (!hs_fw_poll(&fw, now)) {
    }
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_HELLO;
    send_msg(&msg, 0x7777u, now);
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_STATUS_REQUEST;
    send_msg(&msg, 0x7778u, now);
    uart_len = 0;
    hs_fw_tx_drain(&fw);
    hs_fw_tx_drain(&fw);
    memset(&reply, 0, sizeof reply);
    (void)read_uart(&reply, &rh, &samples);
    CHECK(reply.type == HS_MSG_STATUS && rh.ack_seq == 0x7778u);
    CHECK(reply.u.status.rx_framing_errors + reply.u.status.rx_crc_errors > 100u);
}

int main(void)
{
    test_set_result_codes();
    test_generation_wraps();
    test_transactions();
    test_flash_entries();
    test_store();
    test_core_protocol();
    test_core_survives_garbage();
    test_thermal_range();
    printf("fw: %u passed, %u failed\n", passed, failed);
    return failed == 0u ? 0 : 1;
}
