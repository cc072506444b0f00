/* The compiled twins' shared part (netswarm/compiled.py): how a twin takes its arguments and returns
 * its arrays, and the twins themselves, one file per area of netswarm (control.c, metrics.c, tables.c,
 * radio.c) and the module that lists them (module.c).
 *
 * Arguments are taken as numpy arrays of the reference's dtypes (converted, as numpy would, when they
 * are not C-contiguous); every index read from an argument is checked, so a bad one raises IndexError
 * instead of reading or writing outside an array.
 */
#ifndef NETSWARM_TWINS_H
#define NETSWARM_TWINS_H

#define PY_SSIZE_T_CLEAN
#include <Python.h>
#define NPY_NO_DEPRECATED_API NPY_1_22_API_VERSION
/* One numpy C-API table for the module's files; module.c fills it (import_array). */
#define PY_ARRAY_UNIQUE_SYMBOL netswarm_kernels_ARRAY_API
#ifndef NETSWARM_TWINS_MODULE
#define NO_IMPORT_ARRAY
#endif
#include <numpy/arrayobject.h>
#include <math.h>
#include <stdarg.h>
#include <stdlib.h>
#include <stdint.h>
#include <string.h>

/* ---- argument handling: every array a call takes is held here and released once, on every path ---- */

#define MAX_HELD 12
#define HELD_INIT {.count = 0, .n_out = 0}
#define MAX_OUT 6

typedef struct {
    PyArrayObject *arr[MAX_HELD];  /* the arguments, as arrays */
    int writeback[MAX_HELD];
    int count;
    PyArrayObject *out[MAX_OUT];   /* the arrays the call returns, in the order they were made */
    int n_out;
} Held;

/* The argument as a C-contiguous array of `type` with `nd` dimensions, held in `h` (NULL and an
 * exception set if it cannot be one). `out` arrays are written through to the caller's array. */
