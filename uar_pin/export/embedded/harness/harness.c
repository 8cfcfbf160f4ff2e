/* Trace replay harness of the embedded controller (host and Cortex-M under QEMU semihosting).
 *
 * Links against libuar_ctrl.a (any precision) and a trace written by uar_pin.export.embedded.write_trace
 * (uar_trace.h / uar_trace.c: the measurements, references, horizontal flags and dt of a closed-loop run).
 *
 *   harness replay        one line per tick: status, thrust[6], torque[2], observer[24] as the hex bit patterns of
 *                         uar_real (IEEE 754, 8 or 16 hex digits), then "UAR_HARNESS_END 0"
 *   harness faults        the same replay with a faulty call injected before every 37th tick (NaN/inf
 *                         measurement, reference, horizontal; bad dt); each must be rejected without touching the
 *                         state or the outputs, so the printed lines must equal those of "replay"; then checks of
 *                         an overflowing update, a failed init and a NULL context; "FAULTS injected=N violations=M"
 *   harness bench N       N ticks without printing (then a checksum): instructions per tick from two values of N
 *   harness null N        the same loop without the controller (the harness's own cost, to subtract)
 *
 * Exit status 0 when everything ran (and, for faults, no violation).
 */
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "uar_ctrl.h"
#include "uar_trace.h"

#define NOUT (1 + UAR_CTRL_NTHRUST + UAR_CTRL_NTORQUE + UAR_CTRL_NOBS)
#define NR UAR_CTRL_NR

/* the trace was written for this controller's inputs */
typedef char check_trace_nr[(UAR_TRACE_NR == UAR_CTRL_NR) ? 1 : -1];

static uar_ctrl_t ctx;
static uar_ctrl_t ctx_other;
static char line[NOUT * 17 + 16];
static char outbuf[8192];

static uar_real from_bits(uint64_t bits)
{
    uar_real v;
#if UAR_CTRL_REAL_IS_FLOAT
    uint32_t b = (uint32_t)bits;
    memcpy(&v, &b, sizeof v);
#else
    memcpy(&v, &bits, sizeof v);
#endif
    return v;
}

#if UAR_CTRL_REAL_IS_FLOAT
#define BITS_NAN 0x7FC00000u
#define BITS_INF 0x7F800000u
#define BITS_NINF 0xFF800000u
#define BITS_HUGE 0x7F7FFFFFu /* FLT_MAX */
#else
#define BITS_NAN UINT64_C(0x7FF8000000000000)
#define BITS_INF UINT64_C(0x7FF0000000000000)
#define BITS_NINF UINT64_C(0xFFF0000000000000)
#define BITS_HUGE UINT64_C(0x7FEFFFFFFFFFFFFF) /* DBL_MAX */
#endif

static char *put_hex(char *p, uint64_t v, int digits)
{
    static const char hex[] = "0123456789abcdef";
    int i;
    for (i = digits - 1; i >= 0; --i) {
        p[i] = hex[v & 0xFu];
        v >>= 4;
    }
    return p + digits;
}

static char *put_real(char *p, uar_real x)
{
#if UAR_CTRL_REAL_IS_FLOAT
    uint32_t b;
    memcpy(&b, &x, sizeof b);
    *p++ = ' ';
    return put_hex(p, b, 8);
#else
    uint64_t b;
    memcpy(&b, &x, sizeof b);
    *p++ = ' ';
    return put_hex(p, b, 16);
#endif
}

static void emit(unsigned status, const uar_real *thrust, const uar_real *torque, const uar_real *obs)
{
    char *p = put_hex(line, status, 4);
    int i;
    for (i = 0; i < UAR_CTRL_NTHRUST; ++i) p = put_real(p, thrust[i]);
    for (i = 0; i < UAR_CTRL_NTORQUE; ++i) p = put_real(p, torque[i]);
    for (i = 0; i < UAR_CTRL_NOBS; ++i) p = put_real(p, obs[i]);
    *p++ = '\n';
    *p = '\0';
    fputs(line, stdout);
}

static void load(long k, uar_real y[8], uar_real r[NR], uar_real *h, uar_real *dt)
{
    int i;
    for (i = 0; i < 8; ++i) y[i] = (uar_real)uar_trace_y[k][i];
    for (i = 0; i < NR; ++i) r[i] = (uar_real)uar_trace_r[k][i];
    *h = (uar_real)uar_trace_h[k];
    *dt = (uar_real)uar_trace_dt[k];
}

static void load_y0(uar_real y0[8])
{
    int i;
    for (i = 0; i < 8; ++i) y0[i] = (uar_real)uar_trace_y0[i];
}

