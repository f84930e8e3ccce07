/* The datagrams of a vehicle-period's hot path, in compiled code: the X-Plane state and
 * throttle packets (bridge/xplane.py) and the MAVLink 2 framing and LOCAL_POSITION_NED
 * batches of the leader link (bridge/mavlink_io.py); and trajectory.csv's lines
 * (bridge/trajectory.py's written()): the same bytes and the same doubles as
 * those modules' pure-Python paths, which stay the reference and the fallback (tests
 * hold the two equal on every input they are given).
 *
 * Each function does the work of one of those fast paths, or returns None where that path
 * would not apply (another layout, a value that is not finite, a float too large for
 * float32, an argument of another type), and the Python module then takes its own path,
 * which gives the answer or the error it always gave. So this module decides nothing alone.
 *
 * Little-endian IEEE hosts only (what X-Plane's format is): elsewhere `available` is 0 and
 * xplane.py never calls in.
 *
 * Built with -ffp-contract=off (setup.py): no multiply-add may be fused, so each product and
 * sum is rounded as Python rounds it.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#include <float.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

#define RECORD_BYTES 36 /* an int32 index and eight float32 values */
#define HEADER_BYTES 5  /* "DATA" and one byte */
#define STATE_RECORDS 6 /* times, rates, attitude, geodetic, local, actual throttles */
#define STATE_BYTES (HEADER_BYTES + STATE_RECORDS * RECORD_BYTES)
#define FRAME_BYTES (HEADER_BYTES + 2 * RECORD_BYTES)

static const int32_t STATE_LAYOUT[STATE_RECORDS] = {1, 16, 17, 20, 21, 26};
static const int32_t REC_TIMES = 1, REC_THROTTLE_CMD = 25;

/* xplane.py hands these over once (setup()), so that both paths multiply by the same doubles */
static double D2R, R2D, M_PER_FT, NO_VALUE;
static int ready = 0;

static int32_t rec_index(const char *p) {
    int32_t i;
    memcpy(&i, p, 4);
    return i;
}

static double f32(const char *p) {
    float f;
    memcpy(&f, p, 4);
    return (double)f;
}

/* the k-th value (0..7) of record r (0..) of a packet */
static double value(const char *buf, int r, int k) { return f32(buf + HEADER_BYTES + r * RECORD_BYTES + 4 + 4 * k); }

/* t (a new tuple, or a tuple subtype's instance, of n items) filled with items, each
 * reference stolen; NULL, with everything released, where t or an item is NULL */
static PyObject *fill(PyObject *t, PyObject **items, int n) {
    int failed = t == NULL;
    for (int i = 0; i < n; i++) failed |= items[i] == NULL;
    if (failed) {
        for (int i = 0; i < n; i++) Py_XDECREF(items[i]);
        Py_XDECREF(t);
        return NULL;
    }
    for (int i = 0; i < n; i++) PyTuple_SET_ITEM(t, i, items[i]);
    return t;
}

static PyObject *triple(double a, double b, double c) {
    PyObject *items[3] = {PyFloat_FromDouble(a), PyFloat_FromDouble(b), PyFloat_FromDouble(c)};
    return fill(PyTuple_New(3), items, 3);
}

/* the eight values of record r of a packet, as floats */
static PyObject *eight(const char *buf, int r) {
    PyObject *items[8];
    for (int k = 0; k < 8; k++) items[k] = PyFloat_FromDouble(value(buf, r, k));
    return fill(PyTuple_New(8), items, 8);
}

static PyObject *setup(PyObject *self, PyObject *args) {
    if (!PyArg_ParseTuple(args, "dddd", &D2R, &R2D, &M_PER_FT, &NO_VALUE)) return NULL;
    ready = 1;
    Py_RETURN_NONE;
}

/* decode_state's fast path: the sim node's own layout, every value it reads finite. Returns
 * (t, r, v, euler_ned, w, geodetic, throttles, None), SimState's fields, or None. */
