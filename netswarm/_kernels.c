/* netswarm._kernels: the compiled twins of netswarm's hot numpy functions (netswarm/compiled.py).
 *
 * Each function repeats its numpy reference operation for operation, in the reference's order, so the
 * two give the same floats bit for bit: only IEEE +, -, *, /, sqrt and comparisons, sums in the
 * reference's order, and integer work. The build turns off floating-point contraction (no fused
 * multiply-add) and never uses fast-math, so the compiler may not reorder or fuse that arithmetic.
 * The numpy references stay the definition; tests/test_compiled.py and the modules' own tests hold
 * every function here to its reference on random inputs and whole runs.
 *
 * Why C and not a JIT: a run loads this module in about a millisecond, so every run, paper scale
 * included, can use it; numba's start (0.3 s and 130 MiB a process) kept it to large, long runs.
 *
 * Arguments are taken as numpy arrays of the reference's dtypes (converted, as numpy would, when they
 * are not C-contiguous); every index read from an argument is checked, so a bad one raises IndexError
 * instead of reading or writing outside an array.
 */
#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_22_API_VERSION
#include <numpy/arrayobject.h>
#include <math.h>
#include <stdint.h>
#include <string.h>

/* ---- argument handling: every array a call takes is held here and released once, on every path ---- */

#define MAX_HELD 12

typedef struct {
    PyArrayObject *arr[MAX_HELD];
    int writeback[MAX_HELD];
    int count;
} Held;

/* The argument as a C-contiguous array of `type` with `nd` dimensions, held in `h` (NULL and an
 * exception set if it cannot be one). `out` arrays are written through to the caller's array. */
static PyArrayObject *take_array(Held *h, PyObject *obj, int type, int nd, int out, const char *name) {
    int flags = out ? NPY_ARRAY_INOUT_ARRAY2 : NPY_ARRAY_IN_ARRAY;
    PyArrayObject *a = (PyArrayObject *)PyArray_FromAny(obj, PyArray_DescrFromType(type), nd, nd, flags,
                                                        NULL);
    if (a == NULL) {
        PyErr_Format(PyExc_TypeError, "%s: must be a %d-dimensional array of %s", name, nd,
                     type == NPY_DOUBLE ? "float64" : type == NPY_BOOL ? "bool" : "int64");
        return NULL;
    }
    h->arr[h->count] = a;
    h->writeback[h->count] = out;
    h->count++;
    return a;
}

static void release(Held *h, int ok) {
    for (int k = 0; k < h->count; k++) {
        if (h->writeback[k]) {
            if (ok) {
                PyArray_ResolveWritebackIfCopy(h->arr[k]);
            } else {
                PyArray_DiscardWritebackIfCopy(h->arr[k]);
            }
        }
        Py_DECREF(h->arr[k]);
    }
    h->count = 0;
}

static int check_nargs(Py_ssize_t nargs, Py_ssize_t want, const char *fn) {
    if (nargs != want) {
        PyErr_Format(PyExc_TypeError, "%s: takes %zd arguments, got %zd", fn, want, nargs);
        return 0;
    }
    return 1;
}

static int check_cols(PyArrayObject *a, npy_intp cols, const char *name) {
    if (PyArray_DIM(a, 1) < cols) {
        PyErr_Format(PyExc_ValueError, "%s: needs at least %zd columns, has %zd", name, (Py_ssize_t)cols,
                     (Py_ssize_t)PyArray_DIM(a, 1));
        return 0;
    }
    return 1;
}

static int bad_index(const char *name) {
    PyErr_Format(PyExc_IndexError, "%s: index out of range", name);
    return 0;
}

#define IN(h, o, t, nd, name) take_array((h), (o), (t), (nd), 0, (name))
#define OUT(h, o, t, nd, name) take_array((h), (o), (t), (nd), 1, (name))
#define F64(a) ((double *)PyArray_DATA(a))
#define I64(a) ((int64_t *)PyArray_DATA(a))
#define BOOLS(a) ((npy_bool *)PyArray_DATA(a))
#define LEN(a) PyArray_DIM((a), 0)
#define NEW(nd, dims, type) ((PyArrayObject *)PyArray_SimpleNew((nd), (dims), (type)))
#define ZEROS(nd, dims, type) ((PyArrayObject *)PyArray_ZEROS((nd), (dims), (type), 0))

/* ---- control: eqs. (2)-(4) per edge and by owner, Table II's Avr/SD (control/kernels.py) ---- */

/* relative_positions(position (E,3), believed (N,3), owner (E,)) -> position - believed[owner] */
static PyObject *relative_positions(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *out = NULL;
    if (!check_nargs(nargs, 3, "relative_positions")) return NULL;
    PyArrayObject *position = IN(&h, args[0], NPY_DOUBLE, 2, "position");
    PyArrayObject *believed = position ? IN(&h, args[1], NPY_DOUBLE, 2, "believed") : NULL;
    PyArrayObject *owner = believed ? IN(&h, args[2], NPY_INT64, 1, "owner") : NULL;
    if (!owner || !check_cols(position, 3, "position") || !check_cols(believed, 3, "believed")) goto fail;
    npy_intp e_count = LEN(owner), n = LEN(believed), pc = PyArray_DIM(position, 1);
    npy_intp bc = PyArray_DIM(believed, 1);
    if (LEN(position) < e_count) { bad_index("position"); goto fail; }
    npy_intp dims[2] = {e_count, 3};
    if (!(out = NEW(2, dims, NPY_DOUBLE))) goto fail;
    const double *p = F64(position), *b = F64(believed);
    const int64_t *o = I64(owner);
    double *d = F64(out);
    for (npy_intp e = 0; e < e_count; e++) {
        int64_t i = o[e];
        if (i < 0 || i >= n) { bad_index("owner"); goto fail; }
        for (int k = 0; k < 3; k++) d[3 * e + k] = p[pc * e + k] - b[bc * i + k];
    }
    release(&h, 1);
    return (PyObject *)out;
fail:
    Py_XDECREF(out);
    release(&h, 0);
    return NULL;
}

