/* hilstation firmware core. See hs_fw.h and PROTOCOL.md sections 1.3, 3, 5 and 6. */
#include "hs_fw.h"

#include <string.h>

#include "hs_bytes.h"
#include "hs_messages.h"
#include "hs_params.h"
#include "hs_schema.h"
#include "hs_store.h"

/* The reply reserve must fit in the ring with room to spare for at least one SAMPLE. */
typedef char hs_fw_reserve_fits[(HS_FW_REPLY_RESERVE + 64u < HS_FW_TX_BYTES) ? 1 : -1];
/* hs_tx_ring_t counts in uint16_t. */
typedef char hs_fw_ring_fits[(HS_FW_TX_BYTES <= 0xFFFFu) ? 1 : -1];

/* ---------------------------------------------------------------------------------------------- */
/* transmit ring                                                                                  */

static uint16_t hs_tx_free(const hs_tx_ring_t *r)
{
    return (uint16_t)(HS_FW_TX_BYTES - r->len);
}

/* Queues a whole frame if it fits with `reserve` bytes to spare. */
static bool hs_tx_offer(hs_tx_ring_t *r, const uint8_t *frame, size_t len, size_t reserve)
{
    size_t tail, first;
    if (len + reserve > hs_tx_free(r)) {
        return false;
    }
    tail = ((size_t)r->head + r->len) % HS_FW_TX_BYTES;
    first = HS_FW_TX_BYTES - tail < len ? HS_FW_TX_BYTES - tail : len;
    memcpy(&r->buf[tail], frame, first);
    memcpy(&r->buf[0], &frame[first], len - first);
    r->len = (uint16_t)(r->len + len);
    if (r->len > r->highwater) {
        r->highwater = r->len;
    }
    return true;
}

void hs_fw_tx_drain(hs_fw_t *fw)
{
    hs_tx_ring_t *r = &fw->tx;
    unsigned pass;
    for (pass = 0; pass < 2u && r->len > 0u; ++pass) { /* at most two runs: before and after the wrap */
        size_t run = HS_FW_TX_BYTES - r->head < r->len ? HS_FW_TX_BYTES - r->head : r->len;
        size_t n = hs_hal_uart_write(&r->buf[r->head], run);
        if (n > run) {
            n = run;
        }
        r->head = (uint16_t)(((size_t)r->head + n) % HS_FW_TX_BYTES);
        r->len = (uint16_t)(r->len - n);
        if (n < run) {
            return; /* the UART is full: the rest waits */
        }
    }
}

size_t hs_fw_tx_pending(const hs_fw_t *fw)
{
    return fw->tx.len;
}

/* ---------------------------------------------------------------------------------------------- */
/* sending                                                                                        */

/* Frames a payload with the next seq and queues it; unsolicited frames leave room for a reply.
 * False when it did not fit (the caller counts the drop). The seq is used even then, so the host sees
 * the loss as a gap. */
static bool hs_send_payload(hs_fw_t *fw, uint8_t type, const uint8_t *payload, size_t len, bool reply,
                            uint16_t ack_seq)
{
    uint8_t wire[HS_MAX_WIRE];
    size_t wire_len = 0;
    hs_header_t h;
    h.version = HS_PROTOCOL_MAJOR;
    h.msg_type = type;
    h.flags = reply ? (uint8_t)HS_FRAME_FLAG_REPLY : 0u;
    h.seq = fw->seq;
    h.ack_seq = reply ? ack_seq : 0u;
    fw->seq = (uint16_t)(fw->seq + 1u);
    if (hs_frame_encode(&h, payload, len, wire, sizeof wire, &wire_len) != HS_OK) {
        return false; /* cannot happen for the messages built here; counted as a drop */
    }
    return hs_tx_offer(&fw->tx, wire, wire_len, reply ? 0u : HS_FW_REPLY_RESERVE);
}

static bool hs_send(hs_fw_t *fw, const hs_msg_t *msg, bool reply, uint16_t ack_seq)
{
    uint8_t payload[HS_MAX_PAYLOAD];
    size_t len = 0;
    if (hs_msg_encode(msg, payload, sizeof payload, &len) != HS_OK ||
        !hs_send_payload(fw, msg->type, payload, len, reply, ack_seq)) {
        ++fw->counters.frames_dropped; /* samples do not come this way; they count as samples_dropped */
        return false;
    }
    return true;
}

static uint32_t hs_ms_since_boot(const hs_fw_t *fw, uint64_t t_us)
{
    return (uint32_t)((t_us - fw->boot_at_us) / 1000u);
}

/* Tiny text builder for LOG lines: no printf on the target. */
typedef struct {
    char *buf;
    uint8_t len;
    uint8_t cap;
} hs_text_t;

static void hs_text_str(hs_text_t *t, const char *s)
{
    while (*s != '\0' && t->len < t->cap) {
        t->buf[t->len++] = *s++;
    }
}

