/* SpringDamper: a linear spring-damper to ground, F = -k x - d v.
 *
 * Stateless and all direct feedthrough: the force follows the position and velocity
 * inputs at once, and the step does nothing but advance the time. The power output
 * P = F v depends on both inputs as well.
 */
#define MODEL_GUID "{0b9d7e3a-2c41-4f6a-9e58-77a1c2d3e402}"
#define N_REAL 6
#define N_INTEGER 1
#define N_BOOLEAN 1
#define N_STRING 1

#include "fmi2_slave.h"

enum { VR_K, VR_D, VR_X, VR_V, VR_F, VR_P };

static void model_reset(State *s) {
    s->r[VR_K] = 39.47841760435743;  /* 4 pi^2: 1 Hz with a 1 kg mass */
    s->r[VR_D] = 0.0;
    s->r[VR_X] = 0.0;
    s->r[VR_V] = 0.0;
    s->r[VR_F] = 0.0;
    s->r[VR_P] = 0.0;
}

static const char *model_initialize(State *s) {
    return s->r[VR_K] >= 0 && s->r[VR_D] >= 0 ? NULL : "k and d must be non-negative";
}

static void model_calculate(State *s) {
    s->r[VR_F] = -s->r[VR_K] * s->r[VR_X] - s->r[VR_D] * s->r[VR_V];
    s->r[VR_P] = s->r[VR_F] * s->r[VR_V];
}

static const char *model_do_step(State *s, double t, double h) {
    (void)s; (void)t; (void)h;
    return NULL;
}
