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
 */
#define NETSWARM_TWINS_MODULE
#include "twins.h"

#define KERNEL(name, doc) {#name, (PyCFunction)(void (*)(void))twin_##name, METH_FASTCALL, doc}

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