/* edge_forces(diff (E,3), dist (E,), desired_m, repulsion_m3, floor_r, spring, gain) -> (f_a, f_r):
 * eqs. (2)-(3) per edge as forces.edge_pair_forces computes them. */
static PyObject *edge_forces(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *f_a = NULL, *f_r = NULL;
    if (!check_nargs(nargs, 7, "edge_forces")) return NULL;
    PyArrayObject *diff = IN(&h, args[0], NPY_DOUBLE, 2, "diff");
    PyArrayObject *dist = diff ? IN(&h, args[1], NPY_DOUBLE, 1, "dist") : NULL;
    if (!dist || !check_cols(diff, 3, "diff")) goto fail;
    double desired_m = PyFloat_AsDouble(args[2]);
    double repulsion_m3 = PyFloat_AsDouble(args[3]);
    double floor_r = PyFloat_AsDouble(args[4]);
    int spring = PyObject_IsTrue(args[5]);
    double gain = PyFloat_AsDouble(args[6]);
    if (PyErr_Occurred()) goto fail;
    npy_intp e_count = LEN(dist), dc = PyArray_DIM(diff, 1);
    if (LEN(diff) < e_count) { bad_index("diff"); goto fail; }
    npy_intp dims[2] = {e_count, 3};
    if (!(f_a = NEW(2, dims, NPY_DOUBLE)) || !(f_r = NEW(2, dims, NPY_DOUBLE))) goto fail;
    const double *u_in = F64(diff), *dd = F64(dist);
    double *fa = F64(f_a), *fr = F64(f_r);
    for (npy_intp e = 0; e < e_count; e++) {
        double d = dd[e];
        double safe = d > 0.0 ? d : 1.0;
        double held = safe < 1e-3 ? 1e-3 : safe; /* np.maximum(safe, 1e-3): a NaN stays NaN */
        double mag_a, mag_r;
        if (d > desired_m) {
            mag_a = spring ? gain * (d - desired_m) : d;
            mag_r = 0.0;
        } else {
            mag_a = 0.0;
            mag_r = d > 0.0 ? repulsion_m3 / (held * held) - floor_r : 0.0;
        }
        for (int k = 0; k < 3; k++) {
            double u = u_in[dc * e + k] / safe;
            fa[3 * e + k] = u * mag_a;
            fr[3 * e + k] = -u * mag_r;
        }
    }
    release(&h, 1);
    return Py_BuildValue("(NN)", f_a, f_r);
fail:
    Py_XDECREF(f_a);
    Py_XDECREF(f_r);
    release(&h, 0);
    return NULL;
}

/* sum_by_owner(owner (E,), vectors (E,3), n) -> (n,3): bincount's order, edge by edge from 0.0 */
static PyObject *sum_by_owner(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *out = NULL;
    if (!check_nargs(nargs, 3, "sum_by_owner")) return NULL;
    PyArrayObject *owner = IN(&h, args[0], NPY_INT64, 1, "owner");
    PyArrayObject *vectors = owner ? IN(&h, args[1], NPY_DOUBLE, 2, "vectors") : NULL;
    if (!vectors || !check_cols(vectors, 3, "vectors")) goto fail;
    npy_intp n = PyLong_AsSsize_t(args[2]);
    if (n < 0) { if (!PyErr_Occurred()) bad_index("n_robots"); goto fail; }
    npy_intp e_count = LEN(owner), vc = PyArray_DIM(vectors, 1);
    if (LEN(vectors) < e_count) { bad_index("vectors"); goto fail; }
    npy_intp dims[2] = {n, 3};
    if (!(out = ZEROS(2, dims, NPY_DOUBLE))) goto fail;
    const int64_t *o = I64(owner);
    const double *v = F64(vectors);
    double *s = F64(out);
    for (npy_intp e = 0; e < e_count; e++) {
        int64_t i = o[e];
        if (i < 0 || i >= n) { bad_index("owner"); goto fail; }
        for (int k = 0; k < 3; k++) s[3 * i + k] += v[vc * e + k];
    }
    release(&h, 1);
    return (PyObject *)out;
fail:
    Py_XDECREF(out);
    release(&h, 0);
    return NULL;
}

/* distance_stats(owner (E,), distance_m (E,), n) -> (mean, sd, count): Table II's Avr(i) and SD(i) as
 * adaptive.neighbour_distance_stats computes them (NaN where a robot has too few entries). */
