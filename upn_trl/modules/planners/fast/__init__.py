"""Algorithm 1 with a hand-written inner gradient (:func:`gdp_plan_fast`), tested equal to the
autograd reference :func:`upn_trl.modules.planners.gdp.gdp_plan`."""

from upn_trl.modules.planners.fast.gdp_fast import gdp_plan_fast, supports_fast_path

__all__ = ["gdp_plan_fast", "supports_fast_path"]
