/* The neural CPG's ODE integrated over one communication step, compiled (report 3.2.2).
 *
 * The same equations as fmus/cpg/neural.py (Network.output and Network.field) and the same
 * Dormand-Prince 5(4) method with the same step-size control as fmus/integrate.py (dopri5),
 * in one call per communication step: the network's right-hand side costs some 40 numpy
 * calls per evaluation, and the integrator some 20 more per stage, where the arithmetic
 * itself is a few thousand floating-point operations. simuun/build.py compiles this file
 * into every CPG FMU beside the Python it carries (fmus/cpg/neural.py loads it with ctypes);
 * an FMU built without a C compiler integrates the same equations in numpy.
 *
 * State y = (xi+, xi-, A), n values each; u = max(0, 1 - exp(min((theta - xi+) gamma, 50))
 * - xi- - mu A); y' = ((W u + external, u) - y) rate, W the (2n, n) synaptic weights in
 * compressed rows (excitatory rows, then inhibitory ones).
 */
#include <math.h>

#define MAX_EXPONENT 50.0

typedef struct {
    int n;                       /* neurons */
    const double *theta, *gamma, *mu;     /* n each */
    const double *rate;          /* 3n: 1/tau_D, 1/tau_D, 1/tau_A */
    const double *external;      /* 2n: tonic input of every excitatory and inhibitory row */
    const int *indptr, *indices; /* W in compressed rows: 2n + 1 row pointers */
    const double *weights;
    double *u;                   /* n: scratch for the activities */
} Network;

/* Every neuron's activity u from the state (Network.output). */
static void activities(const Network *net, const double *y, double *u) {
    const int n = net->n;
    for (int i = 0; i < n; i++) {
        double arg = (net->theta[i] - y[i]) * net->gamma[i];
        if (arg > MAX_EXPONENT) arg = MAX_EXPONENT;
        double v = 1.0 - exp(arg) - y[n + i] - net->mu[i] * y[2 * n + i];
        u[i] = v > 0.0 ? v : 0.0;
    }
}

/* dy = f(y) (Network.field's rhs). */
static void field(const Network *net, const double *y, double *dy) {
    const int n = net->n;
    double *u = net->u;
    activities(net, y, u);
    for (int r = 0; r < 2 * n; r++) {
        double s = 0.0;
        for (int k = net->indptr[r]; k < net->indptr[r + 1]; k++) s += net->weights[k] * u[net->indices[k]];
        dy[r] = (s + net->external[r] - y[r]) * net->rate[r];
    }
    for (int i = 0; i < n; i++) dy[2 * n + i] = (u[i] - y[2 * n + i]) * net->rate[2 * n + i];
}

static const double A[7][6] = {
    {0},
    {1.0 / 5},
    {3.0 / 40, 9.0 / 40},
    {44.0 / 45, -56.0 / 15, 32.0 / 9},
    {19372.0 / 6561, -25360.0 / 2187, 64448.0 / 6561, -212.0 / 729},
    {9017.0 / 3168, -355.0 / 33, 46732.0 / 5247, 49.0 / 176, -5103.0 / 18656},
    {35.0 / 384, 0.0, 500.0 / 1113, 125.0 / 192, -2187.0 / 6784, 11.0 / 84},
};
static const double E[7] = {71.0 / 57600, 0.0, -71.0 / 16695, 71.0 / 1920, -17253.0 / 339200, 22.0 / 525,
                            -1.0 / 40};

/* Integrate from t0 to t1 as fmus.integrate.dopri5 does: y (3n) in and out, *h the first
 * step to try (0: the whole interval) and on return the step to try next; *steps the
 * accepted steps. work: 10 * 3n + n doubles. Returns 0, or 1 after max_steps tries,
 * 2 on a step-size underflow (the state is then left as at the start). */
int neural_dopri5(int n, const double *theta, const double *gamma, const double *mu, const double *rate,
                  const double *external, const int *indptr, const int *indices, const double *weights,
                  double *y, double t0, double t1, double rtol, double atol, double *h_io, int max_steps,
                  double *work, int *steps) {
    const int m = 3 * n;
    Network net = {n, theta, gamma, mu, rate, external, indptr, indices, weights, work + 9 * m};
    double *k[7], *ys = work + 7 * m, *y_new = work + 8 * m, *y0 = work + 9 * m + n;
    for (int s = 0; s < 7; s++) k[s] = work + s * m;
    const double span = t1 - t0;
    *steps = 0;
    if (span <= 0) return 0;
    double h = *h_io > 0 ? *h_io : span, t = t0;
    int rejected = 0;
    for (int i = 0; i < m; i++) y0[i] = y[i];
    for (int attempt = 0; attempt < max_steps; attempt++) {
        const double planned = h;
        /* stretched by up to a fifth to land on t1 (not right after a rejection) */
        const int last = t + (rejected ? 1.0 : 1.2) * h >= t1 - 1e-12 * fabs(span);
        if (last) h = t1 - t;
        if (attempt == 0) field(&net, y, k[0]);   /* later steps start from the last stage */
        for (int s = 1; s < 7; s++) {
            for (int i = 0; i < m; i++) {
                double acc = 0.0;
                for (int j = 0; j < s; j++) acc += A[s][j] * k[j][i];
                ys[i] = y[i] + h * acc;
            }
            if (s == 6)
                for (int i = 0; i < m; i++) y_new[i] = ys[i];
            field(&net, ys, k[s]);
        }
        double sum = 0.0;
        for (int i = 0; i < m; i++) {
            double err = 0.0;
            for (int j = 0; j < 7; j++) err += E[j] * k[j][i];
            err *= h;
            const double scale = atol + rtol * fmax(fabs(y[i]), fabs(y_new[i]));
            sum += (err / scale) * (err / scale);
        }
        const double norm = sqrt(sum / m);
        double factor;
        if (norm <= 1.0) {
            (*steps)++;
            factor = norm > 0 ? fmin(5.0, 0.9 * pow(norm, -0.2)) : 5.0;
            for (int i = 0; i < m; i++) y[i] = y_new[i];
            if (last) {   /* a step cut short to land on t1 says little about the next one */
                *h_io = fmax(planned, h * factor);
                return 0;
            }
            t += h;
            for (int i = 0; i < m; i++) k[0][i] = k[6][i];
            rejected = 0;
        } else {
            factor = isfinite(norm) ? fmax(0.2, 0.9 * pow(norm, -0.2)) : 0.1;
            rejected = 1;
        }
        h *= factor;
        if (h < 1e-14 * fmax(1.0, fabs(t))) {
            for (int i = 0; i < m; i++) y[i] = y0[i];
            return 2;
        }
    }
    for (int i = 0; i < m; i++) y[i] = y0[i];
    return 1;
}