static void hs_text_u32(hs_text_t *t, uint32_t v)
{
    char digits[10];
    unsigned n = 0;
    do {
        digits[n++] = (char)('0' + (v % 10u));
        v /= 10u;
    } while (v != 0u && n < sizeof digits);
    while (n > 0u && t->len < t->cap) {
        t->buf[t->len++] = digits[--n];
    }
}

static void hs_log_begin(hs_msg_t *msg, hs_text_t *t, uint8_t level, uint32_t time_ms)
{
    memset(msg, 0, sizeof *msg);
    msg->type = HS_MSG_LOG;
    msg->u.log.level = level;
    msg->u.log.device_time_ms = time_ms;
    t->buf = msg->u.log.text;
    t->len = 0;
    t->cap = 200u;
}

static void hs_log_send(hs_fw_t *fw, hs_msg_t *msg, const hs_text_t *t)
{
    msg->u.log.text_len = t->len;
    (void)hs_send(fw, msg, false, 0u); /* dropped, never blocking, when the link is full */
}

/* ---------------------------------------------------------------------------------------------- */
/* parameters in effect                                                                           */

static uint32_t hs_active(const hs_fw_t *fw, hs_param_id_t id)
{
    return fw->params.active[hs_ptable_index((uint16_t)id)];
}

static float hs_active_f32(const hs_fw_t *fw, hs_param_id_t id)
{
    uint32_t bits = hs_active(fw, id);
    float f;
    memcpy(&f, &bits, sizeof f);
    return f;
}

static uint8_t hs_active_len(const hs_fw_t *fw, hs_param_id_t id)
{
    uint32_t v = hs_active(fw, id);
    return (uint8_t)(v > 255u ? 255u : v); /* the table keeps lengths within 1..64 */
}

static void hs_chain_params(const hs_fw_t *fw, hs_chain_params_t *p)
{
    unsigned k, i;
    p->b = hs_active_f32(fw, HS_PARAM_CF_B) + fw->cfg.test_cf_b_offset;
    p->fusion = (uint8_t)hs_active(fw, HS_PARAM_FUSION); /* the table keeps it within 0..1 */
    p->cf_ki = hs_active_f32(fw, HS_PARAM_CF_KI);
    p->gyro_median_len = hs_active_len(fw, HS_PARAM_GYRO_MEDIAN_LEN);
    p->gyro_avg_len = hs_active_len(fw, HS_PARAM_GYRO_AVG_LEN);
    p->accel_median_len = hs_active_len(fw, HS_PARAM_ACCEL_MEDIAN_LEN);
    p->accel_avg_len = hs_active_len(fw, HS_PARAM_ACCEL_AVG_LEN);
    p->gyro_bias_dps[0] = hs_active_f32(fw, HS_PARAM_GYRO_BIAS_X_DPS);
    p->gyro_bias_dps[1] = hs_active_f32(fw, HS_PARAM_GYRO_BIAS_Y_DPS);
    p->gyro_bias_dps[2] = hs_active_f32(fw, HS_PARAM_GYRO_BIAS_Z_DPS);
    p->accel_offset_g[0] = hs_active_f32(fw, HS_PARAM_ACCEL_OFFSET_X_G);
    p->accel_offset_g[1] = hs_active_f32(fw, HS_PARAM_ACCEL_OFFSET_Y_G);
    p->accel_offset_g[2] = hs_active_f32(fw, HS_PARAM_ACCEL_OFFSET_Z_G);
    /* period and 1e6 are exact in float32, so this is float32(period / 1e6) correctly rounded, as the
     * Python chain's float32(ts_s) */
    p->ts_s = (float)fw->period_us / 1000000.0f;
    p->gyro_lsb_per_dps = HS_FW_GYRO_LSB_PER_DPS;
    p->accel_lsb_per_g = HS_FW_ACCEL_LSB_PER_G;
    p->temp_lsb_per_degc = HS_FW_TEMP_LSB_PER_DEGC;
    p->temp_offset_degc = HS_FW_TEMP_OFFSET_DEGC;
    p->thermal.enable = hs_active(fw, HS_PARAM_THERMAL_ENABLE) != 0u;
    p->thermal.t_ref_c = hs_active_f32(fw, HS_PARAM_THERMAL_T_REF_C);
    p->thermal.t_min_c = hs_active_f32(fw, HS_PARAM_THERMAL_T_MIN_C);
    p->thermal.t_max_c = hs_active_f32(fw, HS_PARAM_THERMAL_T_MAX_C);
    /* params.toml numbers the coefficients order by order, x y z within an order */
    for (k = 0; k < 3u; ++k) {
        for (i = 0; i < 3u; ++i) {
            p->thermal.gyro_c[k][i] = hs_active_f32(fw, (hs_param_id_t)(HS_PARAM_GYRO_TC1_X_DPS_PER_C + 3u * k + i));
            p->thermal.accel_c[k][i] = hs_active_f32(fw, (hs_param_id_t)(HS_PARAM_ACCEL_TC1_X_G_PER_C + 3u * k + i));
        }
    }
}