static PyObject *distance_stats(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *mean = NULL, *sd = NULL, *count = NULL;
    double *s1 = NULL, *s2 = NULL;
    if (!check_nargs(nargs, 3, "distance_stats")) return NULL;
    PyArrayObject *owner = IN(&h, args[0], NPY_INT64, 1, "owner");
    PyArrayObject *distance = owner ? IN(&h, args[1], NPY_DOUBLE, 1, "distance_m") : NULL;
    if (!distance) goto fail;
    npy_intp n = PyLong_AsSsize_t(args[2]);
    if (n < 0) { if (!PyErr_Occurred()) bad_index("n_robots"); goto fail; }
    npy_intp e_count = LEN(owner);
    if (LEN(distance) < e_count) { bad_index("distance_m"); goto fail; }
    npy_intp dims[1] = {n};
    if (!(mean = NEW(1, dims, NPY_DOUBLE)) || !(sd = NEW(1, dims, NPY_DOUBLE)) ||
        !(count = ZEROS(1, dims, NPY_INT64))) goto fail;
    s1 = calloc((size_t)(n ? n : 1), sizeof(double));
    s2 = calloc((size_t)(n ? n : 1), sizeof(double));
    if (!s1 || !s2) { PyErr_NoMemory(); goto fail; }
    const int64_t *o = I64(owner);
    const double *dist = F64(distance);
    int64_t *c = I64(count);
    double *m = F64(mean), *s = F64(sd);
    for (npy_intp e = 0; e < e_count; e++) {
        int64_t i = o[e];
        if (i < 0 || i >= n) { bad_index("owner"); goto fail; }
        double d = dist[e];
        c[i] += 1;
        s1[i] += d;
        s2[i] += d * d;
    }
    for (npy_intp i = 0; i < n; i++) {
        m[i] = NAN;
        s[i] = NAN;
        if (c[i] > 0) m[i] = s1[i] / (double)c[i];
        if (c[i] > 1) {
            double v = s2[i] - (double)c[i] * m[i] * m[i];
            s[i] = sqrt((v < 0.0 ? 0.0 : v) / (double)(c[i] - 1));
        }
    }
    free(s1);
    free(s2);
    release(&h, 1);
    return Py_BuildValue("(NNN)", mean, sd, count);
fail:
    free(s1);
    free(s2);
    Py_XDECREF(mean);
    Py_XDECREF(sd);
    Py_XDECREF(count);
    release(&h, 0);
    return NULL;
}

/* ---- metrics: the per-round set comparisons of tables and true links (metrics/sets.py) ---- */

/* component_minima(n, src, dst, nodes) -> each robot's smallest connected id: union-find whose root is
 * always the smallest id of its set, the label the reference's propagation converges to. */
static PyObject *component_minima(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *out = NULL;
    if (!check_nargs(nargs, 4, "component_minima")) return NULL;
    npy_intp n = PyLong_AsSsize_t(args[0]);
    if (n < 0) { if (!PyErr_Occurred()) bad_index("n"); return NULL; }
    PyArrayObject *src = IN(&h, args[1], NPY_INT64, 1, "src");
    PyArrayObject *dst = src ? IN(&h, args[2], NPY_INT64, 1, "dst") : NULL;
    PyArrayObject *nodes = dst ? IN(&h, args[3], NPY_BOOL, 1, "nodes") : NULL;
    if (!nodes) goto fail;
    npy_intp e_count = LEN(src);
    if (LEN(dst) < e_count || LEN(nodes) < n) { bad_index("dst/nodes"); goto fail; }
    npy_intp dims[1] = {n};
    if (!(out = NEW(1, dims, NPY_INT64))) goto fail;
    int64_t *parent = I64(out);
    const int64_t *s = I64(src), *d = I64(dst);
    const npy_bool *in = BOOLS(nodes);
    for (npy_intp i = 0; i < n; i++) parent[i] = i;
    for (npy_intp e = 0; e < e_count; e++) {
        int64_t a = s[e], b = d[e];
        if (a < 0 || a >= n || b < 0 || b >= n) { bad_index("src/dst"); goto fail; }
        if (!(in[a] && in[b])) continue;
        while (parent[a] != a) { parent[a] = parent[parent[a]]; a = parent[a]; }
        while (parent[b] != b) { parent[b] = parent[parent[b]]; b = parent[b]; }
        if (a < b) parent[b] = a;
        else if (b < a) parent[a] = b;
    }
    for (npy_intp i = 0; i < n; i++) {
        int64_t r = i;
        while (parent[r] != r) r = parent[r];
        parent[i] = r;
    }
    release(&h, 1);
    return (PyObject *)out;
fail:
    Py_XDECREF(out);
    release(&h, 0);
    return NULL;
}

/* entry_offsets(position (N,3), keys (E,), n) -> true position of each entry's owner minus its
 * neighbour's (keys owner * n + neighbour) */
