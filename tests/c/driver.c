/*
 * The test driver of the C export (tests/suite/controller_c.rs): runs a generated controller.h
 * on the commands it reads from stdin, one per line, and prints what the header's functions
 * returned, every number with %.17g (which reads back exactly):
 *
 *     i x_1 .. x_d            splinetrack_init         ->  i mode segment tau
 *     r s                     splinetrack_set_rate     ->  r requested_rate
 *     g slow_from             splinetrack_set_governor ->  g governor slow_from
 *     s dt x_1 .. x_d         splinetrack_step         ->  s rc segment tau rate error clearance
 *                                                             in_tube switched u_1 .. u_m
 *     u dt x y theta l        splinetrack_look_ahead, then (if it returned 0) splinetrack_step
 *                             with the look-ahead point and splinetrack_wheels
 *                                                      ->  u rc segment tau rate error clearance
 *                                                             in_tube switched u_1 u_2 v omega
 *
 * u and (v, omega) persist from line to line (a refused step leaves them unchanged), as in the
 * Rust test. Exit code 0 at the end of the input, 2 on input it cannot read.
 */
#include <stdio.h>

#include "controller.h"

static int read_numbers(double *out, int n)
{
    int k;
    for (k = 0; k < n; ++k) {
        if (scanf("%lf", &out[k]) != 1) {
            return 0;
        }
    }
    return 1;
}

static void print_step(char op, int rc, const splinetrack_tracker *tr, const double *u, int m)
{
    int j;
    printf("%c %d %d %.17g %.17g %.17g %.17g %d %d", op, rc, tr->segment, tr->tau, tr->rate,
           tr->error, tr->clearance, tr->in_tube, tr->switched);
    for (j = 0; j < m; ++j) {
        printf(" %.17g", u[j]);
    }
}

int main(void)
{
    /* zeros until the first 'i' (static: the compiler knows it is initialized) */
    static splinetrack_tracker tr;
    double x[SPLINETRACK_D], u[SPLINETRACK_M], value, dt;
#ifdef SPLINETRACK_UNICYCLE
    double pose[3], q[2], vw[2] = {0.0, 0.0}, lookahead;
#endif
    char op;
    int rc, k;
    for (k = 0; k < SPLINETRACK_M; ++k) {
        u[k] = 0.0;
    }
    while (scanf(" %c", &op) == 1) {
        switch (op) {
        case 'i':
            if (!read_numbers(x, SPLINETRACK_D)) {
                return 2;
            }
            splinetrack_init(&tr, x);
            printf("i %d %d %.17g\n", tr.mode, tr.segment, tr.tau);
            break;
        case 'r':
            if (!read_numbers(&value, 1)) {
                return 2;
            }
            splinetrack_set_rate(&tr, value);
            printf("r %.17g\n", tr.requested_rate);
            break;
        case 'g':
            if (!read_numbers(&value, 1)) {
                return 2;
            }
            splinetrack_set_governor(&tr, value);
            printf("g %d %.17g\n", tr.governor, tr.slow_from);
            break;
        case 's':
            if (!read_numbers(&dt, 1) || !read_numbers(x, SPLINETRACK_D)) {
                return 2;
            }
            rc = splinetrack_step(&tr, dt, x, u);
            print_step('s', rc, &tr, u, SPLINETRACK_M);
            printf("\n");
            break;
#ifdef SPLINETRACK_UNICYCLE
        case 'u':
            if (!read_numbers(&dt, 1) || !read_numbers(pose, 3) || !read_numbers(&lookahead, 1)) {
                return 2;
            }
            rc = splinetrack_look_ahead(pose, lookahead, q);
            if (rc == 0) {
                rc = splinetrack_step(&tr, dt, q, u);
                /* the wheels' command of a step that was not refused (vw stays otherwise) */
                if (rc >= 0) {
                    (void)splinetrack_wheels(pose[2], u, lookahead, vw);
                }
            }
            print_step('u', rc, &tr, u, SPLINETRACK_M);
            printf(" %.17g %.17g\n", vw[0], vw[1]);
            break;
#endif
        default:
            fprintf(stderr, "driver: unknown command '%c'\n", op);
            return 2;
        }
    }
    return 0;
}