static void hs_apply_sensor_params(hs_fw_t *fw)
{
    uint32_t divider = hs_active(fw, HS_PARAM_SAMPLE_RATE_DIVIDER);
    fw->period_us = divider * (1000000u / HS_FW_BASE_RATE_HZ);
    hs_hal_sensors_configure(divider, hs_active(fw, HS_PARAM_GYRO_DLPF_CFG));
}

static hs_param_mask_t hs_bit(hs_param_id_t id)
{
    return (hs_param_mask_t)1u << (unsigned)hs_ptable_index((uint16_t)id);
}

/* Puts an applied change into effect before the next sample. Stages whose window length is unchanged
 * keep their state (a new b or bias takes effect without a transient); a stage whose length changed
 * restarts, and the next sample carries FILTER_RESET. */
static void hs_params_changed(hs_fw_t *fw, hs_param_mask_t changed, uint64_t now_us)
{
    hs_chain_params_t p;
    hs_chain_t *c = &fw->chain;
    unsigned i;
    if (changed == 0u) {
        return;
    }
    if ((changed & (hs_bit(HS_PARAM_SAMPLE_RATE_DIVIDER) | hs_bit(HS_PARAM_GYRO_DLPF_CFG))) != 0u) {
        hs_apply_sensor_params(fw);
        if ((changed & hs_bit(HS_PARAM_SAMPLE_RATE_DIVIDER)) != 0u) {
            fw->next_sample_us = now_us + fw->period_us; /* the sampling timer restarts at the new period */
        }
    }
    hs_chain_params(fw, &p);
    for (i = 0; i < 3u; ++i) {
        if (p.gyro_median_len != c->p.gyro_median_len) {
            hs_median_init(&c->gyro_median[i], p.gyro_median_len);
        }
        if (p.gyro_avg_len != c->p.gyro_avg_len) {
            hs_avg_init(&c->gyro_avg[i], p.gyro_avg_len);
        }
        if (p.accel_median_len != c->p.accel_median_len) {
            hs_median_init(&c->accel_median[i], p.accel_median_len);
        }
        if (p.accel_avg_len != c->p.accel_avg_len) {
            hs_avg_init(&c->accel_avg[i], p.accel_avg_len);
        }
    }
    if (p.gyro_median_len != c->p.gyro_median_len || p.gyro_avg_len != c->p.gyro_avg_len ||
        p.accel_median_len != c->p.accel_median_len || p.accel_avg_len != c->p.accel_avg_len) {
        fw->filter_reset = true;
    }
    /* the complementary filters continue from their angle with the new b, Ts and ki; a new fusion stage
     * restarts the bias estimate at 0 */
    for (i = 0; i < 2u; ++i) {
        hs_cf_t *cf = i == 0u ? &c->pitch : &c->roll;
        cf->b = p.b;
        cf->ts_s = p.ts_s;
        cf->ki = p.cf_ki;
        if (cf->fusion != p.fusion) {
            cf->fusion = p.fusion;
            cf->bias_dps = 0.0f;
        }
    }
    c->p = p;
}

/* ---------------------------------------------------------------------------------------------- */
/* power and boot                                                                                 */

static void hs_load_entry(void *ctx, uint16_t id, uint32_t bits)
{
    (void)hs_ptable_load_entry((hs_ptable_t *)ctx, id, bits);
}

void hs_fw_init(hs_fw_t *fw, const hs_fw_config_t *cfg, uint64_t now_us)
{
    hs_image_info_t info;
    hs_chain_params_t p;
    bool read_error = false;
    hs_fw_config_t c = *cfg; /* cfg may point into fw (a reboot) */

    memset(fw, 0, sizeof *fw);
    fw->cfg = c;
    fw->boot_at_us = now_us;
    fw->ready_at_us = now_us + c.boot_us;
    fw->last_request_us = now_us;
    fw->boot_id = hs_hal_boot_id();
    hs_decoder_init(&fw->dec);
    hs_ptable_init(&fw->params);

    fw->flash_slot = hs_store_newest(HS_SCHEMA_HASH, &info, &read_error);
    if (fw->flash_slot != HS_STORE_NO_SLOT && !hs_store_load(fw->flash_slot, hs_load_entry, &fw->params)) {
        hs_ptable_init(&fw->params); /* the image went bad between check and load: defaults */
        fw->flash_slot = HS_STORE_NO_SLOT;
    }
    fw->boot_save_counter = fw->flash_slot == HS_STORE_NO_SLOT ? 0u : info.save_counter;
    /* PROTOCOL.md 5.4: no valid slot at boot sets FLASH_ERROR (until a save succeeds) */
    fw->flash_error = read_error || fw->flash_slot == HS_STORE_NO_SLOT;
    fw->sensor_error = !hs_hal_sensors_init(&fw->sensor_ids);

    hs_apply_sensor_params(fw);
    hs_chain_params(fw, &p);
    hs_chain_init(&fw->chain, &p);
    fw->filter_reset = true;
    fw->next_sample_us = fw->ready_at_us;
    /* STATUS goes out at every whole second of uptime */
    fw->next_status_us = now_us + (uint64_t)c.boot_us / HS_FW_STATUS_PERIOD_US * HS_FW_STATUS_PERIOD_US +
                         HS_FW_STATUS_PERIOD_US;
}

