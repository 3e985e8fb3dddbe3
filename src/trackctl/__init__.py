"""trackctl: design, simulate, tune and compare trajectory-tracking controllers.

Importing trackctl enables JAX's 64-bit mode (``jax_enable_x64``) once, for the whole
process: control studies compare errors of 1e-6 rad and integrate stiff plants, which float32
cannot resolve. Every array trackctl creates is float64.
"""

import jax

jax.config.update("jax_enable_x64", True)

__version__ = "0.1.0"
