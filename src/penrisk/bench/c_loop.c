/* The baseline impact model and its RK23 step loop in plain C: the benchmark's yardstick.
 *
 * A port of penrisk.core.kernel for the baseline model (every effect neglected), without
 * traces: the same force laws (shared/MODEL.md), the same fixed-step Bogacki-Shampine 3(2)
 * with FSAL, the same history update after each step, the Hermite depth, the peaks, the
 * payload-pulse histogram, the work balance and the embedded error, so that the C loop does
 * the work the numba kernel does; written as C is written, one impact after another with
 * the force laws' branches as branches (the kernel advances 16 impacts together instead).
 * Compiled with -DC_DEPTH_HARDENING it is the depth_hardening variant instead (Cms grows as
 * 1 + z / h, h in the row's first effect column), for the cost of an effect's arithmetic.
 *
 * Column indices of the input and output rows are not written here: penrisk.bench.c_reference
 * passes them as -D macros generated from penrisk.core.layout when it compiles this file,
 * so the two layouts cannot drift apart.  Compiled with: cc -O3 -march=native -shared -fPIC.
 */
#include <math.h>
#include <string.h>

#ifndef C_V0
#error "compile through penrisk.bench.c_reference, which defines the row layout"
#endif

#define PULSE_BINS 64
#define RUNAWAY_FACTOR 100.0
#define FRICTION_BAND 1e-3
#define G0 9.80665

typedef struct {
    int rigid;
    double m_prim, m_pl, m_tot, g, drag_b, k_s, k_ser, fric_c, body_length;
    double k_ll, f_lim, stroke, k_stop, guard;
    double f_ms0, theta0;
} Params;

typedef struct {
    double a, b, fsoil, fll, delta;
    int bott;
} Stage;

static inline double series(double f, double k_s) { return f > 0.0 ? f * k_s / (f + k_s) : 0.0; }

static inline void derivs(const Params *p, double z, double v, double y, double u,
                          double z_max_hist, double c_max_hist, Stage *s) {
    double z_max = z > z_max_hist ? z : z_max_hist;
    double f_soil = 0.0;
    if (!(z < 0.0 || (z == 0.0 && v <= 0.0))) {
        double k_load = p->k_ser, k_env = p->k_ser;
#ifdef C_DEPTH_HARDENING
        /* the depth_hardening effect, as its kernel variant computes it: Cms (1 + z / h) */
        k_load = series(p->f_ms0 * (1.0 + (z > 0.0 ? z : 0.0) / p->theta0), p->k_s);
        k_env = series(p->f_ms0 * (1.0 + (z_max > 0.0 ? z_max : 0.0) / p->theta0), p->k_s);
#endif
        double f_ms;
        if (z >= z_max) {
            f_ms = k_load * z;
        } else {
            f_ms = k_env * z_max - p->k_s * (z_max - z);
            if (!(f_ms > 0.0)) f_ms = 0.0;
        }
        double f_dd = v > 0.0 ? p->drag_b * v * v : 0.0;
        double emb = z <= p->body_length ? 0.5 * z * z
                                         : p->body_length * (z - 0.5 * p->body_length);
        double sg = v / FRICTION_BAND;
        if (sg > 1.0) sg = 1.0;
        else if (sg < -1.0) sg = -1.0;
        double f_fr = p->fric_c * emb * sg;
        f_soil = f_ms + f_dd + f_fr + 0.0;
    }
    if (p->rigid) {
        double a = p->g - f_soil / p->m_tot;
        s->a = a;
        s->b = a;
        s->fsoil = f_soil;
        s->fll = p->m_pl * f_soil / p->m_tot;
        s->delta = 0.0;
        s->bott = 0;
        return;
    }
    double c = y - z;
    double cm = c > c_max_hist ? c : c_max_hist;
    double c_el = p->f_lim / p->k_ll;
    double delta = cm - c_el;
    if (delta < 0.0) delta = 0.0;
    else if (delta > p->stroke) delta = p->stroke;
    double e = c - delta;
    int bott = 0;
    double f;
    if (e <= 0.0) f = 0.0;
    else if (p->k_ll * e <= p->f_lim) f = p->k_ll * e;
    else if (delta < p->stroke) f = p->f_lim;
    else {
        f = p->f_lim + p->k_stop * (e - c_el);
        bott = 1;
    }
    if (c < -p->guard) f -= p->k_stop * (-p->guard - c);
    s->a = p->g + (f - f_soil) / p->m_prim;
    s->b = p->g - f / p->m_pl;
    s->fsoil = f_soil;
    s->fll = f;
    s->delta = delta;
    s->bott = bott;
}