static PyObject *decode_state(PyObject *self, PyObject *arg) {
    Py_buffer view;
    if (!ready || PyObject_GetBuffer(arg, &view, PyBUF_SIMPLE) < 0) {
        PyErr_Clear();
        Py_RETURN_NONE;
    }
    const char *buf = view.buf;
    Py_ssize_t n = view.len;
    PyObject *out = Py_None;
    if (n < STATE_BYTES || memcmp(buf, "DATA", 4) != 0 || (n - STATE_BYTES) % RECORD_BYTES != 0) goto done;
    for (int r = 0; r < STATE_RECORDS; r++)
        if (rec_index(buf + HEADER_BYTES + r * RECORD_BYTES) != STATE_LAYOUT[r]) goto done;
    /* what the Python path sums: the first six values of records 0..4 (not the throttles) */
    for (int r = 0; r < 5; r++)
        for (int k = 0; k < 6; k++)
            if (!isfinite(value(buf, r, k))) goto done;
    double lx = value(buf, 4, 0), ly = value(buf, 4, 1), lz = value(buf, 4, 2);
    double lvx = value(buf, 4, 3), lvy = value(buf, 4, 4), lvz = value(buf, 4, 5);
    Py_INCREF(Py_None); /* the sensors' field: Python fills it when records follow */
    PyObject *fields[8] = {
        PyFloat_FromDouble(value(buf, 0, 1)),
        triple(lx, -lz, ly),
        triple(lvx, -lvz, lvy),
        triple(value(buf, 2, 1) * D2R, value(buf, 2, 0) * D2R, value(buf, 2, 2) * D2R),
        triple(value(buf, 1, 1), -value(buf, 1, 0), -value(buf, 1, 2)),
        triple(value(buf, 3, 0) * D2R, value(buf, 3, 1) * D2R, value(buf, 3, 3) * M_PER_FT),
        eight(buf, 5),
        Py_None,
    };
    out = fill(PyTuple_New(8), fields, 8);
done:
    PyBuffer_Release(&view);
    if (out == Py_None) Py_INCREF(out); /* declined: the caller owns a reference to None */
    return out;
}

/* float32 as struct's "f" packs it; 0 where struct would raise OverflowError */
static int put_f32(char *p, double x) {
    float y = (float)x;
    if (isinf(y) && !isinf(x)) return 0;
    memcpy(p, &y, 4);
    return 1;
}

static void put_index(char *p, int32_t i) { memcpy(p, &i, 4); }

/* n doubles from a tuple of exactly n floats (anything else is left to Python) */
static int doubles(PyObject *seq, int n, double *out) {
    if (!PyTuple_Check(seq) || PyTuple_GET_SIZE(seq) != n) return 0;
    for (int i = 0; i < n; i++) {
        PyObject *x = PyTuple_GET_ITEM(seq, i);
        if (!PyFloat_Check(x)) return 0; /* a float subclass (numpy's float64) packs as struct packs it */
        out[i] = PyFloat_AS_DOUBLE(x);
    }
    return 1;
}

static int record(char *buf, int r, int32_t index, const double *v) {
    char *p = buf + HEADER_BYTES + r * RECORD_BYTES;
    put_index(p, index);
    for (int k = 0; k < 8; k++)
        if (!put_f32(p + 4 + 4 * k, v[k])) return 0;
    return 1;
}

/* Python's float %: fmod, then the divisor's sign (CPython's float_rem) */
static double py_mod(double x, double m) {
    double r = fmod(x, m);
    if (r) {
        if ((m < 0) != (r < 0)) r += m;
    } else {
        r = copysign(0.0, m);
    }
    return r;
}

/* encode_state_flat(t, real_time_s, r, v, euler_ned, w_flu, geodetic, throttles,
 * ground_height_m): its bytes, or None (eight throttles of exact floats only). */
