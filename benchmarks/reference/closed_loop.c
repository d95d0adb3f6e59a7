/*
 * closed_loop.c -- servogantry's own reference loop, plain C99 + libm.
 *
 * The benchmarks (benchmarks/anchors.py) compile this file into a temporary
 * directory and time it in the same invocation as servogantry, so every
 * "ratio to C" they print is checkable from a clone:
 *
 *     gcc -std=c99 -O2 -march=native -ffp-contract=off -o closed_loop closed_loop.c -lm
 *     ./closed_loop asmc 5                      best wall time of 5 runs
 *     ./closed_loop pid 1 T=2                   a 2-s horizon
 *     ./closed_loop asmc 5 integrator=dp5       Dormand-Prince 5, 1 step/sample
 *     ./closed_loop asmc 1 lam=500 k1=500       any parameter by name
 *
 * Usage: closed_loop pid|asmc [repeats] [name=value ...].  Prints one
 * "name value" line per result (the metrics of the last run, the number of
 * right-hand-side evaluations, the best wall time of `repeats` identical
 * runs, CLOCK_MONOTONIC) for benchmarks/anchors.py to parse.  Names are
 * those of struct config below (nsub = sub-steps per sample, integrator =
 * rk4 or dp5).
 *
 * The loop is servogantry's configuration of scenario "sine" on the X axis
 * (benchmarks/anchors.py), equations of docs/theory.md:
 *
 *   plant, docs/theory.md eqs. (1)-(3):
 *     M y'' + C y' + K y = K_F K_u u - F_f + d,  y = x1, x2 = y'
 *     M = 1 kg, C = 0.4 N s/m, K = 100 N/m, K_F K_u = 10 N/V, |u| <= 10 V
 *   LuGre, eqs. (4)-(6):
 *     z' = x2 - sigma0 |x2|/g(x2) z,  F_f = beta0 z + beta1 z' (+ sigma2 x2),
 *     g(v) = Fc + (Fs - Fc) exp(-(v/vs)^2);  sigma0 = beta0 = 1e5 N/m,
 *     beta1 = 316.2 N s/m, Fc = 1 N, Fs = 1.5 N, vs = 1e-3 m/s, sigma2 = 0
 *   disturbance d(t) = 0.2 sin(2 pi t) + 0.1 sin(2 pi 5 t) N
 *   reference yd(t) = 1 mm sin(2 pi 0.5 t), with yd' and yd'' analytic
 *   10 s at Ts = 100 us (N = 100 000 samples), plant starting at rest at 0.
 *
 * One sample k, t_k = k Ts, in this order:
 *   1. e_k = x1(t_k) - yd(t_k)  (true position: the metrics)
 *   2. encoder: y_k = q floor(x1/q + 0.5), q = 0.1 um (round to nearest)
 *   3. velocity: w_k = (y_k - y_{k-1})/Ts, y_{-1} = y_0;
 *      v_k = a v_{k-1} + (1 - a) w_k, v_{-1} = 0, a = exp(-2 pi 2000 Ts)
 *   4. the controller forms u_k from (t_k, y_k, v_k) and its state, clips it
 *      to |u| <= umax, then advances its own state (below)
 *   5. the plant is integrated from t_k to t_k + Ts with u_k held:
 *      rk4: classic RK4, nsub = 10 equal sub-steps, d(t) at the stage times;
 *      dp5: Dormand-Prince 5 (Hairer, Norsett & Wanner, Table II.5.2), nsub
 *      = 1 step, and a step whose velocity changes sign is redone as two
 *      steps meeting at the zero of the velocity's cubic Hermite
 *      interpolant (values and slopes at both ends; 40 bisections).  The
 *      slope at the step's end (the 7th stage, weight zero in the solution)
 *      is evaluated only where such a reversal is located.
 *   metrics over k = 0..N-1: rms_e and max_e of e_k; rms_e_1s, max_e_1s over
 *   t_k >= 1 s; rms_u of u_k; tv_u_per_s = sum_k>0 |u_k - u_{k-1}| / (N Ts).
 *
 * PID (docs/theory.md, baselines): e_r = yd - y_k,
 *   u = (Kp e_r + Ki I + Kd (yd' - v_k) + yd'') / b,  b = K_F K_u / M,
 *   triple pole at w = 2 pi 40 rad/s: Kp = 3 w^2, Ki = w^3, Kd = 3 w;
 *   after u is formed I += Ts e_r unless u was clipped.
 *
 * ASMC, eqs. (8)-(15) with the sampled-data options of docs/theory.md
 * (boundary layer, projection, dead zone, anti-windup, Euler observer),
 * x1 = y_k, x2 = v_k, the controller's model equal to the plant:
 *   (8)  e = x1 - yd, e' = x2 - yd', s = e' + lambda e
 *   (9)  u = (1/b)[a2 x1 + a1 x2 + yd'' - lambda e'
 *                  + th1 z0 + th2 x2 - th3 r z1
 *                  - k1 s - k2 |s|^alpha sign(s) - D sat(s/phi)],
 *        r = |x2|/g(x2), a1 = C/M, a2 = K/M; summed in this order
 *   then, unless u was clipped, forward Euler at Ts of
 *   (12) th1' = -gamma1 z0 s   (13) th2' = -gamma2 x2 s
 *   (14) th3' = gamma3 r z1 s  (15) D' = gammaD |s|, only while |s| >= phi,
 *        each th_i projected onto [0.1, 3] x its true value of eq. (7)
 *        (beta0/M, beta1/M, beta1 sigma0/M), D onto [0, Dmax];
 *   and always the dual observer, forward Euler at Ts (the exact update of
 *   the linear part where sigma0 r Ts > 1, never reached in this scenario):
 *   (10) z0' = x2 - sigma0 r z0 - l0 s
 *   (11) z1' = x2 - sigma0 r z1 + l1 r s
 *   all right-hand sides with the values that formed u.  Gains:
 *   lambda = k1 = 2 pi 40 1/s, k2 = 2, alpha = 0.5, phi = 1e-3 m/s,
 *   l0 = l1 = 10, gamma1 = 1e14, gamma2 = 1e9, gamma3 = 1e19,
 *   gammaD = 1e3, Dmax = 2 m/s^2; th_i(0) = 0.5 x true, z0 = z1 = D = 0.
 *
 * Every expression is evaluated in the order servogantry's compiled loop
 * uses.  numba does not fuse multiply-adds; built as above (no contraction)
 * this program performs the same IEEE operations and, on the same libm,
 * reproduces servogantry's metrics to the last printed digit.  Any other
 * difference (a fused multiply-add, another libm, another summation order)
 * is amplified by the 0.1-um quantiser into metric differences of about
 * 1e-5 (PID) to 1e-3 (ASMC) relative: the loop's own floor, the tolerance
 * for comparing with a different implementation.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#define PI 3.14159265358979323846
#define TWO_PI (2.0 * PI)

enum { RK4, DP5 };

struct config {
    /* plant, eqs. (1)-(6), and disturbance */
    double M, C, K, KFKu, umax;
    double sigma0, beta0, beta1, Fc, Fs, vs, sigma2;
    double d1, f1, d2, f2;
    /* scenario, sensor, velocity filter */
    double A, f, T, Ts, q, fc;
    int integrator, nsub;
    /* PID */
    double Kp, Ki, Kd;
    /* ASMC */
    double lam, k1, k2, alpha, phi, l0, l1;
    double gamma1, gamma2, gamma3, gammaD, Dmax;
    double th_init, th_min, th_max;
};

