/* Path unit in C, the same plan as units/path.py (seed paper Sec. III):
 *
 * a 50 mm raster over the 5 mm dome (rows along y0 joined by quintic-smoothstep U-turns,
 * positions by 24-point Gauss-Legendre), the time law (dwell, smoothstep ramps, cruise),
 * the desired tip pose (normal to the dome, stand-off along the outward normal), the
 * closed-form IK of units/arm_kinematics.py on the uniform time grid (theta7 unwrapped
 * along the path, revolute joints in the 2 pi window centred on their limits, limits
 * checked), and the C2 cubic spline with clamped ends (zero rate) of the 24 channels
 * q (9), tip position (3), rotation row-major (9), normal (3), as
 * scipy.interpolate.CubicSpline(bc_type="clamped") builds it: the slopes from the
 * tridiagonal system solved by Gaussian elimination as LAPACK dgtsv does (no row
 * interchange: the system is diagonally dominant for every grid step below 1 s), then
 * the piecewise-cubic coefficients by scipy's formulas. Q_ref is the FlowSchedule table
 * of jumps (grid and bisection tolerance of units.path.FlowSchedule).
 *
 * The plan depends on the parameters only (they are fixed), so it is built at
 * initialisation and shared by the instances of one process with equal parameters
 * (kept outside the FMU state, as the Python unit keeps its _plan); it is never freed.
 * The first build is not thread-safe: instantiate and initialise concurrently running
 * instances from one thread.
 *
 * Model exchange (same binary): no states; the outputs at the time set, the flow value
 * and the end of the motion (path_done, the commands at rest) discrete, changed at their
 * time events (fmi2NewDiscreteStates gives the next jump or the end as nextEventTime).
 *
 * Units: SI (m, s, rad, m^3/s).
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cfmu.h"
#include "path_params.h"

#ifndef M_PI
#define M_PI 3.14159265358979323846
#endif
#define NCH 24          /* table channels */
#define NQ 9            /* joints */

typedef struct {
    double pitch, speed, standoff, dwell, centre_square, q_nominal;
    int flow_pattern;
} PathKey;

typedef struct Plan {
    PathKey key;
    /* raster */
    int nseg;
    int *kind;
    double *seg_start, *seg_y, *seg_z, *seg_heading, *seg_sign;
    double turn_length, turn_overshoot, row_length, length, t_start, duration, sphere_radius;
    double centre[3];
    /* joint trajectory */
    long n;             /* spline pieces */
    double dt;
    double *times;      /* n + 1 */
    double *coef;       /* n x 4 x NCH, highest power first */
    double end[NCH];
    /* flow schedule */
    long njumps;
    double *jump_times; /* njumps */
    double *jump_values;/* njumps + 1 */
    struct Plan *next;
} Plan;

static Plan *plans = NULL;

/* ---- the raster path (RasterPath) ---------------------------------------------------- */
static double smoothstep5(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }
static double smoothstep5_integral(double u) { return pow(u, 4.0) * (2.5 + u * (-3.0 + u)); }
static double clip(double x, double lo, double hi) { return x < lo ? lo : (x > hi ? hi : x); }

static double arc_length(const Plan *p, double t) {
    double tau = t - p->t_start, v = p->key.speed, T = PATH_RAMP, L = p->length;
    double t_end = p->duration - p->t_start, s = 0.0;
    if (tau > 0.0 && tau < T) s = v * T * smoothstep5_integral(clip(tau / T, 0.0, 1.0));
    if (tau >= T && tau <= t_end - T) s = 0.5 * v * T + v * (tau - T);
    if (tau > t_end - T && tau < t_end) s = L - v * T * smoothstep5_integral(clip((t_end - tau) / T, 0.0, 1.0));
    return tau >= t_end ? L : s;
}

