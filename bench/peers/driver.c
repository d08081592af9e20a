/* Timing and checking driver for the generated functions.
 *
 * Built by peers.py (rhs) and jacobians.py (rhs_jac, mass) once per
 * (model, code source, function):
 *   gcc -O3 -march=x86-64-v3 -include cfg.h [-DRHS_JAC | -DMASS] [-DUSE_CASADI -I<dir>] driver.c <code>.c -lm
 * cfg.h defines NQ, NU, NP and `static const double PARAMS[NP]`.
 *
 * The function under test, and its NOUT outputs (row-major matrices):
 *   (default)  rhs      xdot (NX)
 *   -DRHS_JAC  rhs_jac  xdot (NX), A = dxdot/dx (NX x NX), B = dxdot/du (NX x NU),
 *                       the peer of lagrangen's rhs_and_jacobians
 *   -DMASS     mass     M(q) (NQ x NQ), the peer of lagrangen's mass_matrix
 *
 *   ./drv bench CALLS RUNS   warm up, then RUNS timed runs of >= CALLS calls
 *                            over 1024 fixed pseudo-random states; prints
 *                            "ns_per_call V" per run and "checksum V"
 *   ./drv check              reads K, then K lines of NX + NU numbers (x, u)
 *                            from stdin; prints the NOUT outputs per line (%.17g)
 *
 * SymPy code:  void FN(const double *x, const double *u, const double *p, double *out)
 * CasADi code: int FN(const casadi_real **arg, casadi_real **res,
 *                     casadi_int *iw, casadi_real *w, int mem), work sizes
 *              from FN_work(); arguments (x, u, p), results as above, dense.
 * The function lives in another translation unit (no LTO), so every call is
 * a real call; its outputs go into a printed checksum anyway: all of rhs's,
 * the first and the last of the matrices' (summing thousands of Jacobian
 * entries would time the driver's loop, not the function).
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

#if defined(RHS_JAC)
#define FN rhs_jac
#define NOUT (NX + NX * NX + NX * NU)
#define CASADI_HEADER "rhs_jac_casadi.h"
#elif defined(MASS)
#define FN mass
#define NOUT (NQ * NQ)
#define CASADI_HEADER "mass_casadi.h"
#else
#define FN rhs
#define NOUT NX
#define CASADI_HEADER "rhs_casadi.h"
#endif
#if defined(RHS_JAC) || defined(MASS)
#define CHECKSUM(out) ((out)[0] + (out)[NOUT - 1])
#else
static inline double checksum_all(const double *out) {
    double s = 0.0;
    for (int i = 0; i < NOUT; ++i) s += out[i];
    return s;
}
#define CHECKSUM(out) checksum_all(out)
#endif
#define CAT_(a, b) a##b
#define CAT(a, b) CAT_(a, b)

#ifdef USE_CASADI
#include CASADI_HEADER
static const casadi_real **ARG;
static casadi_real **RES;
static casadi_int *IW;
static casadi_real *W;
static int MEM;
static void setup(void) {
    casadi_int sz_arg, sz_res, sz_iw, sz_w;
    CAT(FN, _work)(&sz_arg, &sz_res, &sz_iw, &sz_w);
    ARG = calloc(sz_arg > 3 ? sz_arg : 3, sizeof *ARG);
    RES = calloc(sz_res > 3 ? sz_res : 3, sizeof *RES);
    IW = calloc(sz_iw > 0 ? sz_iw : 1, sizeof *IW);
    W = calloc(sz_w > 0 ? sz_w : 1, sizeof *W);
    CAT(FN, _incref)();
    MEM = CAT(FN, _checkout)();
}
static inline void call(const double *x, const double *u, const double *p, double *out) {
    ARG[0] = x;
    ARG[1] = u;
    ARG[2] = p;
    RES[0] = out;
#ifdef RHS_JAC
    RES[1] = out + NX;
    RES[2] = out + NX + NX * NX;
#endif
    FN(ARG, RES, IW, W, MEM);
}
#else
void FN(const double *x, const double *u, const double *p, double *out);
static void setup(void) {}
static inline void call(const double *x, const double *u, const double *p, double *out) {
    FN(x, u, p, out);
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
            double x[NX], u[NU > 0 ? NU : 1], xd[NOUT];
            for (int i = 0; i < NX; ++i)
                if (scanf("%lf", &x[i]) != 1) return 2;
            for (int i = 0; i < NU; ++i)
                if (scanf("%lf", &u[i]) != 1) return 2;
            call(x, u, PARAMS, xd);
            for (int i = 0; i < NOUT; ++i) printf(i ? " %.17g" : "%.17g", xd[i]);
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
    static double xd[NOUT];
    double chk = 0.0;
    /* warm-up: about a tenth of a run */
    for (long r = 0; r < loops / 10 + 1; ++r)
        for (int s = 0; s < NSTATES; ++s) {
            call(XS[s], US[s], PARAMS, xd);
            chk += CHECKSUM(xd);
        }
    for (int run = 0; run < runs; ++run) {
        double t0 = now();
        for (long r = 0; r < loops; ++r)
            for (int s = 0; s < NSTATES; ++s) {
                call(XS[s], US[s], PARAMS, xd);
                chk += CHECKSUM(xd);
            }
        double t1 = now();
        printf("ns_per_call %.3f\n", (t1 - t0) * 1e9 / ((double)loops * NSTATES));
        fflush(stdout);
    }
    printf("calls_per_run %ld\n", loops * NSTATES);
    printf("checksum %.17g\n", chk);
    return 0;
}
