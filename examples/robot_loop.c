/*
 * robot_loop.c: a robot's control loop running a controller that splinetrack exported to C.
 *
 * controller.h is the export of the controller bundle of examples/two-cells.json: the string
 * splinetrack_documents::controller_header(&bundle) returns, written to a file of that name
 * (tests/suite/controller_c.rs generates it into a temporary directory, builds this program
 * against it and runs it). Build and run with any C99 compiler:
 *
 *     cc -std=c99 -ffp-contract=off -Wall -Wextra -Werror -pedantic -I DIR_OF_CONTROLLER_H \
 *         examples/robot_loop.c -lm \
 *         -o robot_loop && ./robot_loop
 *
 * The robot is simulated: a fake plant x' = u (the scenario's single integrator) integrated by
 * Euler at the loop's rate, 100 Hz. On the way, another robot blocks the route from t = 2 s to
 * t = 3.5 s: a supervisor pauses the reference (splinetrack_set_rate(&tr, 0.0)) and resumes it;
 * and the sensor glitches once (a NaN), which the controller refuses. The program prints what the
 * tracker's monitoring fields say, and exits with 0 once the robot has arrived at the goal (1 if
 * it has not within a minute, or on an error it cannot handle).
 */
#include <stdio.h>

#include "controller.h"

#if !SPLINETRACK_SINGLE_INTEGRATOR || SPLINETRACK_D != SPLINETRACK_M
#error "this example's fake plant is x' = u: export a single-integrator scenario"
#endif

#define HZ 100                /* the loop's rate */
#define MAX_TICKS (60 * HZ)   /* give up after a minute */
#define ARRIVED 1e-3          /* at rest at the goal, within 1 mm */

int main(void)
{
    const double dt = 1.0 / HZ;
    const splinetrack_segment_data *last = &splinetrack_segments[SPLINETRACK_SEGMENTS - 1];
    const double *goal = last->p[last->points - 1];
    double x[SPLINETRACK_D];        /* the (simulated) robot */
    double measured[SPLINETRACK_D]; /* what its sensor says */
    double u[SPLINETRACK_M];
    splinetrack_tracker tr;
    int tick, k, rc, mode = -100;

    for (k = 0; k < SPLINETRACK_M; ++k) {
        u[k] = 0.0;
    }
    /* the robot starts 5 cm off the route's first point */
    for (k = 0; k < SPLINETRACK_D; ++k) {
        x[k] = splinetrack_segments[0].p[0][k] + 0.05;
    }
    splinetrack_init(&tr, x);
    if (tr.mode < 0) {
        printf("the start is in no cell (code %d): the controller cannot run\n", tr.mode);
        return 1;
    }
    printf("scenario %s: %d segments; starting on segment %d at tau = %.3f s, %.3f m off\n",
           SPLINETRACK_SCENARIO_ID, SPLINETRACK_SEGMENTS, tr.segment, tr.tau, tr.error);

    for (tick = 0; tick < MAX_TICKS; ++tick) {
        const double t = tick * dt;

        /* the supervisor: the route is blocked from 2 s to 3.5 s */
        if (tick == 2 * HZ) {
            splinetrack_set_rate(&tr, 0.0);
            printf("t = %5.2f s: paused (the route is blocked)\n", t);
        }
        if (tick == 35 * HZ / 10) {
            splinetrack_set_rate(&tr, 1.0);
            printf("t = %5.2f s: resumed\n", t);
        }

        /* measure (once, the sensor glitches) */
        for (k = 0; k < SPLINETRACK_D; ++k) {
            measured[k] = x[k];
        }
        if (tick == HZ) {
            measured[0] = NAN;
        }

        rc = splinetrack_step(&tr, dt, measured, u);
        if (rc < 0) {
            if (rc == SPLINETRACK_ERR_NON_FINITE) {
                /* refused, u and the tracker unchanged: its clock did not advance, so the robot
                   stops for this tick too and the two wait together (passing 2 dt next time
                   would make the reference jump ahead of a robot that stood still) */
                printf("t = %5.2f s: bad measurement refused (code %d), holding still\n", t, rc);
                for (k = 0; k < SPLINETRACK_M; ++k) {
                    u[k] = 0.0;
                }
            } else {
                printf("t = %5.2f s: controller error %d, stopping\n", t, rc);
                return 1;
            }
        } else {
            if (tr.switched) {
                printf("t = %5.2f s: switched to segment %d\n", t, tr.segment);
            }
            if (rc != mode) {
                printf("t = %5.2f s: %s\n", t,
                       rc == SPLINETRACK_TRACKING  ? "tracking"
                       : rc == SPLINETRACK_AT_REST ? "at rest at the switching point"
                                                   : "done: at rest at the goal");
                mode = rc;
            }
            if (tr.clearance < 0.0) {
                printf("t = %5.2f s: warning: %.3f m outside the certified cell\n", t,
                       -tr.clearance);
            }
            if (tick % HZ == 0) {
                printf("t = %5.2f s: segment %d, tau %.2f s, rate %.2f, error %.4f m, "
                       "clearance %.3f m\n",
                       t, tr.segment, tr.tau, tr.rate, tr.error, tr.clearance);
            }
            if (rc == SPLINETRACK_DONE && tr.error < ARRIVED) {
                printf("t = %5.2f s: arrived at the goal (", t);
                for (k = 0; k < SPLINETRACK_D; ++k) {
                    printf(k == 0 ? "%.4f" : ", %.4f", goal[k]);
                }
                printf("), %.1e m from it\n", tr.error);
                return 0;
            }
        }

        /* the fake plant, x' = u, one Euler step */
        for (k = 0; k < SPLINETRACK_D; ++k) {
            x[k] += dt * u[k];
        }
    }
    printf("did not arrive within %d s\n", MAX_TICKS / HZ);
    return 1;
}
