/* Mass1D: a point mass on a line driven by a force input.
 *
 * Over a communication step the force is held constant, as a co-simulation master gives
 * it, and the motion under a constant force is integrated exactly:
 *   x(t+h) = x + v h + F h^2 / (2 m),   v(t+h) = v + F h / m.
 * So the only error of a coupled simulation is the master's coupling error.
 */
#define MODEL_GUID "{6f3c1a52-9d0e-4b8e-a7f1-1d2c3b4a5e01}"
#define N_REAL 7
#define N_INTEGER 1
#define N_BOOLEAN 1
#define N_STRING 1

#include "fmi2_slave.h"

enum { VR_M, VR_X0, VR_V0, VR_F, VR_X, VR_V, VR_A };

static void model_reset(State *s) {
    s->r[VR_M] = 1.0;
    s->r[VR_X0] = 1.0;
    s->r[VR_V0] = 0.0;
    s->r[VR_F] = 0.0;
    s->r[VR_X] = 1.0;
    s->r[VR_V] = 0.0;
    s->r[VR_A] = 0.0;
}

static const char *model_initialize(State *s) {
    s->r[VR_X] = s->r[VR_X0];
    s->r[VR_V] = s->r[VR_V0];
    return s->r[VR_M] > 0 ? NULL : "the mass m must be positive";
}

static void model_calculate(State *s) {
    s->r[VR_A] = s->r[VR_F] / s->r[VR_M];  /* direct feedthrough of the force */
}

static const char *model_do_step(State *s, double t, double h) {
    (void)t;
    double a = s->r[VR_F] / s->r[VR_M];
    s->r[VR_X] += s->r[VR_V] * h + 0.5 * a * h * h;
    s->r[VR_V] += a * h;
    return NULL;
}
