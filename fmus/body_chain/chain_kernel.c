/* The torque-driven chain over one communication step in classical RK4 steps, compiled
 * (report 2.1; the fluid drag of eq. 1).
 *
 * The same equations as fmus/body_chain/dynamics.py (Chain.torque_rhs, in real rather than
 * complex arithmetic) with the joints' spring-dampers, and, when the body carries its
 * fluid, eq. 1 at each link centre as fmus/drag_model/forces.py (point_drag_on_axes)
 * applies it; the same RK4 steps as fmus/integrate.py (rk4). One call per communication
 * step, where numpy makes some 40 calls per right-hand side on a few links.
 *
 * y = (c, theta, c', omega): 2n + 4 values. Joint j (0-based, between links j and j+1)
 * has the torque  a_j(d) - k_j(d) phi_j - damping_j phi_j',  phi_j = theta_{j+1} - theta_j,
 * with a and k the polynomials  sum_p muscle[p][j] d^p  and  sum_p muscle[p][n - 1 + j] d^p
 * in d = s - t0 (degree 0: held over the step).
 *
 * With `work` (2 doubles), the joints' mechanical power, sum_j u_j phi_j' and its positive
 * part sum_j max(0, u_j phi_j'), is integrated alongside with the same RK4 weights, from the
 * stages' states (fmus/integrate.py rk4's quadrature), and added to work[0], work[1].
 */
#include <math.h>
#include <string.h>

typedef struct {
    int n;
    const double *G, *A;          /* n x n, row-major: G = A^T diag(m) A */
    const double *inertia;        /* n */
    double total_mass;
    const double *drag;           /* 2n: -lambda_T, -lambda_N per link, or NULL: no fluid */
    const double *muscle;         /* degree + 1 rows of 2 (n - 1) */
    int degree;
    const double *damping;        /* n - 1 */
    const double *force, *torque; /* external loads: 2n (x, y per link), n */
    double *scratch;              /* see chain_torque_rk4 */
    double *power;                /* 2: the joints' power and its positive part, or NULL */
} Chain;

/* Cholesky solve of the symmetric positive definite h (n x n, overwritten) with q. */
static void solve(int n, double *h, double *q) {
    for (int j = 0; j < n; j++) {
        double d = h[j * n + j];
        for (int k = 0; k < j; k++) d -= h[j * n + k] * h[j * n + k];
        d = sqrt(d);
        h[j * n + j] = d;
        for (int i = j + 1; i < n; i++) {
            double s = h[i * n + j];
            for (int k = 0; k < j; k++) s -= h[i * n + k] * h[j * n + k];
            h[i * n + j] = s / d;
        }
    }
    for (int i = 0; i < n; i++) {
        double s = q[i];
        for (int k = 0; k < i; k++) s -= h[i * n + k] * q[k];
        q[i] = s / h[i * n + i];
    }
    for (int i = n - 1; i >= 0; i--) {
        double s = q[i];
        for (int k = i + 1; k < n; k++) s -= h[k * n + i] * q[k];
        q[i] = s / h[i * n + i];
    }
}