static double hermite_peak(double z0, double v0, double z1, double v1, double h) {
    double a = 6.0 * (z0 - z1) + 3.0 * h * (v0 + v1);
    double b = 6.0 * (z1 - z0) - h * (4.0 * v0 + 2.0 * v1);
    double c = h * v0;
    double theta;
    if (fabs(a) < 1e-300) {
        theta = -c / b;
    } else {
        double disc = b * b - 4.0 * a * c;
        if (disc < 0.0) disc = 0.0;
        double sq = sqrt(disc);
        double q = b >= 0.0 ? -0.5 * (b + sq) : -0.5 * (b - sq);
        double r1 = q / a;
        double r2 = q != 0.0 ? c / q : r1;
        theta = (0.0 <= r1 && r1 <= 1.0) ? r1 : r2;
    }
    if (theta < 0.0) theta = 0.0;
    else if (theta > 1.0) theta = 1.0;
    double t2 = theta * theta, t3 = t2 * theta;
    double zp = (2.0 * t3 - 3.0 * t2 + 1.0) * z0 + (t3 - 2.0 * t2 + theta) * h * v0
              + (-2.0 * t3 + 3.0 * t2) * z1 + (t3 - t2) * h * v1;
    if (z0 > zp) zp = z0;
    if (z1 > zp) zp = z1;
    return zp;
}

static void pulse_merge(double *hist) {
    int half = PULSE_BINS / 2;
    for (int k = 0; k < half; k++) hist[k] = hist[2 * k] + hist[2 * k + 1];
    for (int k = half; k < PULSE_BINS; k++) hist[k] = 0.0;
}

static double pulse_width(const double *hist, double top, double peak) {
    if (peak <= 0.0) return 0.0;
    double width = top / PULSE_BINS, thr = 0.5 * peak, total = 0.0;
    for (int k = 0; k < PULSE_BINS; k++) {
        double lo = k * width, hi = lo + width;
        if (lo >= thr) total += hist[k];
        else if (hi > thr) total += hist[k] * (hi - thr) / width;
    }
    return total;
}