static inline PyArrayObject *take_array(Held *h, PyObject *obj, int type, int nd, int out, const char *name) {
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

/* A new result array (zeroed if `zero`), held in `h` until the call returns it. */
static inline PyArrayObject *new_array(Held *h, int nd, npy_intp *dims, int type, int zero) {
    PyArrayObject *a = (PyArrayObject *)(zero ? PyArray_ZEROS(nd, dims, type, 0)
                                              : PyArray_SimpleNew(nd, dims, type));
    if (a != NULL) h->out[h->n_out++] = a;
    return a;
}

static inline void release_arguments(Held *h, int ok) {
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

/* A call that succeeded: its arguments released, its result arrays returned (one, or a tuple). */
static inline PyObject *finish(Held *h) {
    release_arguments(h, 1);
    if (h->n_out == 1) return (PyObject *)h->out[0];
    PyObject *result = PyTuple_New(h->n_out);
    for (int k = 0; k < h->n_out; k++) {
        if (result == NULL) Py_DECREF(h->out[k]);
        else PyTuple_SET_ITEM(result, k, (PyObject *)h->out[k]);  /* the tuple takes the reference */
    }
    return result;
}

/* A call that failed (an exception is set): everything it held released, no result. */
static inline PyObject *drop(Held *h) {
    release_arguments(h, 0);
    for (int k = 0; k < h->n_out; k++) Py_DECREF(h->out[k]);
    h->n_out = 0;
    return NULL;
}

static inline int check_cols(PyArrayObject *a, npy_intp cols, const char *name) {
    if (PyArray_DIM(a, 1) < cols) {
        PyErr_Format(PyExc_ValueError, "%s: needs at least %zd columns, has %zd", name, (Py_ssize_t)cols,
                     (Py_ssize_t)PyArray_DIM(a, 1));
        return 0;
    }
    return 1;
}

static inline int wrong_argument(PyObject *kind, const char *name, const char *what) {
    PyErr_Format(kind, "%s: must be %s", name, what);
    return 0;
}

static inline int bad_index(const char *name) {
    PyErr_Format(PyExc_IndexError, "%s: index out of range", name);
    return 0;
}

/* Takes a call's arguments as `spec` says, into the pointers that follow it, in order. `spec` has one
 * `name:code` per argument, separated by spaces; codes:
 *   f1 f2  a float64 array (1-D, 2-D)      F1 F2  the same, written in place
 *   i1 i2  an int64 array                   I2     the same, written in place
 *   b1     a bool array                     .k     after a 2-D code: with at least k columns
 *   d      a double     q  an int64     n  a size (>= 0)     ?  a truth value
 * Returns 0 with an exception set (naming the argument) if an argument is not what it should be. */
static inline int take(Held *h, PyObject *const *args, Py_ssize_t nargs, const char *fn,
                       const char *spec, ...) {
    Py_ssize_t want = 0;
    for (const char *c = spec; *c; c++) want += *c == ':';
    if (nargs != want) {
        PyErr_Format(PyExc_TypeError, "%s: takes %zd arguments, got %zd", fn, want, nargs);
        return 0;
    }
    va_list ap;
    va_start(ap, spec);
    const char *p = spec;
    int ok = 1;
    for (Py_ssize_t k = 0; k < nargs && ok; k++) {
        char name[40];
        while (*p == ' ') p++;
        const char *colon = strchr(p, ':');
        size_t len = (size_t)(colon - p) < sizeof name ? (size_t)(colon - p) : sizeof name - 1;
        memcpy(name, p, len);
        name[len] = '\0';
        char code = colon[1];
        p = colon + 2;
        int nd = 0;
        long cols = 0;
        if (*p == '1' || *p == '2') nd = *p++ - '0';
        if (*p == '.') cols = strtol(p + 1, (char **)&p, 10);
        PyObject *obj = args[k];
        if (code == 'f' || code == 'F' || code == 'i' || code == 'I' || code == 'b') {
            int type = (code == 'f' || code == 'F') ? NPY_DOUBLE : code == 'b' ? NPY_BOOL : NPY_INT64;
            PyArrayObject *a = take_array(h, obj, type, nd, code == 'F' || code == 'I', name);
            *va_arg(ap, PyArrayObject **) = a;
            ok = a != NULL && (cols == 0 || check_cols(a, cols, name));
        } else if (code == 'd') {
            double v = PyFloat_AsDouble(obj);
            *va_arg(ap, double *) = v;
            if (v == -1.0 && PyErr_Occurred()) ok = wrong_argument(PyExc_TypeError, name, "a number");
        } else if (code == 'q' || code == 'n') {
            long long v = PyLong_AsLongLong(obj);
            if (code == 'q') *va_arg(ap, int64_t *) = v;
            else *va_arg(ap, npy_intp *) = (npy_intp)v;
            if (v == -1 && PyErr_Occurred()) ok = wrong_argument(PyExc_TypeError, name, "an integer");
            else if (code == 'n' && v < 0) ok = wrong_argument(PyExc_ValueError, name, "a size (>= 0)");
        } else {  /* '?' */
            int v = PyObject_IsTrue(obj);
            *va_arg(ap, int *) = v;
            ok = v >= 0;
        }
    }
    va_end(ap);
    return ok;
}

#define F64(a) ((double *)PyArray_DATA(a))
#define I64(a) ((int64_t *)PyArray_DATA(a))
#define BOOLS(a) ((npy_bool *)PyArray_DATA(a))
#define LEN(a) PyArray_DIM((a), 0)
#define NEW(nd, dims, type) new_array(&h, (nd), (dims), (type), 0)
#define ZEROS(nd, dims, type) new_array(&h, (nd), (dims), (type), 1)

PyObject *twin_relative_positions(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_edge_forces(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_sum_by_owner(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_distance_stats(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_component_minima(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_entry_offsets(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_changed_owners(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_count_present(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_expand_arrivals(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_lookup(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_store_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_candidate_distances(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_add_latencies(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_hello_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_differences(PyObject *self, PyObject *const *args, Py_ssize_t nargs);
PyObject *twin_within(PyObject *self, PyObject *const *args, Py_ssize_t nargs);

#endif
