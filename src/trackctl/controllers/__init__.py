"""Controllers, one module per family; their scenario tables are in ``configs``."""

from trackctl.controllers.configs import CTCConfig, PDConfig, PDGravityConfig, PIDConfig
from trackctl.controllers.ctc import ComputedTorque
from trackctl.controllers.pd import PD, PDGravity
from trackctl.controllers.pid import PID

__all__ = [
    "CTCConfig",
    "ComputedTorque",
    "PD",
    "PDConfig",
    "PDGravity",
    "PDGravityConfig",
    "PID",
    "PIDConfig",
]