/* dy = f(d, y): the chain's equations of motion (Chain.torque_rhs). */
static void field(const Chain *ch, double d, const double *y, double *dy) {
    const int n = ch->n;
    const double *theta = y + 2, *vc = y + 2 + n, *omega = y + 4 + n;
    double *cs = ch->scratch, *sn = cs + n, *f = sn + n, *af = f + 2 * n, *q = af + 2 * n, *h = q + n;
    for (int i = 0; i < n; i++) {
        cs[i] = cos(theta[i]);
        sn[i] = sin(theta[i]);
    }
    double fx = 0.0, fy = 0.0;
    for (int i = 0; i < n; i++) {
        double x = ch->force[2 * i], yv = ch->force[2 * i + 1];
        if (ch->drag) {   /* eq. 1 at the centre: v_i = c' + sum_j A_ij omega_j n_j */
            double vx = vc[0], vy = vc[1];
            for (int j = 0; j < n; j++) {
                vx -= ch->A[i * n + j] * omega[j] * sn[j];
                vy += ch->A[i * n + j] * omega[j] * cs[j];
            }
            double vt = vx * cs[i] + vy * sn[i], vn = -vx * sn[i] + vy * cs[i];
            double ft = ch->drag[2 * i] * vt * fabs(vt), fn = ch->drag[2 * i + 1] * vn * fabs(vn);
            x += ft * cs[i] - fn * sn[i];
            yv += ft * sn[i] + fn * cs[i];
        }
        f[2 * i] = x;
        f[2 * i + 1] = yv;
        fx += x;
        fy += yv;
    }
    for (int j = 0; j < n; j++) {   /* (A^T F)_j */
        double x = 0.0, yv = 0.0;
        for (int i = 0; i < n; i++) {
            x += ch->A[i * n + j] * f[2 * i];
            yv += ch->A[i * n + j] * f[2 * i + 1];
        }
        af[2 * j] = x;
        af[2 * j + 1] = yv;
    }
    for (int j = 0; j < n; j++) {   /* H and Q - C */
        double coriolis = 0.0;
        for (int k = 0; k < n; k++) {
            double c = cs[j] * cs[k] + sn[j] * sn[k], s = sn[j] * cs[k] - cs[j] * sn[k];
            h[j * n + k] = ch->G[j * n + k] * c;
            coriolis += ch->G[j * n + k] * s * omega[k] * omega[k];
        }
        h[j * n + j] += ch->inertia[j];
        q[j] = -sn[j] * af[2 * j] + cs[j] * af[2 * j + 1] + ch->torque[j] - coriolis;
    }
    const int joints = n - 1;
    double total = 0.0, positive = 0.0;
    for (int j = 0; j < joints; j++) {
        double active = 0.0, stiffness = 0.0, power = 1.0;
        for (int p = 0; p <= ch->degree; p++) {
            active += ch->muscle[p * 2 * joints + j] * power;
            stiffness += ch->muscle[p * 2 * joints + joints + j] * power;
            power *= d;
        }
        double rate = omega[j + 1] - omega[j];
        double u = active - stiffness * (theta[j + 1] - theta[j]) - ch->damping[j] * rate;
        q[j] -= u;
        q[j + 1] += u;
        total += u * rate;
        positive += u * rate > 0.0 ? u * rate : 0.0;
    }
    if (ch->power) {
        ch->power[0] = total;
        ch->power[1] = positive;
    }
    solve(n, h, q);
    memcpy(dy, vc, 2 * sizeof(double));
    memcpy(dy + 2, omega, n * sizeof(double));
    dy[2 + n] = fx / ch->total_mass;
    dy[3 + n] = fy / ch->total_mass;
    memcpy(dy + 4 + n, q, n * sizeof(double));
}

/* y (2n + 4) from t0 to t0 + span in `substeps` RK4 steps. work: 5 (2n + 4) + n^2 + 7n doubles. */
void chain_torque_rk4(int n, const double *G, const double *A, const double *inertia, double total_mass,
                      const double *drag, const double *muscle, int degree, const double *damping,
                      const double *force, const double *torque, double *y, double span, int substeps,
                      double *work, double *actuation) {
    const int m = 2 * n + 4;
    double *k1 = work, *k2 = k1 + m, *k3 = k2 + m, *k4 = k3 + m, *ys = k4 + m;
    double p[4][2];   /* each stage's power, when `actuation` (2: the work so far) asks for it */
    Chain ch = {n, G, A, inertia, total_mass, drag, muscle, degree, damping, force, torque, ys + m, NULL};
    const double h = span / substeps;
    for (int step = 0; step < substeps; step++) {
        const double d = step * h;
        if (actuation) ch.power = p[0];
        field(&ch, d, y, k1);
        for (int i = 0; i < m; i++) ys[i] = y[i] + h / 2 * k1[i];
        if (actuation) ch.power = p[1];
        field(&ch, d + h / 2, ys, k2);
        for (int i = 0; i < m; i++) ys[i] = y[i] + h / 2 * k2[i];
        if (actuation) ch.power = p[2];
        field(&ch, d + h / 2, ys, k3);
        for (int i = 0; i < m; i++) ys[i] = y[i] + h * k3[i];
        if (actuation) ch.power = p[3];
        field(&ch, d + h, ys, k4);
        for (int i = 0; i < m; i++) y[i] += h / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]);
        if (actuation)
            for (int c = 0; c < 2; c++) actuation[c] += h / 6 * (p[0][c] + 2 * p[1][c] + 2 * p[2][c] + p[3][c]);
    }
}