static PyObject *encode_state(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    double t, rt, r[3], v[3], e[3], w[3], g[3], thr[8], ground;
    if (!ready || nargs != 9 || !PyFloat_Check(args[0]) || !PyFloat_Check(args[1]) ||
        !PyFloat_Check(args[8]) || !doubles(args[2], 3, r) || !doubles(args[3], 3, v) ||
        !doubles(args[4], 3, e) || !doubles(args[5], 3, w) || !doubles(args[6], 3, g) || !doubles(args[7], 8, thr))
        Py_RETURN_NONE;
    t = PyFloat_AS_DOUBLE(args[0]);
    rt = PyFloat_AS_DOUBLE(args[1]);
    ground = PyFloat_AS_DOUBLE(args[8]);
    double nv = NO_VALUE;
    double hd = py_mod(e[2] * R2D, 360.0);
    double h_ft = g[2] / M_PER_FT, msl_ft = (g[2] + ground) / M_PER_FT;
    double rec[STATE_RECORDS][8] = {
        {rt, t, t, t, nv, nv, nv, nv},
        {-w[1], w[0], -w[2], nv, nv, nv, nv, nv},
        {e[1] * R2D, e[0] * R2D, hd, hd, nv, nv, nv, nv},
        {g[0] * R2D, g[1] * R2D, msl_ft, h_ft, 0.0, msl_ft, nv, nv},
        {r[0], r[2], -r[1], v[0], v[2], -v[1], nv, nv},
        {thr[0], thr[1], thr[2], thr[3], thr[4], thr[5], thr[6], thr[7]},
    };
    PyObject *out = PyBytes_FromStringAndSize(NULL, STATE_BYTES);
    if (out == NULL) return NULL;
    char *buf = PyBytes_AS_STRING(out);
    memcpy(buf, "DATA", 5); /* with its NUL: the header's fifth byte */
    for (int i = 0; i < STATE_RECORDS; i++) {
        if (!record(buf, i, STATE_LAYOUT[i], rec[i])) {
            Py_DECREF(out);
            Py_RETURN_NONE;
        }
    }
    return out;
}

/* decode_lockstep_frame: (frame time, eight throttles) or None */
static PyObject *decode_frame(PyObject *self, PyObject *arg) {
    if (!ready || !PyBytes_CheckExact(arg) || PyBytes_GET_SIZE(arg) != FRAME_BYTES) Py_RETURN_NONE;
    const char *buf = PyBytes_AS_STRING(arg);
    if (memcmp(buf, "DATA", 4) != 0 || rec_index(buf + HEADER_BYTES) != REC_TIMES ||
        rec_index(buf + HEADER_BYTES + RECORD_BYTES) != REC_THROTTLE_CMD)
        Py_RETURN_NONE;
    double t = value(buf, 0, 1);
    if (!isfinite(t) || t == NO_VALUE) Py_RETURN_NONE;
    for (int k = 0; k < 8; k++) {
        double x = value(buf, 1, k);
        if (!isfinite(x) || x == NO_VALUE) Py_RETURN_NONE;
    }
    PyObject *items[2] = {PyFloat_FromDouble(t), eight(buf, 1)};
    return fill(PyTuple_New(2), items, 2);
}

/* encode_throttles(throttles, frame_time_s), the lockstep frame: its bytes, or None */
static PyObject *encode_frame(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    double thr[8];
    if (!ready || nargs != 2 || !doubles(args[0], 8, thr) || !PyFloat_Check(args[1])) Py_RETURN_NONE;
    double nv = NO_VALUE, t = PyFloat_AS_DOUBLE(args[1]);
    double times[8] = {nv, t, nv, nv, nv, nv, nv, nv};
    PyObject *out = PyBytes_FromStringAndSize(NULL, FRAME_BYTES);
    if (out == NULL) return NULL;
    char *buf = PyBytes_AS_STRING(out);
    memcpy(buf, "DATA", 5);
    if (!record(buf, 0, REC_TIMES, times) || !record(buf, 1, REC_THROTTLE_CMD, thr)) {
        Py_DECREF(out);
        Py_RETURN_NONE;
    }
    return out;
}