static void hs_become_ready(hs_fw_t *fw)
{
    static const uint8_t delimiter = 0u;
    hs_msg_t msg;
    hs_text_t t;
    fw->ready = true;
    /* PROTOCOL.md 6.4: a lone 0x00 first ends any frame the reset cut short, so it cannot spoil this boot's first */
    (void)hs_tx_offer(&fw->tx, &delimiter, 1u, 0u);
    hs_log_begin(&msg, &t, HS_LOG_LEVEL_INFO, hs_ms_since_boot(fw, fw->ready_at_us));
    hs_text_str(&t, "hilstation fw ");
    hs_text_u32(&t, HS_FW_VERSION_MAJOR);
    hs_text_str(&t, ".");
    hs_text_u32(&t, HS_FW_VERSION_MINOR);
    hs_text_str(&t, ".");
    hs_text_u32(&t, HS_FW_VERSION_PATCH);
    hs_text_str(&t, " boot: parameters from ");
    if (fw->flash_slot == HS_STORE_NO_SLOT) {
        hs_text_str(&t, "defaults (no valid flash image)");
    } else {
        hs_text_str(&t, fw->flash_slot == 0u ? "flash slot A (save " : "flash slot B (save ");
        hs_text_u32(&t, fw->boot_save_counter);
        hs_text_str(&t, ")");
    }
    if (fw->sensor_error) {
        hs_text_str(&t, "; sensor error");
    }
    hs_log_send(fw, &msg, &t);
}

/* ---------------------------------------------------------------------------------------------- */
/* time                                                                                           */

uint64_t hs_fw_next_event_us(const hs_fw_t *fw)
{
    uint64_t next;
    if (!fw->ready) {
        return fw->ready_at_us;
    }
    next = fw->next_sample_us < fw->next_status_us ? fw->next_sample_us : fw->next_status_us;
    if (fw->reboot_pending && fw->reboot_at_us < next) {
        next = fw->reboot_at_us;
    }
    if (hs_ptable_txn_open(&fw->params) && fw->last_request_us + HS_FW_TXN_TIMEOUT_US < next) {
        next = fw->last_request_us + HS_FW_TXN_TIMEOUT_US;
    }
    return next;
}

static void hs_fill_status(const hs_fw_t *fw, hs_msg_t *msg, uint64_t at_us)
{
    hs_msg_status_t *s = &msg->u.status;
    uint8_t flags = 0u;
    memset(msg, 0, sizeof *msg);
    msg->type = HS_MSG_STATUS;
    if (hs_ptable_dirty(&fw->params)) {
        flags |= HS_STATUS_FLAG_PARAMS_DIRTY;
    }
    if ((fw->streams & HS_STREAM_MASK_SAMPLE) != 0u) {
        flags |= HS_STATUS_FLAG_SAMPLING;
    }
    if (hs_ptable_txn_open(&fw->params)) {
        flags |= HS_STATUS_FLAG_TXN_OPEN;
    }
    if (fw->flash_error) {
        flags |= HS_STATUS_FLAG_FLASH_ERROR;
    }
    if (fw->out_of_cal) {
        flags |= HS_STATUS_FLAG_OUT_OF_CAL;
    }
    if (fw->sensor_error) {
        flags |= HS_STATUS_FLAG_SENSOR_ERROR;
    }
    s->uptime_ms = hs_ms_since_boot(fw, at_us);
    s->samples_produced = fw->counters.samples_produced;
    s->samples_dropped = fw->counters.samples_dropped;
    s->frames_dropped = fw->counters.frames_dropped;
    s->rx_frames_ok = fw->dec.stats.frames_ok;
    s->rx_crc_errors = fw->dec.stats.crc;
    s->rx_framing_errors = fw->dec.stats.framing;
    s->rx_oversize = fw->dec.stats.oversize;
    s->rx_bad_version = fw->dec.stats.bad_version;
    s->rx_unknown_type = fw->dec.stats.unknown_type;
    s->nacks_sent = fw->counters.nacks_sent;
    s->tx_highwater_bytes = fw->tx.highwater;
    s->param_generation = fw->params.generation;
    s->status_flags = flags;
    s->flash_slot = fw->flash_slot;
    s->rx_malformed = fw->dec.stats.malformed;
    s->samples_out_of_cal = fw->counters.samples_out_of_cal;
}