struct outcome {
    double rms_e, max_e, rms_e_1s, max_e_1s, rms_u, tv_u;
    double th_ratio[3], D;
    long rhs_evals;
};

static void defaults(struct config *c)
{
    const double w = TWO_PI * 40.0;
    *c = (struct config){
        .M = 1.0, .C = 0.4, .K = 100.0, .KFKu = 10.0, .umax = 10.0,
        .sigma0 = 1e5, .beta0 = 1e5, .beta1 = 316.2, .Fc = 1.0, .Fs = 1.5, .vs = 1e-3,
        .sigma2 = 0.0,
        .d1 = 0.2, .f1 = 1.0, .d2 = 0.1, .f2 = 5.0,
        .A = 1e-3, .f = 0.5, .T = 10.0, .Ts = 1e-4, .q = 1e-7, .fc = 2000.0,
        .integrator = RK4, .nsub = 0,           /* 0: 10 for rk4, 1 for dp5 */
        .Kp = 3.0 * w * w, .Ki = pow(w, 3.0), .Kd = 3.0 * w,
        .lam = w, .k1 = w, .k2 = 2.0, .alpha = 0.5, .phi = 1e-3, .l0 = 10.0, .l1 = 10.0,
        .gamma1 = 1e14, .gamma2 = 1e9, .gamma3 = 1e19, .gammaD = 1e3, .Dmax = 2.0,
        .th_init = 0.5, .th_min = 0.1, .th_max = 3.0,
    };
}