static void planar_point(const Plan *p, double s, double *y, double *z) {
    int lo = 0, hi = p->nseg, idx;
    double local, heading;
    s = clip(s, 0.0, p->length);
    while (lo < hi) {               /* searchsorted(seg_start, s, "right") */
        int mid = (lo + hi) / 2;
        if (p->seg_start[mid] <= s) lo = mid + 1; else hi = mid;
    }
    idx = lo - 1 < 0 ? 0 : (lo - 1 > p->nseg - 1 ? p->nseg - 1 : lo - 1);
    local = s - p->seg_start[idx];
    heading = p->seg_heading[idx];
    if (p->kind[idx] == 1) {
        double u = local / p->turn_length, scale = p->turn_length * u, cy = 0.0, cz = 0.0;
        int k;
        for (k = 0; k < PATH_GL_N; k++) {
            double psi = heading + p->seg_sign[idx] * M_PI * smoothstep5(u * PATH_GL_X[k]);
            cy += cos(psi) * PATH_GL_W[k];
            cz += sin(psi) * PATH_GL_W[k];
        }
        *y = p->seg_y[idx] + scale * cy;
        *z = p->seg_z[idx] + scale * cz;
    } else {
        *y = p->seg_y[idx] + local * cos(heading);
        *z = p->seg_z[idx] + local * sin(heading);
    }
}

/* desired tip position, rotation (row-major) and outward normal above (y, z) */
static void tip_pose(const Plan *p, double y, double z, double pos[3], double rot[9], double n[3]) {
    double rs = p->sphere_radius, x = sqrt(rs * rs - (y * y + z * z)), dot, norm, yt[3], zt[3], xt[3];
    int i;
    n[0] = x / rs; n[1] = y / rs; n[2] = z / rs;
    for (i = 0; i < 3; i++) pos[i] = (p->centre[i] + rs * n[i]) + p->key.standoff * n[i];
    for (i = 0; i < 3; i++) zt[i] = -n[i];
    dot = 0.0 * n[0] + 0.0 * n[1] + -1.0 * n[2];          /* down . n, down = -z0 */
    yt[0] = 0.0 - dot * n[0]; yt[1] = 0.0 - dot * n[1]; yt[2] = -1.0 - dot * n[2];
    norm = sqrt(yt[0] * yt[0] + yt[1] * yt[1] + yt[2] * yt[2]);
    for (i = 0; i < 3; i++) yt[i] /= norm;
    xt[0] = yt[1] * zt[2] - yt[2] * zt[1];
    xt[1] = yt[2] * zt[0] - yt[0] * zt[2];
    xt[2] = yt[0] * zt[1] - yt[1] * zt[0];
    for (i = 0; i < 3; i++) { rot[3 * i] = xt[i]; rot[3 * i + 1] = yt[i]; rot[3 * i + 2] = zt[i]; }
}

static double q_ref_at(const Plan *p, double t) {
    double q = t < p->duration ? p->key.q_nominal : 0.0;
    if (p->key.flow_pattern == PATH_FLOW_PULSED) {
        double y, z, half = 0.5 * p->key.centre_square;
        planar_point(p, arc_length(p, t), &y, &z);
        if (fabs(y) < half && fabs(z) < half) q = 0.0;
    }
    return q;
}

/* ---- inverse kinematics (units.arm_kinematics.inverse_kinematics) ------------------- */
static double dot3(const double a[3], const double b[3]) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
static void cross3(const double a[3], const double b[3], double c[3]) {
    c[0] = a[1] * b[2] - a[2] * b[1];
    c[1] = a[2] * b[0] - a[0] * b[2];
    c[2] = a[0] * b[1] - a[1] * b[0];
}
static double wrap(double a) { return atan2(sin(a), cos(a)); }

