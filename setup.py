"""Build of motorlearn's compiled core: every ``.pyx`` file under ``src/motorlearn`` becomes an
extension module of the same dotted name, and ``motorlearn._cyutility`` holds the utility code
Cython would otherwise copy into each (memoryviews: it halves the compile time, measured by
``benchmarks/startup_bench.py``'s install row).

The core is compiled without fast-math and without floating-point contraction (no FMA), so
that every operation rounds as written and every reduction keeps its order, for the
compiler's baseline instruction set (no ``-march``): the numbers ``tests/test_pinned_numbers.py``
pins are this build's. A build for the host's instruction set (``-march=native``) gives
results that differ in the last bits, even for the plant under PD alone, so it is not offered.

``MOTORLEARN_DEBUG_BUILD=1`` builds for debugging instead: no optimisation, debug symbols,
and Cython's bounds, wrap-around and initialisation checks switched on
(``MOTORLEARN_DEBUG_BUILD=1 pip install -e .``).
"""

from __future__ import annotations

import os
from pathlib import Path

from Cython.Build import cythonize
from setuptools import Extension, setup

ROOT = Path(__file__).resolve().parent
SRC = ROOT / "src"
DEBUG = os.environ.get("MOTORLEARN_DEBUG_BUILD", "") not in ("", "0")

FLAGS = ["-ffp-contract=off", "-fno-fast-math", "-fno-finite-math-only"]
FLAGS += ["-O0", "-g"] if DEBUG else ["-O2"]

DIRECTIVES = {
    "language_level": 3,
    "boundscheck": DEBUG,
    "wraparound": False,
    "initializedcheck": DEBUG,
    "cdivision": True,       # C division: no zero check (the kernels guard their divisors)
    "cpow": True,            # x ** y is C's pow; write x * x where the source squares
    "infer_types": True,
    "embedsignature": True,
    "binding": False,
}


SHARED = "motorlearn._cyutility"
"""The one module holding Cython's utility code (memoryviews, ...) for every module of the
core, instead of a copy in each (Cython's shared utility module)."""


def _extensions() -> list[Extension]:
    out = [Extension(SHARED, ["src/motorlearn/_cyutility.c"], extra_compile_args=FLAGS)]
    for pyx in sorted(SRC.rglob("*.pyx")):
        rel = pyx.relative_to(SRC).with_suffix("")
        name = ".".join(rel.parts)
        out.append(Extension(name, [str(pyx.relative_to(ROOT))],
                             include_dirs=[str(pyx.parent.relative_to(ROOT)),
                                           "src/motorlearn/learning"],
                             extra_compile_args=FLAGS,
                             define_macros=[("NPY_NO_DEPRECATED_API", "NPY_1_7_API_VERSION")]))
    return out


# the modules are translated (cythonize's threads) and compiled (build_ext's) on every core
setup(ext_modules=cythonize(_extensions(), compiler_directives=DIRECTIVES,
                            include_path=[str(SRC)], nthreads=os.cpu_count() or 1,
                            shared_utility_qualified_name=SHARED, quiet=True),
      options={"build_ext": {"parallel": os.cpu_count() or 1}})