/* ---------------------------------------------------------------- plant -- */

/* Precomputed constants of the right-hand side. */
struct plant {
    double M, C, K, sigma0, beta0, beta1, Fc, dF, vs, sigma2;
    double d1, w1, d2, w2;
};

/* Eqs. (2) and (4)-(6): slopes (x1', x2', z') at t for the actuator force F. */
static inline void slopes(const struct plant *p, double t, const double x[3], double F,
                          double dx[3])
{
    const double v = x[1];
    const double r = v / p->vs;
    const double g = p->Fc + p->dF * exp(-(r * r));
    const double zdot = v - p->sigma0 * fabs(v) / g * x[2];
    const double Ff = p->beta0 * x[2] + p->beta1 * zdot + p->sigma2 * v;
    double d = p->d1 * sin(p->w1 * t);
    d += p->d2 * sin(p->w2 * t);
    dx[0] = v;
    dx[1] = (F - p->C * v - p->K * x[0] - Ff + d) / p->M;
    dx[2] = zdot;
}

/* n classic RK4 steps over [t0, t0 + Ts], force F held. */
static long advance_rk4(const struct plant *p, double t0, double Ts, int n, double x[3], double F)
{
    const double h = Ts / n;
    double k1[3], k2[3], k3[3], k4[3], xs[3];
    for (int j = 0; j < n; j++) {
        const double t = t0 + j * h;
        slopes(p, t, x, F, k1);
        for (int i = 0; i < 3; i++) xs[i] = x[i] + 0.5 * h * k1[i];
        slopes(p, t + 0.5 * h, xs, F, k2);
        for (int i = 0; i < 3; i++) xs[i] = x[i] + 0.5 * h * k2[i];
        slopes(p, t + 0.5 * h, xs, F, k3);
        for (int i = 0; i < 3; i++) xs[i] = x[i] + h * k3[i];
        slopes(p, t + h, xs, F, k4);
        for (int i = 0; i < 3; i++)
            x[i] = x[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return 4L * n;
}

/* Dormand-Prince 5(4) coefficients; the zero ones are left out below. */
static const double C2 = 1.0 / 5.0, C3 = 3.0 / 10.0, C4 = 4.0 / 5.0, C5 = 8.0 / 9.0;
static const double A21 = 1.0 / 5.0;
static const double A31 = 3.0 / 40.0, A32 = 9.0 / 40.0;
static const double A41 = 44.0 / 45.0, A42 = -56.0 / 15.0, A43 = 32.0 / 9.0;
static const double A51 = 19372.0 / 6561.0, A52 = -25360.0 / 2187.0, A53 = 64448.0 / 6561.0,
                    A54 = -212.0 / 729.0;
static const double A61 = 9017.0 / 3168.0, A62 = -355.0 / 33.0, A63 = 46732.0 / 5247.0,
                    A64 = 49.0 / 176.0, A65 = -5103.0 / 18656.0;
static const double B1 = 35.0 / 384.0, B3 = 500.0 / 1113.0, B4 = 125.0 / 192.0,
                    B5 = -2187.0 / 6784.0, B6 = 11.0 / 84.0;

/* One Dormand-Prince 5 step of size h from (t, x) into out; k[0] holds the
 * slope at (t, x), the stages 2..6 go to k[1..5].  Six stages: the slope at
 * the end (stage 7) is left to the caller. */
static void dp5_step(const struct plant *p, double t, double h, const double x[3], double F,
                     double k[7][3], double out[3])
{
    double xs[3];
    for (int i = 0; i < 3; i++) xs[i] = x[i] + h * (A21 * k[0][i]);
    slopes(p, t + C2 * h, xs, F, k[1]);
    for (int i = 0; i < 3; i++) xs[i] = x[i] + h * (A31 * k[0][i] + A32 * k[1][i]);
    slopes(p, t + C3 * h, xs, F, k[2]);
    for (int i = 0; i < 3; i++)
        xs[i] = x[i] + h * (A41 * k[0][i] + A42 * k[1][i] + A43 * k[2][i]);
    slopes(p, t + C4 * h, xs, F, k[3]);
    for (int i = 0; i < 3; i++)
        xs[i] = x[i] + h * (A51 * k[0][i] + A52 * k[1][i] + A53 * k[2][i] + A54 * k[3][i]);
    slopes(p, t + C5 * h, xs, F, k[4]);
    for (int i = 0; i < 3; i++)
        xs[i] = x[i] + h * (A61 * k[0][i] + A62 * k[1][i] + A63 * k[2][i] + A64 * k[3][i]
                            + A65 * k[4][i]);
    slopes(p, t + h, xs, F, k[5]);
    for (int i = 0; i < 3; i++)
        out[i] = x[i] + h * (B1 * k[0][i] + B3 * k[2][i] + B4 * k[3][i] + B5 * k[4][i]
                             + B6 * k[5][i]);
}

/* Fraction of a step of size h where the cubic Hermite interpolant of the
 * velocity (v0, v1 at the ends, slopes a0, a1) is zero; v0 v1 < 0. */
static double reversal_fraction(double v0, double a0, double v1, double a1, double h)
{
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 40; it++) {
        const double s = 0.5 * (lo + hi), s2 = s * s, s3 = s2 * s;
        const double v = (2.0 * s3 - 3.0 * s2 + 1.0) * v0 + (s3 - 2.0 * s2 + s) * h * a0
                         + (-2.0 * s3 + 3.0 * s2) * v1 + (s3 - s2) * h * a1;
        if ((v > 0.0) == (v0 > 0.0))
            lo = s;
        else
            hi = s;
    }
    return 0.5 * (lo + hi);
}

/* n Dormand-Prince 5 steps over [t0, t0 + Ts], force F held, reversals located. */
static long advance_dp5(const struct plant *p, double t0, double Ts, int n, double x[3], double F)
{
    const double h = Ts / n;
    double k[7][3], out[3], mid[3];
    long evals = 0;
    for (int j = 0; j < n; j++) {
        const double t = t0 + j * h;
        slopes(p, t, x, F, k[0]);
        dp5_step(p, t, h, x, F, k, out);
        evals += 6;
        if (x[1] * out[1] < 0.0) {
            slopes(p, t + h, out, F, k[6]);
            const double h1 = reversal_fraction(x[1], k[0][1], out[1], k[6][1], h) * h;
            dp5_step(p, t, h1, x, F, k, mid);
            slopes(p, t + h1, mid, F, k[0]);
            dp5_step(p, t + h1, h - h1, mid, F, k, out);
            evals += 12;
        }
        x[0] = out[0];
        x[1] = out[1];
        x[2] = out[2];
    }
    return evals;
}

/* ---------------------------------------------------------- controllers -- */

static double clip(double v, double lo, double hi) { return v < lo ? lo : (v > hi ? hi : v); }

struct asmc_state {
    double z0, z1, th[3], D;
};

/* One ASMC sample, eqs. (8)-(15): returns the clipped command, advances st. */
static double asmc_sample(const struct config *c, const double th_true[3], struct asmc_state *st,
                          double y, double v, double yd, double yd1, double yd2)
{
    const double b = c->KFKu / c->M, a1 = c->C / c->M, a2 = c->K / c->M, Ts = c->Ts;
    const double e = y - yd, ed = v - yd1;
    const double s = ed + c->lam * e;                              /* (8) */
    const double w = v / c->vs;
    const double g = c->Fc + (c->Fs - c->Fc) * exp(-(w * w));
    const double r = fabs(v) / g;
    const double sgn = s > 0.0 ? 1.0 : (s < 0.0 ? -1.0 : 0.0);
    const double sat = clip(s / c->phi, -1.0, 1.0);
    const double z0 = st->z0, z1 = st->z1;
    double uu = a2 * y + a1 * v + yd2 - c->lam * ed;               /* (9) */
    uu = uu + st->th[0] * z0 + st->th[1] * v - st->th[2] * r * z1;
    uu = (uu - c->k1 * s - c->k2 * pow(fabs(s), c->alpha) * sgn - st->D * sat) / b;
    const double u = clip(uu, -c->umax, c->umax);
    if (u == uu) {                                 /* anti-windup: frozen while clipped */
        st->th[0] += Ts * (-c->gamma1 * z0 * s);                  /* (12) */
        st->th[1] += Ts * (-c->gamma2 * v * s);                   /* (13) */
        st->th[2] += Ts * (c->gamma3 * r * z1 * s);               /* (14) */
        for (int i = 0; i < 3; i++)
            st->th[i] = clip(st->th[i], c->th_min * th_true[i], c->th_max * th_true[i]);
        if (fabs(s) >= c->phi) st->D += Ts * c->gammaD * fabs(s); /* (15), dead zone */
        st->D = clip(st->D, 0.0, c->Dmax);
    }
    const double decay = c->sigma0 * r;                           /* (10)-(11) */
    const double corr0 = -c->l0 * s, corr1 = c->l1 * r * s;
    if (decay * Ts > 1.0) {
        const double ex = exp(-decay * Ts);
        st->z0 = ex * z0 + (1.0 - ex) / decay * (v + corr0);
        st->z1 = ex * z1 + (1.0 - ex) / decay * (v + corr1);
    } else {
        st->z0 = z0 + Ts * (v - decay * z0 + corr0);
        st->z1 = z1 + Ts * (v - decay * z1 + corr1);
    }
    return u;
}

/* One PID sample: returns the clipped command, advances the integral *I. */
static double pid_sample(const struct config *c, double *I, double y, double v, double yd,
                         double yd1, double yd2)
{
    const double b = c->KFKu / c->M;
    const double er = yd - y;
    const double uu = (c->Kp * er + c->Ki * *I + c->Kd * (yd1 - v) + yd2) / b;
    const double u = clip(uu, -c->umax, c->umax);
    if (u == uu) *I += c->Ts * er;
    return u;
}

/* ----------------------------------------------------------------- loop -- */

static void run(const struct config *c, int asmc, struct outcome *res)
{
    const struct plant p = {
        .M = c->M, .C = c->C, .K = c->K, .sigma0 = c->sigma0, .beta0 = c->beta0,
        .beta1 = c->beta1, .Fc = c->Fc, .dF = c->Fs - c->Fc, .vs = c->vs, .sigma2 = c->sigma2,
        .d1 = c->d1, .w1 = TWO_PI * c->f1, .d2 = c->d2, .w2 = TWO_PI * c->f2,
    };
    const long N = lround(c->T / c->Ts);
    const double Ts = c->Ts, q = c->q;
    const double a = exp(-2.0 * PI * c->fc * Ts);
    const double wr = TWO_PI * c->f, Aw = c->A * wr, Aww = -c->A * wr * wr;
    const int nsub = c->nsub > 0 ? c->nsub : (c->integrator == DP5 ? 1 : 10);
    const double th_true[3] = {c->beta0 / c->M, c->beta1 / c->M, c->beta1 * c->sigma0 / c->M};
    struct asmc_state st = {0.0, 0.0, {0.0, 0.0, 0.0}, 0.0};
    for (int i = 0; i < 3; i++) st.th[i] = c->th_init * th_true[i];
    double x[3] = {0.0, 0.0, 0.0};
    double y_prev = 0.0, v = 0.0, I = 0.0, u_prev = 0.0;
    double se2 = 0.0, emax = 0.0, se2_1 = 0.0, emax_1 = 0.0, su2 = 0.0, tv = 0.0;
    long n_1 = 0, evals = 0;

    for (long k = 0; k < N; k++) {
        const double t = k * Ts;
        const double sn = sin(wr * t);
        const double yd = c->A * sn, yd1 = Aw * cos(wr * t), yd2 = Aww * sn;
        const double e = x[0] - yd;                          /* 1. true error */
        se2 += e * e;
        if (fabs(e) > emax) emax = fabs(e);
        if (t >= 1.0) {
            se2_1 += e * e;
            if (fabs(e) > emax_1) emax_1 = fabs(e);
            n_1++;
        }
        const double y = q * floor(x[0] / q + 0.5);           /* 2. encoder */
        if (k == 0) y_prev = y;
        v = a * v + (1.0 - a) * ((y - y_prev) / Ts);          /* 3. velocity */
        y_prev = y;
        const double u = asmc ? asmc_sample(c, th_true, &st, y, v, yd, yd1, yd2)
                              : pid_sample(c, &I, y, v, yd, yd1, yd2);  /* 4. */
        su2 += u * u;
        if (k > 0) tv += fabs(u - u_prev);
        u_prev = u;
        evals += c->integrator == DP5 ? advance_dp5(&p, t, Ts, nsub, x, c->KFKu * u)
                                      : advance_rk4(&p, t, Ts, nsub, x, c->KFKu * u); /* 5. */
    }
    res->rms_e = sqrt(se2 / N);
    res->max_e = emax;
    res->rms_e_1s = n_1 > 0 ? sqrt(se2_1 / n_1) : NAN;
    res->max_e_1s = emax_1;
    res->rms_u = sqrt(su2 / N);
    res->tv_u = tv / (N * Ts);
    for (int i = 0; i < 3; i++) res->th_ratio[i] = st.th[i] / th_true[i];
    res->D = st.D;
    res->rhs_evals = evals;
}

/* ------------------------------------------------------------------ CLI -- */

static int set_option(struct config *c, const char *arg)
{
    const struct { const char *name; double *value; } table[] = {
        {"M", &c->M}, {"C", &c->C}, {"K", &c->K}, {"KFKu", &c->KFKu}, {"umax", &c->umax},
        {"sigma0", &c->sigma0}, {"beta0", &c->beta0}, {"beta1", &c->beta1}, {"Fc", &c->Fc},
        {"Fs", &c->Fs}, {"vs", &c->vs}, {"sigma2", &c->sigma2}, {"d1", &c->d1},
        {"f1", &c->f1}, {"d2", &c->d2}, {"f2", &c->f2}, {"A", &c->A}, {"f", &c->f},
        {"T", &c->T}, {"Ts", &c->Ts}, {"q", &c->q}, {"fc", &c->fc}, {"Kp", &c->Kp},
        {"Ki", &c->Ki}, {"Kd", &c->Kd}, {"lam", &c->lam}, {"k1", &c->k1}, {"k2", &c->k2},
        {"alpha", &c->alpha}, {"phi", &c->phi}, {"l0", &c->l0}, {"l1", &c->l1},
        {"gamma1", &c->gamma1}, {"gamma2", &c->gamma2}, {"gamma3", &c->gamma3},
        {"gammaD", &c->gammaD}, {"Dmax", &c->Dmax}, {"th_init", &c->th_init},
        {"th_min", &c->th_min}, {"th_max", &c->th_max},
    };
    const char *eq = strchr(arg, '=');
    if (eq == NULL) return -1;
    const size_t len = (size_t)(eq - arg);
    const char *val = eq + 1;
    char *end;
    if (len == 10 && strncmp(arg, "integrator", len) == 0) {
        if (strcmp(val, "rk4") == 0) c->integrator = RK4;
        else if (strcmp(val, "dp5") == 0) c->integrator = DP5;
        else return -1;
        return 0;
    }
    if (len == 4 && strncmp(arg, "nsub", len) == 0) {
        const long n = strtol(val, &end, 10);
        if (*end != '\0' || n < 1 || n > 100000) return -1;
        c->nsub = (int)n;
        return 0;
    }
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++) {
        if (strlen(table[i].name) == len && strncmp(arg, table[i].name, len) == 0) {
            const double d = strtod(val, &end);
            if (end == val || *end != '\0') return -1;
            *table[i].value = d;
            return 0;
        }
    }
    return -1;
}