/* q (9) for the tip pose; 0 or a message naming the failing constraint */
static const char *inverse_kinematics(const double pos[3], const double rot[9], double q[NQ]) {
    const double rcm[3] = {0.0, 0.0, ARM_RCM_HEIGHT};
    double x9[3], z9[3], o9[3], r[3], r_perp[3], x8[3], shaft[3], z7[3], y7[3], x7[3], x6[3], y6[3];
    double rz, k, depth, theta7, theta8, theta9, lam, sin_lam, gamma, cg, sg, cl;
    double dx, dy, c, beta, theta2, phi4;
    int i;
    for (i = 0; i < 3; i++) { x9[i] = rot[3 * i + 2]; z9[i] = -rot[3 * i]; }
    for (i = 0; i < 3; i++) { o9[i] = pos[i] - ARM_NOZZLE_LENGTH * x9[i]; r[i] = o9[i] - rcm[i]; }
    rz = dot3(r, z9);
    for (i = 0; i < 3; i++) r_perp[i] = r[i] - rz * z9[i];
    k = sqrt(dot3(r_perp, r_perp));
    if (k < 1e-9) return "unreachable pose (theta8): the wrist yaw axis points at the RCM (pitch undefined)";
    for (i = 0; i < 3; i++) x8[i] = r_perp[i] / k;
    for (i = 0; i < 3; i++) shaft[i] = o9[i] - ARM_A8 * x8[i] - rcm[i];
    depth = sqrt(dot3(shaft, shaft));
    if (depth < 1e-9) return "unreachable pose (d6): the wrist pitch axis would sit at the RCM";
    for (i = 0; i < 3; i++) z7[i] = shaft[i] / depth;
    cross3(z9, x8, y7);
    cross3(y7, z7, x7);
    theta8 = atan2(dot3(x8, x7), dot3(x8, z7));
    theta9 = atan2(dot3(x9, y7), dot3(x9, x8));
    lam = -acos(clip(z7[2], -1.0, 1.0));
    sin_lam = sin(lam);
    if (fabs(sin_lam) < 1e-12) return "unreachable pose (gamma): the shaft is parallel to the theta1 axis";
    gamma = atan2(-z7[1], -z7[0]);
    cg = cos(gamma); sg = sin(gamma); cl = cos(lam);
    x6[0] = cg * cl; x6[1] = sg * cl; x6[2] = -sin_lam;
    cross3(z7, x6, y6);
    theta7 = atan2(dot3(x7, y6), dot3(x7, x6));
    /* extracorporeal: theta1 = gamma, planar two-link (a2, a4) to the holder */
    dx = -ARM_RCM_DISTANCE * sin(lam) - ARM_A1 - ARM_A3 * cos(ARM_LINK3_ANGLE);
    dy = -(ARM_RCM_HEIGHT - ARM_RCM_DISTANCE * cos(lam)) - ARM_A3 * sin(ARM_LINK3_ANGLE);
    c = (dx * dx + dy * dy - pow(ARM_A2, 2.0) - pow(ARM_A4, 2.0)) / (2.0 * ARM_A2 * ARM_A4);
    if (fabs(c) > 1.0) return "unreachable pose (theta2/theta4): the links a2, a4 cannot reach the instrument holder";
    beta = ARM_ELBOW * acos(c);
    theta2 = atan2(dy, dx) - atan2(ARM_A4 * sin(beta), ARM_A2 + ARM_A4 * cos(beta));
    phi4 = theta2 + beta;
    q[0] = wrap(gamma);
    q[1] = wrap(theta2);
    q[2] = wrap(ARM_LINK3_ANGLE - theta2);
    q[3] = wrap(phi4 - ARM_LINK3_ANGLE);
    q[4] = wrap(lam - phi4);
    q[5] = depth - ARM_D7 + ARM_RCM_DISTANCE;
    q[6] = theta7; q[7] = theta8; q[8] = theta9;
    for (i = 0; i < NQ; i++) {
        if (i != 5) {       /* revolute: into the 2 pi window centred on the limits */
            double mid = 0.5 * (ARM_JOINT_LOWER[i] + ARM_JOINT_UPPER[i]);
            q[i] = mid + wrap(q[i] - mid);
        }
    }
    return 0;
}

/* numpy.mod for doubles: the sign of the divisor */
static double py_mod(double a, double b) {
    double m = fmod(a, b);
    if (m != 0.0) { if ((b < 0.0) != (m < 0.0)) m += b; }
    else m = copysign(0.0, b);
    return m;
}

/* numpy.unwrap(x) (period 2 pi, discont pi) in place */
static void unwrap(double *x, long count, long stride) {
    const double period = 2.0 * M_PI, high = period / 2.0, low = -high;
    double correction = 0.0, prev = x[0];
    long i;
    for (i = 1; i < count; i++) {
        double cur = x[i * stride], dd = cur - prev, ddmod, ph;
        ddmod = py_mod(dd - low, period) + low;
        if (ddmod == low && dd > 0.0) ddmod = high;
        ph = fabs(dd) < high ? 0.0 : ddmod - dd;
        correction += ph;
        prev = cur;
        x[i * stride] = cur + correction;
    }
}

/* ---- building the plan --------------------------------------------------------------- */
static void free_plan(Plan *p) {
    if (!p) return;
    free(p->kind); free(p->seg_start); free(p->seg_y); free(p->seg_z); free(p->seg_heading); free(p->seg_sign);
    free(p->times); free(p->coef); free(p->jump_times); free(p->jump_values);
    free(p);
}

