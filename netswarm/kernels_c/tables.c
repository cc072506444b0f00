/* The neighbour tables' twins (netswarm/protocol/table_kernels.py): a flush's spreading, lookup and
 * row stores.
 * Each repeats its numpy reference operation for operation (see twins.h and netswarm/compiled.py). */
#include "twins.h"

/* expand_arrivals(fields (m,W), counts (m,), receivers (R,), n, int_cols, seq_col, span)
 *   -> (item_of, int_fields (m, len(int_cols)), keys, seq, sort_key) */
PyObject *twin_expand_arrivals(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *fields, *counts, *receivers, *int_cols, *item_of, *int_fields, *keys, *seq, *sort_key;
    int64_t n, span;
    npy_intp seq_col;
    if (!take(&h, args, nargs, "expand_arrivals",
              "fields:f2 counts:i1 receivers:i1 n:q int_cols:i1 seq_col:n span:q",
              &fields, &counts, &receivers, &n, &int_cols, &seq_col, &span)) goto fail;
    npy_intp m = LEN(counts), size = LEN(receivers), n_cols = LEN(int_cols), width = PyArray_DIM(fields, 1);
    if (LEN(fields) < m || width < 1 || seq_col < 0 || seq_col >= n_cols) { bad_index("fields"); goto fail; }
    npy_intp dims_m[2] = {m, n_cols}, dims_r[1] = {size};
    if (!(item_of = NEW(1, dims_r, NPY_INT64)) || !(int_fields = NEW(2, dims_m, NPY_INT64)) ||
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
    return finish(&h);
fail:
    return drop(&h);
}

/* lookup(index_keys, keys) -> (searchsorted positions, found), both lists sorted and unique */
PyObject *twin_lookup(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *index, *keys, *at, *found;
    if (!take(&h, args, nargs, "lookup", "index_keys:i1 keys:i1", &index, &keys)) goto fail;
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
    return finish(&h);
fail:
    return drop(&h);
}

/* store_rows(store_float (S,F), store_int (S,I), heard (S,), slots (K,), rows (K,), fields (m,W),
 *            int_fields (m,I), arrival_s (m,), float_cols (F',)) -> None, writing HELLO rows[k] into
 * slot slots[k] */
PyObject *twin_store_rows(PyObject *self, PyObject *const *args, Py_ssize_t nargs) {
    Held h = HELD_INIT;
    PyArrayObject *sf, *si, *heard, *slots, *rows, *fields, *ifl, *arrival, *fcols;
    if (!take(&h, args, nargs, "store_rows",
              "store_float:F2 store_int:I2 heard:F1 slots:i1 rows:i1 fields:f2 int_fields:i2 arrival_s:f1 "
              "float_cols:i1", &sf, &si, &heard, &slots, &rows, &fields, &ifl, &arrival, &fcols)) goto fail;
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
    release_arguments(&h, 1);
    Py_RETURN_NONE;
fail:
    return drop(&h);
}
