"""Builds netswarm's one compiled module, ``netswarm._kernels``: the C twins of netswarm/compiled.py, whose
sources are in netswarm/kernels_c/.

Everything else is in pyproject.toml. The extension is optional: where it cannot be built (no C
compiler), netswarm installs anyway and runs its numpy references, which give the same results.
"""

import numpy
from setuptools import Extension, setup

setup(ext_modules=[Extension(
    "netswarm._kernels",
    [f"netswarm/kernels_c/{name}.c" for name in ("module", "control", "metrics", "tables", "radio")],
    depends=["netswarm/kernels_c/twins.h"], include_dirs=[numpy.get_include()],
    # No fused multiply-add and no fast-math: the twins must round as numpy's separate operations do.
    extra_compile_args=["-O2", "-ffp-contract=off", "-fno-fast-math", "-std=c11"],
    optional=True,
)])