static PyObject *entry_offsets(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *out = NULL;
    if (!check_nargs(nargs, 3, "entry_offsets")) return NULL;
    PyArrayObject *position = IN(&h, args[0], NPY_DOUBLE, 2, "position");
    PyArrayObject *keys = position ? IN(&h, args[1], NPY_INT64, 1, "keys") : NULL;
    if (!keys || !check_cols(position, 3, "position")) goto fail;
    int64_t n = PyLong_AsLongLong(args[2]);
    if (n <= 0) { if (!PyErr_Occurred()) bad_index("n"); goto fail; }
    npy_intp e_count = LEN(keys), rows = LEN(position), pc = PyArray_DIM(position, 1);
    npy_intp dims[2] = {e_count, 3};
    if (!(out = NEW(2, dims, NPY_DOUBLE))) goto fail;
    const double *p = F64(position);
    const int64_t *k = I64(keys);
    double *o = F64(out);
    for (npy_intp e = 0; e < e_count; e++) {
        if (k[e] < 0) { bad_index("keys"); goto fail; }
        int64_t owner = k[e] / n, neighbour = k[e] % n;
        if (owner >= rows || neighbour >= rows) { bad_index("keys"); goto fail; }
        for (int c = 0; c < 3; c++) o[3 * e + c] = p[pc * owner + c] - p[pc * neighbour + c];
    }
    release(&h, 1);
    return (PyObject *)out;
fail:
    Py_XDECREF(out);
    release(&h, 0);
    return NULL;
}

/* changed_owners(prev_keys, keys, n) -> owners (sorted, unique) with a key in one sorted list and not
 * the other: one merge of the two lists, which visits keys, and so owners, in order. */
static PyObject *changed_owners(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *out = NULL;
    int64_t *buf = NULL;
    if (!check_nargs(nargs, 3, "changed_owners")) return NULL;
    PyArrayObject *prev = IN(&h, args[0], NPY_INT64, 1, "prev_keys");
    PyArrayObject *keys = prev ? IN(&h, args[1], NPY_INT64, 1, "keys") : NULL;
    if (!keys) goto fail;
    int64_t n = PyLong_AsLongLong(args[2]);
    if (n <= 0) { if (!PyErr_Occurred()) bad_index("n"); goto fail; }
    npy_intp np_ = LEN(prev), nk = LEN(keys), i = 0, j = 0, k = 0;
    buf = malloc((size_t)(np_ + nk + 1) * sizeof(int64_t));
    if (!buf) { PyErr_NoMemory(); goto fail; }
    const int64_t *a = I64(prev), *b = I64(keys);
    while (i < np_ || j < nk) {
        int64_t odd;
        if (j == nk || (i < np_ && a[i] < b[j])) {
            odd = a[i++];
        } else if (i == np_ || b[j] < a[i]) {
            odd = b[j++];
        } else {
            i++;
            j++;
            continue;
        }
        int64_t owner = odd / n;  /* keys are non-negative: // and / agree */
        if (k == 0 || buf[k - 1] != owner) buf[k++] = owner;
    }
    npy_intp dims[1] = {k};
    if (!(out = NEW(1, dims, NPY_INT64))) goto fail;
    if (k) memcpy(PyArray_DATA(out), buf, (size_t)k * sizeof(int64_t));
    free(buf);
    release(&h, 1);
    return (PyObject *)out;
fail:
    free(buf);
    Py_XDECREF(out);
    release(&h, 0);
    return NULL;
}

/* count_present(sorted_keys, query) -> how many of query (sorted) are in sorted_keys (sorted, unique) */
static PyObject *count_present(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    if (!check_nargs(nargs, 2, "count_present")) return NULL;
    PyArrayObject *sorted = IN(&h, args[0], NPY_INT64, 1, "sorted_keys");
    PyArrayObject *query = sorted ? IN(&h, args[1], NPY_INT64, 1, "query") : NULL;
    if (!query) { release(&h, 0); return NULL; }
    const int64_t *s = I64(sorted), *q = I64(query);
    npy_intp size = LEN(sorted), i = 0;
    long long count = 0;
    for (npy_intp k = 0; k < LEN(query); k++) {  /* one merge: both lists ascend */
        while (i < size && s[i] < q[k]) i++;
        if (i < size && s[i] == q[k]) count++;
    }
    release(&h, 1);
    return PyLong_FromLongLong(count);
}

/* ---- the neighbour tables' flush (protocol/table_kernels.py) ---- */

/* expand_arrivals(fields (m,W), counts (m,), receivers (R,), n, int_cols, seq_col, span)
 *   -> (item_of, int_fields (m, len(int_cols)), keys, seq, sort_key) */
