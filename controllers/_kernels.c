/* The per-vehicle step's arithmetic in compiled code, the same operations in the same order
 * as the Python methods, which stay the reference and the fallback (tests/test_kernels.py
 * holds the two equal to the bit on every input it is given):
 *
 * - cascade(): the built-in cascade of one vehicle-period, the paper's position law
 *   (Eqs. 24-28, controllers/position.py, the `paper` and `tracking` forms), the geometric
 *   attitude loop (controllers/attitude.py, AttitudeController.torque) and the allocation
 *   (controllers/allocation.py, Mixer.throttles): VehicleController.step for those three;
 * - rotor_residual(): controllers/rotor_watch.py's RotorWatch.check, from its motor-lag
 *   update to its last early exit (the matching of a residual against the rotors, which
 *   a period rarely reaches, stays in Python).
 *
 * Each returns None wherever the Python path would not take its ordinary course: an
 * argument of another type (an int where a float is, a list where a tuple is), a division
 * by zero or a math domain error that Python would raise, a thrust command that is not
 * finite (the Python path then raises its LawFailure), the attitude loop's degenerate
 * branch, a NaN in what cascade() would return (whose sign and payload would be the
 * compiler's choice of operand order). The caller then runs the Python path, which gives
 * the answer or the error it always gave. So this module decides nothing alone.
 *
 * math.hypot is Python's own (handed over by setup()): CPython computes it with its own
 * algorithm, which need not round as the C library's hypot does. sqrt, sin and cos are the
 * C library's, which Python's math module calls too.
 *
 * Built with -ffp-contract=off (setup.py): no multiply-add may be fused, so each product and
 * sum is rounded as Python rounds it.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <math.h>
#include <string.h>

#define MAX_ROTORS 32

static PyObject *ZERO = NULL;  /* controllers.law.ZERO: a Reference's "no acceleration" */
static PyObject *HYPOT = NULL; /* math.hypot */

/* the n doubles of an exact tuple of exact floats, or 0 */
static int doubles(PyObject *o, double *out, Py_ssize_t n) {
    if (!PyTuple_CheckExact(o) || PyTuple_GET_SIZE(o) != n) return 0;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *x = PyTuple_GET_ITEM(o, i);
        if (!PyFloat_CheckExact(x)) return 0;
        out[i] = PyFloat_AS_DOUBLE(x);
    }
    return 1;
}

/* the nine doubles of an exact tuple of three exact tuples of three exact floats, or 0 */
static int matrix(PyObject *o, double out[3][3]) {
    if (!PyTuple_CheckExact(o) || PyTuple_GET_SIZE(o) != 3) return 0;
    for (int i = 0; i < 3; i++)
        if (!doubles(PyTuple_GET_ITEM(o, i), out[i], 3)) return 0;
    return 1;
}

static int real(PyObject *o, double *out) {
    if (!PyFloat_CheckExact(o)) return 0;
    *out = PyFloat_AS_DOUBLE(o);
    return 1;
}

/* Python's math.hypot(a, b), or 0 (the error cleared: the Python path meets it again) */
static int py_hypot(double a, double b, double *out) {
    PyObject *args[2] = {PyFloat_FromDouble(a), PyFloat_FromDouble(b)};
    PyObject *r = NULL;
    if (args[0] != NULL && args[1] != NULL) r = PyObject_Vectorcall(HYPOT, args, 2, NULL);
    Py_XDECREF(args[0]);
    Py_XDECREF(args[1]);
    if (r == NULL || !PyFloat_CheckExact(r)) {
        Py_XDECREF(r);
        PyErr_Clear();
        return 0;
    }
    *out = PyFloat_AS_DOUBLE(r);
    Py_DECREF(r);
    return 1;
}

/* a new tuple of n doubles, or NULL */
static PyObject *tuple_of(const double *x, Py_ssize_t n) {
    PyObject *t = PyTuple_New(n);
    if (t == NULL) return NULL;
    for (Py_ssize_t i = 0; i < n; i++) {
        PyObject *f = PyFloat_FromDouble(x[i]);
        if (f == NULL) {
            Py_DECREF(t);
            return NULL;
        }
        PyTuple_SET_ITEM(t, i, f);
    }
    return t;
}