static void run_one(const double *row, double t_max, double *out) {
    Params p;
    double h = row[C_DT], v0 = row[C_V0], g = row[C_GRAV];
    p.rigid = row[C_HAS_LL] == 0.0;
    double m_prim = row[C_M_PRIM], m_pl = row[C_M_PL];
    double radius = 0.5 * row[C_DIAM];
    double v_prim0 = v0, b_radius = radius, face = 1.0;
#ifdef C_ROCK_D
    {   /* the kernel's rock_collision: the nose meets a rock at impact */
        double rock_d = row[C_ROCK_D], rock_m = row[C_ROCK_M];
        if (rock_d > 0.0 && rock_m > 0.0) {
            double m_struck = p.rigid ? m_prim + m_pl : m_prim;
            v_prim0 = m_struck * v0 / (m_struck + rock_m);
            if (0.5 * rock_d >= radius) {
                m_prim += rock_m;
                b_radius = 0.5 * rock_d;
                face = row[C_ROCK_BLUNT];
            }
        }
    }
#endif
    double v_pl0 = p.rigid ? v_prim0 : v0;
    p.m_prim = m_prim;
    p.m_pl = m_pl;
    p.m_tot = m_prim + m_pl;
    p.g = g;
    double area = M_PI * b_radius * b_radius, rho = row[C_RHO];
    p.drag_b = face * row[C_CD] * rho * area;
    double f_ms0 = face * row[C_CMS] * rho * g * area;
    p.k_s = 2.0 * row[C_E_SOIL] * b_radius / (1.0 - row[C_NU]);
    p.k_ser = series(f_ms0, p.k_s);
    p.f_ms0 = f_ms0;
#ifdef C_DEPTH_HARDENING
    p.theta0 = row[C_N_INPUTS];
#else
    p.theta0 = 1.0;
#endif
    p.fric_c = row[C_MU] * row[C_K0] * rho * g * M_PI * row[C_DIAM];
    p.body_length = row[C_L_BODY];
    p.k_ll = row[C_K_LL];
    p.f_lim = row[C_F_LIM];
    p.stroke = row[C_STROKE];
    p.k_stop = row[C_K_STOP];
    p.guard = row[C_GUARD];
    double inv_pl_g0 = 1.0 / (m_pl * G0), inv_prim_g0 = 1.0 / (m_prim * G0);

    double z = 0.0, v = v_prim0, y = 0.0, u = v_pl0, z_max = 0.0, c_max = 0.0;
    double w_soil = 0.0, w_ll = 0.0;
    long n_max = (long)ceil(t_max / h);
    double runaway = RUNAWAY_FACTOR * (v0 + 1.0);

    Stage s1, s2, s3, s4;
    derivs(&p, z, v, y, u, z_max, c_max, &s1);
    double a1 = s1.a, b1 = s1.b;
    double p1 = s1.fsoil * v, q1 = s1.fll * (u - v);
    double depth = 0.0;
    double payload_peak = s1.fll * inv_pl_g0;
    double nose_peak = (s1.fsoil - s1.fll) * inv_prim_g0;
    int bottomed = 0, diverged = 0, stopped = 0;
    double max_err = 0.0, s_prev = payload_peak, delta = s1.delta;
    double pulse[PULSE_BINS];
    memset(pulse, 0, sizeof pulse);
    double pulse_top = 1.0;
    while (payload_peak > pulse_top) pulse_top *= 2.0;

    long n = 0;
    while (n < n_max) {
        double z2 = z + 0.5 * h * v, v2 = v + 0.5 * h * a1;
        double y2 = y + 0.5 * h * u, u2 = u + 0.5 * h * b1;
        derivs(&p, z2, v2, y2, u2, z_max, c_max, &s2);
        double p2 = s2.fsoil * v2, q2 = s2.fll * (u2 - v2);
        double z3 = z + 0.75 * h * v2, v3 = v + 0.75 * h * s2.a;
        double y3 = y + 0.75 * h * u2, u3 = u + 0.75 * h * s2.b;
        derivs(&p, z3, v3, y3, u3, z_max, c_max, &s3);
        double p3 = s3.fsoil * v3, q3 = s3.fll * (u3 - v3);
        double zn = z + h * (2.0 / 9.0 * v + 1.0 / 3.0 * v2 + 4.0 / 9.0 * v3);
        double vn = v + h * (2.0 / 9.0 * a1 + 1.0 / 3.0 * s2.a + 4.0 / 9.0 * s3.a);
        double yn = y + h * (2.0 / 9.0 * u + 1.0 / 3.0 * u2 + 4.0 / 9.0 * u3);
        double un = u + h * (2.0 / 9.0 * b1 + 1.0 / 3.0 * s2.b + 4.0 / 9.0 * s3.b);
        w_soil += h * (2.0 / 9.0 * p1 + 1.0 / 3.0 * p2 + 4.0 / 9.0 * p3);
        w_ll += h * (2.0 / 9.0 * q1 + 1.0 / 3.0 * q2 + 4.0 / 9.0 * q3);
        derivs(&p, zn, vn, yn, un, z_max, c_max, &s4);
        double err = fabs(h * (-5.0 / 72.0 * v + 1.0 / 12.0 * v2 + 1.0 / 9.0 * v3 - 1.0 / 8.0 * vn));
        if (err > max_err) max_err = err;
        n++;

        if (!(fabs(zn) < runaway && fabs(vn) < runaway && fabs(yn) < runaway
              && fabs(un) < runaway)) {
            diverged = 1;
            break;
        }
        if (v > 0.0 && vn <= 0.0) {
            double zp = hermite_peak(z, v, zn, vn, h);
            if (zp > depth) depth = zp;
        } else if (zn > depth) {
            depth = zn;
        }
        if (zn > z_max) z_max = zn;
        double cn = yn - zn;
        if (cn > c_max) c_max = cn;
        z = zn;
        v = vn;
        y = yn;
        u = un;
        a1 = s4.a;
        b1 = s4.b;
        p1 = s4.fsoil * v;
        q1 = s4.fll * (u - v);
        delta = s4.delta;

        double s_pl = s4.fll * inv_pl_g0, s_nose = (s4.fsoil - s4.fll) * inv_prim_g0;
        if (s_pl > payload_peak) payload_peak = s_pl;
        if (s_nose > nose_peak) nose_peak = s_nose;
        if (s4.bott) bottomed = 1;
        double s_mid = 0.5 * (s_prev + s_pl);
        s_prev = s_pl;
        if (s_mid >= 0.5 * payload_peak && s_mid > 0.0) {
            while (s_mid >= pulse_top) {
                pulse_merge(pulse);
                pulse_top *= 2.0;
            }
            int k = (int)(s_mid / pulse_top * PULSE_BINS);
            if (k >= PULSE_BINS) k = PULSE_BINS - 1;
            pulse[k] += h;
        }
        if (v <= 0.0 && u <= 0.0) {
            stopped = 1;
            break;
        }
    }

    if (diverged) {
        for (int k = 0; k < C_N_OUTPUTS; k++) out[k] = NAN;
        out[C_O_DIVERGED] = 1.0;
        out[C_O_BOTTOMED] = 0.0;
        out[C_O_TIMED_OUT] = 0.0;
        out[C_O_T_STOP] = n * h;
        out[C_O_NSTEPS] = (double)n;
        return;
    }
    double ke0, ke, w_grav;
    if (p.rigid) {
        ke0 = 0.5 * p.m_tot * v_prim0 * v_prim0;
        ke = 0.5 * p.m_tot * v * v;
        w_grav = p.m_tot * g * z;
    } else {
        ke0 = 0.5 * (m_prim * v_prim0 * v_prim0 + m_pl * v_pl0 * v_pl0);
        ke = 0.5 * (m_prim * v * v + m_pl * u * u);
        w_grav = g * (m_prim * z + m_pl * y);
    }
    double e_in = ke0 + w_grav;
    out[C_O_DEPTH] = depth;
    out[C_O_PAYLOAD_G] = payload_peak;
    out[C_O_NOSE_G] = nose_peak;
    out[C_O_CRUSH] = delta;
    out[C_O_BOTTOMED] = bottomed ? 1.0 : 0.0;
    out[C_O_TIMED_OUT] = stopped ? 0.0 : 1.0;
    out[C_O_T_STOP] = n * h;
    out[C_O_EXPOSED] = p.body_length - depth;
    out[C_O_PULSE] = pulse_width(pulse, pulse_top, payload_peak);
    out[C_O_DIVERGED] = 0.0;
    out[C_O_ENERGY] = (e_in - w_soil - w_ll - ke) / e_in;
    out[C_O_NSTEPS] = (double)n;
    out[C_O_STEP_ERR] = max_err;
}

/* Integrate n rows of ncols doubles each, one impact after another, on one thread. */
void penrisk_c_run_rows(const double *rows, long n, long ncols, double t_max, double *out) {
    for (long i = 0; i < n; i++) run_one(rows + i * ncols, t_max, out + i * C_N_OUTPUTS);
}
