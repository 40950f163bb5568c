/* The grounded body over one communication step in ROS34PW2 steps, compiled (report 2.2).
 *
 * The same equations as fmus/body_chain/environment.py (GroundedStep: the prescribed-motion
 * chain, y = (c, theta_1, c', L), with the ground friction of fmus/drag_model/friction.py,
 * GroundFriction.element, on every element, and its Jacobian in closed form) and the same
 * steps as fmus/integrate.py (ros34pw2 with an analytic linearisation: the stages in the
 * variables u = Gamma k, df/dt by a forward difference, the same error norm and PI step
 * control). The shape's coefficients come from GroundedStep's fit over the step: per
 * column, a polynomial of the given degree in x = 2 (t - t0) / span - 1. The method's
 * tableau and controller constants come from Python (integrate.ros34pw2_tableau), so both
 * forms share them. One call per communication step, where Python makes some 40 numpy
 * calls and 4 element loops per try of the integrator.
 */
#include <complex.h>
#include <math.h>
#include <stddef.h>

typedef double complex cx;

typedef struct {
    int n;                  /* elements */
    int degree;             /* of the fit */
    const cx *table;        /* (degree + 1) x (5 n + 3), row-major: GroundedStep._packed's columns */
    double t0, span;        /* the fit's interval */
    const double *loads;    /* n x 3: backward_t, backward_n, forward_step (GroundFriction.element) */
    const double *law;      /* -1 / v_S^2, 1 / v_eps, r_S - 1, c_T, c_N */
    double mass, torque;    /* total mass, external torque */
    cx pushed;              /* the sum of the external forces */
    cx *row;                /* scratch: 5 n + 3 */
} Body;

/* The coefficient row at t (Horner on each column's polynomial). */
static void coefficients(const Body *b, double t) {
    const int cols = 5 * b->n + 3;
    const double x = (t - b->t0) * (2.0 / b->span) - 1.0;
    for (int c = 0; c < cols; c++) {
        cx v = b->table[b->degree * cols + c];
        for (int k = b->degree - 1; k >= 0; k--) v = v * x + b->table[k * cols + c];
        b->row[c] = v;
    }
}

/* y' at (t, y) into out (6); with jac, also d(a_x, a_y, L')/d(c'_x, c'_y, L) (3 x 3,
 * row-major) and 1 / (1^T H 1) (the rate of theta_1' in L) into *k_rate. */
static void rhs(const Body *b, double t, const double *y, double *out, double *jac, double *k_rate) {
    const int n = b->n;
    coefficients(b, t);
    const cx *r = b->row;
    const double p = creal(r[5 * n]), hs = creal(r[5 * n + 1]);
    const double scale = b->law[0], inverse_eps = b->law[1], excess = b->law[2];
    const double viscous_t = b->law[3], viscous_n = b->law[4];
    const cx back_z = cos(y[2]) - I * sin(y[2]);
    const double k = (y[5] - p) / hs;
    const cx moving = (y[3] + I * y[4]) * back_z;
    cx total = 0, p_sum = 0, q_sum = 0, l_sum = 0, tp = 0, tq = 0, tl = 0;
    double spin = 0.0;
    for (int i = 0; i < n; i++) {
        const cx back = r[i], b_rho = r[n + i], b_1 = r[2 * n + i], axis = r[3 * n + i], arm = r[4 * n + i];
        const cx w = moving * back + b_rho + k * b_1;
        const double v_t = creal(w), v_n = cimag(w);
        const double *load = b->loads + 3 * i;
        const double coulomb_t = v_t > 0 ? load[0] + load[2] : load[0], coulomb_n = load[1];
        const double peak_t = excess * exp(v_t * v_t * scale), peak_n = excess * exp(v_n * v_n * scale);
        const double sign_t = tanh(v_t * inverse_eps), sign_n = tanh(v_n * inverse_eps);
        const cx f = (coulomb_t * (1.0 + peak_t) * sign_t - viscous_t * v_t)
                     + I * (coulomb_n * (1.0 + peak_n) * sign_n - viscous_n * v_n);
        total += axis * f;
        spin += cimag(arm * f);
        if (jac) {
            const double slope_t = coulomb_t * ((1.0 + peak_t) * (1.0 - sign_t * sign_t) * inverse_eps
                                                + 2.0 * scale * peak_t * v_t * sign_t) - viscous_t;
            const double slope_n = coulomb_n * ((1.0 + peak_n) * (1.0 - sign_n * sign_n) * inverse_eps
                                                + 2.0 * scale * peak_n * v_n * sign_n) - viscous_n;
            const double p_i = 0.5 * (slope_t + slope_n), q_i = 0.5 * (slope_t - slope_n);
            const cx x = p_i * b_1 + q_i * conj(b_1);
            p_sum += p_i;
            q_sum += axis * axis * q_i;
            l_sum += axis * x;
            tp += arm * p_i * back;
            tq += arm * q_i * axis;
            tl += arm * x;
        }
    }
    const cx z = conj(back_z);
    const cx a = (total * z + b->pushed) / b->mass;
    out[0] = y[3];
    out[1] = y[4];
    out[2] = k;
    out[3] = creal(a);
    out[4] = cimag(a);
    out[5] = spin + b->torque + cimag(back_z * r[5 * n + 2]);
    if (jac) {
        const cx along_x = (creal(p_sum) + z * z * q_sum) / b->mass;
        const cx along_y = I * (creal(p_sum) - z * z * q_sum) / b->mass;
        const cx along_l = z * l_sum / (b->mass * hs);
        jac[0] = creal(along_x); jac[1] = creal(along_y); jac[2] = creal(along_l);
        jac[3] = cimag(along_x); jac[4] = cimag(along_y); jac[5] = cimag(along_l);
        jac[6] = cimag(back_z * tp + z * tq);
        jac[7] = cimag(I * (back_z * tp - z * tq));
        jac[8] = cimag(tl) / hs;
        *k_rate = 1.0 / hs;
    }
}

