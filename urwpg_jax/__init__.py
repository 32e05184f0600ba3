"""urwpg-jax: a faithful, vectorised JAX re-implementation of the URWPGSim2D robotic-fish simulator.

Importing this package sets the process-wide XLA options that bit-exactness needs (see
:mod:`urwpg_jax._xla_setup`): import it before ``jax`` in a fresh process.
"""

from . import _xla_setup  # noqa: F401  (must run before JAX starts)

__version__ = "0.1.0"

from .missions import make  # noqa: E402, F401  (after _xla_setup; the package API)
