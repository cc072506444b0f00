/* The medium's twins (netswarm/radio/batch.py, packets.py, pairs.py): candidate receivers, HELLO
 * rows, latency sums and the pair index's gathers and selection.
 * Each repeats its numpy reference operation for operation (see twins.h and netswarm/compiled.py). */
#include "twins.h"

/* candidate_distances(indptr, senders, t_s, t0_s, a, b2, c, dst) -> (HELLO, receiver, squared
 * distance a + tau (b2 + tau c)) per candidate pair of each HELLO's sender */
PyObject *twin_candidate_distances(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *indptr, *senders, *t_s, *a, *b2, *c, *dst, *hello_of, *receiver, *d2;
    double t0_s;
    if (!take(&h, args, nargs, "candidate_distances",
              "indptr:i1 senders:i1 t_s:f1 t0_s:d a:f1 b2:f1 c:f1 dst:i1",
              &indptr, &senders, &t_s, &t0_s, &a, &b2, &c, &dst)) goto fail;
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
    return finish(&h);
fail:
    return drop(&h);
}

/* add_latencies(total_s, latency_s, counts) -> total_s + latency_s * counts[k], one broadcast after
 * another in send order */
PyObject *twin_add_latencies(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *counts;
    double total, latency;
    if (!take(&h, args, nargs, "add_latencies", "total_s:d latency_s:d counts:i1", &total, &latency, &counts))
        return drop(&h);
    const int64_t *cv = I64(counts);
    for (npy_intp k = 0; k < LEN(counts); k++) total += latency * (double)cv[k];
    release_arguments(&h, 1);
    return PyFloat_FromDouble(total);
}

/* hello_rows(t_s, senders, seqs, t0_s, believed_m (N,3), velocity_mps (N,3), advertised (N,W),
 *            advert_step) -> (m, 7 + W) rows of Hello's fields */
PyObject *twin_hello_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *t_s, *senders, *seqs, *bel, *vel, *adv, *out;
    double t0_s, advert_step;
    if (!take(&h, args, nargs, "hello_rows",
              "t_s:f1 senders:i1 seqs:i1 t0_s:d believed_m:f2.3 velocity_mps:f2.3 advertised:f2 "
              "advert_step:d",
              &t_s, &senders, &seqs, &t0_s, &bel, &vel, &adv, &advert_step)) goto fail;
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
    return finish(&h);
fail:
    return drop(&h);
}

/* differences(pos (N,3), vel (N,3), i, j) -> (pos[j] - pos[i], vel[j] - vel[i]) */
PyObject *twin_differences(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *pos, *vel, *ia, *ja, *dp, *dv;
    if (!take(&h, args, nargs, "differences", "pos:f2.3 vel:f2.3 i:i1 j:i1", &pos, &vel, &ia, &ja)) goto fail;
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
    return finish(&h);
fail:
    return drop(&h);
}

/* within(a_u, b_u, c_u, r2, und, src, dst, n) -> (indptr, src, dst, a, b, c) of the directed pairs
 * whose undirected pair und[k] is within sqrt(r2), in order, with CSR row pointers by sender */
PyObject *twin_within(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *a_u, *b_u, *c_u, *und, *src, *dst, *indptr, *o_src, *o_dst, *oa, *ob, *oc;
    double r2;
    npy_intp n;
    if (!take(&h, args, nargs, "within", "a_u:f1 b_u:f1 c_u:f1 r2:d und:i1 src:i1 dst:i1 n:n",
              &a_u, &b_u, &c_u, &r2, &und, &src, &dst, &n)) goto fail;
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
    return finish(&h);
fail:
    return drop(&h);
}