/* --- MAVLink 2 ------------------------------------------------------------------------ */

/* CRC-16/MCRF4XX (MAVLink's X.25 checksum), continued from crc */
static uint16_t crc_accumulate(const unsigned char *p, Py_ssize_t n, uint16_t crc) {
    for (Py_ssize_t i = 0; i < n; i++) {
        uint8_t tmp = p[i] ^ (uint8_t)(crc & 0xFF);
        tmp ^= (uint8_t)(tmp << 4);
        crc = (uint16_t)((crc >> 8) ^ ((uint16_t)tmp << 8) ^ ((uint16_t)tmp << 3) ^ (tmp >> 4));
    }
    return crc;
}

/* frame(payload, seq, system, component, msg_id, crc_extra): an unsigned MAVLink 2 packet of
 * a packed payload, its trailing zeros dropped (one kept), as mavlink_io._pack_fast frames it */
static PyObject *frame(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    if (nargs != 6 || !PyBytes_CheckExact(args[0])) Py_RETURN_NONE;
    long v[5];
    for (int i = 0; i < 5; i++) {
        v[i] = PyLong_AsLong(args[i + 1]);
        if (v[i] == -1 && PyErr_Occurred()) {
            PyErr_Clear();
            Py_RETURN_NONE;
        }
    }
    long seq = v[0], sys_id = v[1], comp = v[2], msg_id = v[3], extra = v[4];
    if (seq < 0 || seq > 255 || sys_id < 0 || sys_id > 255 || comp < 0 || comp > 255 || msg_id < 0 ||
        msg_id > 0xFFFFFF || extra < 0 || extra > 255)
        Py_RETURN_NONE;
    const unsigned char *payload = (const unsigned char *)PyBytes_AS_STRING(args[0]);
    Py_ssize_t len = PyBytes_GET_SIZE(args[0]);
    while (len > 1 && payload[len - 1] == 0) len--; /* MAVLink 2 drops trailing zeros, keeps one */
    if (len < 1 || len > 255) Py_RETURN_NONE;
    PyObject *out = PyBytes_FromStringAndSize(NULL, 12 + len);
    if (out == NULL) return NULL;
    unsigned char *b = (unsigned char *)PyBytes_AS_STRING(out);
    b[0] = 0xFD;
    b[1] = (unsigned char)len;
    b[2] = 0; /* incompatibility flags: unsigned */
    b[3] = 0;
    b[4] = (unsigned char)seq;
    b[5] = (unsigned char)sys_id;
    b[6] = (unsigned char)comp;
    b[7] = (unsigned char)(msg_id & 0xFF);
    b[8] = (unsigned char)((msg_id >> 8) & 0xFF);
    b[9] = (unsigned char)(msg_id >> 16);
    memcpy(b + 10, payload, len);
    unsigned char e = (unsigned char)extra;
    uint16_t crc = crc_accumulate(&e, 1, crc_accumulate(b + 1, 9 + len, 0xFFFF));
    b[10 + len] = (unsigned char)(crc & 0xFF);
    b[11 + len] = (unsigned char)(crc >> 8);
    return out;
}

#define LPN_ID 32
#define LPN_LEN 28 /* time_boot_ms (uint32), x, y, z, vx, vy, vz (float32): the wire order */
static unsigned char lpn_extra;
static PyTypeObject *leader_sample; /* mavlink_io.LeaderSample: (time_boot_ms, r, v, system_id) */

static PyObject *sample(const unsigned char *payload, int plen, int sys_id) {
    unsigned char p[LPN_LEN] = {0}; /* the dropped trailing zeros, restored */
    memcpy(p, payload, plen);
    uint32_t ms;
    memcpy(&ms, p, 4);
    double x = f32((const char *)p + 4), y = f32((const char *)p + 8), z = f32((const char *)p + 12);
    double vx = f32((const char *)p + 16), vy = f32((const char *)p + 20), vz = f32((const char *)p + 24);
    PyObject *items[4] = {PyLong_FromUnsignedLong(ms), triple(y, x, -z), triple(vy, vx, -vz), PyLong_FromLong(sys_id)};
    return fill(leader_sample->tp_alloc(leader_sample, 4), items, 4);
}

