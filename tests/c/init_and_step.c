/*
 * The least program of the C export's tests (tests/suite/controller_c.rs): it uses only
 * splinetrack_init and splinetrack_step, so that every other function and datum of the header is
 * unused, and must still compile warning-free. Starts at the route's first point and steps once.
 */
#include "controller.h"

int main(void)
{
    splinetrack_tracker tr;
    double x[SPLINETRACK_D], u[SPLINETRACK_M];
    int k;
    for (k = 0; k < SPLINETRACK_D; ++k) {
        x[k] = splinetrack_segments[0].p[0][k];
    }
    splinetrack_init(&tr, x);
    return splinetrack_step(&tr, 0.01, x, u) == SPLINETRACK_TRACKING ? 0 : 1;
}