/* cascade(state, ref, law_flat, mass, g, feed_forward, attitude_flat, mixer_packed):
 *   state: a VehicleState (t, r, v, R, w); ref: a Reference (r, v, a, yaw);
 *   law_flat: the law's (k1, k2, k3, k4, f_min N, f_max N, sin(phi_max));
 *   mass (kg), g (m/s^2): the law's; feed_forward: True for `tracking`, False for `paper`;
 *   attitude_flat: the attitude loop's (kr x3, kw x3, inertia x3);
 *   mixer_packed: the mixer's rows of pinv(Gamma) / kf, then its columns of Gamma * kf,
 *                 4 doubles each, n of each (bytes, native doubles).
 * -> (throttles, f, v_des, tau, sent) as VehicleController.step's Output and the mixer's
 *    `sent`, or None. */
static PyObject *cascade(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 8 || ZERO == NULL || HYPOT == NULL) Py_RETURN_NONE;
    PyObject *s = args[0], *ref = args[1];
    if (!PyTuple_Check(s) || PyTuple_GET_SIZE(s) != 5 || !PyTuple_Check(ref) || PyTuple_GET_SIZE(ref) != 4)
        Py_RETURN_NONE;
    double r[3], v[3], w[3], R[3][3], rd[3], vd[3] = {0.0, 0.0, 0.0}, ad[3] = {0.0, 0.0, 0.0};
    double law[7], mass, g, att[9], yaw;
    if (!doubles(PyTuple_GET_ITEM(s, 1), r, 3) || !doubles(PyTuple_GET_ITEM(s, 2), v, 3) ||
        !doubles(PyTuple_GET_ITEM(s, 4), w, 3) || !matrix(PyTuple_GET_ITEM(s, 3), R))
        Py_RETURN_NONE;
    if (!doubles(PyTuple_GET_ITEM(ref, 0), rd, 3) || !real(PyTuple_GET_ITEM(ref, 3), &yaw)) Py_RETURN_NONE;
    if (!doubles(args[2], law, 7) || !real(args[3], &mass) || !real(args[4], &g) || !doubles(args[6], att, 9))
        Py_RETURN_NONE;
    int feed_forward;
    if (args[5] == Py_True)
        feed_forward = 1;
    else if (args[5] == Py_False)
        feed_forward = 0;
    else
        Py_RETURN_NONE;
    if (!PyBytes_CheckExact(args[7])) Py_RETURN_NONE;
    const char *packed = PyBytes_AS_STRING(args[7]);
    Py_ssize_t size = PyBytes_GET_SIZE(args[7]);
    if (size == 0 || size % (8 * (Py_ssize_t)sizeof(double)) != 0) Py_RETURN_NONE;
    int n = (int)(size / (8 * (Py_ssize_t)sizeof(double)));
    if (n > MAX_ROTORS) Py_RETURN_NONE;
    int accel = 0;
    if (feed_forward) {
        PyObject *a = PyTuple_GET_ITEM(ref, 2);
        if (!doubles(PyTuple_GET_ITEM(ref, 1), vd, 3)) Py_RETURN_NONE;
        if (a != ZERO) { /* adding +0.0 would turn a -0.0 into 0.0: only a real one is added */
            if (!doubles(a, ad, 3)) Py_RETURN_NONE;
            accel = 1;
        }
    }

    /* --- the position law: _Eq24to28.thrust, integral term left out --- */
    double k1 = law[0], k2 = law[1], k3 = law[2], k4 = law[3], f_min = law[4], f_max = law[5], smax = law[6];
    double e0 = r[0] - rd[0], e1 = r[1] - rd[1], e2 = r[2] - rd[2];
    double ed0, ed1, ed2;
    if (feed_forward) {
        ed0 = v[0] - vd[0];
        ed1 = v[1] - vd[1];
        ed2 = v[2] - vd[2];
    } else {
        ed0 = v[0];
        ed1 = v[1];
        ed2 = v[2];
    }
    double acc3 = -k1 * e2 - k2 * ed2;
    double acc1 = -k3 * e0 - k4 * ed0, acc2 = -k3 * e1 - k4 * ed1;
    if (accel) {
        acc3 += ad[2];
        acc1 = acc1 + ad[0];
        acc2 = acc2 + ad[1];
    }
    double c22 = R[2][2];
    double cmax = 1e-3 > c22 ? 1e-3 : c22; /* max(R[2][2], 1e-3), as Python's max() picks */
    double f = mass / cmax * (g + acc3);
    if (f < f_min)
        f = f_min;
    else if (f > f_max)
        f = f_max;
    if (f == 0.0) Py_RETURN_NONE; /* mass / f raises ZeroDivisionError */
    double a1 = mass / f * acc1;
    double a2 = mass / f * acc2;
    double norm;
    if (!py_hypot(a1, a2, &norm)) Py_RETURN_NONE;
    if (norm > smax) {
        double b1 = a1 * smax / norm, b2 = a2 * smax / norm;
        a1 = b1;
        a2 = b2;
    }
    double q = 1.0 - a1 * a1 - a2 * a2;
    double vdes[3] = {a1, a2, sqrt(q > 0.0 ? q : 0.0)}; /* max(0.0, q) */
    if (!isfinite(f + vdes[0] + vdes[1] + vdes[2])) Py_RETURN_NONE;

    /* --- the attitude loop: AttitudeController.torque --- */
    double x = vdes[0], y = vdes[1], z = vdes[2];
    double nv = sqrt(x * x + y * y + z * z);
    if (nv == 0.0 || isinf(yaw)) Py_RETURN_NONE; /* x / n, and math.cos(inf), raise */
    double b3x = x / nv, b3y = y / nv, b3z = z / nv;
    double cy = cos(yaw), sy = sin(yaw);
    double b2x = b3y * 0.0 - b3z * sy, b2y = b3z * cy - b3x * 0.0, b2z = b3x * sy - b3y * cy;
    if (b2x * b2x + b2y * b2y + b2z * b2z < 1e-12) Py_RETURN_NONE; /* the degenerate branch */
    double n2 = sqrt(b2x * b2x + b2y * b2y + b2z * b2z);
    b2x = b2x / n2;
    b2y = b2y / n2;
    b2z = b2z / n2;
    double b1x = b2y * b3z - b2z * b3y, b1y = b2z * b3x - b2x * b3z, b1z = b2x * b3y - b2y * b3x;
    double r00 = R[0][0], r01 = R[0][1], r02 = R[0][2], r10 = R[1][0], r11 = R[1][1], r12 = R[1][2];
    double r20 = R[2][0], r21 = R[2][1], r22 = R[2][2];
    double m21 = b3x * r01 + b3y * r11 + b3z * r21;
    double m12 = b2x * r02 + b2y * r12 + b2z * r22;
    double m02 = b1x * r02 + b1y * r12 + b1z * r22;
    double m20 = b3x * r00 + b3y * r10 + b3z * r20;
    double m10 = b2x * r00 + b2y * r10 + b2z * r20;
    double m01 = b1x * r01 + b1y * r11 + b1z * r21;
    double er0 = 0.5 * (m21 - m12), er1 = 0.5 * (m02 - m20), er2 = 0.5 * (m10 - m01);
    const double *kr = att, *kw = att + 3, *in = att + 6;
    double w0 = w[0], w1 = w[1], w2 = w[2];
    double iw0 = in[0] * w0, iw1 = in[1] * w1, iw2 = in[2] * w2;
    double tau[3] = {
        -kr[0] * er0 - kw[0] * w0 + (w1 * iw2 - w2 * iw1),
        -kr[1] * er1 - kw[1] * w1 + (w2 * iw0 - w0 * iw2),
        -kr[2] * er2 - kw[2] * w2 + (w0 * iw1 - w1 * iw0),
    };

    /* --- the allocation: Mixer.throttles --- */
    double rowcol[8 * MAX_ROTORS], u[MAX_ROTORS];
    memcpy(rowcol, packed, (size_t)size);
    int clipped = 0;
    for (int j = 0; j < n; j++) {
        const double *a = rowcol + 4 * j;
        double uj = a[0] * f + a[1] * tau[0] + a[2] * tau[1] + a[3] * tau[2];
        if (uj < 0.0) {
            uj = 0.0;
            clipped = 1;
        } else if (uj > 1.0) {
            uj = 1.0;
            clipped = 1;
        }
        u[j] = uj;
    }
    double sent[4] = {f, tau[0], tau[1], tau[2]};
    if (clipped) { /* Mixer.wrench_of: what these throttles give */
        double s0 = 0.0, s1 = 0.0, s2 = 0.0, s3 = 0.0;
        for (int j = 0; j < n; j++) {
            const double *c = rowcol + 4 * n + 4 * j;
            s0 += c[0] * u[j];
            s1 += c[1] * u[j];
            s2 += c[2] * u[j];
            s3 += c[3] * u[j];
        }
        sent[0] = s0;
        sent[1] = s1;
        sent[2] = s2;
        sent[3] = s3;
    }
    /* A NaN out of two NaNs may carry either one's sign and payload, as the compiler ordered
     * the operands: a period with one anywhere is the Python path's, to the bit. */
    int nan = isnan(tau[0]) || isnan(tau[1]) || isnan(tau[2]) || isnan(sent[0]) || isnan(sent[1]) ||
              isnan(sent[2]) || isnan(sent[3]);
    for (int j = 0; j < n; j++) nan |= isnan(u[j]);
    if (nan) Py_RETURN_NONE;
    PyObject *items[5] = {tuple_of(u, n), PyFloat_FromDouble(f), tuple_of(vdes, 3), tuple_of(tau, 3),
                          tuple_of(sent, 4)};
    PyObject *out = PyTuple_New(5);
    int failed = out == NULL;
    for (int i = 0; i < 5; i++) failed |= items[i] == NULL;
    if (failed) {
        for (int i = 0; i < 5; i++) Py_XDECREF(items[i]);
        Py_XDECREF(out);
        return NULL;
    }
    for (int i = 0; i < 5; i++) PyTuple_SET_ITEM(out, i, items[i]);
    return out;
}