static PyObject *expand_arrivals(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *item_of = NULL, *int_fields = NULL, *keys = NULL, *seq = NULL, *sort_key = NULL;
    if (!check_nargs(nargs, 7, "expand_arrivals")) return NULL;
    PyArrayObject *fields = IN(&h, args[0], NPY_DOUBLE, 2, "fields");
    PyArrayObject *counts = fields ? IN(&h, args[1], NPY_INT64, 1, "counts") : NULL;
    PyArrayObject *receivers = counts ? IN(&h, args[2], NPY_INT64, 1, "receivers") : NULL;
    PyArrayObject *int_cols = receivers ? IN(&h, args[4], NPY_INT64, 1, "int_cols") : NULL;
    if (!int_cols) goto fail;
    int64_t n = PyLong_AsLongLong(args[3]);
    npy_intp seq_col = PyLong_AsSsize_t(args[5]);
    int64_t span = PyLong_AsLongLong(args[6]);
    if (PyErr_Occurred()) goto fail;
    npy_intp m = LEN(counts), size = LEN(receivers), n_cols = LEN(int_cols), width = PyArray_DIM(fields, 1);
    if (LEN(fields) < m || width < 1 || seq_col < 0 || seq_col >= n_cols) { bad_index("fields"); goto fail; }
    npy_intp dims_m[2] = {m, n_cols}, dims_r[1] = {size};
    if (!(int_fields = NEW(2, dims_m, NPY_INT64)) || !(item_of = NEW(1, dims_r, NPY_INT64)) ||
        !(keys = NEW(1, dims_r, NPY_INT64)) || !(seq = NEW(1, dims_r, NPY_INT64)) ||
        !(sort_key = NEW(1, dims_r, NPY_INT64))) goto fail;
    const double *f = F64(fields);
    const int64_t *cnt = I64(counts), *rec = I64(receivers), *cols = I64(int_cols);
    int64_t *ifl = I64(int_fields), *item = I64(item_of), *key = I64(keys), *sq = I64(seq);
    int64_t *sk = I64(sort_key);
    npy_intp r = 0;
    for (npy_intp k = 0; k < m; k++) {
        for (npy_intp c = 0; c < n_cols; c++) {
            if (cols[c] < 0 || cols[c] >= width) { bad_index("int_cols"); goto fail; }
            ifl[n_cols * k + c] = (int64_t)f[width * k + cols[c]];
        }
        int64_t sender = (int64_t)f[width * k];
        int64_t s = ifl[n_cols * k + seq_col];
        if (cnt[k] < 0 || cnt[k] > size - r) { bad_index("counts"); goto fail; }
        for (int64_t q = 0; q < cnt[k]; q++, r++) {
            item[r] = k;
            key[r] = rec[r] * n + sender;
            sq[r] = s;
            sk[r] = key[r] * span + (span - 1 - s);
        }
    }
    if (r != size) { bad_index("counts"); goto fail; }
    release(&h, 1);
    return Py_BuildValue("(NNNNN)", item_of, int_fields, keys, seq, sort_key);
fail:
    Py_XDECREF(item_of);
    Py_XDECREF(int_fields);
    Py_XDECREF(keys);
    Py_XDECREF(seq);
    Py_XDECREF(sort_key);
    release(&h, 0);
    return NULL;
}

/* lookup(index_keys, keys) -> (searchsorted positions, found), both lists sorted and unique */
static PyObject *lookup(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *at = NULL, *found = NULL;
    if (!check_nargs(nargs, 2, "lookup")) return NULL;
    PyArrayObject *index = IN(&h, args[0], NPY_INT64, 1, "index_keys");
    PyArrayObject *keys = index ? IN(&h, args[1], NPY_INT64, 1, "keys") : NULL;
    if (!keys) goto fail;
    npy_intp nk = LEN(keys), size = LEN(index), i = 0;
    npy_intp dims[1] = {nk};
    if (!(at = NEW(1, dims, NPY_INT64)) || !(found = NEW(1, dims, NPY_BOOL))) goto fail;
    const int64_t *ix = I64(index), *k = I64(keys);
    int64_t *a = I64(at);
    npy_bool *fd = BOOLS(found);
    for (npy_intp q = 0; q < nk; q++) {  /* one merge: both lists ascend */
        while (i < size && ix[i] < k[q]) i++;
        a[q] = i;
        fd[q] = i < size && ix[i] == k[q];
    }
    release(&h, 1);
    return Py_BuildValue("(NN)", at, found);
fail:
    Py_XDECREF(at);
    Py_XDECREF(found);
    release(&h, 0);
    return NULL;
}

/* store_rows(store_float (S,F), store_int (S,I), heard (S,), slots (K,), rows (K,), fields (m,W),
 *            int_fields (m,I), arrival_s (m,), float_cols (F',)) -> None, writing HELLO rows[k] into
 * slot slots[k] */
static PyObject *store_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    if (!check_nargs(nargs, 9, "store_rows")) return NULL;
    PyArrayObject *sf = OUT(&h, args[0], NPY_DOUBLE, 2, "store_float");
    PyArrayObject *si = sf ? OUT(&h, args[1], NPY_INT64, 2, "store_int") : NULL;
    PyArrayObject *heard = si ? OUT(&h, args[2], NPY_DOUBLE, 1, "heard") : NULL;
    PyArrayObject *slots = heard ? IN(&h, args[3], NPY_INT64, 1, "slots") : NULL;
    PyArrayObject *rows = slots ? IN(&h, args[4], NPY_INT64, 1, "rows") : NULL;
    PyArrayObject *fields = rows ? IN(&h, args[5], NPY_DOUBLE, 2, "fields") : NULL;
    PyArrayObject *ifl = fields ? IN(&h, args[6], NPY_INT64, 2, "int_fields") : NULL;
    PyArrayObject *arrival = ifl ? IN(&h, args[7], NPY_DOUBLE, 1, "arrival_s") : NULL;
    PyArrayObject *fcols = arrival ? IN(&h, args[8], NPY_INT64, 1, "float_cols") : NULL;
    if (!fcols) goto fail;
    npy_intp n_slots = LEN(sf), sfw = PyArray_DIM(sf, 1), siw = PyArray_DIM(si, 1);
    npy_intp m = LEN(fields), fw = PyArray_DIM(fields, 1), iw = PyArray_DIM(ifl, 1), nf = LEN(fcols);
    npy_intp kk = LEN(slots);
    if (LEN(rows) < kk || nf > sfw || iw > siw || LEN(si) < n_slots || LEN(heard) < n_slots ||
        LEN(ifl) < m || LEN(arrival) < m) { bad_index("store_rows"); goto fail; }
    const int64_t *sl = I64(slots), *rw = I64(rows), *fc = I64(fcols), *iv = I64(ifl);
    const double *fv = F64(fields), *arr = F64(arrival);
    double *sfv = F64(sf), *hv = F64(heard);
    int64_t *siv = I64(si);
    for (npy_intp c = 0; c < nf; c++) {
        if (fc[c] < 0 || fc[c] >= fw) { bad_index("float_cols"); goto fail; }
    }
    for (npy_intp k = 0; k < kk; k++) {
        int64_t s = sl[k], r = rw[k];
        if (s < 0 || s >= n_slots || r < 0 || r >= m) { bad_index("slots/rows"); goto fail; }
        hv[s] = arr[r];
        for (npy_intp c = 0; c < nf; c++) sfv[sfw * s + c] = fv[fw * r + fc[c]];
        for (npy_intp c = 0; c < iw; c++) siv[siw * s + c] = iv[iw * r + c];
    }
    release(&h, 1);
    Py_RETURN_NONE;