static double seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

int main(int argc, char **argv)
{
    if (argc < 2 || (strcmp(argv[1], "pid") != 0 && strcmp(argv[1], "asmc") != 0)) {
        fprintf(stderr, "usage: %s pid|asmc [repeats] [name=value ...]\n", argv[0]);
        return 2;
    }
    const int asmc = strcmp(argv[1], "asmc") == 0;
    int repeats = 5, first = 2;
    if (argc > 2 && strchr(argv[2], '=') == NULL) {
        repeats = atoi(argv[2]);
        first = 3;
    }
    if (repeats < 1) repeats = 1;
    struct config c;
    defaults(&c);
    for (int i = first; i < argc; i++) {
        if (set_option(&c, argv[i]) != 0) {
            fprintf(stderr, "bad option: %s\n", argv[i]);
            return 2;
        }
    }
    if (!(c.Ts > 0.0) || !(c.T >= c.Ts)) {
        fprintf(stderr, "need Ts > 0 and T >= Ts\n");
        return 2;
    }

    struct outcome r;
    double best = HUGE_VAL;
    for (int i = 0; i < repeats; i++) {
        const double t0 = seconds();
        run(&c, asmc, &r);
        const double dt = seconds() - t0;
        if (dt < best) best = dt;
    }
    const long N = lround(c.T / c.Ts);
    const int nsub = c.nsub > 0 ? c.nsub : (c.integrator == DP5 ? 1 : 10);
    printf("program      servogantry reference loop, C99\n");
    printf("controller   %s\n", asmc ? "asmc" : "pid");
    printf("integrator   %s\n", c.integrator == DP5 ? "dp5" : "rk4");
    printf("substeps     %d\n", nsub);
    printf("horizon_s    %.6g\n", c.T);
    printf("samples      %ld\n", N);
    printf("rms_e        %.10e\n", r.rms_e);
    printf("max_e        %.10e\n", r.max_e);
    if (c.T > 1.0) {
        printf("rms_e_1s     %.10e\n", r.rms_e_1s);
        printf("max_e_1s     %.10e\n", r.max_e_1s);
    }
    printf("rms_u        %.10e\n", r.rms_u);
    printf("tv_u_per_s   %.10e\n", r.tv_u);
    printf("rhs_evals    %ld\n", r.rhs_evals);
    if (asmc) {
        printf("theta1_ratio %.6f\n", r.th_ratio[0]);
        printf("theta2_ratio %.6f\n", r.th_ratio[1]);
        printf("theta3_ratio %.6f\n", r.th_ratio[2]);
        printf("D_final      %.6f\n", r.D);
    }
    printf("wall_s       %.6e  (best of %d runs of %.6g s simulated)\n", best, repeats, c.T);
    return 0;
}