/* The tableau (integrate.ros34pw2_tableau): gamma, the PI gains, the growth limit, the
 * difference increment, c (4), d (4), shift (4 x 2 x 5), per_h (4 x 2 x 5), weights (2 x 4). */
enum { GAMMA, PI_I, PI_P, GROWTH, FD, C0, D0 = C0 + 4, SHIFT = D0 + 4, PER_H = SHIFT + 40, WEIGHTS = PER_H + 40 };

/* Solve (I / (h gamma) - J) u = r for the Jacobian of rhs: its columns of c' and L only,
 * J[0][3] = J[1][4] = 1, J[2][5] = k_rate, J[3..5][3..5] = jac; binv is the block's inverse. */
static void solve(double alpha, const double *binv, double k_rate, const double *r, double *u) {
    for (int i = 0; i < 3; i++) u[3 + i] = binv[3 * i] * r[3] + binv[3 * i + 1] * r[4] + binv[3 * i + 2] * r[5];
    u[0] = (r[0] + u[3]) / alpha;
    u[1] = (r[1] + u[4]) / alpha;
    u[2] = (r[2] + k_rate * u[5]) / alpha;
}

/* Integrate y (6, overwritten) from t0 to t1 (module comment); h[0] is the first step to
 * try (0: the whole interval), overwritten with the next one; returns the accepted steps,
 * or -1 (step size underflow) or -2 (more than max_steps tries), the time reached in h[1]. */
