/*
 * The C filter chain (float32, as on the Cortex-M3) against the Python chain's outputs in
 * vectors/filter/NAME.txt. Prints the largest differences and "N passed, M failed" per tolerance.
 *   test_filter FILE...
 * A line: gyro x y z, accel x y z, temperature (raw counts); then the Python chain's rate x y z (deg/s),
 * accel x y z (g), accel pitch, accel roll, pitch, roll (deg) and thermal_clipped (0/1).
 * Tolerances (docs/filter-chain.md): scaled rates and accelerations 1e-6 (the same float32 operations, the
 * thermal compensation's included),
 * accelerometer angles 1e-4 deg (atan2f vs numpy's float32 arctan2), complementary-filtered angles 1e-3 deg
 * (the C recurrence runs in float32, Python's in float64).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hs_filter.h"

#define TOL_RATE 1e-6
#define TOL_ACC_ANGLE 1e-4
#define TOL_CF 1e-3

static int read_params(FILE *f, hs_chain_params_t *p)
{
    char line[1024];
    unsigned gm, ga, am, aa, fusion, th;
    double b, bx, by, bz, ox, oy, oz, ts, gs, as, ki, tl, to, tr, tmin, tmax;
    double gc[9], ac[9];
    int k;
    while (fgets(line, sizeof line, f) != NULL) {
        if (strncmp(line, "# params", 8) != 0) {
            continue;
        }
        if (sscanf(line,
                   "# params b=%lf gyro_median_len=%u gyro_avg_len=%u accel_median_len=%u accel_avg_len=%u "
                   "gyro_bias_dps=%lf %lf %lf accel_offset_g=%lf %lf %lf ts_s=%lf gyro_lsb_per_dps=%lf "
                   "accel_lsb_per_g=%lf fusion=%u cf_ki=%lf",
                   &b, &gm, &ga, &am, &aa, &bx, &by, &bz, &ox, &oy, &oz, &ts, &gs, &as, &fusion, &ki) != 16) {
            return 0;
        }
        if (fgets(line, sizeof line, f) == NULL ||
            sscanf(line,
                   "# thermal enable=%u temp_lsb_per_degc=%lf temp_offset_degc=%lf t_ref_c=%lf t_min_c=%lf "
                   "t_max_c=%lf gyro_c=%lf %lf %lf %lf %lf %lf %lf %lf %lf "
                   "accel_c=%lf %lf %lf %lf %lf %lf %lf %lf %lf",
                   &th, &tl, &to, &tr, &tmin, &tmax, &gc[0], &gc[1], &gc[2], &gc[3], &gc[4], &gc[5], &gc[6], &gc[7],
                   &gc[8], &ac[0], &ac[1], &ac[2], &ac[3], &ac[4], &ac[5], &ac[6], &ac[7], &ac[8]) != 24) {
            return 0;
        }
        p->temp_lsb_per_degc = (float)tl;
        p->temp_offset_degc = (float)to;
        p->thermal.enable = th != 0u;
        p->thermal.t_ref_c = (float)tr;
        p->thermal.t_min_c = (float)tmin;
        p->thermal.t_max_c = (float)tmax;
        for (k = 0; k < 9; ++k) { /* order by order, x y z within an order */
            p->thermal.gyro_c[k / 3][k % 3] = (float)gc[k];
            p->thermal.accel_c[k / 3][k % 3] = (float)ac[k];
        }
        p->b = (float)b;
        p->fusion = (uint8_t)fusion;
        p->cf_ki = (float)ki;
        p->gyro_median_len = (uint8_t)gm;
        p->gyro_avg_len = (uint8_t)ga;
        p->accel_median_len = (uint8_t)am;
        p->accel_avg_len = (uint8_t)aa;
        p->gyro_bias_dps[0] = (float)bx;
        p->gyro_bias_dps[1] = (float)by;
        p->gyro_bias_dps[2] = (float)bz;
        p->accel_offset_g[0] = (float)ox;
        p->accel_offset_g[1] = (float)oy;
        p->accel_offset_g[2] = (float)oz;
        p->ts_s = (float)ts;
        p->gyro_lsb_per_dps = (float)gs;
        p->accel_lsb_per_g = (float)as;
        return 1;
    }
    return 0;
}

int main(int argc, char **argv)
{
    int file;
    unsigned passed = 0, failed = 0;
    for (file = 1; file < argc; ++file) {
        FILE *f = fopen(argv[file], "r");
        hs_chain_params_t p;
        hs_chain_t chain;
        double max_rate = 0, max_accel = 0, max_acc = 0, max_cf = 0;
        long n = 0, clip_mismatch = 0;
        int g[3], a[3], t, clipped;
        double e[12];
        if (f == NULL || !read_params(f, &p)) {
            printf("FAIL %s: cannot read the vector file\n", argv[file]);
            return 2;
        }
        hs_chain_init(&chain, &p);
        while (fscanf(f, "%d %d %d %d %d %d %d %lf %lf %lf %lf %lf %lf %lf %lf %lf %lf %d", &g[0], &g[1], &g[2],
                      &a[0], &a[1], &a[2], &t, &e[0], &e[1], &e[2], &e[3], &e[4], &e[5], &e[6], &e[7], &e[8],
                      &e[9], &clipped) == 18) {
            int16_t gr[3], ar[3];
            hs_chain_out_t out;
            int i;
            for (i = 0; i < 3; ++i) {
                gr[i] = (int16_t)g[i];
                ar[i] = (int16_t)a[i];
            }
            hs_chain_step(&chain, gr, ar, (int16_t)t, &out);
            for (i = 0; i < 3; ++i) {
                max_rate = fmax(max_rate, fabs((double)out.rate_dps[i] - e[i]));
                max_accel = fmax(max_accel, fabs((double)out.accel_g[i] - e[3 + i]));
            }
            max_acc = fmax(max_acc, fmax(fabs((double)out.accel_pitch_deg - e[6]), fabs((double)out.accel_roll_deg - e[7])));
            max_cf = fmax(max_cf, fmax(fabs((double)out.pitch_deg - e[8]), fabs((double)out.roll_deg - e[9])));
            clip_mismatch += (out.thermal_clipped ? 1 : 0) != clipped;
            ++n;
        }
        fclose(f);
        printf("%s: %ld samples, max |C - Python|: rate %.3g deg/s, accel %.3g g, accel angle %.3g deg, "
               "filtered angle %.3g deg; thermal_clipped differs on %ld\n",
               argv[file], n, max_rate, max_accel, max_acc, max_cf, clip_mismatch);
        if (n > 0 && max_rate <= TOL_RATE && max_accel <= TOL_RATE && max_acc <= TOL_ACC_ANGLE && max_cf <= TOL_CF &&
            clip_mismatch == 0) {
            ++passed;
        } else {
            ++failed;
        }
    }
    printf("filter: %u passed, %u failed\n", passed, failed);
    return failed == 0u ? 0 : 1;
}
