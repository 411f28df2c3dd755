/* example_main.c: the control loop of a robot running Bessel's controller (besselnav_ctrl.c).
 *
 * On the robot, replace the four functions marked HARDWARE with your drivers and call
 * control_period() from a timer at BN_RATE Hz.  As shipped, they simulate the unicycle of
 * eq. (2) under zero-order hold without obstacles, so that `make run` shows the loop working on
 * a desktop: it prints the last return code with its name (BN_ARRIVED), the number of samples
 * and the final pose.
 */
#include <math.h>
#include <stdio.h>

#include "besselnav_ctrl.h"

/* The simulated robot (world frame): only the HARDWARE functions below touch it. */
struct robot {
    double x, y, theta;
};

/* HARDWARE: the heading from a compass or IMU, rad, in the world frame and continuous (unwrap
 * the sensor's angle: add 2 pi at each wrap, as the controller needs the continuous angle). */
static double read_heading(const struct robot *r) { return r->theta; }

/* HARDWARE: the distance to the nearest obstacle's boundary, m (an ultrasonic or infrared
 * ranger); INFINITY when nothing is in range, NAN when the reading failed. */
static double read_distance(const struct robot *r)
{
    (void)r;
    return INFINITY;
}

/* HARDWARE: the wheel speeds, rad/s, to the motor controllers; held until the next period.  The
 * simulation moves the unicycle along the arc these speeds give over one period. */
static void set_wheels(struct robot *r, double left, double right)
{
#if BN_HAS_DRIVE
    const double v = BN_WHEEL_RADIUS * 0.5 * (left + right);
    const double omega = BN_WHEEL_RADIUS * (right - left) / BN_TRACK_WIDTH;
#else
    const double v = left, omega = right; /* no drive: (u1, u2) themselves */
#endif
    const double half = 0.5 * omega * BN_PERIOD;
    const double chord = v * BN_PERIOD * (half != 0.0 ? sin(half) / half : 1.0);
    r->x += chord * cos(r->theta + half);
    r->y += chord * sin(r->theta + half);
    r->theta += omega * BN_PERIOD;
}

/* One control period: read the sensors, change to the goal's frame, step, command the wheels. */
static int control_period(bn_state *s, struct robot *r)
{
    bn_real x_goal, y_goal, theta_goal, left, right;
    int code;
    bn_to_goal_frame((bn_real)0, (bn_real)0, (bn_real)read_heading(r), &x_goal, &y_goal,
                     &theta_goal);
    code = bn_step(s, theta_goal, (bn_real)read_distance(r), &left, &right);
    set_wheels(r, (double)left, (double)right);
    return code;
}

int main(void)
{
    struct robot robot = {BN_START_X, BN_START_Y, BN_START_THETA};
    bn_state state;
    bn_real x_goal, y_goal, theta_goal;
    long samples = 0, limit = (long)(1e8);
    int code;
    /* The start pose is the one thing the controller must be told: it fits C(0) to it. */
    bn_to_goal_frame((bn_real)robot.x, (bn_real)robot.y, (bn_real)robot.theta, &x_goal, &y_goal,
                     &theta_goal);
    code = bn_init(&state, x_goal, y_goal, theta_goal);
    if (code != BN_OK) {
        fprintf(stderr, "bn_init failed: code %d (%s)\n", code, bn_code_name(code));
        return 1;
    }
    do {
        code = control_period(&state, &robot);
        ++samples;
    } while (code >= 0 && code != BN_ARRIVED && samples < limit);
    printf("code %d (%s) after %ld samples (%.1f s): x = %.9g m, y = %.9g m, theta = %.9g rad\n",
           code, bn_code_name(code), samples, (double)samples / (double)BN_RATE, robot.x, robot.y,
           robot.theta);
    return code == BN_ARRIVED ? 0 : 1;
}
