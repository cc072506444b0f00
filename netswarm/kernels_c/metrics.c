/* The metrics' twins (netswarm/metrics/sets.py): the per-round comparisons of tables and true links.
 * Each repeats its numpy reference operation for operation (see twins.h and netswarm/compiled.py). */
#include "twins.h"

/* component_minima(n, src, dst, nodes) -> each robot's smallest connected id: union-find whose root is
 * always the smallest id of its set, the label the reference's propagation converges to. */
PyObject *twin_component_minima(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *src, *dst, *nodes, *out;
    npy_intp n;
    if (!take(&h, args, nargs, "component_minima", "n:n src:i1 dst:i1 nodes:b1", &n, &src, &dst, &nodes))
        goto fail;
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
    return finish(&h);
fail:
    return drop(&h);
}

/* entry_offsets(position (N,3), keys (E,), n) -> true position of each entry's owner minus its
 * neighbour's (keys owner * n + neighbour) */
PyObject *twin_entry_offsets(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *position, *keys, *out;
    npy_intp n;
    if (!take(&h, args, nargs, "entry_offsets", "position:f2.3 keys:i1 n:n", &position, &keys, &n)) goto fail;
    if (n == 0) { wrong_argument(PyExc_ValueError, "n", "positive"); goto fail; }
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
    return finish(&h);
fail:
    return drop(&h);
}

/* changed_owners(prev_keys, keys, n) -> owners (sorted, unique) with a key in one sorted list and not
 * the other: one merge of the two lists, which visits keys, and so owners, in order. */
PyObject *twin_changed_owners(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *prev, *keys, *out;
    int64_t *buf = NULL;
    npy_intp n;
    if (!take(&h, args, nargs, "changed_owners", "prev_keys:i1 keys:i1 n:n", &prev, &keys, &n)) goto fail;
    if (n == 0) { wrong_argument(PyExc_ValueError, "n", "positive"); goto fail; }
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
    return finish(&h);
fail:
    free(buf);
    return drop(&h);
}

/* count_present(sorted_keys, query) -> how many of query (sorted) are in sorted_keys (sorted, unique) */
PyObject *twin_count_present(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *sorted, *query;
    if (!take(&h, args, nargs, "count_present", "sorted_keys:i1 query:i1", &sorted, &query)) return drop(&h);
    const int64_t *s = I64(sorted), *q = I64(query);
    npy_intp size = LEN(sorted), i = 0;
    long long count = 0;
    for (npy_intp k = 0; k < LEN(query); k++) {  /* one merge: both lists ascend */
        while (i < size && s[i] < q[k]) i++;
        if (i < size && s[i] == q[k]) count++;
    }
    release_arguments(&h, 1);
    return PyLong_FromLongLong(count);
}
