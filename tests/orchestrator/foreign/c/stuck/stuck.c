/* Stuck: a native FMU that never returns from fmi2DoStep once t reaches stuck_at.
 *
 * It stands in for a C FMU caught in an endless loop (a solver that does not converge,
 * a wait on a resource that never comes): nothing a master can do from inside the
 * process gets the call back. The output y is the time reached.
 */
#define MODEL_GUID "{3e1f6b27-8a4c-4d19-b0e2-5c7d9a1f8b03}"
#define N_REAL 2
#define N_INTEGER 1
#define N_BOOLEAN 1
#define N_STRING 1

#include <unistd.h>

#include "fmi2_slave.h"

enum { VR_STUCK_AT, VR_Y };

static void model_reset(State *s) {
    s->r[VR_STUCK_AT] = 0.2;
    s->r[VR_Y] = 0.0;
}

static const char *model_initialize(State *s) {
    (void)s;
    return NULL;
}

static void model_calculate(State *s) {
    (void)s;
}

static const char *model_do_step(State *s, double t, double h) {
    while (t >= s->r[VR_STUCK_AT]) {
        sleep(1);  /* signals interrupt the sleep, not the loop */
    }
    s->r[VR_Y] = t + h;
    return NULL;
}