/* local_positions(buf): fast_local_positions' list of LeaderSample, or None where it gives
 * None (any part of the datagram that is not an unsigned LOCAL_POSITION_NED with its CRC) */
static PyObject *local_positions(PyObject *self, PyObject *arg) {
    if (leader_sample == NULL || !PyBytes_CheckExact(arg)) Py_RETURN_NONE;
    const unsigned char *b = (const unsigned char *)PyBytes_AS_STRING(arg);
    Py_ssize_t n = PyBytes_GET_SIZE(arg), off = 0;
    if (n == 0) Py_RETURN_NONE;
    /* first the whole datagram is checked, so that no object is made for a bad one */
    while (off < n) {
        if (n - off < 12) Py_RETURN_NONE;
        int plen = b[off + 1];
        Py_ssize_t end = off + 12 + plen;
        unsigned long mid = b[off + 7] | (unsigned long)b[off + 8] << 8 | (unsigned long)b[off + 9] << 16;
        if (end > n || b[off] != 0xFD || b[off + 2] != 0 || plen > LPN_LEN || mid != LPN_ID) Py_RETURN_NONE;
        uint16_t crc = crc_accumulate(&lpn_extra, 1, crc_accumulate(b + off + 1, 9 + plen, 0xFFFF));
        if (crc != (b[end - 2] | b[end - 1] << 8)) Py_RETURN_NONE;
        off = end;
    }
    PyObject *out = PyList_New(0);
    if (out == NULL) return NULL;
    for (off = 0; off < n; off += 12 + b[off + 1]) {
        PyObject *s = sample(b + off + 10, b[off + 1], b[off + 5]);
        if (s == NULL || PyList_Append(out, s) < 0) {
            Py_XDECREF(s);
            Py_DECREF(out);
            return NULL;
        }
        Py_DECREF(s);
    }
    return out;
}

static PyObject *setup_mavlink(PyObject *self, PyObject *args) {
    PyObject *type;
    int extra;
    if (!PyArg_ParseTuple(args, "O!i", &PyType_Type, &type, &extra)) return NULL;
    if (!PyType_IsSubtype((PyTypeObject *)type, &PyTuple_Type)) {
        PyErr_SetString(PyExc_TypeError, "setup_mavlink: LeaderSample must be a tuple's subclass");
        return NULL;
    }
    Py_INCREF(type);
    Py_XDECREF(leader_sample);
    leader_sample = (PyTypeObject *)type;
    lpn_extra = (unsigned char)extra;
    Py_RETURN_NONE;
}

/* --- trajectory.csv: a flight's rows as text and as the doubles the text reads back as ---
 *
 * One cell as "%.6f" % x writes it (col 1: "%d" % i), and round(x, 6), what the cell reads
 * back as. Where |x| * 1e6 is below 2**52 and more than two ulps from a half-integer, the
 * product's rint() is the integer N that correct rounding gives (trajectory.round_as_written
 * says why), and the cell is N's digits with a point before the last six; elsewhere (a tie
 * too near to tell, a large or non-finite value) Python's own PyOS_double_to_string writes
 * it and PyOS_string_to_double reads it back, which is what "%.6f" and round() call. */
#define CELL_MAX 400 /* "%.6f" of the largest double is 309 + 1 + 6 characters, and a sign */
static const double ROUNDS_EXACTLY_BELOW = 4503599627370496.0 / 1e6; /* 2**52 / 1e6 */

