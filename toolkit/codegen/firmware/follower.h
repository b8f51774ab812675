/*
 * follower.h: one follower's formation controller (BC or FABC) as a robot-firmware control loop.
 *
 * Template shipped with toolkit.codegen.firmware; write_firmware() copies it next to the generated controller
 * step (follower_step.c/.h) and the generated configuration (follower_config.h, which fixes the controller kind).
 *
 * Usage, once per controller sample (the sample time is p->sample_time):
 *
 *     fabc_params p = {...};
 *     fabc_follower_state s;              owned by the caller: no globals, no dynamic memory
 *     fabc_follower_init(&s, theta_d0);   once, before the first sample
 *     for (;;) {
 *         fabc_measurement m = ...;       measured poses, leader velocities, desired formation
 *         fabc_command cmd;
 *         if (fabc_follower_step(&p, &s, &m, &cmd) != FABC_OK) { ... stop the wheels ... }
 *         ... send cmd.wheel_left, cmd.wheel_right (rad/s) to the motors ...
 *     }
 *
 * C99, reentrant (all state is in the caller's structs), depends only on libm.  Lengths in the unit the
 * parameters use (the same unit throughout), angles in radians, time in seconds.
 */
#ifndef FABC_FOLLOWER_H
#define FABC_FOLLOWER_H

#ifdef __cplusplus
extern "C" {
#endif

/* Robot and controller parameters.  wheel_speed_limit <= 0: no wheel-speed saturation (otherwise both wheels are
 * scaled by the same factor).  kappa[0..2] are BC's constant gains kappa_1..kappa_3; FABC ignores them. */
typedef struct {
    double c, wheel_radius, half_axle, sample_time, wheel_speed_limit;
    double kappa[3];
} fabc_params;

/* The controller's memory: the desired heading theta^d (integrated from omega^d) and the previous sample's
 * heading error and e~ = e_theta - e_y with has_prev = 1 once they exist (FABC's backward differences). */
typedef struct {
    double theta_d, prev_e_theta, prev_e_tilde, has_prev;
} fabc_follower_state;

/* One sample's inputs: the leader's pose and velocities, the desired distance l and bearing alpha with their
 * rates, and the follower's measured pose (of its controlled point, c ahead of the axle centre). */
typedef struct {
    double x_l, y_l, theta_l, v_l, omega_l, l, ldot, alpha, alphadot, x_f, y_f, theta_f;
} fabc_measurement;

/* One sample's outputs: wheel speeds (rad/s, after saturation), the law's v and omega, the body-frame errors
 * (e_theta wrapped to [-pi, pi)) and the gains used (BC: kappa; FABC: the fuzzy gains, k2 = k3). */
typedef struct {
    double wheel_left, wheel_right, v, omega, e_x, e_y, e_theta, k1, k2, k3;
} fabc_command;

/* Return values of fabc_follower_step. */
enum {
    FABC_OK = 0,            /* success: *out written, *s advanced to the next sample */
    FABC_ERR_NULL = 1,      /* a pointer argument is NULL */
    FABC_ERR_PARAMS = 2,    /* parameters not finite, or c, wheel_radius, half_axle, sample_time not > 0 */
    FABC_ERR_EVAL = 3,      /* the generated controller step reported a failure */
    FABC_ERR_NONFINITE = 4  /* an output or the next memory is not finite (e.g. a non-finite measurement) */
};

/* Reset the memory: theta^d = theta_d0 (rad), no previous errors. */
void fabc_follower_init(fabc_follower_state *s, double theta_d0);

/* One controller sample.  Returns FABC_OK (0) on success; on any failure (nonzero) neither *s nor *out is
 * modified, so the caller can keep the previous command or stop the robot. */
int fabc_follower_step(const fabc_params *p, fabc_follower_state *s, const fabc_measurement *m, fabc_command *out);

#ifdef __cplusplus
}
#endif

#endif /* FABC_FOLLOWER_H */