fail:
    release(&h, 0);
    return NULL;
}

/* ---- the medium: candidate receivers, HELLO rows, latency sums, the pair index (radio/) ---- */

/* candidate_distances(indptr, senders, t_s, t0_s, a, b2, c, dst) -> (HELLO, receiver, squared
 * distance a + tau (b2 + tau c)) per candidate pair of each HELLO's sender */
static PyObject *candidate_distances(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *hello_of = NULL, *receiver = NULL, *d2 = NULL;
    if (!check_nargs(nargs, 8, "candidate_distances")) return NULL;
    PyArrayObject *indptr = IN(&h, args[0], NPY_INT64, 1, "indptr");
    PyArrayObject *senders = indptr ? IN(&h, args[1], NPY_INT64, 1, "senders") : NULL;
    PyArrayObject *t_s = senders ? IN(&h, args[2], NPY_DOUBLE, 1, "t_s") : NULL;
    PyArrayObject *a = t_s ? IN(&h, args[4], NPY_DOUBLE, 1, "a") : NULL;
    PyArrayObject *b2 = a ? IN(&h, args[5], NPY_DOUBLE, 1, "b2") : NULL;
    PyArrayObject *c = b2 ? IN(&h, args[6], NPY_DOUBLE, 1, "c") : NULL;
    PyArrayObject *dst = c ? IN(&h, args[7], NPY_INT64, 1, "dst") : NULL;
    if (!dst) goto fail;
    double t0_s = PyFloat_AsDouble(args[3]);
    if (PyErr_Occurred()) goto fail;
    const int64_t *ip = I64(indptr), *sd = I64(senders), *ds = I64(dst);
    const double *ts = F64(t_s), *av = F64(a), *bv = F64(b2), *cv = F64(c);
    npy_intp n_rows = LEN(indptr) - 1, m = LEN(senders), pairs = LEN(dst), total = 0;
    if (LEN(t_s) < m || LEN(a) < pairs || LEN(b2) < pairs || LEN(c) < pairs) {
        bad_index("candidate_distances"); goto fail;
    }
    for (npy_intp k = 0; k < m; k++) {
        int64_t s = sd[k];
        if (s < 0 || s >= n_rows || ip[s] < 0 || ip[s] > ip[s + 1] || ip[s + 1] > pairs) {
            bad_index("senders/indptr"); goto fail;
        }
        total += ip[s + 1] - ip[s];
    }
    npy_intp dims[1] = {total};
    if (!(hello_of = NEW(1, dims, NPY_INT64)) || !(receiver = NEW(1, dims, NPY_INT64)) ||
        !(d2 = NEW(1, dims, NPY_DOUBLE))) goto fail;
    int64_t *ho = I64(hello_of), *rc = I64(receiver);
    double *dv = F64(d2);
    npy_intp q = 0;
    for (npy_intp k = 0; k < m; k++) {
        double tau = ts[k] - t0_s;
        for (int64_t p = ip[sd[k]]; p < ip[sd[k] + 1]; p++, q++) {
            ho[q] = k;
            rc[q] = ds[p];
            dv[q] = av[p] + tau * (bv[p] + tau * cv[p]);
        }
    }
    release(&h, 1);
    return Py_BuildValue("(NNN)", hello_of, receiver, d2);
fail:
    Py_XDECREF(hello_of);
    Py_XDECREF(receiver);
    Py_XDECREF(d2);
    release(&h, 0);
    return NULL;
}

/* add_latencies(total_s, latency_s, counts) -> total_s + latency_s * counts[k], one broadcast after
 * another in send order */
static PyObject *add_latencies(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    if (!check_nargs(nargs, 3, "add_latencies")) return NULL;
    double total = PyFloat_AsDouble(args[0]);
    double latency = PyFloat_AsDouble(args[1]);
    if (PyErr_Occurred()) return NULL;
    PyArrayObject *counts = IN(&h, args[2], NPY_INT64, 1, "counts");
    if (!counts) { release(&h, 0); return NULL; }
    const int64_t *cv = I64(counts);
    for (npy_intp k = 0; k < LEN(counts); k++) total += latency * (double)cv[k];
    release(&h, 1);
    return PyFloat_FromDouble(total);
}

/* hello_rows(t_s, senders, seqs, t0_s, believed_m (N,3), velocity_mps (N,3), advertised (N,W),
 *            advert_step) -> (m, 7 + W) rows of Hello's fields */