int grounded_ros34pw2(int n, int degree, const double *table, double fit_t0, double fit_span, const double *loads,
                      const double *law, double mass, double torque, double pushed_x, double pushed_y,
                      const double *tab, double *y, double t0, double t1, double rtol, const double *atol,
                      double *h, int max_steps, double *scratch) {
    Body b = {n, degree, (const cx *)table, fit_t0, fit_span, loads, law, mass, torque, pushed_x + I * pushed_y,
              (cx *)scratch};
    const double span = t1 - t0;
    if (span <= 0) return 0;
    double step = h[0] > 0 ? h[0] : span, t = t0, previous = 1.0;
    int rejected = 0, fresh = 0, steps = 0;
    double yy[6], f0[6], f_t[6], jac[9], k_rate = 0.0, u[5][6], r[6], ys[6], y_new[6], binv[9];
    for (int i = 0; i < 6; i++) yy[i] = y[i];
    for (int attempt = 0; attempt < max_steps; attempt++) {
        const double planned = step;
        const int last = t + (rejected ? 1.0 : 1.2) * step >= t1 - 1e-12 * fabs(span);
        if (last) step = t1 - t;
        if (!fresh) {
            double later[6];
            const double dt = tab[FD] * fmax(fabs(t), 1.0);
            rhs(&b, t, yy, f0, jac, &k_rate);
            rhs(&b, t + dt, yy, later, NULL, NULL);
            for (int i = 0; i < 6; i++) f_t[i] = (later[i] - f0[i]) / dt;
            fresh = 1;
        }
        const double alpha = 1.0 / (step * tab[GAMMA]);
        /* the block alpha I - jac, inverted by its cofactors */
        const double m0 = alpha - jac[0], m1 = -jac[1], m2 = -jac[2];
        const double m3 = -jac[3], m4 = alpha - jac[4], m5 = -jac[5];
        const double m6 = -jac[6], m7 = -jac[7], m8 = alpha - jac[8];
        const double c0 = m4 * m8 - m5 * m7, c1 = m5 * m6 - m3 * m8, c2 = m3 * m7 - m4 * m6;
        const double inverse_det = 1.0 / (m0 * c0 + m1 * c1 + m2 * c2);
        binv[0] = c0 * inverse_det;
        binv[1] = (m2 * m7 - m1 * m8) * inverse_det;
        binv[2] = (m1 * m5 - m2 * m4) * inverse_det;
        binv[3] = c1 * inverse_det;
        binv[4] = (m0 * m8 - m2 * m6) * inverse_det;
        binv[5] = (m2 * m3 - m0 * m5) * inverse_det;
        binv[6] = c2 * inverse_det;
        binv[7] = (m1 * m6 - m0 * m7) * inverse_det;
        binv[8] = (m0 * m4 - m1 * m3) * inverse_det;
        for (int i = 0; i < 6; i++) {
            u[0][i] = step * f_t[i];
            r[i] = f0[i] + tab[D0] * u[0][i];
        }
        solve(alpha, binv, k_rate, r, u[1]);
        for (int s = 1; s < 4; s++) {
            const double *shift = tab + SHIFT + 10 * s, *per_h = tab + PER_H + 10 * s;
            for (int i = 0; i < 6; i++) {
                double moved = 0.0, extra = 0.0;
                for (int j = 0; j <= s; j++) {
                    moved += shift[j] * u[j][i];
                    extra += (shift[5 + j] + per_h[5 + j] / step) * u[j][i];
                }
                ys[i] = yy[i] + moved;
                r[i] = extra;
            }
            double fs[6];
            rhs(&b, t + tab[C0 + s] * step, ys, fs, NULL, NULL);
            for (int i = 0; i < 6; i++) r[i] += fs[i];
            solve(alpha, binv, k_rate, r, u[s + 1]);
        }
        double sum = 0.0;
        for (int i = 0; i < 6; i++) {
            double increment = 0.0, estimate = 0.0;
            for (int q = 0; q < 4; q++) {
                increment += tab[WEIGHTS + q] * u[q + 1][i];
                estimate += tab[WEIGHTS + 4 + q] * u[q + 1][i];
            }
            y_new[i] = yy[i] + increment;
            const double e = estimate / (atol[i] + rtol * fmax(fabs(yy[i]), fabs(y_new[i])));
            sum += e * e;
        }
        const double norm = sqrt(sum / 6);
        double factor;
        if (norm <= 1.0) {
            steps++;
            factor = 0.9 * pow(fmax(norm, 1e-4), -tab[PI_I] / 3) * pow(previous, tab[PI_P] / 3);
            factor = fmin(rejected ? 1.0 : tab[GROWTH], factor);
            previous = fmax(norm, 1e-4);
            rejected = 0;
            if (last) {
                for (int i = 0; i < 6; i++) y[i] = y_new[i];
                h[0] = fmax(planned, step) * factor;
                h[1] = t1;
                return steps;
            }
            t += step;
            for (int i = 0; i < 6; i++) yy[i] = y_new[i];
            fresh = 0;
        } else {
            factor = isfinite(norm) ? fmax(0.2, 0.9 * pow(norm, -1.0 / 3)) : 0.1;
            rejected = 1;
        }
        step *= factor;
        if (step < 1e-14 * fmax(1.0, fabs(t))) {
            h[1] = t;
            return -1;
        }
    }
    h[1] = t;
    return -2;
}