static void hs_produce(hs_fw_t *fw, uint64_t t_us)
{
    int16_t g[3], a[3], temp = 0;
    hs_chain_out_t out;
    hs_msg_t msg;
    hs_msg_sample_t *s = &msg.u.sample;
    uint8_t payload[HS_MSG_SAMPLE_MAX_SIZE];
    size_t len = 0;
    uint16_t flags = 0u;
    unsigned i;
    unsigned r = hs_hal_read_sensors(g, a, &temp);

    if ((r & HS_HAL_NO_SAMPLE) != 0u) {
        return; /* no sensor data at all (host build: the stream ended): nothing produced */
    }
    if ((r & HS_HAL_GYRO_FAILED) != 0u) {
        flags |= HS_SAMPLE_FLAG_GYRO_STALE; /* the previous gyro values (and its die temperature) repeat */
    } else {
        memcpy(fw->gyro, g, sizeof g);
        fw->temp = temp;
    }
    if ((r & HS_HAL_ACCEL_FAILED) != 0u) {
        flags |= HS_SAMPLE_FLAG_ACCEL_STALE;
    } else {
        memcpy(fw->accel, a, sizeof a);
    }
    s->sample_seq = fw->sample_seq;
    fw->sample_seq = fw->sample_seq + 1u;
    ++fw->counters.samples_produced;
    /* the chain runs on every sample, streamed or not, so the streamed angles are continuous */
    hs_chain_step(&fw->chain, fw->gyro, fw->accel, fw->temp, &out);
    fw->out_of_cal = out.thermal_clipped;
    if (out.thermal_clipped) {
        flags |= HS_SAMPLE_FLAG_THERMAL_CLIPPED;
        ++fw->counters.samples_out_of_cal;
    }
    if (fw->filter_reset) {
        flags |= HS_SAMPLE_FLAG_FILTER_RESET; /* "restarted at this sample": the flag belongs here */
        fw->filter_reset = false;
    }
    if (t_us < fw->stall_until_us) {
        ++fw->counters.samples_dropped; /* the flash stalled the CPU: produced and dropped */
        return;
    }
    if ((fw->streams & HS_STREAM_MASK_SAMPLE) == 0u) {
        return;
    }
    if (hs_ptable_dirty(&fw->params)) {
        flags |= HS_SAMPLE_FLAG_PARAMS_DIRTY;
    }
    for (i = 0; i < 3u; ++i) {
        int32_t gv = fw->gyro[i], av = fw->accel[i];
        if ((gv < 0 ? -gv : gv) >= HS_FW_GYRO_SATURATED_LSB) {
            flags |= HS_SAMPLE_FLAG_GYRO_SATURATED;
        }
        if ((av < 0 ? -av : av) >= HS_FW_ACCEL_SATURATED_LSB) {
            flags |= HS_SAMPLE_FLAG_ACCEL_SATURATED;
        }
        s->gyro_raw_lsb[i] = fw->gyro[i];
        s->accel_raw_lsb[i] = fw->accel[i];
    }
    msg.type = HS_MSG_SAMPLE;
    s->device_time_us = t_us - fw->boot_at_us;
    s->temp_raw_lsb = fw->temp;
    s->sample_flags = flags;
    s->param_generation = fw->params.generation;
    s->pitch_deg = out.pitch_deg;
    s->roll_deg = out.roll_deg;
    if (hs_msg_encode(&msg, payload, sizeof payload, &len) != HS_OK ||
        !hs_send_payload(fw, HS_MSG_SAMPLE, payload, len, false, 0u)) {
        ++fw->counters.samples_dropped; /* it would not leave room for a reply: dropped, counted */
    }
}

static void hs_reboot_now(hs_fw_t *fw)
{
    uint64_t at = fw->reboot_at_us;
    hs_fw_tx_drain(fw); /* last chance for the ACK */
    hs_hal_reboot();    /* on hardware this does not return */
    hs_fw_init(fw, &fw->cfg, at);
}

bool hs_fw_poll(hs_fw_t *fw, uint64_t now_us)
{
    unsigned events;
    for (events = 0; events < HS_FW_POLL_MAX_EVENTS; ++events) {
        uint64_t horizon = now_us < fw->next_sample_us ? now_us : fw->next_sample_us;
        if (fw->reboot_pending && fw->reboot_at_us <= horizon) {
            hs_reboot_now(fw);
            continue;
        }
        if (!fw->ready) {
            if (fw->ready_at_us > now_us) {
                return true;
            }
            hs_become_ready(fw);
            continue;
        }
        if (hs_ptable_txn_open(&fw->params) && now_us - fw->last_request_us >= HS_FW_TXN_TIMEOUT_US) {
            hs_msg_t msg;
            hs_text_t t;
            hs_ptable_abort_any(&fw->params);
            hs_log_begin(&msg, &t, HS_LOG_LEVEL_WARNING, hs_ms_since_boot(fw, now_us));
            hs_text_str(&t, "transaction aborted: no request for 5 s");
            hs_log_send(fw, &msg, &t);
        }
        if (fw->next_status_us <= horizon) {
            if ((fw->streams & HS_STREAM_MASK_STATUS) != 0u) {
                hs_msg_t msg;
                hs_fill_status(fw, &msg, fw->next_status_us);
                (void)hs_send(fw, &msg, false, 0u);
            }
            fw->next_status_us += HS_FW_STATUS_PERIOD_US;
            continue;
        }
        if (fw->next_sample_us > now_us) {
            return true;
        }
        hs_produce(fw, fw->next_sample_us);
        fw->next_sample_us += fw->period_us;
    }
    return false;
}

/* ---------------------------------------------------------------------------------------------- */
/* requests                                                                                       */

