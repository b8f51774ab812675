/*
 * follower_demo.c: the follower's control loop fed from stdin, one controller sample per line.
 *
 * Template shipped with toolkit.codegen.firmware (build it with build_firmware_demo()).
 *
 *   follower_demo [name=value ...] < measurements > commands
 *
 * Arguments (all optional) set the parameters and the initial desired heading:
 *   c, wheel_radius, half_axle, sample_time, wheel_speed_limit (<= 0: none), kappa_1, kappa_2, kappa_3 (BC only)
 *   default: the values given to write_firmware() (FABC_DEFAULT_PARAMS in follower_config.h);
 *   theta_d0  default: theta_f of the first measurement.
 *
 * stdin, one sample per line, 13 numbers separated by white space (blank lines and lines starting with '#' are
 * skipped; t is not used by the controller, which assumes the lines are sample_time apart):
 *   t x_l y_l theta_l v_l omega_l l ldot alpha alphadot x_f y_f theta_f
 * stdout, one line per sample, %.17g:
 *   wheel_left wheel_right v omega e_x e_y e_theta k1 k2 k3
 *
 * The controller's memory (theta^d, the previous errors) is one fabc_follower_state kept across lines.
 * Exit status: 0 at the end of input; 1 on a malformed line or a failed step (message on stderr, after the
 * lines already printed); 2 on bad arguments.
 */
#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "follower.h"
#include "follower_config.h"

#define DEMO_LINE_CHARS 4096
#define DEMO_FIELDS 13

static const char *const demo_names[] = {
    "c", "wheel_radius", "half_axle", "sample_time", "wheel_speed_limit", "kappa_1", "kappa_2", "kappa_3", "theta_d0"
};
#define DEMO_N_NAMES ((int) (sizeof demo_names / sizeof demo_names[0]))

static void usage(FILE *to, const char *prog)
{
    fprintf(to, "usage: %s [name=value ...] < measurements\n", prog);
    fprintf(to, "  controller: %s; names: c wheel_radius half_axle sample_time wheel_speed_limit kappa_1 kappa_2 "
                "kappa_3 theta_d0\n", FABC_KIND);
    fprintf(to, "  stdin per line: t x_l y_l theta_l v_l omega_l l ldot alpha alphadot x_f y_f theta_f\n");
    fprintf(to, "  stdout per line: wheel_left wheel_right v omega e_x e_y e_theta k1 k2 k3\n");
}

static const char *status_text(int status)
{
    switch (status) {
    case FABC_ERR_NULL: return "null pointer";
    case FABC_ERR_PARAMS: return "invalid parameters";
    case FABC_ERR_EVAL: return "controller step failed";
    case FABC_ERR_NONFINITE: return "non-finite output";
    default: return "unknown error";
    }
}

/* The number s, entirely; 1 on success. */
static int parse_number(const char *s, double *value)
{
    char *end;
    if (*s == '\0' || isspace((unsigned char) *s)) return 0;
    *value = strtod(s, &end);
    return end != s && *end == '\0';
}

/* Set parameter or theta_d0 from "name=value"; 1 on success. */
static int parse_argument(const char *a, fabc_params *p, double *theta_d0, int *theta_d0_given)
{
    double *targets[DEMO_N_NAMES];
    const char *eq = strchr(a, '=');
    int i;
    size_t len;

    targets[0] = &p->c;
    targets[1] = &p->wheel_radius;
    targets[2] = &p->half_axle;
    targets[3] = &p->sample_time;
    targets[4] = &p->wheel_speed_limit;
    targets[5] = &p->kappa[0];
    targets[6] = &p->kappa[1];
    targets[7] = &p->kappa[2];
    targets[8] = theta_d0;
    if (eq == NULL) return 0;
    len = (size_t) (eq - a);
    for (i = 0; i < DEMO_N_NAMES; ++i) {
        if (strlen(demo_names[i]) == len && strncmp(a, demo_names[i], len) == 0) {
            if (!parse_number(eq + 1, targets[i])) return 0;
            if (targets[i] == theta_d0) *theta_d0_given = 1;
            return 1;
        }
    }
    return 0;
}

