/* Benchmark: the image encoder (sdc/enc.h), forward with the tape and the parameter gradient
 * of a batch, for ResNet-18's width (64) and narrower ones, at the image sizes single-view
 * reconstruction can train on here (issue 14: the encoder's width is to be chosen by
 * measurement; this gives the cost side).
 *
 *   build/release/bench/bench_enc [--runs R] [--batch B] [--size S] [--threads 1,2]
 *
 * Greyscale images, 4 stages of 2 blocks, a 64-long code, group norm with width/2 groups (at
 * most 32). For each width: parameters, then per thread count one warm-up and R timed runs of
 * forward + backward; the median and minimum milliseconds per batch and images per second. The
 * codes of 1 and 2 threads are checked to be the same bytes. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sdc/enc.h"
#include "bench_util.h"

int main(int argc, char **argv)
{
    int runs = 5, B = 8, S = 64, nthr = 2, thr[2] = { 1, 2 };
    for (int i = 1; i < argc; i++) {
        if (!strcmp(argv[i], "--runs") && i + 1 < argc) runs = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--batch") && i + 1 < argc) B = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--size") && i + 1 < argc) S = atoi(argv[++i]);
        else if (!strcmp(argv[i], "--threads") && i + 1 < argc) {
            const char *t = argv[++i];
            nthr = sscanf(t, "%d,%d", &thr[0], &thr[1]);
            if (nthr < 1) nthr = 1;
        } else {
            fprintf(stderr, "usage: bench_enc [--runs R] [--batch B] [--size S] [--threads 1,2]\n");
            return 2;
        }
    }
    if (runs < 1 || runs > 1000 || B < 1 || B > 1024 || S < 32 || S > 1024) {
        fprintf(stderr, "bench_enc: --runs 1..1000, --batch 1..1024, --size 32..1024\n");
        return 2;
    }
    size_t ni = (size_t)B * S * S;
    float *img = malloc(ni * sizeof *img), code[2][1024 * 64], dcode[1024 * 64];
    uint64_t r = 12345;
    for (size_t i = 0; i < ni; i++) {
        r = r * 6364136223846793005ull + 1442695040888963407ull;
        img[i] = (float)((r >> 40) & 255) / 127.5f - 1.0f;
    }
    for (int i = 0; i < B * 64; i++) dcode[i] = (float)((i * 7919) % 13) / 13.0f - 0.5f;
    printf("encoder: %d x %d greyscale, batch %d, 4 stages x 2 blocks, code 64, %d runs\n", S, S,
           B, runs);
    printf("| width | parameters | threads | ms per batch (median) | min | images/s |\n");
    printf("|---|---|---|---|---|---|\n");
    const int widths[4] = { 8, 16, 32, 64 };
    int status = 0;
    for (int w = 0; w < 4; w++) {
        sdc_enc_config c = { 1, widths[w], 4, 2, widths[w] / 2 < 32 ? widths[w] / 2 : 32, 64,
                             1e-5f };
        sdc_encoder e;
        if (sdc_encoder_init(&e, &c, 1)) {
            fprintf(stderr, "bench_enc: init failed\n");
            return 1;
        }
        for (int k = 0; k < nthr; k++) {
            sdc_enc_tape t;
            memset(&t, 0, sizeof t);
            double *ms = malloc((size_t)runs * sizeof *ms);
            for (int rep = -1; rep < runs; rep++) {
                double t0 = bench_now_ms();
                if (sdc_encoder_forward(&e, img, B, S, S, &t, code[k], thr[k]) ||
                    sdc_encoder_backward(&e, &t, dcode, thr[k])) {
                    fprintf(stderr, "bench_enc: forward/backward failed\n");
                    return 1;
                }
                if (rep >= 0) ms[rep] = bench_now_ms() - t0;
            }
            qsort(ms, (size_t)runs, sizeof *ms, bench_cmp_double);
            double med = runs % 2 ? ms[runs / 2] : 0.5 * (ms[runs / 2 - 1] + ms[runs / 2]);
            printf("| %d | %zu | %d | %.1f | %.1f | %.1f |\n", widths[w], e.nparams, thr[k], med,
                   ms[0], 1000.0 * B / med);
            free(ms);
            sdc_enc_tape_free(&t);
        }
        if (nthr == 2 && memcmp(code[0], code[1], (size_t)B * 64 * sizeof(float)) != 0) {
            fprintf(stderr, "bench_enc: width %d: codes differ between thread counts\n", widths[w]);
            status = 1;
        }
        sdc_encoder_free(&e);
    }
    free(img);
    return status;
}
