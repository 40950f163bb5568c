/* EventCounter: discrete logic with Integer, Boolean and String variables.
 *
 * At each step, from the inputs at its start:
 *   if enable: count += increment (direction "up") or -= increment ("down");
 *   if u has risen above the threshold since the last communication point: crossings += 1.
 * Outputs: count, crossings (Integer); above = u > threshold (Boolean, direct feedthrough
 * of u); odd = count is odd (Boolean); y = gain * count (Real); status (String) "above" or
 * "below". A direction other than "up" or "down" is refused at initialization.
 * The Real and Integer value references overlap (both start at 0), as FMI 2.0 allows.
 */
#define MODEL_GUID "{d41e8b20-5a7c-4c39-8f06-3e9b1a2c4d03}"
#define N_REAL 4
#define N_INTEGER 4
#define N_BOOLEAN 4
#define N_STRING 2

#include "fmi2_slave.h"

enum { VR_U, VR_THRESHOLD, VR_GAIN, VR_Y };                      /* Real */
enum { VR_INCREMENT, VR_START_COUNT, VR_COUNT, VR_CROSSINGS };   /* Integer */
enum { VR_ENABLE, VR_ABOVE, VR_ODD, WAS_ABOVE };                 /* Boolean; the last is internal */
enum { VR_DIRECTION, VR_STATUS };                                /* String */

static void model_reset(State *s) {
    s->r[VR_U] = 0.0;
    s->r[VR_THRESHOLD] = 0.5;
    s->r[VR_GAIN] = 0.25;
    s->r[VR_Y] = 0.0;
    s->i[VR_INCREMENT] = 1;
    s->i[VR_START_COUNT] = 0;
    s->i[VR_COUNT] = 0;
    s->i[VR_CROSSINGS] = 0;
    s->b[VR_ENABLE] = fmi2True;
    s->b[VR_ABOVE] = fmi2False;
    s->b[VR_ODD] = fmi2False;
    s->b[WAS_ABOVE] = fmi2False;
    strcpy(s->s[VR_DIRECTION], "up");
    strcpy(s->s[VR_STATUS], "below");
}

static const char *model_initialize(State *s) {
    static char message[128];
    s->i[VR_COUNT] = s->i[VR_START_COUNT];
    s->i[VR_CROSSINGS] = 0;
    s->b[WAS_ABOVE] = s->r[VR_U] > s->r[VR_THRESHOLD];
    if (strcmp(s->s[VR_DIRECTION], "up") != 0 && strcmp(s->s[VR_DIRECTION], "down") != 0) {
        snprintf(message, sizeof message, "direction must be 'up' or 'down', got '%s'", s->s[VR_DIRECTION]);
        return message;
    }
    return NULL;
}

static void model_calculate(State *s) {
    s->b[VR_ABOVE] = s->r[VR_U] > s->r[VR_THRESHOLD];
    s->b[VR_ODD] = s->i[VR_COUNT] % 2 != 0;
    s->r[VR_Y] = s->r[VR_GAIN] * s->i[VR_COUNT];
    strcpy(s->s[VR_STATUS], s->b[VR_ABOVE] ? "above" : "below");
}

static const char *model_do_step(State *s, double t, double h) {
    (void)t; (void)h;
    if (s->b[VR_ENABLE]) {
        int sign = strcmp(s->s[VR_DIRECTION], "down") == 0 ? -1 : 1;
        s->i[VR_COUNT] += sign * s->i[VR_INCREMENT];
    }
    int above = s->r[VR_U] > s->r[VR_THRESHOLD];
    if (above && !s->b[WAS_ABOVE]) s->i[VR_CROSSINGS]++;
    s->b[WAS_ABOVE] = above;
    return NULL;
}
