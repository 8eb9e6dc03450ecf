/*
 * hilstation firmware filter chain, as the board runs it (float32, no heap, bounded loops):
 *   raw counts -> causal moving median -> causal moving average -> scale, minus bias/offset
 *   gyro rate (deg/s); accel (g) -> pitch/roll (deg) -> complementary filter
 *   alpha(k) = b * (alpha(k-1) + omega(k) * Ts) + (1 - b) * alpha_A(k)              (fusion 0, the paper's)
 * or, fusion 1, the same with a gyro-bias integrator (Mahony-style):
 *   alpha(k) = b * (alpha(k-1) + (omega(k) - beta(k-1)) * Ts) + (1 - b) * alpha_A(k)
 *   beta(k)  = beta(k-1) + ki * Ts * (alpha(k) - alpha_A(k))
 * Pitch fuses gyro Y with the accelerometer pitch, roll gyro X with the accelerometer roll.
 * Thermal compensation (thermal.enable): the bias and offsets become polynomials of the die temperature,
 *   T = raw / temp_lsb_per_degc + temp_offset_degc, d = clip(T, t_min, t_max) - t_ref,
 *   rate = g / scale - bias - ((c3 d + c2) d + c1) d,   accel = a / scale - offset - ((a3 d + a2) d + a1) d
 * (float32, in this order; docs/thermal.md). A sample outside [t_min, t_max] is flagged thermal_clipped.
 * The Python chain (hilstation/filters) computes the same; docs/filter-chain.md states the tolerance.
 */
#ifndef HS_FILTER_H
#define HS_FILTER_H

#include <stdbool.h>
#include <stdint.h>

#define HS_MEDIAN_MAX 31u /* params.toml: gyro_median_len / accel_median_len max */
#define HS_AVG_MAX 64u    /* params.toml: gyro_avg_len / accel_avg_len max */

/* Trailing median of len samples; the lower middle value for even lengths. Exact (integers). */
typedef struct {
    int16_t ring[HS_MEDIAN_MAX];
    uint8_t len;
    uint8_t pos;
    bool primed; /* after a reset the window is pre-filled with the first input */
} hs_median_t;

/* Trailing mean of len samples: an exact integer sum, one float division. */
typedef struct {
    int32_t ring[HS_AVG_MAX];
    int32_t sum;
    uint8_t len;
    uint8_t pos;
    bool primed;
} hs_avg_t;

#define HS_FUSION_CF 0u      /* params.toml fusion: the paper's complementary filter */
#define HS_FUSION_CF_BIAS 1u /* ... with the gyro-bias integrator */

typedef struct {
    float b;
    float ts_s;
    float ki;        /* 1/s^2, fusion 1 only */
    uint8_t fusion;  /* HS_FUSION_* */
    float alpha_deg;
    float bias_dps;  /* beta: the estimated residual gyro bias (fusion 1), 0 at the start */
    bool primed;     /* starts at the first accelerometer angle */
} hs_cf_t;

/* Thermal compensation (params.toml thermal_*): coefficient [k][axis] multiplies d^(k+1). */
typedef struct {
    bool enable;
    float t_ref_c, t_min_c, t_max_c;
    float gyro_c[3][3];  /* deg/s per degC^(k+1) */
    float accel_c[3][3]; /* g per degC^(k+1) */
} hs_thermal_params_t;

typedef struct {
    float b;
    uint8_t fusion; /* HS_FUSION_* */
    float cf_ki;    /* 1/s^2 */
    uint8_t gyro_median_len, gyro_avg_len, accel_median_len, accel_avg_len;
    float gyro_bias_dps[3];
    float accel_offset_g[3];
    float ts_s;
    float gyro_lsb_per_dps;
    float accel_lsb_per_g;
    float temp_lsb_per_degc; /* the die temperature's scale and offset (DEVICE_INFO) */
    float temp_offset_degc;
    hs_thermal_params_t thermal;
} hs_chain_params_t;

typedef struct {
    hs_median_t gyro_median[3], accel_median[3];
    hs_avg_t gyro_avg[3], accel_avg[3];
    hs_cf_t pitch, roll;
    hs_chain_params_t p;
} hs_chain_t;

typedef struct {
    float rate_dps[3];
    float accel_g[3];
    float accel_pitch_deg, accel_roll_deg;
    float pitch_deg, roll_deg;
    bool thermal_clipped; /* compensation on and the die temperature outside [t_min, t_max] */
} hs_chain_out_t;

void hs_median_init(hs_median_t *f, uint8_t len);
int16_t hs_median_push(hs_median_t *f, int16_t x);
void hs_avg_init(hs_avg_t *f, uint8_t len);
float hs_avg_push(hs_avg_t *f, int32_t x);
void hs_cf_init(hs_cf_t *f, float b, float ts_s, uint8_t fusion, float ki);
float hs_cf_step(hs_cf_t *f, float rate_dps, float accel_angle_deg);

/* Lengths are clamped to 1..HS_MEDIAN_MAX / 1..HS_AVG_MAX (the parameter table refuses others anyway). */
void hs_chain_init(hs_chain_t *c, const hs_chain_params_t *p);
/* temp_raw: the die temperature's counts read with the gyro (used only with thermal.enable). */
void hs_chain_step(hs_chain_t *c, const int16_t gyro_raw[3], const int16_t accel_raw[3], int16_t temp_raw,
                   hs_chain_out_t *out);

#endif /* HS_FILTER_H */