/* one faulty call of kind `kind` on ctx: must be rejected with exactly `expected` and change nothing */
static int inject(int kind, long k)
{
    uar_real y[8], r[NR], h, dt, thrust[6], torque[2], obs[UAR_CTRL_NOBS];
    uar_real xc_before[UAR_CTRL_NXC], thrust_before[6], torque_before[2];
    unsigned expected = 0u, status;
    int j = (int)(k % 8), bad = 0;
    unsigned long steps = ctx.steps;
    load(k, y, r, &h, &dt);
    switch (kind) {
    case 0: y[j] = from_bits(BITS_NAN); expected = UAR_CTRL_FAULT_MEASUREMENT; break;
    case 1: y[j] = from_bits(BITS_INF); expected = UAR_CTRL_FAULT_MEASUREMENT; break;
    case 2: r[(j * 3) % NR] = from_bits(BITS_NAN); expected = UAR_CTRL_FAULT_REFERENCE; break;
    case 3: r[NR - 1 - j] = from_bits(BITS_NINF); expected = UAR_CTRL_FAULT_REFERENCE; break;
    case 4: h = from_bits(BITS_NAN); expected = UAR_CTRL_FAULT_HORIZONTAL; break;
    case 5: dt = from_bits(BITS_NAN); expected = UAR_CTRL_FAULT_DT; break;
    case 6: dt = from_bits(BITS_INF); expected = UAR_CTRL_FAULT_DT; break;
    case 7: dt = (uar_real)0; expected = UAR_CTRL_FAULT_DT; break;
    case 8: dt = -(uar_real)UAR_CTRL_DT; expected = UAR_CTRL_FAULT_DT; break;
    case 9: dt = (uar_real)UAR_CTRL_DT * (uar_real)1.11; expected = UAR_CTRL_FAULT_DT; break;
    case 10: dt = (uar_real)UAR_CTRL_DT * (uar_real)0.89; expected = UAR_CTRL_FAULT_DT; break;
    case 11: dt = from_bits(BITS_NINF); expected = UAR_CTRL_FAULT_DT; break;
    default:
        y[j] = from_bits(BITS_NAN);
        r[(j + 3) % NR] = from_bits(BITS_INF);
        dt = (uar_real)0;
        expected = UAR_CTRL_FAULT_MEASUREMENT | UAR_CTRL_FAULT_REFERENCE | UAR_CTRL_FAULT_DT;
        break;
    }
    memcpy(xc_before, UAR_CTRL_STATE(&ctx), sizeof xc_before);
    memcpy(thrust_before, ctx.last_thrust, sizeof thrust_before);
    memcpy(torque_before, ctx.last_torque, sizeof torque_before);
    status = uar_ctrl_step(&ctx, y, r, h, dt, thrust, torque, obs);
    if ((status & UAR_CTRL_FAULT_MASK) != expected || UAR_CTRL_CASE(status) != 3u) bad |= 1;
    if (memcmp(xc_before, UAR_CTRL_STATE(&ctx), sizeof xc_before) != 0) bad |= 2;
    if (memcmp(thrust, thrust_before, sizeof thrust) != 0) bad |= 4;
    if (memcmp(torque, torque_before, sizeof torque) != 0) bad |= 4;
    if (memcmp(obs, UAR_CTRL_STATE(&ctx) + UAR_CTRL_XC_OBS, sizeof obs) != 0) bad |= 8;
    if (ctx.steps != steps || ctx.consecutive_faults != 1u) bad |= 16;
    if (bad) {
        printf("VIOLATION tick %ld kind %d status %04x expected %04x flags %d\n", k, kind, status, expected, bad);
    }
    return bad != 0;
}

/* an update that overflows (measurement near the largest finite value, at a position tick) on a copy of ctx */
static int overflow_check(long k)
{
    uar_real y[8], r[NR], h, dt, thrust[6], torque[2], obs[UAR_CTRL_NOBS];
    unsigned status;
    int bad = 0;
    memcpy(&ctx_other, &ctx, sizeof ctx);
    load(k, y, r, &h, &dt);
    y[2] = from_bits(BITS_HUGE);
    status = uar_ctrl_step(&ctx_other, y, r, h, dt, thrust, torque, obs);
    if ((status & UAR_CTRL_FAULT_MASK) != UAR_CTRL_FAULT_NUMERIC) bad |= 1;
    if (memcmp(UAR_CTRL_STATE(&ctx_other), UAR_CTRL_STATE(&ctx), UAR_CTRL_NXC * sizeof(uar_real)) != 0) bad |= 2;
    if (memcmp(thrust, ctx.last_thrust, sizeof thrust) != 0 || memcmp(torque, ctx.last_torque, sizeof torque) != 0)
        bad |= 4;
    if (bad) printf("VIOLATION overflow tick %ld status %04x flags %d\n", k, status, bad);
    return bad != 0;
}