static void hs_nack(hs_fw_t *fw, uint8_t reason, const hs_header_t *h, uint16_t detail)
{
    hs_msg_t msg;
    memset(&msg, 0, sizeof msg);
    msg.type = HS_MSG_NACK;
    msg.u.nack.reason = reason;
    msg.u.nack.request_type = h->msg_type;
    msg.u.nack.detail = detail;
    ++fw->counters.nacks_sent;
    (void)hs_send(fw, &msg, true, h->seq);
}

static void hs_copy_str(char *dst, size_t size, const char *src)
{
    size_t i;
    for (i = 0; i + 1u < size && src != NULL && src[i] != '\0'; ++i) {
        dst[i] = src[i];
    }
    dst[i] = '\0';
}

static void hs_device_info(const hs_fw_t *fw, uint64_t now_us, hs_msg_t *msg)
{
    hs_msg_device_info_t *d = &msg->u.device_info;
    memset(msg, 0, sizeof *msg);
    msg->type = HS_MSG_DEVICE_INFO;
    d->proto_major = HS_PROTOCOL_MAJOR;
    d->proto_minor = HS_PROTOCOL_MINOR;
    d->fw_major = HS_FW_VERSION_MAJOR;
    d->fw_minor = HS_FW_VERSION_MINOR;
    d->fw_patch = HS_FW_VERSION_PATCH;
    hs_hal_device_uid(d->device_uid);
    d->gyro_part = HS_SENSOR_PART_ITG3200;
    d->accel_part = HS_SENSOR_PART_ADXL345;
    d->gyro_chip_id = fw->sensor_ids.gyro_chip_id;
    d->accel_chip_id = fw->sensor_ids.accel_chip_id;
    d->sample_period_us = fw->period_us;
    d->schema_hash = HS_SCHEMA_HASH;
    d->capabilities = fw->cfg.capabilities;
    d->param_count = HS_PARAM_COUNT;
    d->tx_buffer_bytes = HS_FW_TX_BYTES;
    d->gyro_lsb_per_dps = HS_FW_GYRO_LSB_PER_DPS;
    d->accel_lsb_per_g = HS_FW_ACCEL_LSB_PER_G;
    d->temp_lsb_per_degc = HS_FW_TEMP_LSB_PER_DEGC;
    d->temp_offset_degc = HS_FW_TEMP_OFFSET_DEGC;
    hs_copy_str(d->board_name, sizeof d->board_name, fw->cfg.board_name);
    d->fw_build = HS_FW_BUILD;
    d->boot_id = fw->boot_id;
    d->uptime_ms = hs_ms_since_boot(fw, now_us);
}

static void hs_describe(uint16_t index, hs_msg_t *reply)
{
    hs_msg_param_description_t *d = &reply->u.param_description;
    reply->type = HS_MSG_PARAM_DESCRIPTION;
    d->index = index;
    if (index >= HS_PARAM_COUNT) {
        d->result = HS_RESULT_CODE_UNKNOWN_PARAM;
        return;
    }
    d->result = HS_RESULT_CODE_OK;
    d->param_type = hs_param_specs[index].type;
    d->param_id = hs_param_specs[index].id;
    d->param_flags = hs_param_specs[index].flags;
    d->min_bits = hs_param_specs[index].min_bits;
    d->max_bits = hs_param_specs[index].max_bits;
    d->default_bits = hs_param_specs[index].default_bits;
    hs_copy_str(d->name, sizeof d->name, hs_param_specs[index].name);
    hs_copy_str(d->unit, sizeof d->unit, hs_param_specs[index].unit);
}

static void hs_get(const hs_fw_t *fw, uint16_t id, hs_msg_t *reply)
{
    hs_msg_param_value_t *v = &reply->u.param_value;
    int i = hs_ptable_index(id);
    reply->type = HS_MSG_PARAM_VALUE;
    v->param_id = id;
    v->generation = fw->params.generation;
    if (i < 0) {
        v->result = HS_RESULT_CODE_UNKNOWN_PARAM;
        return;
    }
    v->result = HS_RESULT_CODE_OK;
    v->param_type = hs_param_specs[i].type;
    v->value_bits = fw->params.active[i]; /* the active value, even inside a transaction */
    v->value_flags = hs_ptable_value_flags(&fw->params, (unsigned)i);
}

