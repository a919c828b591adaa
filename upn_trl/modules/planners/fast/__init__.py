"""Algorithm 1 with a hand-written inner gradient, tested equal to the autograd reference
:func:`upn_trl.modules.planners.gdp.gdp_plan`: :func:`gdp_plan_fast` runs its recursions as torch
ops (``impl="fast"``, any device), :func:`gdp_plan_fused` as fused C kernels (``impl="fused"``,
CPU; ``gdp_kernels.c``, built on first use by :mod:`.kernel_build`, called through the checked
binding of :mod:`.kernel_binding`).

Files, one job each: ``params.py`` (the dynamics' tensors as the adjoint splits them),
``torch_ops.py`` / ``fused_ops.py`` (the recursions, two ways), ``inner_gradient.py`` (one plan
update's gradient and its hand-written backward), ``gdp_fast.py`` (the planning loop).
"""

from upn_trl.modules.planners.fast.gdp_fast import gdp_plan_fast, gdp_plan_fused
from upn_trl.modules.planners.fast.kernel_binding import FusedKernels, FusedKernelsUnavailable, load_kernels
from upn_trl.modules.planners.fast.params import supports_fast_path

__all__ = ["FusedKernels", "FusedKernelsUnavailable", "gdp_plan_fast", "gdp_plan_fused", "load_kernels",
           "supports_fast_path"]
