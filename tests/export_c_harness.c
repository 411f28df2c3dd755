/* Test harness of the generated controller (tests/test_export_c.py): the generated source is
 * included, so that its static functions (the Bessel table) can be checked too, and whole
 * arrays of inputs go through one ctypes call. */
#include "besselnav_ctrl.c"

int h_terms(void) { return BN_TERMS; }
int h_basis(void) { return BN_BASIS; }
int h_state_size(void) { return (int)sizeof(bn_state); }

/* The body speeds (v, omega) bn_step's wheel speeds give, for the plant. */
void h_body(const bn_state *s, double *out)
{
    out[0] = (double)s->v;
    out[1] = (double)s->omega;
}

void h_fit(long n, const bn_real *x, const bn_real *y, const bn_real *theta, bn_real *c, int *code)
{
    long i;
    for (i = 0; i < n; ++i) {
        code[i] = bn_fit(x[i], y[i], theta[i], c + i * BN_TERMS);
    }
}

void h_command(long n, const bn_real *theta, const bn_real *c, bn_real *u1, bn_real *u2)
{
    long i;
    for (i = 0; i < n; ++i) {
        bn_command(theta[i], c + i * BN_TERMS, u1 + i, u2 + i);
    }
}

void h_switch(long n, const bn_real *theta, const bn_real *c, bn_real *c_next, int *code)
{
    long i;
    for (i = 0; i < n; ++i) {
        code[i] = bn_switch(theta[i], c + i * BN_TERMS, c_next + i * BN_TERMS);
    }
}

void h_position(long n, const bn_real *theta, const bn_real *c, bn_real *x, bn_real *y)
{
    long i;
    for (i = 0; i < n; ++i) {
        bn_position(theta[i], c + i * BN_TERMS, x + i, y + i);
    }
}

#if BN_BASIS == BN_BASIS_BESSEL
/* J_1 .. J_(N+1) at each x, from the table jhat: J_n = (x/2)^n jhat_n / n!, in double. */
void h_bessel(long n, const bn_real *x, double *out)
{
    long i;
    int order;
    for (i = 0; i < n; ++i) {
        bn_real jhat[BN_JMAX + 2];
        double scale = 1.0;
        bn_jhat(x[i], jhat);
        for (order = 1; order <= BN_TERMS + 1; ++order) {
            scale *= 0.5 * (double)x[i] / (double)order;
            out[i * (BN_TERMS + 1) + order - 1] = scale * (double)jhat[order];
        }
    }
}
#endif

/* The sampled engine's plant around bn_step, for circles (cx, cy, r; goal frame) and an ideal
 * distance sensor with a range: besselnav.loop.LoopRun.step's arc, sample by
 * sample.  Returns the samples taken; switch samples go to switches[], the final state to
 * final[] (x, y, theta), bn_step's last code to *code. */
long h_closed_loop(const double *circles, int count, double max_range, double x, double y,
                   double theta, long max_steps, long *switches, int max_events, int *events,
                   double *final, int *code)
{
    bn_state s;
    long k = 0;
    *events = 0;
    *code = bn_init(&s, (bn_real)x, (bn_real)y, (bn_real)theta);
    while (*code >= 0 && k < max_steps) {
        double d = INFINITY, half, chord, middle, v, turn;
        bn_real left, right;
        int i;
        for (i = 0; i < count; ++i) {
            const double here =
                hypot(x - circles[3 * i], y - circles[3 * i + 1]) - circles[3 * i + 2];
            d = here < d ? here : d;
        }
        if (d > max_range) {
            d = INFINITY;
        }
        *code = bn_step(&s, (bn_real)theta, (bn_real)d, &left, &right);
        if (*code == BN_ARRIVED || *code < 0) {
            break;
        }
        if (*code == BN_SWITCHED && *events < max_events) {
            switches[(*events)++] = k;
        }
        v = (double)s.v;
        turn = (double)s.omega;
        half = 0.5 * turn * BN_PERIOD;
        chord = v * BN_PERIOD * (half != 0.0 ? sin(half) / half : 1.0);
        middle = theta + half;
        x += chord * cos(middle);
        y += chord * sin(middle);
        theta += turn * BN_PERIOD;
        ++k;
    }
    final[0] = x;
    final[1] = y;
    final[2] = theta;
    return k;
}

#if BN_HAS_SCHEDULE
/* The schedule at many headings: |theta'| (bn_schedule_rate), time_at, the held command with
 * and without a previous command (previous: n x 2, or NULL). */
void h_schedule(long n, const bn_real *theta, const bn_real *previous, bn_real *rate,
                bn_real *time, bn_real *u1, bn_real *u2)
{
    long i;
    int index;
    for (i = 0; i < n; ++i) {
        rate[i] = bn_schedule_rate(theta[i]);
        time[i] = bn_time_at(theta[i], &index);
        bn_schedule_command(theta[i], previous != 0 ? previous + 2 * i : 0, u1 + i, u2 + i);
    }
}

int h_scheduled(const bn_state *s) { return s->scheduled; }
#endif