static const char *build_raster(Plan *p) {
    const double half = 0.5 * PATH_SIDE, pitch = p->key.pitch;
    double s = 0.0, y, z = -half, heading = 0.0, rows = PATH_SIDE / pitch, c2;
    int n_rows, row, k = 0;
    if (fabs(rows - rint(rows)) > 1e-6 || rint(rows) < 1) return "PathParameters.pitch must divide side";
    n_rows = (int)rint(rows) + 1;
    p->turn_length = pitch / PATH_TURN_SHIFT;
    p->turn_overshoot = p->turn_length * PATH_TURN_OVER;
    p->row_length = PATH_SIDE - 2.0 * p->turn_overshoot;
    if (p->row_length <= 0.0) return "PathParameters.pitch too large for the side: the U-turns would overlap [m]";
    p->nseg = 2 * n_rows - 1;
    p->kind = malloc(sizeof(int) * p->nseg);
    p->seg_start = malloc(sizeof(double) * p->nseg);
    p->seg_y = malloc(sizeof(double) * p->nseg);
    p->seg_z = malloc(sizeof(double) * p->nseg);
    p->seg_heading = malloc(sizeof(double) * p->nseg);
    p->seg_sign = malloc(sizeof(double) * p->nseg);
    if (!p->kind || !p->seg_start || !p->seg_y || !p->seg_z || !p->seg_heading || !p->seg_sign) return "out of memory";
    y = -half + p->turn_overshoot;
    for (row = 0; row < n_rows; row++) {
        double length = p->row_length + p->turn_overshoot * (double)((row == 0) + (row == n_rows - 1));
        if (row == 0) y -= p->turn_overshoot;
        p->kind[k] = 0; p->seg_start[k] = s; p->seg_y[k] = y; p->seg_z[k] = z; p->seg_heading[k] = heading;
        p->seg_sign[k] = 0.0; k++;
        s += length;
        y += length * cos(heading);
        if (row == n_rows - 1) break;
        p->kind[k] = 1; p->seg_start[k] = s; p->seg_y[k] = y; p->seg_z[k] = z; p->seg_heading[k] = heading;
        p->seg_sign[k] = row % 2 == 0 ? 1.0 : -1.0; k++;
        s += p->turn_length;
        z += pitch;
        heading = M_PI - heading;
    }
    p->length = s;
    if (p->length < p->key.speed * PATH_RAMP) return "PathParameters.ramp too long for the path length at this speed [s]";
    p->t_start = p->key.dwell;
    p->duration = p->key.dwell + p->length / p->key.speed + PATH_RAMP;
    c2 = 0.5 * pow(PATH_SIDE, 2.0);
    p->sphere_radius = (c2 + pow(PATH_DOME_HEIGHT, 2.0)) / (2.0 * PATH_DOME_HEIGHT);
    p->centre[0] = (0.0 + PATH_APEX_FROM_RCM[0]) - p->sphere_radius;
    p->centre[1] = (0.0 + PATH_APEX_FROM_RCM[1]) - 0.0;
    p->centre[2] = (ARM_RCM_HEIGHT + PATH_APEX_FROM_RCM[2]) - 0.0;
    return 0;
}