/* rotor_residual(prev, s, lag, sent, warm, flat): RotorWatch.check's arithmetic from its
 * lag update to its last early exit, or None (the Python path then runs):
 *   prev, s: the VehicleStates of the last period and of this one;
 *   lag: the watch's ((the lag's output at prev, 4 doubles), (its input then, 4 doubles));
 *   sent: the wrench [f, tau1, tau2, tau3] the throttles flown since prev were sent for;
 *   warm: whether WARM_UP_PERIODS have passed since the watch's reset;
 *   flat: RotorWatch.flat (the lag's weights, mass, g, inertia, arm, period, bounds).
 * -> ((the lag's output at s, sent), e): e the residual (e0, e1, e2, e3) to match against
 *    the rotors' signatures, or None where check() returns None before matching. */
static PyObject *rotor_residual(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    (void)self;
    if (nargs != 6) Py_RETURN_NONE;
    PyObject *prev = args[0], *s = args[1], *lag = args[2], *sent_obj = args[3];
    double c[16], y[4], x[4], sent[4];
    if (!doubles(args[5], c, 16) || !PyTuple_CheckExact(lag) || PyTuple_GET_SIZE(lag) != 2 ||
        !doubles(PyTuple_GET_ITEM(lag, 0), y, 4) || !doubles(PyTuple_GET_ITEM(lag, 1), x, 4) ||
        !doubles(sent_obj, sent, 4) || (args[4] != Py_True && args[4] != Py_False))
        Py_RETURN_NONE;
    double a = c[0], b = c[1], cc = c[2], am = c[3], bm = c[4], cm = c[5], m = c[6], g = c[7];
    double I1 = c[8], I2 = c[9], I3 = c[10], L = c[11], period = c[12], bound = c[13], quiet2 = c[14];
    double min_height = c[15];
    if (L == 0.0) Py_RETURN_NONE; /* / L raises */
    double ny[4];
    for (int i = 0; i < 4; i++) ny[i] = a * y[i] + b * sent[i] + cc * x[i];
    PyObject *ylag = tuple_of(ny, 4);
    if (ylag == NULL) return NULL;
    PyObject *new_lag = PyTuple_Pack(2, ylag, sent_obj);
    Py_DECREF(ylag);
    if (new_lag == NULL) return NULL;
    /* what the Python path reads of the states; anything else is its own to read */
    double t0, t1, r1[3], v0[3], v1[3], w0[3], w1[3], Ra[3][3], Rb[3][3];
    int ok = PyTuple_Check(prev) && PyTuple_GET_SIZE(prev) == 5 && PyTuple_Check(s) && PyTuple_GET_SIZE(s) == 5 &&
             real(PyTuple_GET_ITEM(prev, 0), &t0) && real(PyTuple_GET_ITEM(s, 0), &t1) &&
             doubles(PyTuple_GET_ITEM(s, 1), r1, 3) && doubles(PyTuple_GET_ITEM(prev, 2), v0, 3) &&
             doubles(PyTuple_GET_ITEM(s, 2), v1, 3) && doubles(PyTuple_GET_ITEM(prev, 4), w0, 3) &&
             doubles(PyTuple_GET_ITEM(s, 4), w1, 3) && matrix(PyTuple_GET_ITEM(prev, 3), Ra) &&
             matrix(PyTuple_GET_ITEM(s, 3), Rb);
    if (!ok) {
        Py_DECREF(new_lag);
        Py_RETURN_NONE;
    }
    double dt = t1 - t0;
    PyObject *e = NULL;
    if (!(r1[2] < min_height || args[4] == Py_False || !(0.5 * period < dt && dt < 1.5 * period))) {
        double e0 = 0.5 * m *
                        ((v1[0] - v0[0]) / dt * (Ra[0][2] + Rb[0][2]) + (v1[1] - v0[1]) / dt * (Ra[1][2] + Rb[1][2]) +
                         ((v1[2] - v0[2]) / dt + g) * (Ra[2][2] + Rb[2][2])) -
                    (am * y[0] + bm * sent[0] + cm * x[0]);
        if (!(e0 > bound)) {
            double p = 0.5 * (w0[0] + w1[0]), q = 0.5 * (w0[1] + w1[1]), r = 0.5 * (w0[2] + w1[2]);
            double res[4] = {
                e0,
                (I1 * (w1[0] - w0[0]) / dt + (I3 - I2) * q * r - (am * y[1] + bm * sent[1] + cm * x[1])) / L,
                (I2 * (w1[1] - w0[1]) / dt + (I1 - I3) * r * p - (am * y[2] + bm * sent[2] + cm * x[2])) / L,
                (I3 * (w1[2] - w0[2]) / dt + (I2 - I1) * p * q - (am * y[3] + bm * sent[3] + cm * x[3])) / L,
            };
            if (!(res[0] * res[0] + res[1] * res[1] + res[2] * res[2] + res[3] * res[3] < quiet2)) {
                e = tuple_of(res, 4);
                if (e == NULL) {
                    Py_DECREF(new_lag);
                    return NULL;
                }
            }
        }
    }
    if (e == NULL) e = Py_NewRef(Py_None);
    PyObject *out = PyTuple_Pack(2, new_lag, e);
    Py_DECREF(new_lag);
    Py_DECREF(e);
    return out;
}

/* setup(ZERO, math.hypot): controllers/cascade.py's, once */
static PyObject *setup(PyObject *self, PyObject *args) {
    (void)self;
    PyObject *zero, *hypot;
    if (!PyArg_ParseTuple(args, "OO", &zero, &hypot)) return NULL;
    Py_XSETREF(ZERO, Py_NewRef(zero));
    Py_XSETREF(HYPOT, Py_NewRef(hypot));
    Py_RETURN_NONE;
}

static PyMethodDef methods[] = {
    {"cascade", (PyCFunction)(void (*)(void))cascade, METH_FASTCALL, "VehicleController.step's cascade, or None"},
    {"rotor_residual", (PyCFunction)(void (*)(void))rotor_residual, METH_FASTCALL,
     "RotorWatch.check's lag and residual, or None"},
    {"setup", setup, METH_VARARGS, "setup(controllers.law.ZERO, math.hypot)"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_kernels", NULL, -1, methods};

PyMODINIT_FUNC PyInit__kernels(void) { return PyModule_Create(&module); }
