/*
 * follower.c: fabc_follower_step() around the generated controller step (see follower.h).
 *
 * Template shipped with toolkit.codegen.firmware.  The controller kind, the generated function's name, its input
 * and output slots and its work-array sizes come from the generated follower_config.h; the work arrays live on the
 * stack, so the code is reentrant and uses no dynamic memory.
 */
#include <math.h>
#include <stddef.h>

#include "follower.h"
#include "follower_config.h"
#include "follower_step.h"

/* Array lengths: at least 1 (C has no zero-length arrays). */
#define FABC_ALLOC(n) ((n) > 0 ? (n) : 1)

/* The generated code's types must be the structs' double. */
typedef char fabc_check_real_is_double[sizeof(casadi_real) == sizeof(double) ? 1 : -1];

void fabc_follower_init(fabc_follower_state *s, double theta_d0)
{
    if (s == NULL) return;
    s->theta_d = theta_d0;
    s->prev_e_theta = 0.0;
    s->prev_e_tilde = 0.0;
    s->has_prev = 0.0;
}

static int params_valid(const fabc_params *p)
{
    if (!(isfinite(p->c) && p->c > 0.0)) return 0;
    if (!(isfinite(p->wheel_radius) && p->wheel_radius > 0.0)) return 0;
    if (!(isfinite(p->half_axle) && p->half_axle > 0.0)) return 0;
    if (!(isfinite(p->sample_time) && p->sample_time > 0.0)) return 0;
    if (!isfinite(p->wheel_speed_limit)) return 0;
#if FABC_HAS_GAINS
    if (!(isfinite(p->kappa[0]) && isfinite(p->kappa[1]) && isfinite(p->kappa[2]))) return 0;
#endif
    return 1;
}

static int all_finite(const double *v, int n)
{
    int i;
    for (i = 0; i < n; ++i) {
        if (!isfinite(v[i])) return 0;
    }
    return 1;
}

int fabc_follower_step(const fabc_params *p, fabc_follower_state *s, const fabc_measurement *m, fabc_command *out)
{
    const casadi_real *arg[FABC_ALLOC(FABC_SZ_ARG)];
    casadi_real *res[FABC_ALLOC(FABC_SZ_RES)];
    casadi_int iw[FABC_ALLOC(FABC_SZ_IW)];
    casadi_real w[FABC_ALLOC(FABC_SZ_W)];
    fabc_command cmd;
    double omega_d, next[4];
    double check[15];
    int mem, status;

    if (p == NULL || s == NULL || m == NULL || out == NULL) return FABC_ERR_NULL;
    if (!params_valid(p)) return FABC_ERR_PARAMS;

    arg[FABC_IN_X_L] = &m->x_l;
    arg[FABC_IN_Y_L] = &m->y_l;
    arg[FABC_IN_THETA_L] = &m->theta_l;
    arg[FABC_IN_V_L] = &m->v_l;
    arg[FABC_IN_OMEGA_L] = &m->omega_l;
    arg[FABC_IN_L] = &m->l;
    arg[FABC_IN_LDOT] = &m->ldot;
    arg[FABC_IN_ALPHA] = &m->alpha;
    arg[FABC_IN_ALPHADOT] = &m->alphadot;
    arg[FABC_IN_X_F] = &m->x_f;
    arg[FABC_IN_Y_F] = &m->y_f;
    arg[FABC_IN_THETA_F] = &m->theta_f;
    arg[FABC_IN_THETA_D] = &s->theta_d;
    arg[FABC_IN_PREV_E_THETA] = &s->prev_e_theta;
    arg[FABC_IN_PREV_E_TILDE] = &s->prev_e_tilde;
    arg[FABC_IN_HAS_PREV] = &s->has_prev;
    arg[FABC_IN_C] = &p->c;
    arg[FABC_IN_WHEEL_RADIUS] = &p->wheel_radius;
    arg[FABC_IN_HALF_AXLE] = &p->half_axle;
    arg[FABC_IN_SAMPLE_TIME] = &p->sample_time;
    arg[FABC_IN_WHEEL_SPEED_LIMIT] = &p->wheel_speed_limit;
#if FABC_HAS_GAINS
    arg[FABC_IN_KAPPA_1] = &p->kappa[0];
    arg[FABC_IN_KAPPA_2] = &p->kappa[1];
    arg[FABC_IN_KAPPA_3] = &p->kappa[2];
#endif

    res[FABC_OUT_WHEEL_LEFT] = &cmd.wheel_left;
    res[FABC_OUT_WHEEL_RIGHT] = &cmd.wheel_right;
    res[FABC_OUT_V] = &cmd.v;
    res[FABC_OUT_OMEGA] = &cmd.omega;
    res[FABC_OUT_OMEGA_D] = &omega_d;
    res[FABC_OUT_E_X] = &cmd.e_x;
    res[FABC_OUT_E_Y] = &cmd.e_y;
    res[FABC_OUT_E_THETA] = &cmd.e_theta;
    res[FABC_OUT_K1] = &cmd.k1;
    res[FABC_OUT_K2] = &cmd.k2;
    res[FABC_OUT_K3] = &cmd.k3;
    res[FABC_OUT_THETA_D_NEXT] = &next[0];
    res[FABC_OUT_PREV_E_THETA_NEXT] = &next[1];
    res[FABC_OUT_PREV_E_TILDE_NEXT] = &next[2];
    res[FABC_OUT_HAS_PREV_NEXT] = &next[3];

    mem = FABC_STEP_CHECKOUT();
    if (mem < 0) return FABC_ERR_EVAL;
    status = FABC_STEP(arg, res, iw, w, mem);
    FABC_STEP_RELEASE(mem);
    if (status != 0) return FABC_ERR_EVAL;

    check[0] = cmd.wheel_left;
    check[1] = cmd.wheel_right;
    check[2] = cmd.v;
    check[3] = cmd.omega;
    check[4] = omega_d;
    check[5] = cmd.e_x;
    check[6] = cmd.e_y;
    check[7] = cmd.e_theta;
    check[8] = cmd.k1;
    check[9] = cmd.k2;
    check[10] = cmd.k3;
    check[11] = next[0];
    check[12] = next[1];
    check[13] = next[2];
    check[14] = next[3];
    if (!all_finite(check, 15)) return FABC_ERR_NONFINITE;

    *out = cmd;
    s->theta_d = next[0];
    s->prev_e_theta = next[1];
    s->prev_e_tilde = next[2];
    s->has_prev = next[3];
    return FABC_OK;
}
