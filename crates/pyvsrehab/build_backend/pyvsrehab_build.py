"""In-tree PEP 517 backend: maturin, but with the wheel repaired into a self-contained one.

maturin's PEP 517 hooks pass ``--compatibility off`` (a plain local ``linux`` wheel, no auditwheel
repair) unless told otherwise through ``MATURIN_PEP517_ARGS``. Clarabel links the system OpenBLAS
(and through it libgfortran), so a plain ``pip install ./crates/pyvsrehab`` would give a wheel that
needs those libraries at import. Defaulting the variable here makes maturin's built-in auditwheel
copy them into ``pyvsrehab.libs/`` and set the rpath (``[tool.maturin] auditwheel = "repair"``).
Set ``MATURIN_PEP517_ARGS`` yourself to override.
"""

import os

os.environ.setdefault("MATURIN_PEP517_ARGS", "--compatibility manylinux_2_35")

from maturin import *  # noqa: E402,F401,F403