static void hs_save(hs_fw_t *fw, uint64_t now_us, hs_msg_t *reply)
{
    hs_msg_save_result_t *s = &reply->u.save_result;
    uint16_t ids[HS_PARAM_COUNT];
    uint32_t bits[HS_PARAM_COUNT];
    uint16_t n = 0u;
    unsigned i;
    uint8_t slot = HS_STORE_NO_SLOT;
    hs_image_info_t info;

    reply->type = HS_MSG_SAVE_RESULT;
    s->generation = fw->params.generation;
    s->slot = HS_STORE_NO_SLOT;
    if (hs_ptable_txn_open(&fw->params)) {
        s->result = HS_RESULT_CODE_BUSY;
        return;
    }
    for (i = 0; i < HS_PARAM_COUNT; ++i) {
        if ((hs_param_specs[i].flags & HS_PARAM_FLAG_PERSIST) != 0u) {
            ids[n] = hs_param_specs[i].id;
            bits[n] = fw->params.active[i];
            ++n;
        }
    }
    if (hs_store_save(HS_SCHEMA_HASH, ids, bits, n, &slot, &info) != HS_STORE_OK) {
        fw->flash_error = true;
        s->result = HS_RESULT_CODE_FLASH_ERROR;
        return;
    }
    hs_ptable_saved(&fw->params);
    fw->flash_slot = slot;
    fw->flash_error = false;
    fw->stall_until_us = now_us + HS_FW_SAVE_STALL_US;
    s->result = HS_RESULT_CODE_OK;
    s->slot = slot;
    s->save_counter = info.save_counter;
    s->image_crc = info.image_crc;
}

static void hs_txn_reply(const hs_fw_t *fw, uint8_t request_type, uint16_t txn_id, const hs_txn_outcome_t *o,
                         hs_msg_t *reply)
{
    hs_msg_txn_result_t *r = &reply->u.txn_result;
    reply->type = HS_MSG_TXN_RESULT;
    r->txn_id = txn_id;
    r->request_type = request_type;
    r->result = o->result;
    r->staged_count = o->staged_count;
    r->generation = fw->params.generation;
    r->staged_crc = o->staged_crc;
}

/* Executes a request (HELLO excepted) and fills the reply. */
static void hs_execute(hs_fw_t *fw, const hs_msg_t *req, uint64_t now_us, hs_msg_t *reply)
{
    memset(reply, 0, sizeof *reply);
    switch (req->type) {
    case HS_MSG_STREAM_START:
    case HS_MSG_STREAM_STOP: {
        uint8_t mask = req->type == HS_MSG_STREAM_START ? req->u.stream_start.streams : req->u.stream_stop.streams;
        reply->type = HS_MSG_ACK;
        reply->u.ack.request_type = req->type;
        if ((mask & ~(HS_STREAM_MASK_SAMPLE | HS_STREAM_MASK_STATUS)) != 0u) {
            reply->u.ack.result = HS_RESULT_CODE_BAD_ARGUMENT;
        } else if (req->type == HS_MSG_STREAM_START) {
            fw->streams = (uint8_t)(fw->streams | mask);
        } else {
            fw->streams = (uint8_t)(fw->streams & ~mask);
        }
        reply->u.ack.detail = fw->streams;
        return;
    }
    case HS_MSG_STATUS_REQUEST:
        hs_fill_status(fw, reply, now_us);
        return;
    case HS_MSG_PARAM_DESCRIBE:
        hs_describe(req->u.param_describe.index, reply);
        return;
    case HS_MSG_PARAM_GET:
        hs_get(fw, req->u.param_get.param_id, reply);
        return;
    case HS_MSG_PARAM_SET: {
        const hs_msg_param_set_t *ps = &req->u.param_set;
        hs_set_outcome_t o = hs_ptable_set(&fw->params, ps->param_id, ps->param_type, ps->value_bits);
        hs_params_changed(fw, o.changed, now_us);
        reply->type = HS_MSG_PARAM_SET_RESULT;
        reply->u.param_set_result.param_id = ps->param_id;
        reply->u.param_set_result.result = o.result;
        reply->u.param_set_result.param_type = o.param_type;
        reply->u.param_set_result.value_bits = o.value_bits;
        reply->u.param_set_result.generation = fw->params.generation;
        reply->u.param_set_result.staged = o.staged ? 1u : 0u;
        return;
    }
    case HS_MSG_TXN_BEGIN: {
        hs_txn_outcome_t o = hs_ptable_begin(&fw->params, req->u.txn_begin.txn_id);
        hs_txn_reply(fw, req->type, req->u.txn_begin.txn_id, &o, reply);
        return;
    }
    case HS_MSG_TXN_COMMIT: {
        hs_txn_outcome_t o =
            hs_ptable_commit(&fw->params, req->u.txn_commit.txn_id, req->u.txn_commit.staged_crc);
        hs_params_changed(fw, o.changed, now_us);
        hs_txn_reply(fw, req->type, req->u.txn_commit.txn_id, &o, reply);
        return;
    }
    case HS_MSG_TXN_ABORT: {
        hs_txn_outcome_t o = hs_ptable_abort(&fw->params, req->u.txn_abort.txn_id);
        hs_txn_reply(fw, req->type, req->u.txn_abort.txn_id, &o, reply);
        return;
    }
    case HS_MSG_SAVE:
        hs_save(fw, now_us, reply);
        return;
    case HS_MSG_LOAD_DEFAULTS:
        reply->type = HS_MSG_ACK;
        reply->u.ack.request_type = req->type;
        if (hs_ptable_txn_open(&fw->params)) {
            reply->u.ack.result = HS_RESULT_CODE_BUSY;
        } else {
            hs_params_changed(fw, hs_ptable_load_defaults(&fw->params), now_us);
        }
        reply->u.ack.detail = fw->params.generation;
        return;
    case HS_MSG_REBOOT:
        reply->type = HS_MSG_ACK;
        reply->u.ack.request_type = req->type;
        if (req->u.reboot.magic != HS_REBOOT_MAGIC) {
            reply->u.ack.result = HS_RESULT_CODE_BAD_ARGUMENT;
        } else {
            fw->reboot_pending = true;
            fw->reboot_at_us = now_us + HS_FW_REBOOT_DELAY_US;
        }
        return;
    default:
        /* every request type is handled above; hs_msg_is_request guards this */
        reply->type = HS_MSG_NACK;
        reply->u.nack.reason = HS_NACK_REASON_UNKNOWN_TYPE;
        reply->u.nack.request_type = req->type;
        return;
    }
}

