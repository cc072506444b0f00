/* The control round's twins (netswarm/control/kernels.py): eqs. (2)-(4) per edge and by owner, and
 * Table II's Avr(i) and SD(i).
 * Each repeats its numpy reference operation for operation (see twins.h and netswarm/compiled.py). */
#include "twins.h"

/* relative_positions(position (E,3), believed (N,3), owner (E,)) -> position - believed[owner] */
PyObject *twin_relative_positions(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *position, *believed, *owner, *out;
    if (!take(&h, args, nargs, "relative_positions", "position:f2.3 believed:f2.3 owner:i1", &position,
              &believed, &owner)) goto fail;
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
    return finish(&h);
fail:
    return drop(&h);
}

/* edge_forces(diff (E,3), dist (E,), desired_m, repulsion_m3, floor_r, spring, gain) -> (f_a, f_r):
 * eqs. (2)-(3) per edge as forces.edge_pair_forces computes them. */
PyObject *twin_edge_forces(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *diff, *dist, *f_a, *f_r;
    double desired_m, repulsion_m3, floor_r, gain;
    int spring;
    if (!take(&h, args, nargs, "edge_forces",
              "diff:f2.3 dist:f1 desired_m:d repulsion_m3:d floor_r:d spring:? gain:d",
              &diff, &dist, &desired_m, &repulsion_m3, &floor_r, &spring, &gain)) goto fail;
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
    return finish(&h);
fail:
    return drop(&h);
}

/* sum_by_owner(owner (E,), vectors (E,3), n) -> (n,3): bincount's order, edge by edge from 0.0 */
PyObject *twin_sum_by_owner(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *owner, *vectors, *out;
    npy_intp n;
    if (!take(&h, args, nargs, "sum_by_owner", "owner:i1 vectors:f2.3 n_robots:n", &owner, &vectors, &n))
        goto fail;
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
    return finish(&h);
fail:
    return drop(&h);
}

/* distance_stats(owner (E,), distance_m (E,), n) -> (mean, sd, count): Table II's Avr(i) and SD(i) as
 * adaptive.neighbour_distance_stats computes them (NaN where a robot has too few entries). */
PyObject *twin_distance_stats(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *owner, *distance, *mean, *sd, *count;
    double *s1 = NULL, *s2 = NULL;
    npy_intp n;
    if (!take(&h, args, nargs, "distance_stats", "owner:i1 distance_m:f1 n_robots:n", &owner, &distance, &n))
        goto fail;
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
    return finish(&h);
fail:
    free(s1);
    free(s2);
    return drop(&h);
}