/* the tabulated channels at the grid times and their clamped cubic spline */
static const char *build_trajectory(Plan *p, char *message, size_t size) {
    long n = (long)ceil(p->duration * p->key.speed / PATH_SAMPLE_SPACING), m, i, j;
    double *y, *dx, *slope, *d, *du, *dl, *b, step;
    if (n < 2) n = 2;
    m = n + 1;
    p->n = n;
    p->dt = p->duration / (double)n;
    p->times = malloc(sizeof(double) * m);
    p->coef = malloc(sizeof(double) * 4 * NCH * n);
    y = malloc(sizeof(double) * NCH * m);
    dx = malloc(sizeof(double) * n);
    slope = malloc(sizeof(double) * NCH * n);
    d = malloc(sizeof(double) * m); du = malloc(sizeof(double) * m); dl = malloc(sizeof(double) * m);
    b = malloc(sizeof(double) * NCH * m);
    if (!p->times || !p->coef || !y || !dx || !slope || !d || !du || !dl || !b) {
        free(y); free(dx); free(slope); free(d); free(du); free(dl); free(b);
        return "out of memory";
    }
    step = p->duration / (double)n;               /* numpy.linspace(0, duration, n + 1) */
    for (i = 0; i < m; i++) p->times[i] = (double)i * step + 0.0;
    p->times[n] = p->duration;
    for (i = 0; i < m; i++) {
        double yy, zz, *row = y + NCH * i;
        const char *why;
        planar_point(p, arc_length(p, p->times[i]), &yy, &zz);
        tip_pose(p, yy, zz, row + 9, row + 12, row + 21);
        why = inverse_kinematics(row + 9, row + 12, row);
        if (why) {
            snprintf(message, size, "%s (sample %ld)", why, i);
            free(y); free(dx); free(slope); free(d); free(du); free(dl); free(b);
            return message;
        }
    }
    unwrap(y + 6, m, NCH);                         /* theta7 continuous along the path */
    for (i = 0; i < m; i++) {
        for (j = 0; j < NQ; j++) {
            double v = y[NCH * i + j];
            if (v < ARM_JOINT_LOWER[j] || v > ARM_JOINT_UPPER[j]) {
                static const char *const names[NQ] = {"theta1", "theta2", "theta3", "theta4", "theta5", "d6",
                                                      "theta7", "theta8", "theta9"};
                snprintf(message, size, "unreachable pose (%s): %s = %.6g outside its limits [%g, %g] at sample %ld",
                         names[j], names[j], v, ARM_JOINT_LOWER[j], ARM_JOINT_UPPER[j], i);
                free(y); free(dx); free(slope); free(d); free(du); free(dl); free(b);
                return message;
            }
        }
    }
    memcpy(p->end, y + NCH * n, sizeof p->end);
    /* scipy CubicSpline, bc "clamped": tridiagonal system for the slopes s */
    for (i = 0; i < n; i++) dx[i] = p->times[i + 1] - p->times[i];
    for (i = 0; i < n; i++)
        for (j = 0; j < NCH; j++) slope[NCH * i + j] = (y[NCH * (i + 1) + j] - y[NCH * i + j]) / dx[i];
    /* rows: d = diagonal, du[i] = coefficient of s[i+1] in row i, dl[i] = of s[i] in row i+1 */
    d[0] = 1.0; du[0] = 0.0;
    for (i = 1; i < n; i++) { d[i] = 2.0 * (dx[i - 1] + dx[i]); du[i] = dx[i - 1]; dl[i - 1] = dx[i]; }
    d[n] = 1.0; dl[n - 1] = 0.0;
    for (j = 0; j < NCH; j++) { b[j] = 0.0; b[NCH * n + j] = 0.0; }
    for (i = 1; i < n; i++)
        for (j = 0; j < NCH; j++)
            b[NCH * i + j] = 3.0 * (dx[i] * slope[NCH * (i - 1) + j] + dx[i - 1] * slope[NCH * i + j]);
    /* elimination as LAPACK dgtsv without row interchange (|d[i]| >= |dl[i]| always here) */
    for (i = 0; i < n; i++) {
        double fact;
        if (!(fabs(d[i]) >= fabs(dl[i])) || d[i] == 0.0) {
            free(y); free(dx); free(slope); free(d); free(du); free(dl); free(b);
            return "spline system needs pivoting (grid step above 1 s): not supported";
        }
        fact = dl[i] / d[i];
        d[i + 1] = d[i + 1] - fact * du[i];
        for (j = 0; j < NCH; j++) b[NCH * (i + 1) + j] = b[NCH * (i + 1) + j] - fact * b[NCH * i + j];
    }
    for (j = 0; j < NCH; j++) {
        b[NCH * n + j] = b[NCH * n + j] / d[n];
        for (i = n - 1; i >= 0; i--) b[NCH * i + j] = (b[NCH * i + j] - du[i] * b[NCH * (i + 1) + j]) / d[i];
    }
    /* PPoly coefficients, highest power first */
    for (i = 0; i < n; i++) {
        for (j = 0; j < NCH; j++) {
            double s0 = b[NCH * i + j], s1 = b[NCH * (i + 1) + j], sl = slope[NCH * i + j];
            double t = (s0 + s1 - 2.0 * sl) / dx[i];
            double *c = p->coef + 4 * NCH * i;
            c[j] = t / dx[i];
            c[NCH + j] = (sl - s0) / dx[i] - t;
            c[2 * NCH + j] = s0;
            c[3 * NCH + j] = y[NCH * i + j];
        }
    }
    free(y); free(dx); free(slope); free(d); free(du); free(dl); free(b);
    return 0;
}