static void hs_request(hs_fw_t *fw, const hs_rx_frame_t *f, uint64_t now_us)
{
    hs_msg_t req, reply;
    uint8_t key[HS_FW_CACHE_KEY_BYTES];
    uint8_t payload[HS_MAX_PAYLOAD];
    size_t key_len = 0, len = 0;
    const hs_header_t *h = &f->header;

    if (hs_msg_decode(h->msg_type, f->payload, f->payload_len, &req) != HS_OK) {
        hs_decoder_note_malformed(&fw->dec);
        hs_nack(fw, HS_NACK_REASON_MALFORMED, h, 0u);
        return;
    }
    if (!hs_msg_is_request(h->msg_type)) {
        hs_nack(fw, HS_NACK_REASON_NOT_A_REQUEST, h, 0u);
        return;
    }
    fw->last_request_us = now_us;
    if (h->msg_type == HS_MSG_HELLO) {
        /* always executed; clears the cache so a new host reusing seqs never gets a stale reply */
        fw->hello_seen = true;
        fw->cache_valid = false;
        hs_device_info(fw, now_us, &reply);
        (void)hs_send(fw, &reply, true, h->seq);
        return;
    }
    if (!fw->hello_seen) {
        hs_nack(fw, HS_NACK_REASON_WRONG_STATE, h, 0u);
        return;
    }
    /* the key is the payload as re-encoded, so a short tail and its zero-filled form are one request */
    if (hs_msg_encode(&req, key, sizeof key, &key_len) != HS_OK) {
        key_len = HS_FW_CACHE_KEY_BYTES + 1u; /* not cacheable (cannot happen: requests are <= 8 bytes) */
    }
    if (fw->cache_valid && key_len <= HS_FW_CACHE_KEY_BYTES && fw->cache_seq == h->seq &&
        fw->cache_type == h->msg_type && fw->cache_key_len == key_len && memcmp(fw->cache_key, key, key_len) == 0) {
        /* a retry: answer again, do not execute again */
        if (!hs_send_payload(fw, fw->cache_reply_type, fw->cache_reply, fw->cache_reply_len, true, h->seq)) {
            ++fw->counters.frames_dropped;
        }
        return;
    }
    hs_execute(fw, &req, now_us, &reply);
    if (hs_msg_encode(&reply, payload, sizeof payload, &len) != HS_OK) {
        ++fw->counters.frames_dropped;
        return;
    }
    fw->cache_valid = key_len <= HS_FW_CACHE_KEY_BYTES && len <= HS_FW_CACHE_REPLY_BYTES;
    if (fw->cache_valid) {
        fw->cache_seq = h->seq;
        fw->cache_type = h->msg_type;
        fw->cache_key_len = (uint8_t)key_len;
        memcpy(fw->cache_key, key, key_len);
        fw->cache_reply_type = reply.type;
        fw->cache_reply_len = (uint8_t)len;
        memcpy(fw->cache_reply, payload, len);
    }
    if (!hs_send_payload(fw, reply.type, payload, len, true, h->seq)) {
        ++fw->counters.frames_dropped;
    }
}

void hs_fw_rx(hs_fw_t *fw, const uint8_t *data, size_t len, uint64_t now_us)
{
    size_t i;
    hs_rx_frame_t f;
    if (!fw->ready) {
        return; /* the UART is not listening while the firmware boots */
    }
    /* after the ACK to REBOOT nothing more is read: a request answered by this boot would be lost with it */
    for (i = 0; i < len && !fw->reboot_pending; ++i) {
        hs_rx_result_t r = hs_decoder_push(&fw->dec, data[i], &f);
        if (r == HS_RX_FRAME) {
            hs_request(fw, &f, now_us);
        } else if (r == HS_RX_ERROR) {
            /* CRC, framing, oversize: nothing in the frame can be trusted, not even its seq; counted only */
            if (f.error == HS_RXERR_BAD_VERSION) {
                hs_nack(fw, HS_NACK_REASON_BAD_VERSION, &f.header,
                        (uint16_t)(HS_PROTOCOL_MAJOR << 8 | HS_PROTOCOL_MINOR));
            } else if (f.error == HS_RXERR_UNKNOWN_TYPE) {
                hs_nack(fw, HS_NACK_REASON_UNKNOWN_TYPE, &f.header, 0u);
            }
        }
    }
}
