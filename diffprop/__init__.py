"""diffprop: differentiable boundary-element design of marine propellers.

The physics chain, one concern per sub-package (data flows one way):

    fluid/     water properties (ITTC 2011)
    hull/      resistance in submerged and surface conditions
    geometry/  sections, radial distributions, blade/hub/wake surfaces, panels
    bem/       influence coefficients and the Morino panel solver
    design/    design parameterisation and sensitivities

``io/``, ``plots/`` and ``cli/`` sit at the edge and may import any of the above;
nothing in the physics packages imports them.
"""

import jax

from diffprop._xla import choose_cpu_emitters

jax.config.update("jax_enable_x64", True)
#: the XLA:CPU emitters asked for at import (``diffprop._xla``: the classic ones, which
#: compile diffprop's many small kernels faster), or why the setting was left alone
XLA_EMITTERS = choose_cpu_emitters()

__version__ = "0.1.0"