/* write "%.6f" % x at out (returns its length, or -1 with an error set) and set *rounded */
static int cell_f6(double x, char *out, double *rounded) {
    if (fabs(x) < ROUNDS_EXACTLY_BELOW) {
        double p = x * 1e6, n = rint(p), ap = fabs(p);
        if (fabs(fabs(p - n) - 0.5) > 2.0 * (nextafter(ap, INFINITY) - ap)) {
            *rounded = n / 1e6;
            unsigned long long an = (unsigned long long)fabs(n), whole = an / 1000000ULL;
            unsigned frac = (unsigned)(an % 1000000ULL);
            char digits[24], *o = out;
            int k = 0;
            if (signbit(x)) *o++ = '-';
            do {
                digits[k++] = (char)('0' + whole % 10);
                whole /= 10;
            } while (whole);
            while (k) *o++ = digits[--k];
            *o++ = '.';
            for (int j = 5; j >= 0; j--) {
                o[j] = (char)('0' + frac % 10);
                frac /= 10;
            }
            return (int)(o + 6 - out);
        }
    }
    char *s = PyOS_double_to_string(x, 'f', 6, 0, NULL);
    if (s == NULL) return -1;
    size_t len = strlen(s);
    if (len >= CELL_MAX) { /* cannot happen for a double; refuse rather than overrun */
        PyMem_Free(s);
        PyErr_SetString(PyExc_OverflowError, "a cell longer than a double's");
        return -1;
    }
    memcpy(out, s, len);
    if (isfinite(x)) {
        *rounded = PyOS_string_to_double(s, NULL, NULL);
        if (*rounded == -1.0 && PyErr_Occurred()) {
            PyMem_Free(s);
            return -1;
        }
    } else {
        *rounded = x; /* round() leaves inf and NaN as they are */
    }
    PyMem_Free(s);
    return (int)len;
}

/* rows (a list of equal-length tuples of floats, ints and None) -> (text, doubles): the
 * lines trajectory.format_row writes for them, joined (None instead with text False), and
 * a bytearray of each cell's round(x, 6) (NaN for None), row after row; None for anything
 * else (another type, unequal lengths, an empty list, an int too large), which the Python
 * path takes */
static PyObject *csv_rows(PyObject *self, PyObject *args) {
    PyObject *rows;
    int text;
    if (!PyArg_ParseTuple(args, "Op", &rows, &text)) return NULL;
    if (!PyList_CheckExact(rows) || PyList_GET_SIZE(rows) == 0) Py_RETURN_NONE;
    Py_ssize_t n_rows = PyList_GET_SIZE(rows);
    PyObject *first = PyList_GET_ITEM(rows, 0);
    if (!PyTuple_CheckExact(first) || PyTuple_GET_SIZE(first) < 2) Py_RETURN_NONE;
    Py_ssize_t width = PyTuple_GET_SIZE(first);
    if (n_rows > PY_SSIZE_T_MAX / width / (Py_ssize_t)sizeof(double)) Py_RETURN_NONE;
    PyObject *values = PyByteArray_FromStringAndSize(NULL, n_rows * width * (Py_ssize_t)sizeof(double));
    if (values == NULL) return NULL;
    double *v = (double *)PyByteArray_AS_STRING(values);
    char *buf = NULL;
    size_t cap = 0, used = 0;
    if (text) {
        cap = (size_t)n_rows * (size_t)width * 16 + 64;
        buf = PyMem_Malloc(cap);
        if (buf == NULL) {
            Py_DECREF(values);
            return PyErr_NoMemory();
        }
    }
    for (Py_ssize_t r = 0; r < n_rows; r++) {
        PyObject *row = PyList_GET_ITEM(rows, r);
        if (!PyTuple_CheckExact(row) || PyTuple_GET_SIZE(row) != width) goto decline;
        if (text && cap - used < (size_t)width * CELL_MAX + 2) {
            size_t want = cap * 2 + (size_t)width * CELL_MAX;
            char *grown = PyMem_Realloc(buf, want);
            if (grown == NULL) {
                PyErr_NoMemory();
                goto fail;
            }
            buf = grown;
            cap = want;
        }
        char scratch[CELL_MAX];
        for (Py_ssize_t c = 0; c < width; c++) {
            PyObject *x = PyTuple_GET_ITEM(row, c);
            char *out = text ? buf + used : scratch;
            int len = 0;
            if (x == Py_None) {
                *v++ = NAN;
            } else if (c == 1) { /* "%d": the vehicle, an int */
                if (!PyLong_CheckExact(x)) goto decline;
                int overflow = 0;
                long long i = PyLong_AsLongLongAndOverflow(x, &overflow);
                if (overflow || (i == -1 && PyErr_Occurred()) || i > (1LL << 53) || i < -(1LL << 53)) {
                    PyErr_Clear();
                    goto decline;
                }
                len = snprintf(out, CELL_MAX, "%lld", i);
                *v++ = (double)i;
            } else {
                double d;
                if (PyFloat_Check(x)) {
                    d = PyFloat_AS_DOUBLE(x);
                } else if (PyLong_CheckExact(x)) {
                    d = PyLong_AsDouble(x);
                    if (d == -1.0 && PyErr_Occurred()) {
                        PyErr_Clear();
                        goto decline; /* too large: Python's path raises as it always did */
                    }
                } else {
                    goto decline;
                }
                len = cell_f6(d, out, v++);
                if (len < 0) goto fail;
            }
            if (text) {
                used += (size_t)len;
                buf[used++] = c + 1 < width ? ',' : '\n';
            }
        }
    }
    PyObject *lines = Py_None;
    if (text) {
        lines = PyUnicode_DecodeASCII(buf, (Py_ssize_t)used, NULL);
        PyMem_Free(buf);
        if (lines == NULL) {
            Py_DECREF(values);
            return NULL;
        }
    } else {
        Py_INCREF(lines);
    }
    PyObject *pair = PyTuple_Pack(2, lines, values);
    Py_DECREF(lines);
    Py_DECREF(values);
    return pair;
decline:
    PyMem_Free(buf);
    Py_DECREF(values);
    Py_RETURN_NONE;
fail:
    PyMem_Free(buf);
    Py_DECREF(values);
    return NULL;
}