/* Parse one line into v[DEMO_FIELDS]: 1 read, 0 blank or comment, -1 malformed. */
static int parse_line(const char *line, double *v)
{
    const char *s = line;
    char *end;
    int i;

    while (isspace((unsigned char) *s)) ++s;
    if (*s == '\0' || *s == '#') return 0;
    for (i = 0; i < DEMO_FIELDS; ++i) {
        v[i] = strtod(s, &end);
        if (end == s) return -1;
        s = end;
    }
    while (isspace((unsigned char) *s)) ++s;
    return *s == '\0' ? 1 : -1;
}

int main(int argc, char **argv)
{
    static const fabc_params defaults = FABC_DEFAULT_PARAMS;
    fabc_params p = defaults;
    fabc_follower_state s;
    fabc_measurement m;
    fabc_command cmd;
    char line[DEMO_LINE_CHARS];
    double v[DEMO_FIELDS];
    double theta_d0 = 0.0;
    int theta_d0_given = 0, started = 0, i, status, parsed;
    unsigned long lineno = 0;

    for (i = 1; i < argc; ++i) {
        if (strcmp(argv[i], "-h") == 0 || strcmp(argv[i], "--help") == 0) {
            usage(stdout, argv[0]);
            return 0;
        }
        if (!parse_argument(argv[i], &p, &theta_d0, &theta_d0_given)) {
            fprintf(stderr, "%s: bad argument '%s' (expected name=number)\n", argv[0], argv[i]);
            usage(stderr, argv[0]);
            return 2;
        }
    }

    while (fgets(line, (int) sizeof line, stdin) != NULL) {
        size_t len = strlen(line);
        ++lineno;
        if (len > 0 && line[len - 1] != '\n' && !feof(stdin)) {
            fprintf(stderr, "%s: line %lu: longer than %d characters\n", argv[0], lineno, DEMO_LINE_CHARS - 2);
            return 1;
        }
        parsed = parse_line(line, v);
        if (parsed == 0) continue;
        if (parsed < 0) {
            fprintf(stderr, "%s: line %lu: expected %d numbers: t x_l y_l theta_l v_l omega_l l ldot alpha "
                            "alphadot x_f y_f theta_f\n", argv[0], lineno, DEMO_FIELDS);
            return 1;
        }
        m.x_l = v[1];
        m.y_l = v[2];
        m.theta_l = v[3];
        m.v_l = v[4];
        m.omega_l = v[5];
        m.l = v[6];
        m.ldot = v[7];
        m.alpha = v[8];
        m.alphadot = v[9];
        m.x_f = v[10];
        m.y_f = v[11];
        m.theta_f = v[12];
        if (!started) {
            fabc_follower_init(&s, theta_d0_given ? theta_d0 : m.theta_f);
            started = 1;
        }
        status = fabc_follower_step(&p, &s, &m, &cmd);
        if (status != FABC_OK) {
            fflush(stdout);
            fprintf(stderr, "%s: line %lu (t = %.17g): fabc_follower_step returned %d (%s)\n", argv[0], lineno,
                    v[0], status, status_text(status));
            return 1;
        }
        printf("%.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g %.17g\n", cmd.wheel_left, cmd.wheel_right,
               cmd.v, cmd.omega, cmd.e_x, cmd.e_y, cmd.e_theta, cmd.k1, cmd.k2, cmd.k3);
    }
    if (ferror(stdin)) {
        fprintf(stderr, "%s: error reading stdin\n", argv[0]);
        return 1;
    }
    if (fflush(stdout) != 0 || ferror(stdout)) {
        fprintf(stderr, "%s: error writing stdout\n", argv[0]);
        return 1;
    }
    return 0;
}