static PyObject *hello_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *out = NULL;
    if (!check_nargs(nargs, 8, "hello_rows")) return NULL;
    PyArrayObject *t_s = IN(&h, args[0], NPY_DOUBLE, 1, "t_s");
    PyArrayObject *senders = t_s ? IN(&h, args[1], NPY_INT64, 1, "senders") : NULL;
    PyArrayObject *seqs = senders ? IN(&h, args[2], NPY_INT64, 1, "seqs") : NULL;
    PyArrayObject *bel = seqs ? IN(&h, args[4], NPY_DOUBLE, 2, "believed_m") : NULL;
    PyArrayObject *vel = bel ? IN(&h, args[5], NPY_DOUBLE, 2, "velocity_mps") : NULL;
    PyArrayObject *adv = vel ? IN(&h, args[6], NPY_DOUBLE, 2, "advertised") : NULL;
    if (!adv || !check_cols(bel, 3, "believed_m") || !check_cols(vel, 3, "velocity_mps")) goto fail;
    double t0_s = PyFloat_AsDouble(args[3]);
    double advert_step = PyFloat_AsDouble(args[7]);
    if (PyErr_Occurred()) goto fail;
    npy_intp m = LEN(senders), width = PyArray_DIM(adv, 1), w = 7 + width;
    npy_intp bc = PyArray_DIM(bel, 1), vc = PyArray_DIM(vel, 1);
    npy_intp n = LEN(bel) < LEN(vel) ? LEN(bel) : LEN(vel);
    if (LEN(adv) < n) n = LEN(adv);
    if (LEN(t_s) < m || LEN(seqs) < m) { bad_index("t_s/seqs"); goto fail; }
    npy_intp dims[2] = {m, w};
    if (!(out = NEW(2, dims, NPY_DOUBLE))) goto fail;
    const double *ts = F64(t_s), *b = F64(bel), *v = F64(vel), *ad = F64(adv);
    const int64_t *sd = I64(senders), *sq = I64(seqs);
    double *rows = F64(out);
    for (npy_intp k = 0; k < m; k++) {
        int64_t s = sd[k];
        if (s < 0 || s >= n) { bad_index("senders"); goto fail; }
        double *row = rows + w * k;
        row[0] = (double)s;
        row[1] = (double)sq[k];
        row[2] = ts[k];
        double dt = ts[k] - t0_s;
        for (int d = 0; d < 3; d++) row[3 + d] = b[bc * s + d] + v[vc * s + d] * dt;
        for (npy_intp c = 0; c < width; c++) row[6 + c] = ad[width * s + c];
        row[w - 1] = advert_step;
    }
    release(&h, 1);
    return (PyObject *)out;
fail:
    Py_XDECREF(out);
    release(&h, 0);
    return NULL;
}

/* differences(pos (N,3), vel (N,3), i, j) -> (pos[j] - pos[i], vel[j] - vel[i]) */
static PyObject *differences(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *dp = NULL, *dv = NULL;
    if (!check_nargs(nargs, 4, "differences")) return NULL;
    PyArrayObject *pos = IN(&h, args[0], NPY_DOUBLE, 2, "pos");
    PyArrayObject *vel = pos ? IN(&h, args[1], NPY_DOUBLE, 2, "vel") : NULL;
    PyArrayObject *ia = vel ? IN(&h, args[2], NPY_INT64, 1, "i") : NULL;
    PyArrayObject *ja = ia ? IN(&h, args[3], NPY_INT64, 1, "j") : NULL;
    if (!ja || !check_cols(pos, 3, "pos") || !check_cols(vel, 3, "vel")) goto fail;
    npy_intp m = LEN(ia), pc = PyArray_DIM(pos, 1), vc = PyArray_DIM(vel, 1);
    npy_intp n = LEN(pos) < LEN(vel) ? LEN(pos) : LEN(vel);
    if (LEN(ja) < m) { bad_index("j"); goto fail; }
    npy_intp dims[2] = {m, 3};
    if (!(dp = NEW(2, dims, NPY_DOUBLE)) || !(dv = NEW(2, dims, NPY_DOUBLE))) goto fail;
    const double *p = F64(pos), *v = F64(vel);
    const int64_t *iv = I64(ia), *jv = I64(ja);
    double *o_p = F64(dp), *o_v = F64(dv);
    for (npy_intp k = 0; k < m; k++) {
        int64_t a = iv[k], b = jv[k];
        if (a < 0 || a >= n || b < 0 || b >= n) { bad_index("i/j"); goto fail; }
        for (int d = 0; d < 3; d++) {
            o_p[3 * k + d] = p[pc * b + d] - p[pc * a + d];
            o_v[3 * k + d] = v[vc * b + d] - v[vc * a + d];
        }
    }
    release(&h, 1);
    return Py_BuildValue("(NN)", dp, dv);
fail:
    Py_XDECREF(dp);
    Py_XDECREF(dv);
    release(&h, 0);
    return NULL;
}

/* within(a_u, b_u, c_u, r2, und, src, dst, n) -> (indptr, src, dst, a, b, c) of the directed pairs
 * whose undirected pair und[k] is within sqrt(r2), in order, with CSR row pointers by sender */