/* FlowSchedule: Q_ref's jumps on a grid, located by bisection; the path's end exactly */
static const char *build_flow(Plan *p) {
    long count = (long)ceil(p->duration / PATH_FLOW_GRID), i, cap = 16, nj = 0;
    double *jumps = malloc(sizeof(double) * cap), prev = 0.0, qprev = 0.0;
    if (!jumps) return "out of memory";
    /* times: arange(0, duration, grid) then duration; a jump between i and i+1 inside the grid */
    for (i = 0; i < count; i++) {
        double t = (double)i * PATH_FLOW_GRID, q = q_ref_at(p, t);
        if (i > 0 && q != qprev) {
            double a = prev, b = t, qa = q_ref_at(p, a);
            while (b - a > PATH_FLOW_TOL) {
                double mid = 0.5 * (a + b);
                if (q_ref_at(p, mid) == qa) a = mid; else b = mid;
            }
            if (nj + 1 >= cap) {
                double *more = realloc(jumps, sizeof(double) * (cap *= 2));
                if (!more) { free(jumps); return "out of memory"; }
                jumps = more;
            }
            jumps[nj++] = b;
        }
        prev = t;
        qprev = q;
    }
    jumps[nj++] = p->duration;
    p->njumps = nj;
    p->jump_times = jumps;
    p->jump_values = malloc(sizeof(double) * (nj + 1));
    if (!p->jump_values) return "out of memory";
    p->jump_values[0] = q_ref_at(p, 0.0);
    for (i = 0; i < nj; i++) p->jump_values[i + 1] = q_ref_at(p, jumps[i]);
    return 0;
}

static int same_key(const PathKey *a, const PathKey *b) {
    return a->pitch == b->pitch && a->speed == b->speed && a->standoff == b->standoff && a->dwell == b->dwell
           && a->centre_square == b->centre_square && a->q_nominal == b->q_nominal
           && a->flow_pattern == b->flow_pattern;
}

static const Plan *find_plan(const PathKey *key) {
    const Plan *p;
    for (p = plans; p; p = p->next) if (same_key(&p->key, key)) return p;
    return NULL;
}

static PathKey key_of(ModelInstance *m) {
    PathKey key;
    memset(&key, 0, sizeof key);
    key.pitch = R(pitch); key.speed = R(speed); key.standoff = R(standoff); key.dwell = R(dwell);
    key.centre_square = R(centre_square); key.q_nominal = R(Q_nominal); key.flow_pattern = I(flow_pattern);
    return key;
}

/* ---- outputs ------------------------------------------------------------------------- */
/* the commands and the pose at t from the spline (at_end: the end values, at rest) */
static void trajectory_outputs(ModelInstance *m, const Plan *p, double t, int at_end) {
    static const int cmd[NQ] = {V_theta1_cmd, V_theta2_cmd, V_theta3_cmd, V_theta4_cmd, V_theta5_cmd, V_d6_cmd,
                                V_theta7_cmd, V_theta8_cmd, V_theta9_cmd};
    static const int dot[NQ] = {V_theta1_dot_cmd, V_theta2_dot_cmd, V_theta3_dot_cmd, V_theta4_dot_cmd,
                                V_theta5_dot_cmd, V_d6_dot_cmd, V_theta7_dot_cmd, V_theta8_dot_cmd, V_theta9_dot_cmd};
    static const int ddot[6] = {V_theta1_ddot_cmd, V_theta2_ddot_cmd, V_theta3_ddot_cmd, V_theta4_ddot_cmd,
                                V_theta5_ddot_cmd, V_d6_ddot_cmd};
    static const int pose[15] = {V_x_des, V_y_des, V_z_des, V_R11_des, V_R12_des, V_R13_des, V_R21_des, V_R22_des,
                                 V_R23_des, V_R31_des, V_R32_des, V_R33_des, V_n_x, V_n_y, V_n_z};
    double value[NCH], rate[NCH], accel[NCH];
    int j;
    if (at_end) {
        memcpy(value, p->end, sizeof value);
        for (j = 0; j < NCH; j++) rate[j] = accel[j] = 0.0;
    } else {
        double kf = (t - 0.0) / p->dt, x;
        long k = (long)kf;   /* int(): toward zero */
        const double *c;
        if (k < 0) k = 0;
        if (k > p->n - 1) k = p->n - 1;
        c = p->coef + 4 * NCH * k;
        x = t - p->times[k];
        if (!(x > 0.0)) x = x < 0.0 ? 0.0 : x;
        for (j = 0; j < NCH; j++) {
            double c3 = c[j], c2 = c[NCH + j], c1 = c[2 * NCH + j], c0 = c[3 * NCH + j];
            value[j] = ((c3 * x + c2) * x + c1) * x + c0;
            rate[j] = (3.0 * c3 * x + 2.0 * c2) * x + c1;
            accel[j] = 6.0 * c3 * x + 2.0 * c2;
        }
    }
    for (j = 0; j < NQ; j++) { m->s.v.r[cmd[j]] = value[j]; m->s.v.r[dot[j]] = rate[j]; }
    for (j = 0; j < 6; j++) m->s.v.r[ddot[j]] = accel[j];
    for (j = 0; j < 15; j++) m->s.v.r[pose[j]] = value[9 + j];
}

