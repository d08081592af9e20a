/* Timing and checking driver for the generated right-hand sides.
 *
 * Built by peers.py once per (model, code source):
 *   gcc -O3 -march=x86-64-v3 -include cfg.h [-DUSE_CASADI -I<dir>] driver.c <rhs>.c -lm
 * cfg.h defines NQ, NU, NP and `static const double PARAMS[NP]`.
 *
 *   ./drv bench CALLS RUNS   warm up, then RUNS timed runs of >= CALLS calls
 *                            over 1024 fixed pseudo-random states; prints
 *                            "ns_per_call V" per run and "checksum V"
 *   ./drv check              reads K, then K lines of NX + NU numbers (x, u)
 *                            from stdin; prints xdot per line (%.17g)
 *
 * SymPy code:  void rhs(const double *x, const double *u, const double *p, double *xdot)
 * CasADi code: int rhs(const casadi_real **arg, casadi_real **res,
 *                      casadi_int *iw, casadi_real *w, int mem), work sizes
 *              from rhs_work(); arguments (x, u, p), result xdot.
 * The rhs lives in another translation unit (no LTO), so every call is a
 * real call; the outputs are summed into a printed checksum anyway.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define NX (2 * NQ)
#define NSTATES 1024
#define PI 3.14159265358979323846

#ifdef USE_CASADI
#include "rhs_casadi.h"
static const casadi_real **ARG;
static casadi_real **RES;
static casadi_int *IW;
static casadi_real *W;
static int MEM;
static void setup(void) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    rhs_work(&sz_arg, &sz_res, &sz_iw, &sz_w);
    ARG = calloc(sz_arg > 3 ? sz_arg : 3, sizeof *ARG);
    RES = calloc(sz_res > 1 ? sz_res : 1, sizeof *RES);
    IW = calloc(sz_iw > 0 ? sz_iw : 1, sizeof *IW);
    W = calloc(sz_w > 0 ? sz_w : 1, sizeof *W);
    rhs_incref();
    MEM = rhs_checkout();
}
static inline void call(const double *x, const double *u, const double *p, double *xdot) {
    ARG[0] = x;
    ARG[1] = u;
    ARG[2] = p;
    RES[0] = xdot;
    rhs(ARG, RES, IW, W, MEM);
}
#else
void rhs(const double *x, const double *u, const double *p, double *xdot);
static void setup(void) {}
static inline void call(const double *x, const double *u, const double *p, double *xdot) {
    rhs(x, u, p, xdot);
}
#endif

static uint64_t lcg_state = 1;
static double next_uniform(void) { /* same LCG as generated/benches/rhs.rs */
    lcg_state = lcg_state * 6364136223846793005ULL + 1442695040888963407ULL;
    return (double)(lcg_state >> 11) / 9007199254740992.0;
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

static double XS[NSTATES][NX], US[NSTATES][NU > 0 ? NU : 1];

int main(int argc, char **argv) {
    setup();
    if (argc >= 2 && strcmp(argv[1], "check") == 0) {
        int k;
        if (scanf("%d", &k) != 1) return 2;
        for (int s = 0; s < k; ++s) {
            double x[NX], u[NU > 0 ? NU : 1], xd[NX];
            for (int i = 0; i < NX; ++i)
                if (scanf("%lf", &x[i]) != 1) return 2;
            for (int i = 0; i < NU; ++i)
                if (scanf("%lf", &u[i]) != 1) return 2;
            call(x, u, PARAMS, xd);
            for (int i = 0; i < NX; ++i) printf(i ? " %.17g" : "%.17g", xd[i]);
            printf("\n");
        }
        return 0;
    }
    if (argc < 4 || strcmp(argv[1], "bench") != 0) {
        fprintf(stderr, "usage: %s bench CALLS RUNS | check\n", argv[0]);
        return 2;
    }
    long calls = atol(argv[2]);
    int runs = atoi(argv[3]);
    /* theta in [-pi, pi], theta_dot in [-5, 5], u in [-1, 1] */
    for (int s = 0; s < NSTATES; ++s) {
        for (int i = 0; i < NQ; ++i) XS[s][i] = -PI + 2.0 * PI * next_uniform();
        for (int i = NQ; i < NX; ++i) XS[s][i] = -5.0 + 10.0 * next_uniform();
        for (int i = 0; i < NU; ++i) US[s][i] = -1.0 + 2.0 * next_uniform();
    }
    long loops = (calls + NSTATES - 1) / NSTATES;
    double xd[NX], chk = 0.0;
    /* warm-up: about a tenth of a run */
    for (long r = 0; r < loops / 10 + 1; ++r)
        for (int s = 0; s < NSTATES; ++s) {
            call(XS[s], US[s], PARAMS, xd);
            for (int i = 0; i < NX; ++i) chk += xd[i];
        }
    for (int run = 0; run < runs; ++run) {
        double t0 = now();
        for (long r = 0; r < loops; ++r)
            for (int s = 0; s < NSTATES; ++s) {
                call(XS[s], US[s], PARAMS, xd);
                for (int i = 0; i < NX; ++i) chk += xd[i];
            }
        double t1 = now();
        printf("ns_per_call %.3f\n", (t1 - t0) * 1e9 / ((double)loops * NSTATES));
        fflush(stdout);
    }
    printf("calls_per_run %ld\n", loops * NSTATES);
    printf("checksum %.17g\n", chk);
    return 0;
}
