"""In-tree PEP 517 backend: maturin, set up for one portable wheel.

The wheel is ``cp39-abi3-manylinux_2_28_x86_64``: one file for CPython 3.9 and every later version,
installable on glibc 2.28 and newer (RHEL/Rocky 8, Ubuntu 20.04, Debian 11 and later). Two things
make that possible, and this module arranges both before handing over to maturin:

* **zig as the linker** (``--zig``, the ``ziglang`` package from PyPI): links against glibc 2.28's
  symbol versions whatever the build machine's glibc is;
* **the BLAS**: Clarabel's PSD cones call eight LAPACK/BLAS routines. The system OpenBLAS of a
  recent distribution needs glibc 2.34, so the wheel uses ``scipy-openblas32`` (the OpenBLAS that
  SciPy ships, glibc 2.27, no libgfortran) instead: its library is copied to a stable directory
  under the cargo target dir, ``openblas-src``'s pkg-config probe is pointed at it, and the
  ``scipy-openblas`` feature compiles the forwarders of ``src/blas.rs`` (its symbols carry a
  ``scipy_`` prefix). maturin's auditwheel repair then copies the library into ``pyvsrehab.libs/``.

``MATURIN_PEP517_ARGS`` set by the caller wins over the default below (e.g. ``--compatibility off``
for a quick local build against the system OpenBLAS, without the feature).
"""

import os
import shutil
import sys
from pathlib import Path

_HERE = Path(__file__).resolve().parent.parent  # crates/pyvsrehab
_DEFAULT_ARGS = "--zig --compatibility manylinux_2_28 --features scipy-openblas"


def _prepend(var: str, value: str) -> None:
    old = os.environ.get(var)
    os.environ[var] = value if not old else value + os.pathsep + old


def _stage_openblas() -> None:
    """Copies libscipy_openblas to <target>/scipy-openblas/<version>/ and writes openblas.pc there.

    A stable path keeps cargo's fingerprints (the build script's link flags) unchanged from one
    build to the next even when the package itself lives in a fresh isolated build environment.
    """
    import scipy_openblas32  # a build requirement (pyproject.toml)

    src = Path(scipy_openblas32.get_lib_dir()) / "libscipy_openblas.so"
    target = Path(os.environ.get("CARGO_TARGET_DIR", _HERE.parent.parent / "target"))
    dest = target / "scipy-openblas" / scipy_openblas32.__version__
    dest.mkdir(parents=True, exist_ok=True)
    lib = dest / src.name
    if not lib.exists() or lib.stat().st_size != src.stat().st_size:
        shutil.copy2(src, lib)
    pc = (
        f"libdir={dest}\n"
        "Name: openblas\n"
        "Description: scipy-openblas32 (symbols prefixed scipy_), for the pyvsrehab wheel\n"
        f"Version: {scipy_openblas32.__version__}\n"
        "Libs: -L${libdir} -lscipy_openblas\n"
        "Cflags:\n"
    )
    pcfile = dest / "openblas.pc"
    if not pcfile.exists() or pcfile.read_text() != pc:
        pcfile.write_text(pc)
    _prepend("PKG_CONFIG_PATH", str(dest))
    _prepend("LD_LIBRARY_PATH", str(dest))  # where the auditwheel repair finds it


if "MATURIN_PEP517_ARGS" not in os.environ:
    os.environ["MATURIN_PEP517_ARGS"] = _DEFAULT_ARGS
    # maturin runs `python -m ziglang` with the first python on PATH: make it this one (the
    # build environment's, where ziglang is installed), also when the venv is not activated.
    _prepend("PATH", os.path.dirname(sys.executable))
    _stage_openblas()

from maturin import *  # noqa: E402,F401,F403