/* index of the flow schedule's value at t: bisect_right(jump_times, t) */
static long flow_index(const Plan *p, double t) {
    long lo = 0, hi = p->njumps;
    while (lo < hi) {
        long mid = (lo + hi) / 2;
        if (t < p->jump_times[mid]) hi = mid; else lo = mid + 1;
    }
    return lo;
}

static void flow_outputs(ModelInstance *m, const Plan *p, long index, int done) {
    R(Q_ref) = p->jump_values[index];
    R(path_duration) = p->duration;
    I(path_done) = done;
}

static void update(ModelInstance *m, const Plan *p, double t) {
    trajectory_outputs(m, p, t, t >= p->duration);
    flow_outputs(m, p, flow_index(p, t), t >= p->duration);
}

fmi2Status cfmu_initialize(ModelInstance *m) {
    static char message[512];
    PathKey key = key_of(m);
    const Plan *found;
    const char *why = 0;
    Plan *p;
    if (!(key.pitch > 0.0)) why = "PathParameters.pitch must be > 0 m";
    else if (!(key.speed > 0.0)) why = "PathParameters.speed must be > 0 m/s";
    else if (!(key.standoff >= 0.0)) why = "PathParameters.standoff must be >= 0 m";
    else if (!(key.dwell >= 0.0)) why = "PathParameters.dwell must be >= 0 s";
    else if (!(key.centre_square >= 0.0)) why = "PathParameters.centre_square must be >= 0 m";
    else if (!(key.q_nominal >= 0.0)) why = "PathParameters.q_nominal must be >= 0 m3/s";
    else if (key.flow_pattern != PATH_FLOW_CONSTANT && key.flow_pattern != PATH_FLOW_PULSED)
        why = "PathParameters.flow_pattern must be 0 (constant) or 1 (pulsed)";
    if (why) {
        cfmu_log(m, fmi2Error, "logStatusError", "%s", why);
        return fmi2Error;
    }
    found = find_plan(&key);
    if (!found) {
        p = calloc(1, sizeof *p);
        if (!p) { cfmu_log(m, fmi2Error, "logStatusError", "out of memory"); return fmi2Error; }
        p->key = key;
        why = build_raster(p);
        if (!why) why = build_trajectory(p, message, sizeof message);
        if (!why) why = build_flow(p);
        if (why) {
            cfmu_log(m, fmi2Error, "logStatusError", "path: %s", why);
            free_plan(p);
            return fmi2Error;
        }
        p->next = plans;
        plans = p;
        found = p;
    }
    update(m, found, 0.0);
    return fmi2OK;
}

fmi2Status cfmu_advance(ModelInstance *m, double t, double h) {
    PathKey key = key_of(m);
    const Plan *p = find_plan(&key);
    if (!p) {
        cfmu_log(m, fmi2Error, "logStatusError", "path: no plan for the parameters (not initialised)");
        return fmi2Error;
    }
    update(m, p, t + h);
    return fmi2OK;
}

#include "path_me.h"  /* model exchange: the same functions, another interface */