static PyMethodDef methods[] = {
    {"frame", (PyCFunction)(void (*)(void))frame, METH_FASTCALL, "an unsigned MAVLink 2 packet of a payload, or None"},
    {"local_positions", local_positions, METH_O, "fast_local_positions' samples, or None"},
    {"setup_mavlink", setup_mavlink, METH_VARARGS, "setup_mavlink(LeaderSample, crc_extra of LOCAL_POSITION_NED)"},
    {"setup", setup, METH_VARARGS, "setup(rad_per_deg, deg_per_rad, m_per_ft, no_value): xplane.py's constants"},
    {"decode_state", decode_state, METH_O, "decode_state's fast path: SimState's fields, or None"},
    {"encode_state", (PyCFunction)(void (*)(void))encode_state, METH_FASTCALL, "encode_state_flat's bytes, or None"},
    {"decode_frame", decode_frame, METH_O, "decode_lockstep_frame's (t, throttles), or None"},
    {"encode_frame", (PyCFunction)(void (*)(void))encode_frame, METH_FASTCALL, "a lockstep frame's bytes, or None"},
    {"csv_rows", csv_rows, METH_VARARGS, "csv_rows(rows, text): trajectory.csv's lines and round(x, 6) of each cell, or None"},
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {PyModuleDef_HEAD_INIT, "_wire", NULL, -1, methods};

PyMODINIT_FUNC PyInit__wire(void) {
    PyObject *m = PyModule_Create(&module);
    if (m == NULL) return NULL;
#if PY_LITTLE_ENDIAN
    int little = 1;
#else
    int little = 0;
#endif
    /* IEEE float32 and a little-endian host: X-Plane's bytes are the machine's own */
    int ok = little && sizeof(float) == 4 && FLT_MANT_DIG == 24 && FLT_MAX_EXP == 128;
    if (PyModule_AddIntConstant(m, "available", ok) < 0) {
        Py_DECREF(m);
        return NULL;
    }
    return m;
}