static PyObject *within(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = {.count = 0};
    PyArrayObject *indptr = NULL, *o_src = NULL, *o_dst = NULL, *oa = NULL, *ob = NULL, *oc = NULL;
    if (!check_nargs(nargs, 8, "within")) return NULL;
    PyArrayObject *a_u = IN(&h, args[0], NPY_DOUBLE, 1, "a_u");
    PyArrayObject *b_u = a_u ? IN(&h, args[1], NPY_DOUBLE, 1, "b_u") : NULL;
    PyArrayObject *c_u = b_u ? IN(&h, args[2], NPY_DOUBLE, 1, "c_u") : NULL;
    PyArrayObject *und = c_u ? IN(&h, args[4], NPY_INT64, 1, "und") : NULL;
    PyArrayObject *src = und ? IN(&h, args[5], NPY_INT64, 1, "src") : NULL;
    PyArrayObject *dst = src ? IN(&h, args[6], NPY_INT64, 1, "dst") : NULL;
    if (!dst) goto fail;
    double r2 = PyFloat_AsDouble(args[3]);
    npy_intp n = PyLong_AsSsize_t(args[7]);
    if (PyErr_Occurred()) goto fail;
    if (n < 0) { bad_index("n"); goto fail; }
    npy_intp m = LEN(und), nu = LEN(a_u), total = 0;
    if (LEN(src) < m || LEN(dst) < m || LEN(b_u) < nu || LEN(c_u) < nu) { bad_index("within"); goto fail; }
    const double *av = F64(a_u), *bv = F64(b_u), *cv = F64(c_u);
    const int64_t *u = I64(und), *s = I64(src), *d = I64(dst);
    for (npy_intp k = 0; k < m; k++) {
        if (u[k] < 0 || u[k] >= nu || s[k] < 0 || s[k] >= n) { bad_index("und/src"); goto fail; }
        if (av[u[k]] <= r2) total++;
    }
    npy_intp dims_n[1] = {n + 1}, dims[1] = {total};
    if (!(indptr = ZEROS(1, dims_n, NPY_INT64)) || !(o_src = NEW(1, dims, NPY_INT64)) ||
        !(o_dst = NEW(1, dims, NPY_INT64)) || !(oa = NEW(1, dims, NPY_DOUBLE)) ||
        !(ob = NEW(1, dims, NPY_DOUBLE)) || !(oc = NEW(1, dims, NPY_DOUBLE))) goto fail;
    int64_t *ip = I64(indptr), *os = I64(o_src), *od = I64(o_dst);
    double *pa = F64(oa), *pb = F64(ob), *pc = F64(oc);
    npy_intp q = 0;
    for (npy_intp k = 0; k < m; k++) {
        int64_t x = u[k];
        if (av[x] <= r2) {
            os[q] = s[k];
            od[q] = d[k];
            pa[q] = av[x];
            pb[q] = bv[x];
            pc[q] = cv[x];
            ip[s[k] + 1] += 1;
            q++;
        }
    }
    for (npy_intp r = 0; r < n; r++) ip[r + 1] += ip[r];
    release(&h, 1);
    return Py_BuildValue("(NNNNNN)", indptr, o_src, o_dst, oa, ob, oc);
fail:
    Py_XDECREF(indptr);
    Py_XDECREF(o_src);
    Py_XDECREF(o_dst);
    Py_XDECREF(oa);
    Py_XDECREF(ob);
    Py_XDECREF(oc);
    release(&h, 0);
    return NULL;
}

/* ---- the module ---- */

#define KERNEL(name, doc) {#name, (PyCFunction)(void (*)(void))name, METH_FASTCALL, doc}

static PyMethodDef methods[] = {
    KERNEL(relative_positions, "control.kernels.relative_positions_numpy"),
    KERNEL(edge_forces, "forces.edge_pair_forces (eqs. (2)-(3) per edge)"),
    KERNEL(sum_by_owner, "forces.sum_by_owner (eq. (4)'s sums)"),
    KERNEL(distance_stats, "adaptive.neighbour_distance_stats (Table II's Avr and SD)"),
    KERNEL(component_minima, "metrics.sets.component_minima_numpy"),
    KERNEL(entry_offsets, "metrics.sets.entry_offsets_numpy"),
    KERNEL(changed_owners, "metrics.sets.changed_owners_numpy"),
    KERNEL(count_present, "metrics.sets.count_present_numpy"),
    KERNEL(expand_arrivals, "protocol.table_kernels.expand_arrivals_numpy"),
    KERNEL(lookup, "protocol.table_kernels.lookup_numpy"),
    KERNEL(store_rows, "protocol.table_kernels.store_rows_numpy"),
    KERNEL(candidate_distances, "radio.batch.candidate_distances_numpy"),
    KERNEL(add_latencies, "radio.batch.add_latencies_numpy"),
    KERNEL(hello_rows, "radio.packets.hello_rows (its numpy path)"),
    KERNEL(differences, "radio.pairs' gathers of position and velocity differences"),
    KERNEL(within, "radio.pairs' selection of the pairs within range"),
    {NULL, NULL, 0, NULL},
};

static struct PyModuleDef module = {
    PyModuleDef_HEAD_INIT, "netswarm._kernels",
    "The compiled twins of netswarm's hot numpy functions (see netswarm/compiled.py).", -1, methods,
    NULL, NULL, NULL, NULL,
};

PyMODINIT_FUNC PyInit__kernels(void) {
    import_array();
    return PyModule_Create(&module);
}
