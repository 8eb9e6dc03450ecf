/* hilstation firmware filter chain. See hs_filter.h. */
#include "hs_filter.h"

#include <math.h>

#define HS_RAD_TO_DEG 57.29578f /* float32(180 / pi), the constant the Python chain uses */

static uint8_t hs_clamp_len(uint8_t len, uint8_t max)
{
    return len < 1u ? 1u : (len > max ? max : len);
}

void hs_median_init(hs_median_t *f, uint8_t len)
{
    f->len = hs_clamp_len(len, HS_MEDIAN_MAX);
    f->pos = 0;
    f->primed = false;
}

int16_t hs_median_push(hs_median_t *f, int16_t x)
{
    int16_t sorted[HS_MEDIAN_MAX];
    uint8_t i;
    uint8_t n = f->len;
    if (!f->primed) {
        for (i = 0; i < n; ++i) {
            f->ring[i] = x;
        }
        f->primed = true;
    }
    f->ring[f->pos] = x;
    f->pos = (uint8_t)((f->pos + 1u) % n);
    /* insertion sort of at most 31 values: bounded, and fast enough at 100 Hz on a Cortex-M3 */
    for (i = 0; i < n; ++i) {
        int16_t v = f->ring[i];
        uint8_t j = i;
        while (j > 0u && sorted[j - 1u] > v) {
            sorted[j] = sorted[j - 1u];
            --j;
        }
        sorted[j] = v;
    }
    return sorted[(n - 1u) / 2u];
}

void hs_avg_init(hs_avg_t *f, uint8_t len)
{
    f->len = hs_clamp_len(len, HS_AVG_MAX);
    f->pos = 0;
    f->sum = 0;
    f->primed = false;
}

float hs_avg_push(hs_avg_t *f, int32_t x)
{
    uint8_t i;
    if (!f->primed) {
        for (i = 0; i < f->len; ++i) {
            f->ring[i] = x;
        }
        f->sum = x * (int32_t)f->len;
        f->primed = true;
    }
    f->sum += x - f->ring[f->pos];
    f->ring[f->pos] = x;
    f->pos = (uint8_t)((f->pos + 1u) % f->len);
    return (float)f->sum / (float)f->len; /* |sum| < 2^24: exact in float, one rounded division */
}

void hs_cf_init(hs_cf_t *f, float b, float ts_s, uint8_t fusion, float ki)
{
    f->b = b;
    f->ts_s = ts_s;
    f->fusion = fusion;
    f->ki = ki;
    f->alpha_deg = 0.0f;
    f->bias_dps = 0.0f;
    f->primed = false;
}

float hs_cf_step(hs_cf_t *f, float rate_dps, float accel_angle_deg)
{
    if (!f->primed) {
        f->alpha_deg = accel_angle_deg;
        f->bias_dps = 0.0f;
        f->primed = true;
    }
    if (f->fusion == HS_FUSION_CF_BIAS) {
        f->alpha_deg = f->b * (f->alpha_deg + (rate_dps - f->bias_dps) * f->ts_s) + (1.0f - f->b) * accel_angle_deg;
        f->bias_dps = f->bias_dps + f->ki * f->ts_s * (f->alpha_deg - accel_angle_deg);
    } else {
        f->alpha_deg = f->b * (f->alpha_deg + rate_dps * f->ts_s) + (1.0f - f->b) * accel_angle_deg;
    }
    return f->alpha_deg;
}

void hs_chain_init(hs_chain_t *c, const hs_chain_params_t *p)
{
    uint8_t i;
    c->p = *p;
    for (i = 0; i < 3u; ++i) {
        hs_median_init(&c->gyro_median[i], p->gyro_median_len);
        hs_median_init(&c->accel_median[i], p->accel_median_len);
        hs_avg_init(&c->gyro_avg[i], p->gyro_avg_len);
        hs_avg_init(&c->accel_avg[i], p->accel_avg_len);
    }
    hs_cf_init(&c->pitch, p->b, p->ts_s, p->fusion, p->cf_ki);
    hs_cf_init(&c->roll, p->b, p->ts_s, p->fusion, p->cf_ki);
}

/* ((c3 d + c2) d + c1) d, the polynomial without its constant, in float32 and in this order */
static float hs_thermal_poly(const float c[3][3], uint8_t axis, float d)
{
    return ((c[2][axis] * d + c[1][axis]) * d + c[0][axis]) * d;
}

void hs_chain_step(hs_chain_t *c, const int16_t gyro_raw[3], const int16_t accel_raw[3], int16_t temp_raw,
                   hs_chain_out_t *out)
{
    uint8_t i;
    float ax, ay, az;
    float d = 0.0f;
    const hs_thermal_params_t *th = &c->p.thermal;
    out->thermal_clipped = false;
    if (th->enable) {
        float t = (float)temp_raw / c->p.temp_lsb_per_degc + c->p.temp_offset_degc;
        if (t < th->t_min_c) {
            t = th->t_min_c;
            out->thermal_clipped = true;
        } else if (t > th->t_max_c) {
            t = th->t_max_c;
            out->thermal_clipped = true;
        }
        d = t - th->t_ref_c;
    }
    for (i = 0; i < 3u; ++i) {
        float g = hs_avg_push(&c->gyro_avg[i], hs_median_push(&c->gyro_median[i], gyro_raw[i]));
        float a = hs_avg_push(&c->accel_avg[i], hs_median_push(&c->accel_median[i], accel_raw[i]));
        out->rate_dps[i] = g / c->p.gyro_lsb_per_dps - c->p.gyro_bias_dps[i];
        out->accel_g[i] = a / c->p.accel_lsb_per_g - c->p.accel_offset_g[i];
        if (th->enable) {
            out->rate_dps[i] -= hs_thermal_poly(th->gyro_c, i, d);
            out->accel_g[i] -= hs_thermal_poly(th->accel_c, i, d);
        }
    }
    ax = out->accel_g[0];
    ay = out->accel_g[1];
    az = out->accel_g[2];
    out->accel_roll_deg = atan2f(ay, az) * HS_RAD_TO_DEG;
    out->accel_pitch_deg = atan2f(-ax, sqrtf(ay * ay + az * az)) * HS_RAD_TO_DEG;
    out->pitch_deg = hs_cf_step(&c->pitch, out->rate_dps[1], out->accel_pitch_deg);
    out->roll_deg = hs_cf_step(&c->roll, out->rate_dps[0], out->accel_roll_deg);
}
