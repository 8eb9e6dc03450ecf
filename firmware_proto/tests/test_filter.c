/*
 * The C filter chain (float32, as on the Cortex-M3) against the Python chain's outputs in
 * vectors/filter/NAME.txt. Prints the largest differences and "N passed, M failed" per tolerance.
 *   test_filter FILE...
 * Tolerances (docs/filter-chain.md): scaled rates and accelerations 1e-6 (the same float32 operations),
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
    unsigned gm, ga, am, aa, fusion;
    double b, bx, by, bz, ox, oy, oz, ts, gs, as, ki;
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
        double max_rate = 0, max_acc = 0, max_cf = 0;
        long n = 0;
        int g[3], a[3];
        double e[7];
        if (f == NULL || !read_params(f, &p)) {
            printf("FAIL %s: cannot read the vector file\n", argv[file]);
            return 2;
        }
        hs_chain_init(&chain, &p);
        while (fscanf(f, "%d %d %d %d %d %d %lf %lf %lf %lf %lf %lf %lf", &g[0], &g[1], &g[2], &a[0], &a[1], &a[2],
                      &e[0], &e[1], &e[2], &e[3], &e[4], &e[5], &e[6]) == 13) {
            int16_t gr[3], ar[3];
            hs_chain_out_t out;
            int i;
            for (i = 0; i < 3; ++i) {
                gr[i] = (int16_t)g[i];
                ar[i] = (int16_t)a[i];
            }
            hs_chain_step(&chain, gr, ar, &out);
            for (i = 0; i < 3; ++i) {
                max_rate = fmax(max_rate, fabs((double)out.rate_dps[i] - e[i]));
            }
            max_acc = fmax(max_acc, fmax(fabs((double)out.accel_pitch_deg - e[3]), fabs((double)out.accel_roll_deg - e[4])));
            max_cf = fmax(max_cf, fmax(fabs((double)out.pitch_deg - e[5]), fabs((double)out.roll_deg - e[6])));
            ++n;
        }
        fclose(f);
        printf("%s: %ld samples, max |C - Python|: rate %.3g deg/s, accel angle %.3g deg, filtered angle %.3g deg\n",
               argv[file], n, max_rate, max_acc, max_cf);
        if (n > 0 && max_rate <= TOL_RATE && max_acc <= TOL_ACC_ANGLE && max_cf <= TOL_CF) {
            ++passed;
        } else {
            ++failed;
        }
    }
    printf("filter: %u passed, %u failed\n", passed, failed);
    return failed == 0u ? 0 : 1;
}