/* init with a NaN measurement: not ready, hover commands; a NULL context */
static int init_checks(void)
{
    uar_real y0[8], y[8], r[NR], h, dt, thrust[6], torque[2];
    unsigned status;
    int i, bad = 0;
    load_y0(y0);
    y0[4] = from_bits(BITS_NAN);
    status = uar_ctrl_init(&ctx_other, y0);
    if (status != (UAR_CTRL_FAULT_MEASUREMENT | UAR_CTRL_FAULT_NOT_READY)) bad |= 1;
    load(0, y, r, &h, &dt);
    status = uar_ctrl_step(&ctx_other, y, r, h, dt, thrust, torque, 0);
    if ((status & UAR_CTRL_FAULT_MASK) != UAR_CTRL_FAULT_NOT_READY) bad |= 2;
    for (i = 0; i < 6; ++i) {
        if (!(thrust[i] > (uar_real)1 && thrust[i] < (uar_real)15) || thrust[i] != thrust[0]) bad |= 4;
    }
    if (torque[0] != (uar_real)0 || torque[1] != (uar_real)0) bad |= 8;
    status = uar_ctrl_step(0, y, r, h, dt, thrust, torque, 0);
    if ((status & UAR_CTRL_FAULT_MASK) != UAR_CTRL_FAULT_NOT_READY) bad |= 16;
    if (uar_ctrl_init(0, y) != UAR_CTRL_FAULT_NOT_READY) bad |= 32;
    if (bad) printf("VIOLATION init flags %d\n", bad);
    return bad != 0;
}

static int replay(int with_faults)
{
    uar_real y0[8], y[8], r[NR], h, dt, thrust[6], torque[2], obs[UAR_CTRL_NOBS];
    long k;
    int injected = 0, violations = 0, overflow_done = 0;
    load_y0(y0);
    if (uar_ctrl_init(&ctx, y0) != 0u) {
        printf("init failed: %04x\n", ctx.status);
        return 1;
    }
    for (k = 0; k < UAR_TRACE_N; ++k) {
        unsigned status;
        if (with_faults && k % 37 == 5) {
            violations += inject(injected % 13, k);
            injected += 1;
        }
        if (with_faults && !overflow_done && k >= 100 && UAR_CTRL_STATE(&ctx)[UAR_CTRL_XC_COUNTER] == (uar_real)0) {
            violations += overflow_check(k);
            overflow_done = 1;
        }
        load(k, y, r, &h, &dt);
        status = uar_ctrl_step(&ctx, y, r, h, dt, thrust, torque, obs);
        emit(status, thrust, torque, obs);
    }
    if (with_faults) {
        violations += init_checks();
        printf("FAULTS injected=%d overflow=%d violations=%d\n", injected, overflow_done, violations);
    }
    return violations != 0;
}

typedef unsigned (*step_fn_t)(uar_ctrl_t *, const uar_real *, const uar_real *, uar_real, uar_real, uar_real *,
                              uar_real *, uar_real *);

/* the harness's own cost: the same call through the same pointer, to a function that does nothing */
static unsigned null_step(uar_ctrl_t *c, const uar_real *y, const uar_real *r, uar_real h, uar_real dt,
                          uar_real *thrust, uar_real *torque, uar_real *obs)
{
    (void)c; (void)y; (void)r; (void)h; (void)dt; (void)thrust; (void)torque; (void)obs;
    return 0u;
}

static int bench(long n, int with_controller)
{
    /* a volatile pointer: the compiler can neither inline the step nor drop the loads of the trace */
    step_fn_t volatile step = with_controller ? uar_ctrl_step : null_step;
    uar_real y0[8], y[8], r[NR], h, dt, thrust[6] = {0}, torque[2];
    uint32_t sum = 0u;
    long k;
    load_y0(y0);
    if (uar_ctrl_init(&ctx, y0) != 0u) return 1;
    for (k = 0; k < n; ++k) {
        load(k % UAR_TRACE_N, y, r, &h, &dt);
        sum = sum * 31u + step(&ctx, y, r, h, dt, thrust, torque, 0);
    }
    printf("BENCH n=%ld controller=%d checksum=%08lx thrust0=%08lx\n", n, with_controller, (unsigned long)sum,
           (unsigned long)(uint32_t)(thrust[0] * (uar_real)1000));
    return 0;
}

int main(int argc, char **argv)
{
    const char *mode = argc > 1 ? argv[1] : "replay";
    long n = argc > 2 ? atol(argv[2]) : 100;
    int rc;
    setvbuf(stdout, outbuf, _IOFBF, sizeof outbuf);
    printf("UAR_HARNESS %s precision=%s kind=%s ticks=%d sizeof(uar_ctrl_t)=%lu\n", mode,
           UAR_CTRL_REAL_IS_FLOAT ? "float" : "double", UAR_CTRL_KIND, (int)UAR_TRACE_N,
           (unsigned long)sizeof(uar_ctrl_t));
    if (strcmp(mode, "replay") == 0) {
        rc = replay(0);
    } else if (strcmp(mode, "faults") == 0) {
        rc = replay(1);
    } else if (strcmp(mode, "bench") == 0) {
        rc = bench(n, 1);
    } else if (strcmp(mode, "null") == 0) {
        rc = bench(n, 0);
    } else {
        printf("unknown mode %s: expected replay, faults, bench N or null N\n", mode);
        rc = 2;
    }
    printf("UAR_HARNESS_END %d\n", rc);
    fflush(stdout);
    return rc;
}
